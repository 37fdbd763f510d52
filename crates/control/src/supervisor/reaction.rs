//! The reaction table: what the controller does when a fault becomes active, by fault and phase.

use serde::{Deserialize, Serialize};

use super::{Fault, FaultSource};
use crate::event::Phase;

/// What the controller does when a fault becomes active, by phase (see [`reaction`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reaction {
    /// Logged, not latched, nothing changes (a condition expected in this phase).
    AlertOnly,
    /// Keep the held object (servo 90), alert, latch; only the wearer's release opens.
    KeepHoldingAndAlert,
    /// Servo 90 now: Closing → Holding, Armed → Idle; latch.
    Stop,
    /// Release the glove (→ Releasing → Idle); latch.
    Open,
}

impl Reaction {
    /// Whether the reaction latches the supervisor in [`SupervisorState::Faulted`].
    pub fn latches(self) -> bool {
        self != Reaction::AlertOnly
    }

    /// Short name, as in `docs/safety.md`.
    pub fn name(self) -> &'static str {
        match self {
            Reaction::AlertOnly => "alert only",
            Reaction::KeepHoldingAndAlert => "keep holding + alert",
            Reaction::Stop => "stop",
            Reaction::Open => "open",
        }
    }
}

/// Every phase, in cycle order (the columns of the reaction table).
pub const PHASES: [Phase; 5] = [
    Phase::Idle,
    Phase::Armed,
    Phase::Closing,
    Phase::Holding,
    Phase::Releasing,
];

/// The reaction to `fault` becoming active while the grasp is in `phase`.
///
/// * Camera faults stop a close that has not committed and while holding keep the hold: a blind
///   camera never drops a held object. Invalid frames (too few valid pixels) are expected at
///   close range after the commit: an alert only while closing or holding.
/// * FSR faults stop (a force reading that cannot be trusted cannot limit the force) and keep a
///   hold.
/// * Actuator faults, the e-stop and a signal open the glove (the board's own watchdog releases
///   as well).
/// * While releasing, every fault lets the release continue: the wearer's release always works.
pub fn reaction(fault: Fault, phase: Phase) -> Reaction {
    use Reaction::*;
    match (fault.source(), phase) {
        (FaultSource::Actuator | FaultSource::User, _) => Open,
        (_, Phase::Releasing) if fault == Fault::InvalidFrame => AlertOnly,
        (_, Phase::Releasing) => Open,
        (FaultSource::Camera, Phase::Closing | Phase::Holding) if fault == Fault::InvalidFrame => {
            AlertOnly
        }
        (_, Phase::Holding) => KeepHoldingAndAlert,
        (_, Phase::Idle | Phase::Armed | Phase::Closing) => Stop,
    }
}
