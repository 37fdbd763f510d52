//! Force-sensing mode (Section II-D, after Rho et al.): close when the fingertip FSR detects
//! contact, with the paper's Δ5-count dead zone.
//!
//! Definitions (the paper says only "a small pressure dead zone was established at a threshold
//! of Δ5 ADC readings to prevent unintended actions"):
//!
//! * **Dead zone**: a reading r with r ≤ baseline + Δ (Δ = `dead_zone_counts` = 5, baseline =
//!   the no-load reading, 0 counts for the paper's pull-down divider) is *no contact*, whatever
//!   the threshold; such a reading never triggers.
//! * **Trigger**: any sensor with r > baseline + Δ **and** r ≥ the threshold (given as a force,
//!   converted to counts with the FSR calibration, or directly in counts), for
//!   `trigger_samples` consecutive readings.
//! * **Re-trigger lockout**: after a grasp starts, the mode does not trigger again until every
//!   sensor is back inside the dead zone (the finger has left the object), so a release is not
//!   immediately followed by a new close while the fingertip still touches the object.

use serde::{Deserialize, Serialize};

use crate::cycle::GraspCycle;
use crate::error::{check_range, check_range_u32, ControlError};
use crate::event::{Phase, Reason, StepCtx};
use crate::fsr::FsrConfig;

/// The trigger threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ForceThreshold {
    /// A force, N, converted to ADC counts with the FSR calibration.
    ForceN(f64),
    /// ADC counts.
    Adc(u16),
}

/// Parameters of the force-sensing mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForceModeConfig {
    /// Trigger threshold. Default 1 N (above the FSR 402's ≈0.2 N turn-on, far below the
    /// paper's 10.5 N pinch force): a light touch.
    pub threshold: ForceThreshold,
    /// Δ, ADC counts. Default 5 (the paper).
    pub dead_zone_counts: u16,
    /// No-load reading, ADC counts. Default 0.
    pub baseline_adc: u16,
    /// Consecutive above-threshold readings needed. Default 2 (rejects single-sample spikes; at
    /// ≥100 Hz sampling this adds ≤ 10 ms).
    pub trigger_samples: u32,
}

impl Default for ForceModeConfig {
    fn default() -> Self {
        Self {
            threshold: ForceThreshold::ForceN(1.0),
            dead_zone_counts: 5,
            baseline_adc: 0,
            trigger_samples: 2,
        }
    }
}

impl ForceModeConfig {
    /// Checks every field against its safe range; `field` is the path of this value in the
    /// configuration. Ranges: `threshold.force_n` 0.05..=20 N, `threshold.adc` 1..=65535,
    /// `dead_zone_counts` 0..=100, `baseline_adc` 0..=1000, `trigger_samples` 1..=20.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        match self.threshold {
            ForceThreshold::ForceN(f) => {
                check_range(&format!("{field}.threshold.force_n"), f, 0.05, 20.0, "N")?
            }
            ForceThreshold::Adc(a) => check_range_u32(
                &format!("{field}.threshold.adc"),
                u32::from(a),
                1,
                u32::from(u16::MAX),
            )?,
        }
        check_range_u32(
            &format!("{field}.dead_zone_counts"),
            u32::from(self.dead_zone_counts),
            0,
            100,
        )?;
        check_range_u32(
            &format!("{field}.baseline_adc"),
            u32::from(self.baseline_adc),
            0,
            1000,
        )?;
        check_range_u32(
            &format!("{field}.trigger_samples"),
            self.trigger_samples,
            1,
            20,
        )
    }
}

/// The force-mode trigger.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceMode {
    cfg: ForceModeConfig,
    dead_zone_top: u16,
    threshold_adc: u16,
    run: u32,
    lockout: bool,
}

impl ForceMode {
    /// The mode with its threshold converted to counts by `fsr`.
    pub fn new(cfg: ForceModeConfig, fsr: &FsrConfig) -> Self {
        let dead_zone_top = cfg.baseline_adc.saturating_add(cfg.dead_zone_counts);
        let threshold_adc = match cfg.threshold {
            ForceThreshold::Adc(a) => a,
            ForceThreshold::ForceN(f) => fsr.adc_from_force_n(f),
        };
        Self {
            cfg,
            dead_zone_top,
            threshold_adc,
            run: 0,
            lockout: false,
        }
    }

    /// The effective trigger count: the smallest reading that triggers.
    pub fn trigger_adc(&self) -> u16 {
        self.threshold_adc.max(self.dead_zone_top.saturating_add(1))
    }

    /// Upper end of the dead zone (baseline + Δ), counts.
    pub fn dead_zone_top(&self) -> u16 {
        self.dead_zone_top
    }

    /// The configuration.
    pub fn config(&self) -> &ForceModeConfig {
        &self.cfg
    }

