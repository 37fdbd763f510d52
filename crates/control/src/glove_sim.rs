//! A simulated glove (the plant): continuous-rotation servo, tendon closure, contact with the
//! object, fingertip FSR and a heartbeat. Deterministic; time is the caller's `dt_s`.
//!
//! Model, per integration sub-step (≤ 2 ms):
//!
//! ```text
//! v_cmd  = v_max · (S − 90)/90            (0 inside ±deadband of 90; 0 when disabled)
//! v_cmd  = v_max · u · max(0, 1 − F/F_stall)  closing, u = (S − 90)/90 (the servo's
//!                                         torque–speed line, eq. T4 of [`crate::torque`]:
//!                                         F_stall from the stall torque, pulley and cable)
//! F_pred = F + max(0, dF/dt) · T         (the force once the servo lag has coasted out)
//! v_cmd ← v_cmd · clamp((F_lim − F_pred)/band, floor, 1), 0 at F_pred ≥ F_lim
//!                                         when closing with the actuator's own force limit
//!                                         (the firmware's `fsr_limit_adc`, at the sub-step rate)
//! v     ← v + (v_cmd − v)(1 − e^(−dt/T))  (first-order servo lag)
//! c     ← clamp(c + v·dt, 0, 1)           (tendon closure; mechanical stops at 0 and 1)
//! F      = k · max(0, c − c_contact)      (contact force, linear stiffness)
//! FSR    = adc_from_force_n(F)            (divider + ADC, see `fsr`)
//! ```
//!
//! The contact closure of an object comes from its smallest extent e_min:
//! `c_contact = clamp(1 − e_min / open_aperture_mm, 0, 1)` (a 120 mm open hand closes on a
//! 36 mm banana at closure 0.7).

use serde::{Deserialize, Serialize};

use crate::controller::ActuatorStatus;
use crate::fsr::FsrConfig;
use crate::servo::SERVO_STOP;
use crate::torque::ServoTorqueModel;

/// Parameters of the simulated glove.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GloveSimConfig {
    /// Closure velocity at S = 180 with no load, 1/s. Default 0.7 /s (deliberately not the
    /// controller's feed-forward 0.8 /s, so the PID has work to do).
    pub max_velocity_per_s: f64,
    /// First-order servo time constant, s. Default 0.06 s.
    pub time_constant_s: f64,
    /// Commands within this of 90 do not move the servo, command units. Default 1.
    pub deadband: f64,
    /// The servo, pulley and cable: the fingertip force at which the full command stalls
    /// (`F_stall`, ≈ 15 N by default: 24 kgcm at 4.8 V on a 30 mm pulley), whatever the closing
    /// command (the servo's own loop spends up to the stall current on any of them).
    pub servo: ServoTorqueModel,
    /// Contact stiffness, N per unit closure beyond contact. Default 150 N.
    pub stiffness_n: f64,
    /// Open-hand aperture, mm, for [`SimObject::from_extent_mm`]. Default 120 mm.
    pub open_aperture_mm: f64,
    /// The heartbeat counter increments every this many seconds. Default 0.05 s.
    pub heartbeat_period_s: f64,
    /// The actuator's own force limit, N, acting on the true contact force at every sub-step
    /// whatever the host commands (the board firmware's limit on its local FSR); `None` = the
    /// bare plant. Default 10.5 N: a backstop 5 % above the controller's default
    /// `servo.force_limit_n` (10 N), so the host's limit acts first and the force stays within
    /// +10 % of it whatever the host does.
    pub force_limit_n: Option<f64>,
    /// Below the limit, closing slows down linearly over this fraction of it (on the predicted
    /// force, so the lag is already accounted for). Default 0.1: the backstop leaves the
    /// controller's own slow-down (`servo.force_slow_band_n`) alone.
    pub force_slow_band_fraction: f64,
    /// Smallest closing speed fraction inside the band (so the limit is still reached).
    /// Default 0.1.
    pub force_slow_floor: f64,
    /// The FSR circuit turning force into ADC counts.
    pub fsr: FsrConfig,
}

impl Default for GloveSimConfig {
    fn default() -> Self {
        Self {
            max_velocity_per_s: 0.7,
            time_constant_s: 0.06,
            deadband: 1.0,
            servo: ServoTorqueModel::default(),
            stiffness_n: 150.0,
            open_aperture_mm: 120.0,
            heartbeat_period_s: 0.05,
            force_limit_n: Some(10.5),
            force_slow_band_fraction: 0.1,
            force_slow_floor: 0.1,
            fsr: FsrConfig::default(),
        }
    }
}

/// The object in the hand.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimObject {
    /// Closure at which the fingers touch it, 0..=1.
    pub contact_closure: f64,
}

