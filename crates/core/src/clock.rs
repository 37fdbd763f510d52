//! The one clock interface of the project: the detector's stage timings, the live camera's
//! reconnection backoff and the run loop read time through [`Clock`], so the core reads no
//! clock of its own and every timed path can be tested without waiting. The monotonic wall
//! clock that implements it is `exograsp_io::clock::WallClock` (the only one); tests and
//! simulated runs supply their own.

use core::time::Duration;

/// A monotonic clock supplied by the caller.
pub trait Clock {
    /// Time since the clock's origin (an arbitrary fixed instant), ns.
    fn now_ns(&self) -> u64;

    /// Time since the clock's origin.
    fn now(&self) -> Duration {
        Duration::from_nanos(self.now_ns())
    }

    /// Waits `d`: a real clock sleeps, a simulated one moves on by `d`.
    fn sleep(&mut self, d: Duration);
}

/// A clock that always reads 0 (timings come out as 0) and never waits.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoClock;

impl Clock for NoClock {
    fn now_ns(&self) -> u64 {
        0
    }

    fn sleep(&mut self, _d: Duration) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A clock that moves only when slept on.
    struct Stepped(u64);

    impl Clock for Stepped {
        fn now_ns(&self) -> u64 {
            self.0
        }
        fn sleep(&mut self, d: Duration) {
            self.0 += u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        }
    }

    #[test]
    fn now_is_now_ns_as_a_duration() {
        let mut c = Stepped(5);
        c.sleep(Duration::from_millis(2));
        assert_eq!(c.now_ns(), 2_000_005);
        assert_eq!(c.now(), Duration::from_nanos(2_000_005));
        let mut z = NoClock;
        z.sleep(Duration::from_secs(1));
        assert_eq!(z.now(), Duration::ZERO);
    }
}
