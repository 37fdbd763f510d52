//! The grasp cycle shared by the three modes: Closing → Holding → Releasing → Idle, with the
//! rules that end each phase. The modes decide only *when to start closing* (and the vision mode
//! adds its Armed phase before that); release triggers are the same for all modes.

use serde::{Deserialize, Serialize};

use crate::error::{check, check_range, ControlError};
use crate::event::{EventKind, ModeState, Phase, Reason, StepCtx};

/// What the mode asks of the servo layer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "request", rename_all = "snake_case")]
pub enum MotionRequest {
    /// Stationary: the servo command is exactly 90 (the paper's S = 90).
    Stop,
    /// Close at this tendon-closure velocity, closure units (0..1) per second, > 0.
    Close {
        /// Setpoint, 1/s.
        velocity_per_s: f64,
    },
    /// Open at this tendon-closure velocity, 1/s, > 0 (the servo turns backwards).
    Open {
        /// Setpoint, 1/s.
        velocity_per_s: f64,
    },
}

/// Measurements the cycle's rules look at, gathered by the caller each step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Feedback {
    /// Measured tendon closure, 0 (open) ..= 1 (closed), if the actuator reports it.
    pub closure: Option<f64>,
    /// Largest fingertip force, N, if an FSR is read.
    pub force_n: Option<f64>,
    /// The closing travel limit is reached (see [`crate::servo::ServoConfig::closure_max`]).
    pub at_closing_limit: bool,
    /// The opening travel limit is reached (closure ≤ closure_min + tolerance).
    pub at_opening_limit: bool,
    /// The force limit is reached (see [`crate::servo::ServoConfig::force_limit_n`]).
    pub force_limited: bool,
}

/// Timing and velocities of the grasp cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CycleConfig {
    /// Closing velocity v, closure per second. Default 0.5 /s (0 → 1 in 2 s). The paper drives
    /// the servo at a constant command v; here v is the velocity PID's setpoint.
    pub close_velocity_per_s: f64,
    /// Opening velocity, closure per second. Default 0.6 /s.
    pub open_velocity_per_s: f64,
    /// Release automatically after holding this long, s; `None` (default) = release only by the
    /// release button or a release command. The paper's protocol held 3 s, rotated the hand and
    /// held another 3 s before the release (see [`CycleConfig::paper_protocol`]).
    pub hold_time_s: Option<f64>,
    /// Closing ends (→ Holding) after this long even without contact, limit or stall, s.
    /// Default 4 s.
    pub close_timeout_s: f64,
    /// Closing ends as stalled when the closure has not increased by `stall_closure_delta`
    /// within this time, s. Default 0.3 s.
    pub stall_time_s: f64,
    /// Closure progress that counts as "still moving". Default 0.01.
    pub stall_closure_delta: f64,
    /// Without closure feedback, opening is open-loop for this long, s. Default 2 s.
    pub open_time_s: f64,
    /// Opening ends (→ Idle) after this long even if the opening limit is not seen, s.
    /// Default 4 s.
    pub open_timeout_s: f64,
    /// A closure within this of a travel limit counts as at the limit. Default 0.01.
    pub travel_tolerance: f64,
}

impl Default for CycleConfig {
    fn default() -> Self {
        Self {
            close_velocity_per_s: 0.5,
            open_velocity_per_s: 0.6,
            hold_time_s: None,
            close_timeout_s: 4.0,
            stall_time_s: 0.3,
            stall_closure_delta: 0.01,
            open_time_s: 2.0,
            open_timeout_s: 4.0,
            travel_tolerance: 0.01,
        }
    }
}

impl CycleConfig {
    /// The defaults with the paper's protocol hold: release 6 s after closing (3 s hold, rotate,
    /// 3 s hold).
    pub fn paper_protocol() -> Self {
        Self {
            hold_time_s: Some(6.0),
            ..Self::default()
        }
    }

    /// Checks every field against its safe range; `field` is the path of this value in the
    /// configuration. Ranges: velocities 0.05..=1.5 /s (the servo does ≈0.8 /s at full
    /// command), `hold_time_s` 0.1..=600 s, `close_timeout_s` and `open_timeout_s` 0.5..=10 s,
    /// `stall_time_s` 0.05..=2 s, `stall_closure_delta` 0.001..=0.2, `open_time_s` 0.1..=10 s
    /// (and not above `open_timeout_s`), `travel_tolerance` 0..=0.2.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        let f = |n: &str| format!("{field}.{n}");
        for (n, v, lo, hi, unit) in [
            (
                "close_velocity_per_s",
                self.close_velocity_per_s,
                0.05,
                1.5,
                "/s",
            ),
            (
                "open_velocity_per_s",
                self.open_velocity_per_s,
                0.05,
                1.5,
                "/s",
            ),
            ("close_timeout_s", self.close_timeout_s, 0.5, 10.0, "s"),
            ("stall_time_s", self.stall_time_s, 0.05, 2.0, "s"),
            (
                "stall_closure_delta",
                self.stall_closure_delta,
                0.001,
                0.2,
                "",
            ),
            ("open_time_s", self.open_time_s, 0.1, 10.0, "s"),
            ("open_timeout_s", self.open_timeout_s, 0.5, 10.0, "s"),
            ("travel_tolerance", self.travel_tolerance, 0.0, 0.2, ""),
        ] {
            check_range(&f(n), v, lo, hi, unit)?;
        }
        if let Some(h) = self.hold_time_s {
            check_range(&f("hold_time_s"), h, 0.1, 600.0, "s")?;
        }
        check(
            self.open_time_s <= self.open_timeout_s,
            &f("open_time_s"),
            "a value <= open_timeout_s",
            self.open_time_s,
        )
    }
}

