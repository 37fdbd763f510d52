//! Run outcomes and their process exit codes, for the CLI's `run` and `demo` (documented in
//! `docs/safety.md`).
//!
//! | code | outcome |
//! |---|---|
//! | 0 | [`RunOutcome::Success`]: the run ended normally, no latched fault |
//! | 1 | [`RunOutcome::FrameErrors`]: the run ended, but frames could not be read or detected |
//! | 2 | [`RunOutcome::Usage`]: bad arguments or configuration (nothing ran) |
//! | 3 | [`RunOutcome::SafetyFault`]: a camera, FSR, e-stop or clock fault latched the supervisor |
//! | 4 | [`RunOutcome::ActuatorFailure`]: heartbeat lost, release not confirmed, board fault |
//! | 5 | [`RunOutcome::Interrupted`]: a signal ended the run (after releasing the glove) |
//!
//! When several apply, the highest-priority one is reported: actuator failure, then safety
//! fault, then interrupted, then frame errors.

use serde::{Deserialize, Serialize};

use crate::supervisor::{Fault, FaultSet, FaultSource};

/// How a run ended; [`RunOutcome::exit_code`] is the process exit status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunOutcome {
    /// Normal end, no latched fault. Exit code 0.
    Success,
    /// The run ended but some frames failed to read or to detect. Exit code 1.
    FrameErrors,
    /// Bad command line or configuration; nothing ran. Exit code 2.
    Usage,
    /// A safety fault (camera, FSR, e-stop, clock) latched the supervisor. Exit code 3.
    SafetyFault,
    /// The actuator failed: heartbeat lost, release not confirmed, board fault. Exit code 4.
    ActuatorFailure,
    /// A termination signal ended the run (the glove was released first). Exit code 5.
    Interrupted,
}

impl RunOutcome {
    /// The process exit status.
    pub fn exit_code(self) -> u8 {
        match self {
            RunOutcome::Success => 0,
            RunOutcome::FrameErrors => 1,
            RunOutcome::Usage => 2,
            RunOutcome::SafetyFault => 3,
            RunOutcome::ActuatorFailure => 4,
            RunOutcome::Interrupted => 5,
        }
    }

    /// The outcome of a run that latched `faults` (every fault seen during the run, not only
    /// since the last re-arm) and had `frame_errors` unreadable frames.
    pub fn from_run(faults: FaultSet, frame_errors: u64) -> RunOutcome {
        let by_source =
            |s: FaultSource| faults.iter().any(|f| f.source() == s && f != Fault::Signal);
        if by_source(FaultSource::Actuator) {
            RunOutcome::ActuatorFailure
        } else if by_source(FaultSource::Camera)
            || by_source(FaultSource::Fsr)
            || by_source(FaultSource::Host)
            || faults.contains(Fault::EStop)
        {
            RunOutcome::SafetyFault
        } else if faults.contains(Fault::Signal) {
            RunOutcome::Interrupted
        } else if frame_errors > 0 {
            RunOutcome::FrameErrors
        } else {
            RunOutcome::Success
        }
    }

    /// Every outcome, in exit-code order.
    pub const ALL: [RunOutcome; 6] = [
        RunOutcome::Success,
        RunOutcome::FrameErrors,
        RunOutcome::Usage,
        RunOutcome::SafetyFault,
        RunOutcome::ActuatorFailure,
        RunOutcome::Interrupted,
    ];

    /// One line of description, as in `docs/safety.md`.
    pub fn describe(self) -> &'static str {
        match self {
            RunOutcome::Success => "the run ended normally, no latched fault",
            RunOutcome::FrameErrors => {
                "the run ended, but some frames could not be read or detected"
            }
            RunOutcome::Usage => "bad arguments or configuration; nothing ran",
            RunOutcome::SafetyFault => {
                "a camera, FSR, e-stop or clock fault latched the supervisor"
            }
            RunOutcome::ActuatorFailure => {
                "the actuator failed: heartbeat lost, release not confirmed, board fault"
            }
            RunOutcome::Interrupted => {
                "a signal (SIGINT, SIGTERM, SIGHUP) ended the run after releasing the glove"
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priorities_and_codes() {
        let set = |v: Vec<Fault>| FaultSet::from(v);
        assert_eq!(RunOutcome::from_run(set(vec![]), 0), RunOutcome::Success);
        assert_eq!(
            RunOutcome::from_run(set(vec![]), 3),
            RunOutcome::FrameErrors
        );
        assert_eq!(
            RunOutcome::from_run(set(vec![Fault::Signal]), 3),
            RunOutcome::Interrupted
        );
        assert_eq!(
            RunOutcome::from_run(set(vec![Fault::Signal, Fault::FrameFrozen]), 0),
            RunOutcome::SafetyFault
        );
        assert_eq!(
            RunOutcome::from_run(set(vec![Fault::EStop, Fault::ReleaseNotConfirmed]), 0),
            RunOutcome::ActuatorFailure
        );
        assert_eq!(RunOutcome::ActuatorFailure.exit_code(), 4);
        assert_eq!(RunOutcome::Usage.exit_code(), 2);
        let codes: Vec<u8> = RunOutcome::ALL.iter().map(|o| o.exit_code()).collect();
        assert_eq!(codes, vec![0, 1, 2, 3, 4, 5]);
    }
}
