//! The thresholds of the fault conditions and their safe ranges.

use serde::{Deserialize, Serialize};

use crate::error::{check_range, check_range_u32, ControlError};

/// Thresholds of the fault conditions. Every field has a safe range (checked by
/// [`SupervisorConfig::validate`]), chosen for a 10–90 fps camera and 100 Hz control ticks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupervisorConfig {
    /// Stale depth: no new frame for longer than this, s. Default 0.5 s (5 frames at 10 fps).
    /// Range 0.05..=2 s.
    pub stale_depth_timeout_s: f64,
    /// A frame with fewer valid pixels than this fraction of all pixels is invalid. Default 0.2.
    /// Range 0.01..=0.9.
    pub min_valid_pixel_fraction: f64,
    /// This many consecutive invalid frames raise `invalid_frame`. Default 3. Range 1..=30
    /// (3 s at 10 fps).
    pub invalid_frames_to_fault: u32,
    /// This many consecutive valid frames with identical content raise `frame_frozen`.
    /// Default 5 (0.5 s at 10 fps). Range 2..=30.
    pub frozen_frames_to_fault: u32,
    /// Content fingerprints of this many past frames are kept: a frame repeating one of them
    /// (other than the previous) is `frame_out_of_order`. Default 30. Range 2..=300.
    pub frame_history: u32,
    /// This many consecutive implausible frames raise `depth_implausible`. Default 3.
    /// Range 1..=30.
    pub implausible_frames_to_fault: u32,
    /// A frame with more than this fraction of its valid pixels outside the sensor's range
    /// ([`FrameInfo::SENSOR_MIN_DEPTH_MM`](super::FrameInfo::SENSOR_MIN_DEPTH_MM)..=[`FrameInfo::SENSOR_MAX_DEPTH_MM`](super::FrameInfo::SENSOR_MAX_DEPTH_MM)) is implausible.
    /// Default 0.5. Range 0.05..=1.
    pub max_out_of_range_fraction: f64,
    /// Heartbeat loss: the actuator's heartbeat counter unchanged for longer than this, s.
    /// Default 0.5 s. Range 0.1..=2 s (the board's status period is 50 ms).
    pub heartbeat_timeout_s: f64,
    /// A reading at or above ADC max − this is at the rail. Default 2 (1021..=1023 on a 10-bit
    /// ADC). Range 0..=64 counts.
    pub fsr_rail_margin_counts: u16,
    /// Consecutive rail readings that raise `fsr_at_rail`. Default 2 (a 2-sample glitch is a
    /// fault). Range 1..=10.
    pub fsr_rail_samples: u32,
    /// Two consecutive readings further apart than this are `fsr_jump`, N. Default 8 N (the
    /// simulated glove's fastest contact adds ≈1 N per 10 ms). Range 1..=50 N.
    pub fsr_max_jump_n: f64,
    /// Below this force the FSR counts as reading nothing (for `fsr_open`), N. Default 0.2 N
    /// (the FSR 402's turn-on force). Range 0..=2 N.
    pub fsr_open_force_n: f64,
    /// The motor counts as loaded when the measured closure velocity is below this fraction of
    /// the unloaded velocity of its command. Default 0.4. Range 0.05..=0.9.
    pub loaded_velocity_fraction: f64,
    /// … or below this fraction of the best velocity ratio seen since `effort_settle_s` in this
    /// close (the glove's own free motion, whatever its servo model error). Default 0.85
    /// (≈5 N of contact on the simulated glove). Range 0.3..=0.95.
    pub loaded_relative_fraction: f64,
    /// The load check starts this long after closing began (servo lag and slew), s.
    /// Default 0.25 s. Range 0.05..=1 s.
    pub effort_settle_s: f64,
    /// Loaded with no force for this long is `fsr_open`, s. Default 0.02 s. Range 0.01..=0.5 s.
    pub fsr_plausibility_time_s: f64,
    /// An unchanged reading over this much closure travel while closing is `fsr_stuck`.
    /// Default 0.1 (15 N of contact at the simulated glove's stiffness). Range 0.02..=0.5.
    pub fsr_stuck_closure_delta: f64,
    /// Readings at or below this are "no contact" for the stuck check, counts. Default 5 (the
    /// paper's Δ5 dead zone). Range 0..=100.
    pub fsr_stuck_min_adc: u16,
    /// A release the actuator does not confirm within this is `release_not_confirmed`, s.
    /// Default 0.5 s. Range 0.05..=2 s.
    pub release_confirm_timeout_s: f64,
    /// Check the FSR in every mode, not just the force-sensing mode (e.g. when the FSR also
    /// feeds the servo's force limit). Default true.
    pub check_fsr_always: bool,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            stale_depth_timeout_s: 0.5,
            min_valid_pixel_fraction: 0.2,
            invalid_frames_to_fault: 3,
            frozen_frames_to_fault: 5,
            frame_history: 30,
            implausible_frames_to_fault: 3,
            max_out_of_range_fraction: 0.5,
            heartbeat_timeout_s: 0.5,
            fsr_rail_margin_counts: 2,
            fsr_rail_samples: 2,
            fsr_max_jump_n: 8.0,
            fsr_open_force_n: 0.2,
            loaded_velocity_fraction: 0.4,
            loaded_relative_fraction: 0.85,
            effort_settle_s: 0.25,
            fsr_plausibility_time_s: 0.02,
            fsr_stuck_closure_delta: 0.1,
            fsr_stuck_min_adc: 5,
            release_confirm_timeout_s: 0.5,
            check_fsr_always: true,
        }
    }
}