/// The phase machine of one grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspCycle {
    state: ModeState,
    progress_closure: f64,
    progress_s: f64,
}

impl GraspCycle {
    /// Starts Idle at `now_s`.
    pub fn new(now_s: f64) -> Self {
        Self {
            state: ModeState {
                phase: Phase::Idle,
                since_s: now_s,
            },
            progress_closure: f64::NEG_INFINITY,
            progress_s: now_s,
        }
    }

    /// Current phase and when it was entered.
    pub fn state(&self) -> ModeState {
        self.state
    }

    /// Current phase.
    pub fn phase(&self) -> Phase {
        self.state.phase
    }

    /// Moves to `to` (logging the transition with `reason`); no-op if already there.
    pub fn transition(&mut self, to: Phase, reason: Reason, ctx: &mut StepCtx<'_>) {
        if self.state.phase == to {
            return;
        }
        ctx.push(EventKind::Mode {
            from: self.state.phase,
            to,
            reason,
        });
        self.state = ModeState {
            phase: to,
            since_s: ctx.now_s,
        };
        if to == Phase::Closing {
            self.progress_closure = f64::NEG_INFINITY;
            self.progress_s = ctx.now_s;
        }
    }

    /// A release trigger (button, command, safe state): Closing/Holding → Releasing,
    /// Armed → Idle (cancel); nothing in Idle or Releasing.
    pub fn release(&mut self, reason: Reason, ctx: &mut StepCtx<'_>) {
        match self.state.phase {
            Phase::Closing | Phase::Holding => self.transition(Phase::Releasing, reason, ctx),
            Phase::Armed => self.transition(Phase::Idle, reason, ctx),
            Phase::Idle | Phase::Releasing => {}
        }
    }

    /// The automatic rules: Closing → Holding on force limit, closing limit, stall or timeout;
    /// Holding → Releasing after the hold time; Releasing → Idle when opened or on timeout.
    pub fn update(&mut self, cfg: &CycleConfig, fb: &Feedback, ctx: &mut StepCtx<'_>) {
        let elapsed = ctx.now_s - self.state.since_s;
        match self.state.phase {
            Phase::Closing => {
                if let Some(c) = fb.closure {
                    if c > self.progress_closure + cfg.stall_closure_delta {
                        self.progress_closure = c;
                        self.progress_s = ctx.now_s;
                    }
                }
                if fb.force_limited {
                    let force_n = fb.force_n.unwrap_or(f64::NAN);
                    self.transition(Phase::Holding, Reason::ForceLimit { force_n }, ctx);
                } else if fb.at_closing_limit {
                    let closure = fb.closure.unwrap_or(f64::NAN);
                    self.transition(Phase::Holding, Reason::ClosingLimit { closure }, ctx);
                } else if fb.closure.is_some() && ctx.now_s - self.progress_s >= cfg.stall_time_s {
                    let closure = fb.closure.unwrap_or(f64::NAN);
                    self.transition(Phase::Holding, Reason::Stalled { closure }, ctx);
                } else if elapsed >= cfg.close_timeout_s {
                    self.transition(Phase::Holding, Reason::CloseTimeout, ctx);
                }
            }
            Phase::Holding => {
                if let Some(h) = cfg.hold_time_s {
                    if elapsed >= h - crate::TIME_EPS_S {
                        self.transition(
                            Phase::Releasing,
                            Reason::HoldTimeElapsed { hold_s: h },
                            ctx,
                        );
                    }
                }
            }
            Phase::Releasing => {
                let opened = match fb.closure {
                    Some(_) => fb.at_opening_limit,
                    None => elapsed >= cfg.open_time_s,
                };
                if opened {
                    self.transition(Phase::Idle, Reason::Opened, ctx);
                } else if elapsed >= cfg.open_timeout_s {
                    self.transition(Phase::Idle, Reason::OpenTimeout, ctx);
                }
            }
            Phase::Idle | Phase::Armed => {}
        }
    }

    /// The servo request of the current phase.
    pub fn request(&self, cfg: &CycleConfig) -> MotionRequest {
        match self.state.phase {
            Phase::Closing => MotionRequest::Close {
                velocity_per_s: cfg.close_velocity_per_s,
            },
            Phase::Releasing => MotionRequest::Open {
                velocity_per_s: cfg.open_velocity_per_s,
            },
            Phase::Idle | Phase::Armed | Phase::Holding => MotionRequest::Stop,
        }
    }
}