impl SimObject {
    /// From the object's PCA extents (mm): `1 − e_min / open_aperture_mm`, clamped to 0..=1.
    pub fn from_extent_mm(extent_mm: [f64; 3], open_aperture_mm: f64) -> Self {
        let e_min = extent_mm.iter().copied().fold(f64::INFINITY, f64::min);
        let c = if e_min.is_finite() && open_aperture_mm > 0.0 {
            1.0 - e_min / open_aperture_mm
        } else {
            1.0
        };
        Self {
            contact_closure: c.clamp(0.0, 1.0),
        }
    }
}

/// What the simulated glove reports after a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GloveStatus {
    /// Simulated time, s.
    pub time_s: f64,
    /// Tendon closure, 0..=1.
    pub closure: f64,
    /// Closure velocity, 1/s.
    pub velocity_per_s: f64,
    /// Contact force at the fingertip, N.
    pub contact_force_n: f64,
    /// FSR reading, ADC counts.
    pub fsr_adc: u16,
    /// Heartbeat counter.
    pub heartbeat: u32,
    /// Motor powered.
    pub enabled: bool,
}

impl GloveStatus {
    /// The actuator status the controller consumes.
    pub fn actuator(&self) -> ActuatorStatus {
        ActuatorStatus {
            heartbeat: self.heartbeat,
            closure: Some(self.closure),
            enabled: self.enabled,
        }
    }
}

/// The simulated glove.
#[derive(Debug, Clone, PartialEq)]
pub struct GloveSim {
    cfg: GloveSimConfig,
    object: Option<SimObject>,
    time_s: f64,
    closure: f64,
    velocity: f64,
    heartbeat: u32,
    heartbeat_accum_s: f64,
    heartbeat_running: bool,
    enabled: bool,
    prev_force_n: f64,
}

