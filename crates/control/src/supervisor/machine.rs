//! The state machine: [`Supervisor::step`] runs every check (camera, FSR, actuator, the run
//! loop's facts), reacts by the table to the conditions that became active, then applies the
//! user's arm / disarm.

use serde::{Deserialize, Serialize};

use super::{reaction, Fault, FaultSet, Reaction, SupervisorConfig, SupervisorInputs};
use crate::event::{EventKind, Phase, Reason, StepCtx};

/// Supervisor state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupervisorState {
    /// Not armed by the user (start-up, or after `disarm`): safe state, no fault.
    Disarmed,
    /// Armed: the mode may close the glove.
    Armed,
    /// A fault occurred: latched until an explicit `arm` with no active fault and a healthy
    /// system. The phase reaction of [`reaction`] was applied when it occurred.
    Faulted,
}

/// The supervisor.
#[derive(Debug, Clone, PartialEq)]
pub struct Supervisor {
    pub(super) cfg: SupervisorConfig,
    pub(super) state: SupervisorState,
    pub(super) active: FaultSet,
    pub(super) latched: FaultSet,
    pub(super) reaction: Option<(Reaction, Fault, String)>,
    pub(super) last_frame: Option<u64>,
    pub(super) last_source_time_s: Option<f64>,
    pub(super) last_frame_s: f64,
    pub(super) last_frame_bad_order: Option<Fault>,
    pub(super) last_valid_frame_s: Option<f64>,
    pub(super) invalid_run: u32,
    pub(super) history: Vec<u64>,
    pub(super) frozen_run: u32,
    pub(super) content_repeat: Option<usize>,
    pub(super) implausible_run: u32,
    pub(super) heartbeat: Option<u32>,
    pub(super) heartbeat_s: f64,
    pub(super) rail_run: u32,
    pub(super) rail_now: bool,
    pub(super) out_of_range: bool,
    pub(super) last_force_n: Option<f64>,
    pub(super) jump: Option<(f64, f64)>,
    pub(super) loaded_since_s: Option<f64>,
    pub(super) free_ratio: Option<f64>,
    pub(super) stuck_ref: Option<(u16, f64)>,
    pub(super) stuck: bool,
    pub(super) release_progress: Option<(f64, f64)>,
    pub(super) release_unconfirmed_since_s: Option<f64>,
    pub(super) board_faults: u16,
    pub(super) prev_phase: Phase,
}

impl Supervisor {
    /// Disarmed, with the stale-depth and heartbeat timers starting at `now_s`.
    pub fn new(cfg: SupervisorConfig, now_s: f64) -> Self {
        Self {
            cfg,
            state: SupervisorState::Disarmed,
            active: FaultSet::EMPTY,
            latched: FaultSet::EMPTY,
            reaction: None,
            last_frame: None,
            last_source_time_s: None,
            last_frame_s: now_s,
            last_frame_bad_order: None,
            last_valid_frame_s: None,
            invalid_run: 0,
            history: Vec::new(),
            frozen_run: 0,
            content_repeat: None,
            implausible_run: 0,
            heartbeat: None,
            heartbeat_s: now_s,
            rail_run: 0,
            rail_now: false,
            out_of_range: false,
            last_force_n: None,
            jump: None,
            loaded_since_s: None,
            free_ratio: None,
            stuck_ref: None,
            stuck: false,
            release_progress: None,
            release_unconfirmed_since_s: None,
            board_faults: 0,
            prev_phase: Phase::Idle,
        }
    }

    /// Current state.
    pub fn state(&self) -> SupervisorState {
        self.state
    }

    /// Whether the mode may act (state is Armed).
    pub fn is_armed(&self) -> bool {
        self.state == SupervisorState::Armed
    }

    /// Fault conditions active in the last step.
    pub fn active(&self) -> FaultSet {
        self.active
    }

    /// Faults seen since the last (re-)arm.
    pub fn latched(&self) -> FaultSet {
        self.latched
    }

    /// The reaction to apply in this step (the strongest of the faults that became active in
    /// the last [`Supervisor::step`], with the fault and its detail), if any.
    pub fn reaction(&self) -> Option<&(Reaction, Fault, String)> {
        self.reaction.as_ref()
    }

    /// The last FSR reading was at or above the rail (or out of range): no trigger may start a
    /// close on it, even before `fsr_rail_samples` make it a fault.
    pub fn fsr_suspect(&self) -> bool {
        self.rail_now || self.out_of_range
    }

    /// Conditions that prevent arming now besides the active faults: no valid frame within the
    /// stale timeout (camera modes), an FSR reading at the rail or out of range.
    pub fn readiness(&self, depth_required: bool, fsr_checked: bool, now_s: f64) -> FaultSet {
        let mut s = FaultSet::EMPTY;
        if depth_required
            && !self
                .last_valid_frame_s
                .is_some_and(|t| now_s - t <= self.cfg.stale_depth_timeout_s)
        {
            s.insert(Fault::NoValidFrame);
        }
        if fsr_checked && self.rail_now {
            s.insert(Fault::FsrAtRail);
        }
        if fsr_checked && self.out_of_range {
            s.insert(Fault::FsrOutOfRange);
        }
        if self.heartbeat.is_some() && now_s - self.heartbeat_s > self.cfg.heartbeat_timeout_s {
            s.insert(Fault::ActuatorHeartbeatLost);
        }
        s
    }