    /// Processes this step's readings (empty = no new reading) under `motor_state`.
    pub fn step(
        &mut self,
        fsr_adc: &[u16],
        fsr: &FsrConfig,
        motor_state: bool,
        cycle: &mut GraspCycle,
        ctx: &mut StepCtx<'_>,
    ) {
        if matches!(
            cycle.phase(),
            Phase::Closing | Phase::Holding | Phase::Releasing
        ) {
            self.lockout = true;
        }
        let Some(max) = fsr_adc.iter().copied().max() else {
            return;
        };
        if max <= self.dead_zone_top {
            self.lockout = false;
        }
        if max >= self.trigger_adc() {
            self.run = self.run.saturating_add(1);
        } else {
            self.run = 0;
        }
        if motor_state
            && !self.lockout
            && cycle.phase() == Phase::Idle
            && self.run >= self.cfg.trigger_samples
        {
            cycle.transition(
                Phase::Closing,
                Reason::ForceAboveThreshold {
                    adc: max,
                    force_n: fsr.force_n_from_adc(max),
                },
                ctx,
            );
            self.lockout = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::Event;
    use proptest::prelude::*;

    fn run(mode: &mut ForceMode, cycle: &mut GraspCycle, readings: &[u16], t0: f64) -> Vec<Event> {
        let fsr = FsrConfig::default();
        let mut events = Vec::new();
        for (k, &r) in readings.iter().enumerate() {
            let mut ctx = StepCtx {
                now_s: t0 + k as f64 * 0.01,
                frame: None,
                events: &mut events,
            };
            mode.step(&[r], &fsr, true, cycle, &mut ctx);
        }
        events
    }

    #[test]
    fn readings_inside_the_dead_zone_never_trigger() {
        // Even with a threshold below the dead zone, Δ5 around the baseline wins.
        let cfg = ForceModeConfig {
            threshold: ForceThreshold::Adc(2),
            baseline_adc: 10,
            ..ForceModeConfig::default()
        };
        let mut m = ForceMode::new(cfg, &FsrConfig::default());
        assert_eq!(m.dead_zone_top(), 15);
        assert_eq!(m.trigger_adc(), 16);
        let mut c = GraspCycle::new(0.0);
        let inside: Vec<u16> = (0..200).map(|k| 10 + (k % 6) as u16).collect(); // 10..=15
        run(&mut m, &mut c, &inside, 0.0);
        assert_eq!(c.phase(), Phase::Idle);
        let ev = run(&mut m, &mut c, &[16, 16], 5.0);
        assert_eq!(
            c.phase(),
            Phase::Closing,
            "baseline + Δ + 1 for 2 samples triggers"
        );
        assert!(matches!(
            &ev[0].kind,
            crate::event::EventKind::Mode {
                reason: Reason::ForceAboveThreshold { adc: 16, .. },
                ..
            }
        ));
    }

    #[test]
    fn single_spike_does_not_trigger_and_threshold_is_a_force() {
        let fsr = FsrConfig::default();
        let mut m = ForceMode::new(ForceModeConfig::default(), &fsr);
        assert_eq!(m.trigger_adc(), fsr.adc_from_force_n(1.0));
        let mut c = GraspCycle::new(0.0);
        let hi = fsr.adc_from_force_n(2.0);
        let lo = fsr.adc_from_force_n(0.5);
        run(&mut m, &mut c, &[0, hi, 0, hi, lo, lo, hi, lo], 0.0);
        assert_eq!(c.phase(), Phase::Idle);
        run(&mut m, &mut c, &[hi, hi], 1.0);
        assert_eq!(c.phase(), Phase::Closing);
    }

    #[test]
    fn no_retrigger_until_contact_is_released() {
        let fsr = FsrConfig::default();
        let mut m = ForceMode::new(ForceModeConfig::default(), &fsr);
        let mut c = GraspCycle::new(0.0);
        let hi = fsr.adc_from_force_n(3.0);
        run(&mut m, &mut c, &[hi, hi], 0.0);
        assert_eq!(c.phase(), Phase::Closing);
        let mut ev = Vec::new();
        let mut ctx = StepCtx {
            now_s: 1.0,
            frame: None,
            events: &mut ev,
        };
        c.transition(Phase::Releasing, Reason::ReleaseButton, &mut ctx);
        c.transition(Phase::Idle, Reason::Opened, &mut ctx);
        run(&mut m, &mut c, &[hi; 20], 2.0);
        assert_eq!(c.phase(), Phase::Idle, "finger still on the object");
        run(&mut m, &mut c, &[3, hi, hi], 3.0);
        assert_eq!(
            c.phase(),
            Phase::Closing,
            "after leaving the dead zone from below"
        );
    }

    proptest! {
        #[test]
        fn never_triggers_inside_dead_zone(base in 0u16..1000, readings in proptest::collection::vec(0u16..=5, 1..200), thr in 0u16..1023) {
            let cfg = ForceModeConfig { threshold: ForceThreshold::Adc(thr), baseline_adc: base, ..ForceModeConfig::default() };
            let mut m = ForceMode::new(cfg, &FsrConfig::default());
            let mut c = GraspCycle::new(0.0);
            let rs: Vec<u16> = readings.iter().map(|r| base + r).collect();
            run(&mut m, &mut c, &rs, 0.0);
            prop_assert_eq!(c.phase(), Phase::Idle);
        }
    }
}
