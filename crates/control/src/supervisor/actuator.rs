//! The actuator's checks (its heartbeat, the confirmation of a release) and the facts only the
//! run loop knows: the board's fault bits, a termination signal, the e-stop and the clock.

use super::machine::Raised;
use super::{Fault, Supervisor, SupervisorInputs};
use crate::event::Phase;

impl Supervisor {
    /// `actuator_heartbeat_lost`: the heartbeat counter unchanged for longer than the timeout.
    pub(super) fn check_heartbeat(
        &mut self,
        inp: &SupervisorInputs<'_>,
        now: f64,
        raised: &mut Raised,
    ) {
        if let Some(h) = inp.heartbeat {
            if self.heartbeat != Some(h) {
                self.heartbeat = Some(h);
                self.heartbeat_s = now;
            }
        }
        let hb_age = now - self.heartbeat_s;
        if hb_age > self.cfg.heartbeat_timeout_s {
            raised.raise(
                Fault::ActuatorHeartbeatLost,
                format!(
                    "heartbeat unchanged for {hb_age:.3} s (timeout {} s)",
                    self.cfg.heartbeat_timeout_s
                ),
            );
        }
    }

    /// `release_not_confirmed` while releasing: the request failed, the actuator does not report
    /// releasing, or the measured closure does not decrease.
    pub(super) fn check_release(
        &mut self,
        inp: &SupervisorInputs<'_>,
        now: f64,
        raised: &mut Raised,
    ) {
        if inp.phase != Phase::Releasing {
            return;
        }
        let timeout = self.cfg.release_confirm_timeout_s;
        let s = &inp.safety;
        if s.release_failed {
            raised.raise(
                Fault::ReleaseNotConfirmed,
                "the release request to the actuator failed".into(),
            );
        }
        if s.release_confirmed == Some(false) {
            let since = *self.release_unconfirmed_since_s.get_or_insert(now);
            if now - since >= timeout - crate::TIME_EPS_S {
                raised.raise(
                    Fault::ReleaseNotConfirmed,
                    format!(
                        "the actuator has not reported releasing for {:.3} s (timeout {timeout} s)",
                        now - since,
                    ),
                );
            }
        } else {
            self.release_unconfirmed_since_s = None;
        }
        if let Some(c) = inp.closure.filter(|_| !inp.at_opening_limit) {
            let (c0, t0) = *self.release_progress.get_or_insert((c, now));
            if c < c0 - 0.01 {
                self.release_progress = Some((c, now));
            } else if now - t0 >= timeout - crate::TIME_EPS_S {
                raised.raise(
                    Fault::ReleaseNotConfirmed,
                    format!(
                        "closure {c:.3} has not decreased for {:.3} s while releasing (timeout {timeout} s)",
                        now - t0,
                    ),
                );
            }
        }
    }

    /// A new board fault bit, a termination signal, the e-stop and an invalid clock.
    pub(super) fn check_run_loop_facts(&mut self, inp: &SupervisorInputs<'_>, raised: &mut Raised) {
        let s = &inp.safety;
        let new_bits = s.board_faults & !self.board_faults;
        self.board_faults = s.board_faults;
        if new_bits != 0 {
            raised.raise(
                Fault::BoardFault,
                format!("the board reported fault bits {new_bits:#06x}"),
            );
        }
        if s.signal {
            raised.raise(Fault::Signal, "termination signal received".into());
        }
        if inp.estop {
            raised.raise(Fault::EStop, "e-stop asserted".into());
        }
        if inp.clock_invalid {
            raised.raise(
                Fault::ClockInvalid,
                "time not finite or went backwards".into(),
            );
        }
    }
}