    pub(super) fn set_state(&mut self, to: SupervisorState, reason: Reason, ctx: &mut StepCtx<'_>) {
        if self.state != to {
            ctx.push(EventKind::Supervisor {
                from: self.state,
                to,
                reason,
            });
            self.state = to;
        }
    }

    /// Evaluates every fault condition, applies the reaction table (the reaction to apply is
    /// then [`Supervisor::reaction`]), then the user's arm/disarm; returns the new state.
    pub fn step(&mut self, inp: &SupervisorInputs<'_>, ctx: &mut StepCtx<'_>) -> SupervisorState {
        let now = ctx.now_s;
        let mut raised = Raised::default();
        if inp.phase != self.prev_phase {
            self.reset_phase_checks();
        }
        // Depth stream.
        self.check_depth(inp, now, ctx, &mut raised);
        // FSR.
        self.check_fsr(inp, now, &mut raised);
        // Actuator heartbeat.
        self.check_heartbeat(inp, now, &mut raised);
        // Release confirmation.
        self.check_release(inp, now, &mut raised);
        // The board's fault bits, the signal, the e-stop, the clock.
        self.check_run_loop_facts(inp, &mut raised);
        // Log newly active conditions; latch them and react by the table.
        self.react(inp, &raised, ctx);
        self.prev_phase = inp.phase;
        // User actions.
        self.user_actions(inp, now, ctx)
    }

    /// A new phase starts the phase-bound checks afresh (load, stuck, release progress).
    fn reset_phase_checks(&mut self) {
        self.loaded_since_s = None;
        self.free_ratio = None;
        self.stuck_ref = None;
        self.stuck = false;
        self.release_progress = None;
        self.release_unconfirmed_since_s = None;
    }

    /// Logs the conditions that became active in this step, latches those whose reaction in
    /// this phase latches, and picks the strongest reaction (then [`Supervisor::reaction`]).
    fn react(&mut self, inp: &SupervisorInputs<'_>, raised: &Raised, ctx: &mut StepCtx<'_>) {
        self.reaction = None;
        let mut first_latching: Option<(Fault, String)> = None;
        for f in raised.active.iter() {
            if self.active.contains(f) {
                continue;
            }
            let detail = raised.detail(f);
            ctx.push(EventKind::Fault {
                fault: f,
                detail: detail.clone(),
            });
            let r = if f == Fault::InvalidFrame && inp.close_range && inp.phase == Phase::Armed {
                Reaction::AlertOnly
            } else {
                reaction(f, inp.phase)
            };
            if r.latches() {
                self.latched.insert(f);
                if first_latching.is_none() {
                    first_latching = Some((f, detail.clone()));
                }
            }
            if self.reaction.as_ref().is_none_or(|(r0, _, _)| r > *r0) {
                self.reaction = Some((r, f, detail));
            }
        }
        self.active = raised.active;
        if let Some((fault, detail)) = first_latching {
            self.set_state(
                SupervisorState::Faulted,
                Reason::Fault { fault, detail },
                ctx,
            );
        }
    }

    /// The user's disarm, arm (refused, with the conditions in the way, unless the system is
    /// healthy) and the start-up arm; returns the new state.
    fn user_actions(
        &mut self,
        inp: &SupervisorInputs<'_>,
        now: f64,
        ctx: &mut StepCtx<'_>,
    ) -> SupervisorState {
        if inp.disarm {
            if self.state == SupervisorState::Armed {
                self.set_state(SupervisorState::Disarmed, Reason::UserDisarm, ctx);
            }
        } else if (inp.arm && self.state != SupervisorState::Armed)
            || (inp.arm_when_ready && self.state == SupervisorState::Disarmed)
        {
            // Conditions that only alert in this phase still block arming.
            let blocking =
                self.active
                    .union(self.readiness(inp.depth_required, inp.fsr_checked, now));
            if blocking.is_empty() {
                self.latched = FaultSet::EMPTY;
                self.set_state(SupervisorState::Armed, Reason::UserArm, ctx);
            } else if inp.arm {
                ctx.push(EventKind::RearmRefused {
                    active: blocking.iter().collect(),
                });
            }
        }
        self.state
    }
}

/// The fault conditions found active in one step, with their details, in the order raised.
#[derive(Debug, Default)]
pub(super) struct Raised {
    /// Every condition active in this step.
    pub(super) active: FaultSet,
    details: Vec<(Fault, String)>,
}

impl Raised {
    /// Marks `f` active in this step, with what was seen.
    pub(super) fn raise(&mut self, f: Fault, detail: String) {
        self.active.insert(f);
        self.details.push((f, detail));
    }

    /// The detail of the first raise of `f`.
    fn detail(&self, f: Fault) -> String {
        self.details
            .iter()
            .find(|d| d.0 == f)
            .map(|d| d.1.clone())
            .unwrap_or_default()
    }
}