impl GloveSim {
    /// An open, enabled glove with no object at t = 0.
    pub fn new(cfg: GloveSimConfig) -> Self {
        Self {
            cfg,
            object: None,
            time_s: 0.0,
            closure: 0.0,
            velocity: 0.0,
            heartbeat: 0,
            heartbeat_accum_s: 0.0,
            heartbeat_running: true,
            enabled: true,
            prev_force_n: 0.0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &GloveSimConfig {
        &self.cfg
    }

    /// Puts an object in (or, with `None`, takes it out of) the hand.
    pub fn set_object(&mut self, object: Option<SimObject>) {
        self.object = object;
    }

    /// Fault injection: stop or restart the heartbeat.
    pub fn set_heartbeat_running(&mut self, running: bool) {
        self.heartbeat_running = running;
    }

    /// Powers the motor on or off (Algorithm 1's `motor_state` as reported by the actuator).
    pub fn set_enabled(&mut self, enabled: bool) {
        self.enabled = enabled;
    }

    /// Contact force at the current closure, N.
    pub fn contact_force_n(&self) -> f64 {
        match self.object {
            Some(o) => self.cfg.stiffness_n * (self.closure - o.contact_closure).max(0.0),
            None => 0.0,
        }
    }

    /// The status without stepping.
    pub fn status(&self) -> GloveStatus {
        let f = self.contact_force_n();
        GloveStatus {
            time_s: self.time_s,
            closure: self.closure,
            velocity_per_s: self.velocity,
            contact_force_n: f,
            fsr_adc: self.cfg.fsr.adc_from_force_n(f),
            heartbeat: self.heartbeat,
            enabled: self.enabled,
        }
    }

    /// Advances `dt_s` seconds under servo command `command` (0..=180, 90 = stop, > 90 closes).
    pub fn step(&mut self, dt_s: f64, command: u8) -> GloveStatus {
        let dt_s = if dt_s.is_finite() && dt_s > 0.0 {
            dt_s
        } else {
            0.0
        };
        let n = (dt_s / 0.002).ceil().max(1.0) as usize;
        let h = dt_s / n as f64;
        let u = command.min(180) as f64 - SERVO_STOP as f64;
        for _ in 0..n {
            let f = self.contact_force_n();
            let mut v_cmd = if !self.enabled || u.abs() <= self.cfg.deadband {
                0.0
            } else if u > 0.0 {
                self.cfg
                    .servo
                    .closing_velocity_per_s(self.cfg.max_velocity_per_s, command, f)
            } else {
                self.cfg.max_velocity_per_s * u / 90.0
            };
            let rate = if h > 0.0 {
                ((f - self.prev_force_n) / h).max(0.0)
            } else {
                0.0
            };
            self.prev_force_n = f;
            if v_cmd > 0.0 && f > 0.0 {
                if let Some(lim) = self.cfg.force_limit_n {
                    let band = (self.cfg.force_slow_band_fraction * lim).max(1e-9);
                    let f_pred = f + rate * self.cfg.time_constant_s;
                    v_cmd *= if f_pred >= lim {
                        0.0
                    } else {
                        ((lim - f_pred) / band).clamp(self.cfg.force_slow_floor, 1.0)
                    };
                }
            }
            let a = if self.cfg.time_constant_s > 0.0 {
                1.0 - (-h / self.cfg.time_constant_s).exp()
            } else {
                1.0
            };
            self.velocity += (v_cmd - self.velocity) * a;
            let c = self.closure + self.velocity * h;
            if !(0.0..=1.0).contains(&c) {
                self.velocity = 0.0;
            }
            self.closure = c.clamp(0.0, 1.0);
        }
        self.time_s += dt_s;
        if self.heartbeat_running {
            self.heartbeat_accum_s += dt_s;
            while self.heartbeat_accum_s >= self.cfg.heartbeat_period_s {
                self.heartbeat_accum_s -= self.cfg.heartbeat_period_s;
                self.heartbeat = self.heartbeat.wrapping_add(1);
            }
        }
        self.status()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_command_closes_at_max_velocity_and_stop_holds() {
        let mut g = GloveSim::new(GloveSimConfig::default());
        for _ in 0..50 {
            g.step(0.01, 180);
        }
        let s = g.status();
        assert!((s.velocity_per_s - 0.7).abs() < 0.01, "{s:?}");
        let c = s.closure;
        for _ in 0..100 {
            g.step(0.01, 90);
        }
        assert!(g.status().closure - c < 0.05, "coasts only through the lag");
        let c2 = g.status().closure;
        g.step(0.5, 90);
        assert!((g.status().closure - c2).abs() < 1e-6, "stationary at 90");
    }

    #[test]
    fn contact_force_rises_and_stalls_below_stall_force() {
        let cfg = GloveSimConfig {
            open_aperture_mm: 120.0,
            ..GloveSimConfig::default()
        };
        let obj = SimObject::from_extent_mm([190.0, 60.0, 36.0], 120.0);
        assert!((obj.contact_closure - 0.7).abs() < 1e-12);
        // The bare plant (no actuator force limit): closes until it stalls.
        let mut g = GloveSim::new(GloveSimConfig {
            force_limit_n: None,
            ..cfg
        });
        g.set_object(Some(obj));
        let mut s = g.status();
        assert_eq!(s.fsr_adc, 0);
        for _ in 0..500 {
            s = g.step(0.01, 180);
        }
        // Stalls near F_stall (a little above it through the servo lag).
        assert!(
            s.contact_force_n > 14.0 && s.contact_force_n < 16.5,
            "{s:?}"
        );
        assert!(s.velocity_per_s.abs() < 1e-6, "{s:?}");
        assert!(s.fsr_adc > 900, "{s:?}");
    }

    #[test]
    fn actuator_force_limit_holds_within_10_percent_at_full_command() {
        let mut g = GloveSim::new(GloveSimConfig::default());
        g.set_object(Some(SimObject {
            contact_closure: 0.3,
        }));
        let mut f_max: f64 = 0.0;
        for _ in 0..500 {
            f_max = f_max.max(g.step(0.01, 180).contact_force_n);
        }
        assert!((9.5..=11.0).contains(&f_max), "{f_max}");
        // Slower as the force rises: the velocity at 9.5 N is below half the free velocity.
        let mut g = GloveSim::new(GloveSimConfig::default());
        g.set_object(Some(SimObject {
            contact_closure: 0.3,
        }));
        let mut v_near_limit = None;
        for _ in 0..500 {
            let s = g.step(0.01, 180);
            if s.contact_force_n >= 9.5 && v_near_limit.is_none() {
                v_near_limit = Some(s.velocity_per_s);
            }
        }
        assert!(v_near_limit.unwrap() < 0.35, "{v_near_limit:?}");
    }

    proptest::proptest! {
        /// Whatever the command sequence, the actuator's own limit holds the force below
        /// 1.1 × the limit.
        #[test]
        fn force_never_exceeds_the_limit_by_10_percent(
            cmds in proptest::collection::vec((0u8..=180, 0.001f64..0.05), 1..400),
            contact in 0.0f64..0.9,
        ) {
            let mut g = GloveSim::new(GloveSimConfig::default());
            g.set_object(Some(SimObject { contact_closure: contact }));
            for (c, dt) in cmds {
                let s = g.step(dt, c);
                proptest::prop_assert!(s.contact_force_n <= 11.0, "{s:?}");
            }
        }
    }

    #[test]
    fn heartbeat_counts_and_can_stop() {
        let mut g = GloveSim::new(GloveSimConfig::default());
        g.step(0.52, 90);
        assert_eq!(g.status().heartbeat, 10);
        g.set_heartbeat_running(false);
        g.step(0.5, 90);
        assert_eq!(g.status().heartbeat, 10);
        g.set_enabled(false);
        g.step(0.5, 180);
        assert_eq!(g.status().closure, 0.0, "disabled motor does not move");
    }
}
