//! Servo output: a velocity PID on the measured tendon closure driving a continuous-rotation
//! servo.
//!
//! **Command convention** (the paper's S): 0..=180, **90 = stationary**, **> 90 closes** (winds
//! the tendon; the paper's v = 180 is full-speed closing), **< 90 opens**. The speed is roughly
//! proportional to |S − 90|.
//!
//! Per step, with setpoint v_sp (> 0 closing, < 0 opening, closure units per second) and the
//! closure velocity v̂ estimated from successive closure readings (first-order filtered):
//!
//! ```text
//! e = v_sp − v̂
//! S = 90 + 90 · v_sp / v_max  (feed-forward)  +  kp·e + ki·∫e dt + kd·de/dt
//! ```
//!
//! The setpoint first passes two braking ramps: towards a travel limit it is at most
//! (distance to the limit)/`approach_time_s`, and within `force_slow_band_n` below the force
//! limit it scales down linearly (both floored at `min_approach_velocity_per_s`), so that the
//! servo's lag does not carry the glove past a limit. Then, in this order: the PID output is confined to the requested direction (a close request
//! never opens, an open request never closes); anti-windup (the integral term is clamped to
//! ±`integral_limit` and does not integrate while the output is saturated in the direction of the
//! error); a slew limit on moves *away* from 90 (returning to 90 is always immediate, so stopping
//! is never delayed); and last the hard limits: no closing at or beyond `closure_max`, no opening
//! at or below `closure_min`, no closing at or above the force limit. Without a closure
//! measurement the output is the feed-forward term alone (the paper's open-loop constant v).

use serde::{Deserialize, Serialize};

use crate::cycle::MotionRequest;
use crate::error::{check, check_range, ControlError};

/// The stationary command.
pub const SERVO_STOP: u8 = 90;
/// Largest command.
pub const SERVO_MAX: u8 = 180;

/// Velocity PID, travel and force limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServoConfig {
    /// Closure velocity at full command (S = 180), 1/s, for the feed-forward term. Default 0.8 /s.
    pub max_velocity_per_s: f64,
    /// Use the feed-forward term. Default true.
    pub feedforward: bool,
    /// Proportional gain, command units per (1/s) of velocity error. Default 80.
    pub kp: f64,
    /// Integral gain, command units per (1/s · s). Default 600.
    pub ki: f64,
    /// Derivative gain, command units per (1/s²). Default 0.
    pub kd: f64,
    /// Bound on |ki·∫e|, command units. Default 45.
    pub integral_limit: f64,
    /// Time constant of the velocity-estimate filter, s. Default 0.03 s.
    pub velocity_filter_s: f64,
    /// Largest change of the command away from 90 per second, command units/s. Default 900
    /// (0 → full speed in 0.1 s).
    pub slew_per_s: f64,
    /// Opening travel limit inside the mechanical range 0..=1. Default 0.02.
    pub closure_min: f64,
    /// Closing travel limit inside the mechanical range 0..=1. Default 0.98.
    pub closure_max: f64,
    /// Torque/force limit: no closing while the fingertip force is at or above this, N.
    /// Default 10 N (the paper: most daily pinch tasks need < 10.5 N; ADL grasps < 15 N).
    pub force_limit_n: f64,
    /// Braking ramp near the travel limits: the velocity setpoint towards a limit is at most
    /// (distance to the limit) / this, s, but not below `min_approach_velocity_per_s`, so the
    /// servo's lag does not carry the glove past the limit. Default 0.15 s.
    pub approach_time_s: f64,
    /// Braking ramp near the force limit: within this band below the limit the closing setpoint
    /// scales down linearly, N. Default 5 N.
    pub force_slow_band_n: f64,
    /// Floor of both ramps, 1/s, so the limit is still reached. Default 0.05 /s.
    pub min_approach_velocity_per_s: f64,
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self {
            max_velocity_per_s: 0.8,
            feedforward: true,
            kp: 80.0,
            ki: 600.0,
            kd: 0.0,
            integral_limit: 45.0,
            velocity_filter_s: 0.03,
            slew_per_s: 900.0,
            closure_min: 0.02,
            closure_max: 0.98,
            force_limit_n: 10.0,
            approach_time_s: 0.15,
            force_slow_band_n: 5.0,
            min_approach_velocity_per_s: 0.05,
        }
    }
}

