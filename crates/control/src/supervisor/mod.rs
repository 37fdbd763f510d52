//! The safety supervisor wrapped around every mode.
//!
//! Every fault condition is evaluated in every step; what happens when one becomes active depends
//! on the fault **and the grasp phase at that moment**: [`reaction`] is the table (rendered by
//! [`reaction_table_markdown`] into `docs/safety.md`, so the documentation cannot drift from the
//! code). The reactions are:
//!
//! * [`Reaction::Stop`] — servo 90 now: a closing grasp stops where it is (→ Holding), an armed
//!   vision countdown is cancelled (→ Idle); nothing new may close.
//! * [`Reaction::KeepHoldingAndAlert`] — the held object stays held (servo 90), the fault is
//!   logged; only the wearer's release (button or command) opens. A camera that goes blind at
//!   close range must not drop a hot cup.
//! * [`Reaction::Open`] — the glove is released (→ Releasing → Idle).
//! * [`Reaction::AlertOnly`] — logged, not latched, no change: a condition that is expected in
//!   this phase (invalid frames once the object fills the view after the commit to close).
//!
//! Every reaction except `AlertOnly` **latches**: the supervisor goes to
//! [`SupervisorState::Faulted`] and stays there. There is **no automatic re-arm**: only an
//! explicit user `arm` leaves it, and only when no fault condition is active any more and the
//! system is healthy ([`Supervisor::readiness`]: a valid frame in camera modes, a live actuator
//! heartbeat when the actuator reports one, the FSR in range); a refused request is logged with
//! the conditions still in the way ([`crate::EventKind::RearmRefused`]). The wearer's release
//! always works, in every state.
//!
//! The controller also starts [`SupervisorState::Disarmed`]: arming is always a user action.
//!
//! Fault conditions and when each one is "gone" (so that re-arming is allowed) are listed in
//! [`Fault`]; the thresholds are in [`SupervisorConfig`], each with a safe range.
//!
//! The module by concern: [`Fault`] and its source (`fault.rs`), the [`FaultSet`] bit set
//! (`set.rs`), the [`reaction`] table (`reaction.rs`) and its Markdown (`markdown.rs`), the
//! thresholds and their ranges (`config.rs`), the inputs (`inputs.rs`), and the state machine
//! ([`Supervisor`], `machine.rs`) with its checks by part of the system: the camera
//! (`camera.rs`), the FSR (`fsr.rs`), the actuator and the run loop's facts (`actuator.rs`).

mod actuator;
mod camera;
mod config;
mod fault;
mod fsr;
mod inputs;
mod machine;
mod markdown;
mod reaction;
mod set;

pub use config::SupervisorConfig;
pub use fault::{Fault, FaultSource};
pub use inputs::{FrameInfo, SafetyInputs, SupervisorInputs};
pub use machine::{Supervisor, SupervisorState};
pub use markdown::reaction_table_markdown;
pub use reaction::{reaction, Reaction, PHASES};
pub use set::FaultSet;

#[cfg(test)]
mod tests;
