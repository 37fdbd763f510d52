//! The event log: every state transition of a mode or of the supervisor, with its reason.
//!
//! Events serialise to JSON (one object per line in a log), e.g.
//! `{"time_s":3.0,"frame":90,"kind":{"event":"mode","from":"armed","to":"closing","reason":{"code":"delay_elapsed","delay_s":3.0}}}`.

use serde::{Deserialize, Serialize};

use crate::intent::IntentReason;
use crate::supervisor::{Fault, SupervisorState};

/// Phase of a grasp cycle, shared by the three control modes (only the vision mode uses
/// [`Phase::Armed`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Glove open (or opening finished), waiting for a trigger.
    Idle,
    /// Vision mode: the target is within τ and the paper's delay is counting down.
    Armed,
    /// The servo closes the glove at the closing velocity v.
    Closing,
    /// Closed on the object; the servo is stationary (command 90).
    Holding,
    /// The servo opens the glove.
    Releasing,
}

/// Phase plus the time it was entered.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModeState {
    /// Current phase.
    pub phase: Phase,
    /// Caller time at which `phase` was entered, s.
    pub since_s: f64,
}

/// Why a transition happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "code", rename_all = "snake_case")]
pub enum Reason {
    /// Vision: the target was within τ in at least k of the last n frames (eq. 15 true).
    TargetWithinTau {
        /// Gated distance of the target in the arming frame, mm.
        distance_mm: f64,
        /// τ in effect, mm.
        tau_mm: f64,
    },
    /// Vision: the paper's delay (3 s) has elapsed since arming.
    DelayElapsed {
        /// The configured delay, s.
        delay_s: f64,
    },
    /// Vision: no target in k of the last n frames.
    TargetLost,
    /// Vision: the target was at or beyond τ + hysteresis in k of the last n frames.
    TargetMovedAway {
        /// Gated distance in the frame that completed the count, mm.
        distance_mm: f64,
        /// τ in effect, mm.
        tau_mm: f64,
    },
    /// Vision: the target centroid jumped by more than the configured distance between frames
    /// (another object became the target) in k of the last n frames.
    TargetJumped {
        /// Centroid jump in the frame that completed the count, mm.
        jump_mm: f64,
    },
    /// Algorithm 1's `motor_state` is false (actuator not enabled, or supervisor not armed):
    /// the control law is not evaluated.
    MotorStateFalse,
    /// Force-sensing mode: an FSR reading left the dead zone and crossed the trigger threshold.
    ForceAboveThreshold {
        /// The reading, ADC counts.
        adc: u16,
        /// Its force, N (from the calibration in use).
        force_n: f64,
    },
    /// Push-button mode: the grasp button was pressed (debounced).
    GraspButton,
    /// The release button was pressed (debounced).
    ReleaseButton,
    /// A release command from the caller (e.g. a host command).
    ReleaseCommand,
    /// The configured hold time has elapsed.
    HoldTimeElapsed {
        /// The configured hold time, s.
        hold_s: f64,
    },
    /// Closing stopped: the contact force reached the servo's force limit.
    ForceLimit {
        /// Measured force, N.
        force_n: f64,
    },
    /// Closing stopped: the closure reached the closing travel limit.
    ClosingLimit {
        /// Measured closure, 0..1.
        closure: f64,
    },
    /// Closing stopped: the closure stopped increasing (servo stalled on the object).
    Stalled {
        /// Measured closure, 0..1.
        closure: f64,
    },
    /// Closing stopped after the configured maximum closing time.
    CloseTimeout,
    /// Opening finished (closure at the opening limit, or the open-loop opening time elapsed
    /// when there is no closure measurement).
    Opened,
    /// Opening stopped after the configured maximum opening time without reaching the limit.
    OpenTimeout,
    /// The supervisor is not armed: the mode is driven to the safe state.
    SafeState,
    /// A fault condition became active.
    Fault {
        /// Which fault.
        fault: Fault,
        /// Measured values, in words.
        detail: String,
    },
    /// The user armed (or re-armed) the controller.
    UserArm,
    /// The user disarmed the controller.
    UserDisarm,
    /// Vision mode with target rule `intent` (departs from the paper): a lock, close or cancel
    /// on a tracked object, with the track and cluster ids and the numbers behind it.
    Intent(IntentReason),
}

/// What happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EventKind {
    /// The control mode changed phase.
    Mode {
        /// Previous phase.
        from: Phase,
        /// New phase.
        to: Phase,
        /// Why.
        reason: Reason,
    },
    /// The safety supervisor changed state.
    Supervisor {
        /// Previous state.
        from: SupervisorState,
        /// New state.
        to: SupervisorState,
        /// Why.
        reason: Reason,
    },
    /// A fault condition became active (logged also when already faulted).
    Fault {
        /// Which fault.
        fault: Fault,
        /// Measured values, in words.
        detail: String,
    },
    /// A re-arm request was refused because fault conditions are still active.
    RearmRefused {
        /// The conditions still active.
        active: Vec<Fault>,
    },
    /// Frame numbers skipped ahead (frames dropped upstream). Not a fault.
    FramesDropped {
        /// How many frame numbers were skipped.
        count: u64,
    },
}

/// One entry of the event log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Caller time, s.
    pub time_s: f64,
    /// Number of the depth frame processed in this step, if any.
    pub frame: Option<u64>,
    /// What happened.
    pub kind: EventKind,
}

/// Time and frame of the current step plus the event log being filled; passed to every
/// state machine's `step`.
#[derive(Debug)]
pub struct StepCtx<'a> {
    /// Caller time, s.
    pub now_s: f64,
    /// Number of the depth frame processed in this step, if any.
    pub frame: Option<u64>,
    /// Events are appended here.
    pub events: &'a mut Vec<Event>,
}

impl StepCtx<'_> {
    /// Appends an event stamped with this step's time and frame.
    pub fn push(&mut self, kind: EventKind) {
        self.events.push(Event {
            time_s: self.now_s,
            frame: self.frame,
            kind,
        });
    }
}