impl ServoConfig {
    /// Checks every field against its safe range; `field` is the path of this value in the
    /// configuration. Ranges: `max_velocity_per_s` 0.05..=5 /s, `kp` 0..=1000, `ki` 0..=10000,
    /// `kd` 0..=100, `integral_limit` 0..=90, `velocity_filter_s` 0..=0.5 s, `slew_per_s`
    /// 10..=100000 /s, `closure_min` 0..=0.5, `closure_max` 0.5..=1 (above `closure_min`),
    /// `force_limit_n` 0.5..=30 N (ADL grasps need ≤ 15 N), `approach_time_s` 0..=1 s,
    /// `force_slow_band_n` 0..=`force_limit_n`, `min_approach_velocity_per_s` 0..=0.5 /s.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        let f = |n: &str| format!("{field}.{n}");
        for (n, v, lo, hi, unit) in [
            (
                "max_velocity_per_s",
                self.max_velocity_per_s,
                0.05,
                5.0,
                "/s",
            ),
            ("kp", self.kp, 0.0, 1000.0, ""),
            ("ki", self.ki, 0.0, 10_000.0, ""),
            ("kd", self.kd, 0.0, 100.0, ""),
            ("integral_limit", self.integral_limit, 0.0, 90.0, ""),
            ("velocity_filter_s", self.velocity_filter_s, 0.0, 0.5, "s"),
            ("slew_per_s", self.slew_per_s, 10.0, 100_000.0, "/s"),
            ("closure_min", self.closure_min, 0.0, 0.5, ""),
            ("closure_max", self.closure_max, 0.5, 1.0, ""),
            ("force_limit_n", self.force_limit_n, 0.5, 30.0, "N"),
            ("approach_time_s", self.approach_time_s, 0.0, 1.0, "s"),
            (
                "force_slow_band_n",
                self.force_slow_band_n,
                0.0,
                self.force_limit_n,
                "N",
            ),
            (
                "min_approach_velocity_per_s",
                self.min_approach_velocity_per_s,
                0.0,
                0.5,
                "/s",
            ),
        ] {
            check_range(&f(n), v, lo, hi, unit)?;
        }
        check(
            self.closure_max > self.closure_min,
            &f("closure_max"),
            "a value above closure_min",
            self.closure_max,
        )
    }
}

/// Which directions the limits block.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LimitFlags {
    /// closure ≥ closure_max: no closing.
    pub closing_blocked: bool,
    /// closure ≤ closure_min: no opening.
    pub opening_blocked: bool,
    /// force ≥ force_limit_n: no closing.
    pub force_limited: bool,
}

impl LimitFlags {
    /// The limits at a measured closure and force (unknown values block nothing).
    pub fn at(cfg: &ServoConfig, closure: Option<f64>, force_n: Option<f64>) -> Self {
        Self {
            closing_blocked: closure.is_some_and(|c| c >= cfg.closure_max),
            opening_blocked: closure.is_some_and(|c| c <= cfg.closure_min),
            force_limited: force_n.is_some_and(|f| f >= cfg.force_limit_n),
        }
    }
}

/// The velocity PID and its state.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityPid {
    cfg: ServoConfig,
    integral: f64,
    prev_error: Option<f64>,
    prev_closure: Option<f64>,
    velocity_per_s: f64,
    last_command: f64,
}

