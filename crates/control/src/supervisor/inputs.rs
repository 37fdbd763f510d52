//! What the supervisor looks at: the frame facts ([`FrameInfo`]), the step's inputs
//! ([`SupervisorInputs`]) and the facts only the run loop knows ([`SafetyInputs`]).

use serde::{Deserialize, Serialize};

use crate::event::Phase;

/// Frame-level facts the supervisor checks (cheap to compute by the caller, one pass over the
/// depth buffer in [`FrameInfo::from_depth`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameInfo {
    /// Frame number from the source, strictly increasing in a healthy stream.
    pub frame: u64,
    /// Pixels with a non-zero depth (0 = unknown, never "near").
    pub valid_pixels: usize,
    /// All pixels of the frame.
    pub total_pixels: usize,
    /// 64-bit FNV-1a fingerprint of the depth buffer (values and size); `None` = not computed
    /// (the content checks `frame_frozen` / repeated content are skipped).
    pub fingerprint: Option<u64>,
    /// Smallest and largest valid depth, mm; `None` = not computed or no valid pixel.
    pub depth_range_mm: Option<(f64, f64)>,
    /// Valid pixels outside [`FrameInfo::SENSOR_MIN_DEPTH_MM`]..=[`FrameInfo::SENSOR_MAX_DEPTH_MM`].
    pub out_of_range_pixels: usize,
    /// The source's timestamp of the frame, s, if it has one (set with
    /// [`FrameInfo::with_source_time_s`]); going backwards is `frame_out_of_order`.
    pub source_time_s: Option<f64>,
}

impl FrameInfo {
    /// Nearest depth a RealSense D4xx reports, mm (below its minimum Z it reports 0).
    pub const SENSOR_MIN_DEPTH_MM: f64 = 50.0;
    /// Farthest plausible depth of a D4xx, mm (its RMS error exceeds 2 % beyond ≈10 m).
    pub const SENSOR_MAX_DEPTH_MM: f64 = 10_000.0;

    /// Counts, fingerprints and ranges a depth image in one pass.
    pub fn from_depth(frame: u64, depth: &exograsp_core::DepthImage) -> Self {
        const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
        const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;
        let mut h = FNV_OFFSET;
        for b in [depth.width, depth.height] {
            h = (h ^ u64::from(b)).wrapping_mul(FNV_PRIME);
        }
        let unit_mm = depth.depth_unit_m * 1000.0;
        let lo_raw = Self::SENSOR_MIN_DEPTH_MM / unit_mm;
        let hi_raw = Self::SENSOR_MAX_DEPTH_MM / unit_mm;
        let mut valid = 0usize;
        let mut out = 0usize;
        let mut min = u16::MAX;
        let mut max = 0u16;
        for &d in &depth.data {
            h = (h ^ u64::from(d)).wrapping_mul(FNV_PRIME);
            if d != 0 {
                valid += 1;
                min = min.min(d);
                max = max.max(d);
                let x = f64::from(d);
                if x < lo_raw || x > hi_raw {
                    out += 1;
                }
            }
        }
        Self {
            frame,
            valid_pixels: valid,
            total_pixels: depth.data.len(),
            fingerprint: Some(h),
            depth_range_mm: (valid > 0)
                .then(|| (f64::from(min) * unit_mm, f64::from(max) * unit_mm)),
            out_of_range_pixels: out,
            source_time_s: None,
        }
    }

    /// Facts from pixel counts only (no content checks), e.g. for tests and benchmarks.
    pub fn from_counts(frame: u64, valid_pixels: usize, total_pixels: usize) -> Self {
        Self {
            frame,
            valid_pixels,
            total_pixels,
            fingerprint: None,
            depth_range_mm: None,
            out_of_range_pixels: 0,
            source_time_s: None,
        }
    }

    /// The same facts with the source's timestamp of the frame, s.
    pub fn with_source_time_s(self, t_s: f64) -> Self {
        Self {
            source_time_s: Some(t_s),
            ..self
        }
    }
}