impl SupervisorConfig {
    /// Checks every field against its safe range; `field` is the path of this value in the
    /// configuration.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        let f = |n: &str| format!("{field}.{n}");
        for (n, v, lo, hi, unit) in [
            (
                "stale_depth_timeout_s",
                self.stale_depth_timeout_s,
                0.05,
                2.0,
                "s",
            ),
            (
                "min_valid_pixel_fraction",
                self.min_valid_pixel_fraction,
                0.01,
                0.9,
                "",
            ),
            (
                "max_out_of_range_fraction",
                self.max_out_of_range_fraction,
                0.05,
                1.0,
                "",
            ),
            (
                "heartbeat_timeout_s",
                self.heartbeat_timeout_s,
                0.1,
                2.0,
                "s",
            ),
            ("fsr_max_jump_n", self.fsr_max_jump_n, 1.0, 50.0, "N"),
            ("fsr_open_force_n", self.fsr_open_force_n, 0.0, 2.0, "N"),
            (
                "loaded_velocity_fraction",
                self.loaded_velocity_fraction,
                0.05,
                0.9,
                "",
            ),
            (
                "loaded_relative_fraction",
                self.loaded_relative_fraction,
                0.3,
                0.95,
                "",
            ),
            ("effort_settle_s", self.effort_settle_s, 0.05, 1.0, "s"),
            (
                "fsr_plausibility_time_s",
                self.fsr_plausibility_time_s,
                0.01,
                0.5,
                "s",
            ),
            (
                "fsr_stuck_closure_delta",
                self.fsr_stuck_closure_delta,
                0.02,
                0.5,
                "",
            ),
            (
                "release_confirm_timeout_s",
                self.release_confirm_timeout_s,
                0.05,
                2.0,
                "s",
            ),
        ] {
            check_range(&f(n), v, lo, hi, unit)?;
        }
        for (n, v, lo, hi) in [
            (
                "invalid_frames_to_fault",
                self.invalid_frames_to_fault,
                1,
                30,
            ),
            ("frozen_frames_to_fault", self.frozen_frames_to_fault, 2, 30),
            ("frame_history", self.frame_history, 2, 300),
            (
                "implausible_frames_to_fault",
                self.implausible_frames_to_fault,
                1,
                30,
            ),
            ("fsr_rail_samples", self.fsr_rail_samples, 1, 10),
            (
                "fsr_rail_margin_counts",
                u32::from(self.fsr_rail_margin_counts),
                0,
                64,
            ),
            (
                "fsr_stuck_min_adc",
                u32::from(self.fsr_stuck_min_adc),
                0,
                100,
            ),
        ] {
            check_range_u32(&f(n), v, lo, hi)?;
        }
        Ok(())
    }
}
