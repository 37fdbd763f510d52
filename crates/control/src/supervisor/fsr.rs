//! The FSR's checks: rail, out of range, impossible jumps, a stuck reading while closing, and an
//! open sensor against the motor's effort.

use super::machine::Raised;
use super::{Fault, Supervisor, SupervisorInputs};
use crate::event::Phase;

impl Supervisor {
    /// The FSR faults of this step (raised only when `fsr_checked`; the readings are tracked in
    /// every mode).
    pub(super) fn check_fsr(&mut self, inp: &SupervisorInputs<'_>, now: f64, raised: &mut Raised) {
        self.track_fsr_readings(inp);
        self.track_load(inp, now);
        if inp.fsr_checked {
            self.raise_fsr_faults(inp, now, raised);
        }
    }

    /// Rail, out of range, jump and stuck state from this step's readings.
    fn track_fsr_readings(&mut self, inp: &SupervisorInputs<'_>) {
        let cfg = &self.cfg;
        self.jump = None;
        let Some(max) = inp.fsr_adc.iter().copied().max() else {
            return;
        };
        self.out_of_range = max > inp.fsr_adc_max;
        let rail = inp.fsr_adc_max.saturating_sub(cfg.fsr_rail_margin_counts);
        self.rail_now = !self.out_of_range && max >= rail;
        self.rail_run = if self.rail_now { self.rail_run + 1 } else { 0 };
        let force = if self.out_of_range {
            None
        } else {
            inp.fsr_force_n.filter(|f| f.is_finite())
        };
        if let (Some(f), Some(prev)) = (force, self.last_force_n) {
            if (f - prev).abs() > cfg.fsr_max_jump_n {
                self.jump = Some((prev, f));
            }
        }
        if force.is_some() {
            self.last_force_n = force;
        }
        // Stuck: an identical reading while the closure moves (closing only).
        if inp.phase == Phase::Closing && max > cfg.fsr_stuck_min_adc && !self.out_of_range {
            if let Some(c) = inp.closure {
                match self.stuck_ref {
                    Some((adc, c0)) if adc == max => {
                        self.stuck = (c - c0).abs() >= cfg.fsr_stuck_closure_delta;
                    }
                    _ => {
                        self.stuck_ref = Some((max, c));
                        self.stuck = false;
                    }
                }
            }
        } else {
            self.stuck_ref = None;
            self.stuck = false;
        }
    }

    /// Open: whether the motor is loaded (closing only, with a measured closure), and since when.
    fn track_load(&mut self, inp: &SupervisorInputs<'_>, now: f64) {
        let cfg = &self.cfg;
        let mut loaded = false;
        if inp.phase == Phase::Closing
            && inp.safety.closure_measured
            && now - inp.phase_since_s >= cfg.effort_settle_s
            && inp.closure.is_some()
            && inp.expected_velocity_per_s >= 0.1
        {
            let ratio = inp.velocity_per_s / inp.expected_velocity_per_s;
            loaded = ratio < cfg.loaded_velocity_fraction
                || self
                    .free_ratio
                    .is_some_and(|r| ratio < cfg.loaded_relative_fraction * r);
            if !loaded {
                self.free_ratio = Some(self.free_ratio.map_or(ratio, |r| r.max(ratio)));
            }
        }
        if loaded {
            self.loaded_since_s.get_or_insert(now);
        } else {
            self.loaded_since_s = None;
        }
    }

    fn raise_fsr_faults(&self, inp: &SupervisorInputs<'_>, now: f64, raised: &mut Raised) {
        let cfg = &self.cfg;
        if self.out_of_range {
            raised.raise(
                Fault::FsrOutOfRange,
                format!(
                    "reading {:?} above the ADC maximum {}",
                    inp.fsr_adc, inp.fsr_adc_max
                ),
            );
        }
        if self.rail_run >= cfg.fsr_rail_samples {
            raised.raise(
                Fault::FsrAtRail,
                format!(
                    "{} consecutive readings at the rail (>= {} counts)",
                    self.rail_run,
                    inp.fsr_adc_max.saturating_sub(cfg.fsr_rail_margin_counts)
                ),
            );
        }
        if let Some((a, b)) = self.jump {
            raised.raise(
                Fault::FsrJump,
                format!(
                    "force jumped from {a:.2} N to {b:.2} N between two readings (limit {} N)",
                    cfg.fsr_max_jump_n
                ),
            );
        }
        if self.stuck {
            raised.raise(
                Fault::FsrStuck,
                format!(
                    "reading stuck at {:?} counts while the closure moved by >= {}",
                    self.stuck_ref.map(|s| s.0),
                    cfg.fsr_stuck_closure_delta
                ),
            );
        }
        if let Some(since) = self.loaded_since_s {
            let f = self.last_force_n.unwrap_or(0.0);
            if now - since >= cfg.fsr_plausibility_time_s - crate::TIME_EPS_S
                && f < cfg.fsr_open_force_n
            {
                raised.raise(
                    Fault::FsrOpen,
                    format!(
                        "motor loaded (closure velocity {:.3} /s, {:.3} /s expected) but the FSR reads {f:.2} N",
                        inp.velocity_per_s, inp.expected_velocity_per_s
                    ),
                );
            }
        }
    }
}
