//! The monotonic wall clock: the one implementation of [`exograsp_core::Clock`] that reads real
//! time ([`Instant`]) and really sleeps ([`std::thread::sleep`]). The detector's stage timings
//! (`timing_ms`), the run loop's and the live camera's reconnection backoff all read it.

use std::time::{Duration, Instant};

use exograsp_core::Clock;

/// The monotonic wall clock, reading 0 when it was started.
#[derive(Debug, Clone, Copy)]
pub struct WallClock(Instant);

impl WallClock {
    /// A clock reading 0 now.
    pub fn start() -> Self {
        Self(Instant::now())
    }
}

impl Default for WallClock {
    /// [`WallClock::start`].
    fn default() -> Self {
        Self::start()
    }
}

impl Clock for WallClock {
    fn now_ns(&self) -> u64 {
        u64::try_from(self.0.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }

    fn now(&self) -> Duration {
        self.0.elapsed()
    }

    fn sleep(&mut self, d: Duration) {
        std::thread::sleep(d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_forward_and_sleeps() {
        let mut c = WallClock::start();
        let a = c.now_ns();
        c.sleep(Duration::from_millis(2));
        let b = c.now();
        assert!(b >= Duration::from_millis(2), "{b:?}");
        assert!(u128::from(a) <= b.as_nanos());
    }
}