/// What the supervisor looks at in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorInputs<'a> {
    /// A new depth frame arrived in this step.
    pub frame: Option<FrameInfo>,
    /// Whether depth faults apply (the active mode uses the camera).
    pub depth_required: bool,
    /// FSR readings of this step (empty if none arrived).
    pub fsr_adc: &'a [u16],
    /// Force of the largest reading of this step, N (`None` if none arrived or out of range).
    pub fsr_force_n: Option<f64>,
    /// The ADC's maximum count.
    pub fsr_adc_max: u16,
    /// Whether FSR faults apply.
    pub fsr_checked: bool,
    /// The actuator's heartbeat counter, if a status arrived in this step.
    pub heartbeat: Option<u32>,
    /// Grasp phase at the start of this step, and when it was entered, s.
    pub phase: Phase,
    /// When `phase` was entered, s.
    pub phase_since_s: f64,
    /// Last measured closure, if the actuator measures it.
    pub closure: Option<f64>,
    /// Measured closure velocity, 1/s (the servo PID's estimate).
    pub velocity_per_s: f64,
    /// Closure velocity the last servo command gives an unloaded glove, 1/s (servo model).
    pub expected_velocity_per_s: f64,
    /// The closure is at the opening travel limit.
    pub at_opening_limit: bool,
    /// See [`SafetyInputs`].
    pub safety: SafetyInputs,
    /// E-stop asserted.
    pub estop: bool,
    /// The clock check failed in this step.
    pub clock_invalid: bool,
    /// User action: arm / re-arm.
    pub arm: bool,
    /// Start-up arm for unattended runs (`start_armed`): arm as soon as the system is healthy,
    /// silently until then; never after a fault.
    pub arm_when_ready: bool,
    /// User action: disarm.
    pub disarm: bool,
    /// A pending grasp's locked object was last seen within the contact range (the vision
    /// mode's `intent.contact_range_mm`): the hand is at the object, whose near surface is
    /// inside the camera's minimum range, so invalid frames are expected in Armed as they are
    /// in Closing — an alert, not a stop.
    pub close_range: bool,
}

impl Default for SupervisorInputs<'_> {
    fn default() -> Self {
        Self {
            frame: None,
            depth_required: false,
            fsr_adc: &[],
            fsr_force_n: None,
            fsr_adc_max: 1023,
            fsr_checked: false,
            heartbeat: None,
            phase: Phase::Idle,
            phase_since_s: 0.0,
            closure: None,
            velocity_per_s: 0.0,
            expected_velocity_per_s: 0.0,
            at_opening_limit: false,
            safety: SafetyInputs::default(),
            estop: false,
            clock_invalid: false,
            arm: false,
            arm_when_ready: false,
            disarm: false,
            close_range: false,
        }
    }
}

/// Facts only the run loop knows, fed with [`crate::Controller::step_with`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SafetyInputs {
    /// A termination signal (SIGINT, SIGTERM, SIGHUP) has been received; keep it set.
    pub signal: bool,
    /// The board's fault bits (`exograsp_protocol::faults`) from its last status; a bit that
    /// appears raises `board_fault`.
    pub board_faults: u16,
    /// The actuator's own report of the release: `Some(true)` releasing or open, `Some(false)`
    /// holding / following commands, `None` unknown (e.g. the simulated glove).
    pub release_confirmed: Option<bool>,
    /// A release request to the actuator failed in this step (e.g. the link refused or timed
    /// out): `release_not_confirmed` at once.
    pub release_failed: bool,
    /// The actuator's closure is a measurement taken at every step (the simulated glove, a
    /// glove with an encoder), not an estimate integrated from the commands (the board's dead
    /// reckoning, updated every 50 ms): only then does the motor's effort tell a load, and the
    /// effort-based `fsr_open` check apply.
    pub closure_measured: bool,
}