impl VelocityPid {
    /// A PID at rest (command 90). `cfg` should be validated.
    pub fn new(cfg: ServoConfig) -> Self {
        Self {
            cfg,
            integral: 0.0,
            prev_error: None,
            prev_closure: None,
            velocity_per_s: 0.0,
            last_command: SERVO_STOP as f64,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ServoConfig {
        &self.cfg
    }

    /// Filtered closure-velocity estimate v̂, 1/s.
    pub fn measured_velocity_per_s(&self) -> f64 {
        self.velocity_per_s
    }

    /// Clears the integral and derivative memory (kept: the velocity estimate).
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.prev_error = None;
    }

    /// One control step of `dt_s` seconds: returns the servo command 0..=180 (see the module
    /// documentation for the law and the order of the limits).
    pub fn step(
        &mut self,
        request: MotionRequest,
        closure: Option<f64>,
        force_n: Option<f64>,
        dt_s: f64,
    ) -> u8 {
        let dt = if dt_s.is_finite() && dt_s > 0.0 {
            dt_s
        } else {
            0.0
        };
        let closure = closure.filter(|c| c.is_finite());
        // Velocity estimate.
        match (closure, self.prev_closure) {
            (Some(c), Some(p)) if dt > 0.0 => {
                let raw = (c - p) / dt;
                let a = dt / (self.cfg.velocity_filter_s + dt);
                self.velocity_per_s += a * (raw - self.velocity_per_s);
            }
            (None, _) => self.velocity_per_s = 0.0,
            _ => {}
        }
        if closure.is_some() {
            self.prev_closure = closure;
        }
        let limits = LimitFlags::at(&self.cfg, closure, force_n);
        let c = &self.cfg;
        let floor = c.min_approach_velocity_per_s;
        let setpoint = match request {
            MotionRequest::Stop => 0.0,
            MotionRequest::Close { velocity_per_s } => {
                let mut v = velocity_per_s.abs();
                if let Some(x) = closure {
                    if c.approach_time_s > 0.0 {
                        v = v.min(((c.closure_max - x) / c.approach_time_s).max(floor));
                    }
                }
                if let Some(f) = force_n.filter(|f| f.is_finite()) {
                    if c.force_slow_band_n > 0.0 {
                        let scale = ((c.force_limit_n - f) / c.force_slow_band_n).clamp(0.0, 1.0);
                        v = v.min((v * scale).max(floor));
                    }
                }
                v
            }
            MotionRequest::Open { velocity_per_s } => {
                let mut v = velocity_per_s.abs();
                if let Some(x) = closure {
                    if c.approach_time_s > 0.0 {
                        v = v.min(((x - c.closure_min) / c.approach_time_s).max(floor));
                    }
                }
                -v
            }
        };
        let blocked = setpoint == 0.0
            || !setpoint.is_finite()
            || (setpoint > 0.0 && (limits.closing_blocked || limits.force_limited))
            || (setpoint < 0.0 && limits.opening_blocked);
        if blocked {
            self.reset();
            self.last_command = SERVO_STOP as f64;
            return SERVO_STOP;
        }
        let stop = SERVO_STOP as f64;
        let ff = if c.feedforward {
            90.0 * setpoint / c.max_velocity_per_s
        } else {
            0.0
        };
        let mut u = stop + ff;
        if closure.is_some() {
            let e = setpoint - self.velocity_per_s;
            let d = match self.prev_error {
                Some(pe) if dt > 0.0 => (e - pe) / dt,
                _ => 0.0,
            };
            self.prev_error = Some(e);
            let candidate = (self.integral + e * dt).clamp(
                -c.integral_limit / c.ki.max(1e-12),
                c.integral_limit / c.ki.max(1e-12),
            );
            let u_try = stop + ff + c.kp * e + c.ki * candidate + c.kd * d;
            // Conditional integration: keep the new integral unless the output saturates in the
            // direction the error pushes.
            let saturated_up = u_try > SERVO_MAX as f64 && e > 0.0;
            let saturated_down = u_try < 0.0 && e < 0.0;
            if !(saturated_up || saturated_down) {
                self.integral = candidate;
            }
            u = stop + ff + c.kp * e + c.ki * self.integral + c.kd * d;
        }
        // Confine to the requested direction.
        u = if setpoint > 0.0 {
            u.clamp(stop, SERVO_MAX as f64)
        } else {
            u.clamp(0.0, stop)
        };
        // Slew limit away from 90; returning towards 90 is immediate.
        let mut prev = self.last_command;
        if (prev - stop) * (u - stop) < 0.0 {
            prev = stop;
        }
        if (u - stop).abs() > (prev - stop).abs() {
            let max_step = c.slew_per_s * dt;
            u = prev + (u - prev).clamp(-max_step, max_step);
        }
        self.last_command = u;
        u.round().clamp(0.0, SERVO_MAX as f64) as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::glove_sim::{GloveSim, GloveSimConfig, SimObject};
    use proptest::prelude::*;

    fn close(v: f64) -> MotionRequest {
        MotionRequest::Close { velocity_per_s: v }
    }

    /// Runs the PID against the simulated glove at 100 Hz; returns (time, closure, velocity, cmd).
    fn run(
        pid: &mut VelocityPid,
        glove: &mut GloveSim,
        req: MotionRequest,
        seconds: f64,
    ) -> Vec<(f64, f64, f64, u8)> {
        let dt = 0.01;
        let mut out = Vec::new();
        let mut s = glove.status();
        for k in 0..(seconds / dt).round() as usize {
            let f = s.contact_force_n;
            let cmd = pid.step(req, Some(s.closure), Some(f), dt);
            s = glove.step(dt, cmd);
            out.push((k as f64 * dt, s.closure, s.velocity_per_s, cmd));
        }
        out
    }

    #[test]
    fn pid_converges_on_the_glove_despite_a_wrong_feedforward_model() {
        // Controller assumes 0.8 /s at full command, the glove does 0.7 /s (and 0.5 /s below).
        for plant_v in [0.5, 0.7] {
            let mut pid = VelocityPid::new(ServoConfig::default());
            let mut g = GloveSim::new(GloveSimConfig {
                max_velocity_per_s: plant_v,
                ..GloveSimConfig::default()
            });
            let trace = run(&mut pid, &mut g, close(0.3), 1.5);
            let settled: Vec<_> = trace.iter().filter(|p| p.0 >= 0.6 && p.1 < 0.9).collect();
            assert!(!settled.is_empty());
            for p in &settled {
                assert!((p.2 - 0.3).abs() < 0.02, "plant {plant_v}: {p:?}");
            }
            // Pure feed-forward would give 0.3·plant_v/0.8: the integral term removes the error.
            let mut ff = VelocityPid::new(ServoConfig {
                kp: 0.0,
                ki: 0.0,
                ..ServoConfig::default()
            });
            let mut g2 = GloveSim::new(GloveSimConfig {
                max_velocity_per_s: plant_v,
                ..GloveSimConfig::default()
            });
            let v_ff = run(&mut ff, &mut g2, close(0.3), 1.0).last().unwrap().2;
            assert!((v_ff - 0.3 * plant_v / 0.8).abs() < 0.02, "{v_ff}");
        }
    }

    #[test]
    fn travel_limits_stop_closing_and_opening() {
        let cfg = ServoConfig::default();
        let mut pid = VelocityPid::new(cfg.clone());
        let mut g = GloveSim::new(GloveSimConfig::default());
        let trace = run(&mut pid, &mut g, close(0.6), 4.0);
        let max_c = trace.iter().map(|p| p.1).fold(0.0, f64::max);
        assert!(
            max_c < cfg.closure_max + 0.02,
            "overshoot past the limit: {max_c}"
        );
        assert!(max_c > cfg.closure_max - 0.02, "reaches the limit: {max_c}");
        assert_eq!(trace.last().unwrap().3, SERVO_STOP);
        let trace = run(
            &mut pid,
            &mut g,
            MotionRequest::Open {
                velocity_per_s: 0.6,
            },
            4.0,
        );
        let min_c = trace.iter().map(|p| p.1).fold(1.0, f64::min);
        assert!(
            min_c > cfg.closure_min - 0.02 && min_c < cfg.closure_min + 0.02,
            "{min_c}"
        );
        assert_eq!(trace.last().unwrap().3, SERVO_STOP);
        // At the limit, requests towards it give exactly 90.
        let mut pid = VelocityPid::new(cfg.clone());
        assert_eq!(
            pid.step(
                MotionRequest::Open {
                    velocity_per_s: 0.6
                },
                Some(0.0),
                None,
                0.01
            ),
            90
        );
        assert_eq!(pid.step(close(0.6), Some(1.0), None, 0.01), 90);
        let mut fresh = VelocityPid::new(cfg.clone());
        assert!(fresh.step(close(0.6), Some(0.5), None, 0.01) > 90);
    }

    #[test]
    fn force_limit_stops_closing() {
        let cfg = ServoConfig::default();
        let mut pid = VelocityPid::new(cfg.clone());
        let mut g = GloveSim::new(GloveSimConfig::default());
        g.set_object(Some(SimObject {
            contact_closure: 0.5,
        }));
        let trace = run(&mut pid, &mut g, close(0.5), 4.0);
        let f_max = trace
            .iter()
            .map(|p| 150.0 * (p.1 - 0.5).max(0.0))
            .fold(0.0, f64::max);
        assert!(f_max >= cfg.force_limit_n, "reaches the limit: {f_max}");
        assert!(
            f_max < cfg.force_limit_n + 1.0,
            "stops there (lag only): {f_max}"
        );
        assert_eq!(trace.last().unwrap().3, SERVO_STOP);
        assert_eq!(
            pid.step(close(0.5), Some(0.6), Some(10.0), 0.01),
            SERVO_STOP
        );
        assert!(
            pid.step(
                MotionRequest::Open {
                    velocity_per_s: 0.5
                },
                Some(0.6),
                Some(12.0),
                0.01
            ) < 90,
            "opening is always allowed above the force limit"
        );
    }

    #[test]
    fn slew_limits_acceleration_but_not_stopping() {
        let mut pid = VelocityPid::new(ServoConfig::default());
        let a = pid.step(close(0.8), None, None, 0.01);
        assert_eq!(a, 99, "900 units/s · 10 ms = 9 units");
        let b = pid.step(close(0.8), None, None, 0.01);
        assert_eq!(b, 108);
        assert_eq!(
            pid.step(MotionRequest::Stop, None, None, 0.01),
            90,
            "stop is immediate"
        );
        // Reversal goes through 90: the first opening step is limited from 90.
        pid.step(close(0.8), None, None, 0.1);
        assert_eq!(
            pid.step(
                MotionRequest::Open {
                    velocity_per_s: 0.8
                },
                None,
                None,
                0.01
            ),
            81
        );
    }

    #[test]
    fn open_loop_reproduces_the_papers_constant_v() {
        // Gains 0 and no closure feedback: S = 90 + 90·v/v_max, e.g. v = v_max → 180.
        let mut pid = VelocityPid::new(ServoConfig {
            slew_per_s: 1e9,
            ..ServoConfig::default()
        });
        assert_eq!(pid.step(close(0.8), None, None, 0.01), 180);
        assert_eq!(pid.step(close(0.4), None, None, 0.01), 135);
    }

    proptest! {
        #[test]
        fn command_in_range_direction_and_limits(
            steps in proptest::collection::vec((0u8..3, 0.0f64..2.0, -0.2f64..1.2, 0.0f64..20.0, 0.0f64..0.1), 1..100)
        ) {
            let cfg = ServoConfig::default();
            let mut pid = VelocityPid::new(cfg.clone());
            for (kind, v, c, f, dt) in steps {
                let req = match kind { 0 => MotionRequest::Stop, 1 => close(v), _ => MotionRequest::Open { velocity_per_s: v } };
                let cmd = pid.step(req, Some(c), Some(f), dt);
                prop_assert!(cmd <= SERVO_MAX);
                match req {
                    MotionRequest::Stop => prop_assert_eq!(cmd, 90),
                    MotionRequest::Close { .. } => prop_assert!(cmd >= 90),
                    MotionRequest::Open { .. } => prop_assert!(cmd <= 90),
                }
                if c >= cfg.closure_max || f >= cfg.force_limit_n { prop_assert!(cmd <= 90); }
                if c <= cfg.closure_min { prop_assert!(cmd >= 90); }
            }
        }
    }
}
