//! Supervision of a live depth stream, independent of librealsense: frame timeouts, disconnects
//! and reconnection with exponential backoff, optional hardware reset, duplicate-frame dropping
//! and even rate reduction (the paper's 10 fps from a 30 fps profile).
//!
//! [`LiveSource`] drives any [`CameraBackend`] (the librealsense one behind the `realsense`
//! feature, a scripted fake in the tests) with time from a [`Clock`], so every path of the state
//! machine is tested in the default build without a camera:
//!
//! ```text
//!  Idle ──open ok──▶ Streaming ──timeout ×N / disconnect──▶ Lost ──reopen ok──▶ Streaming
//!   │  └─reset──▶ Lost (after the reset settle time)         │ └─reopen failed: backoff, retry
//!   └─open failed: non-recoverable error                      └─attempts exhausted──▶ Failed
//! ```
//!
//! Every error while the stream can still recover (a timeout, a disconnect, a failed reopen with
//! attempts left) is a [`SourceError`] with `recoverable: true`, so the `run` loop keeps calling
//! [`DepthSource::next_frame`]; only a camera that cannot be opened at all, or that stays away
//! for all reconnect attempts, ends the stream with a non-recoverable error.

use std::time::Duration;

use exograsp_core::{DepthImage, Intrinsics};
pub use exograsp_io::source::StreamStats;
use exograsp_io::source::{DepthSource, Frame, SourceError};

/// What an opened camera stream is.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamInfo {
    /// The camera's serial number.
    pub serial: String,
    /// Product name (`Intel RealSense D415`).
    pub name: String,
    /// Depth profile frame rate, frames per second.
    pub fps: f64,
    /// Intrinsics Φ of the depth profile (eq. 2).
    pub intrinsics: Intrinsics,
    /// Metres per depth unit (the depth sensor's `Depth_Units` option).
    pub depth_unit_m: f64,
}

/// One depth frame as a backend delivers it.
#[derive(Debug, Clone, PartialEq)]
pub struct RawFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major Z16 depth values.
    pub data: Vec<u16>,
    /// Metres per depth unit of this frame.
    pub depth_unit_m: f64,
    /// Intrinsics of this frame's stream profile.
    pub intrinsics: Intrinsics,
    /// The camera's frame counter.
    pub frame_number: u64,
    /// The frame's timestamp, milliseconds, on the camera's clock.
    pub timestamp_ms: f64,
}

/// What can go wrong talking to a camera.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// No frame arrived within the timeout.
    #[error("no frame within the timeout")]
    Timeout,
    /// The requested camera is not connected (the message lists the connected serials).
    #[error("{0}")]
    NotFound(String),
    /// The camera went away or its stream broke.
    #[error("{0}")]
    Disconnected(String),
    /// A problem reconnecting cannot fix (an unsupported profile, a broken install).
    #[error("{0}")]
    Fatal(String),
    /// A recording played through the backend has ended.
    #[error("end of stream")]
    EndOfStream,
}

/// A camera the supervisor can open, read and reset.
pub trait CameraBackend {
    /// Opens the camera and starts its depth stream.
    fn open(&mut self) -> Result<StreamInfo, CameraError>;
    /// Waits up to `timeout` for the next depth frame.
    fn wait_frame(&mut self, timeout: Duration) -> Result<RawFrame, CameraError>;
    /// Stops the stream and releases the camera (no-op when closed).
    fn close(&mut self);
    /// Asks the camera to reset itself; it disappears and re-enumerates.
    fn hardware_reset(&mut self) -> Result<(), CameraError>;
    /// The camera as a `--source` string, for messages (`realsense:822512060411`).
    fn origin(&self) -> String;
}

// Monotonic time and sleeping come from the project's one clock interface, so that backoff is
// testable without waiting; the real clock is the wall clock.
pub use exograsp_core::Clock;
pub use exograsp_io::clock::WallClock;

/// How the supervisor reacts to a lost camera.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconnectPolicy {
    /// Wait before the second reopen attempt (the first is immediate); doubles after each
    /// failure.
    pub initial_backoff: Duration,
    /// Longest wait between attempts.
    pub max_backoff: Duration,
    /// Reopen attempts before giving up (`None`: never give up; `Some(0)`: never reconnect).
    pub max_attempts: Option<u32>,
    /// Consecutive frame timeouts after which the stream counts as lost and is reopened.
    pub timeouts_before_reconnect: u32,
    /// Wait after a hardware reset before the first reopen (the camera re-enumerates).
    pub reset_settle: Duration,
    /// Timeout of the first frame after (re)opening: auto-exposure and USB start-up take longer
    /// than one frame period.
    pub first_frame_timeout: Duration,
}

impl Default for ReconnectPolicy {
    /// 250 ms doubling to 4 s, 30 attempts (about 1.7 min), reopen after 3 timeouts, 3 s settle
    /// after a reset, 5 s for the first frame.
    fn default() -> Self {
        Self {
            initial_backoff: Duration::from_millis(250),
            max_backoff: Duration::from_secs(4),
            max_attempts: Some(30),
            timeouts_before_reconnect: 3,
            reset_settle: Duration::from_secs(3),
            first_frame_timeout: Duration::from_secs(5),
        }
    }
}

impl ReconnectPolicy {
    /// Wait before reopen attempt `attempt + 1` after `attempt` failures (≥ 1):
    /// `min(initial_backoff · 2^(attempt−1), max_backoff)`.
    pub fn backoff(&self, attempt: u32) -> Duration {
        let doubling = 1u32 << attempt.saturating_sub(1).min(20);
        self.initial_backoff
            .saturating_mul(doubling)
            .min(self.max_backoff)
    }

    fn may_retry(&self, failures: u32) -> bool {
        self.max_attempts.is_none_or(|max| failures < max)
    }
}

/// Drops a frame librealsense hands out again: one whose frame counter or timestamp repeats the
/// previous frame's (both advance with every exposure of a real camera).
#[derive(Debug, Clone, Default)]
pub struct DuplicateFilter {
    last: Option<(u64, f64)>,
}

impl DuplicateFilter {
    /// Whether the frame (`frame_number`, `timestamp_ms`) repeats the previous one; a new frame
    /// becomes the one the next is compared with.
    pub fn is_duplicate(&mut self, frame_number: u64, timestamp_ms: f64) -> bool {
        if let Some((n, t)) = self.last {
            if n == frame_number || t == timestamp_ms {
                return true;
            }
        }
        self.last = Some((frame_number, timestamp_ms));
        false
    }

    /// Forgets the previous frame (after a reopen the camera's counters start again).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

/// Hands on frames at `rate_hz` on average, taken evenly from a faster stream by their
/// timestamps: a frame passes when it is at most half an input frame period before the next due
/// time, which then advances by one output period (or restarts from this frame after a gap).
#[derive(Debug, Clone)]
pub struct RateLimiter {
    period_ms: f64,
    slack_ms: f64,
    next_due_ms: Option<f64>,
}

impl RateLimiter {
    /// A limiter to `rate_hz` for a stream of `input_fps`.
    pub fn new(rate_hz: f64, input_fps: f64) -> Self {
        Self {
            period_ms: 1000.0 / rate_hz,
            slack_ms: 500.0 / input_fps.max(rate_hz),
            next_due_ms: None,
        }
    }

    /// Whether the frame at `timestamp_ms` is handed on.
    pub fn admit(&mut self, timestamp_ms: f64) -> bool {
        match self.next_due_ms {
            Some(due) if timestamp_ms + self.slack_ms < due => false,
            Some(due) if timestamp_ms - due < self.period_ms => {
                self.next_due_ms = Some(due + self.period_ms);
                true
            }
            _ => {
                self.next_due_ms = Some(timestamp_ms + self.period_ms);
                true
            }
        }
    }

    /// Starts over (after a reopen).
    pub fn reset(&mut self) {
        self.next_due_ms = None;
    }
}

#[derive(Debug, Clone, PartialEq)]
enum State {
    Idle,
    Streaming { first_frame: bool },
    Lost { failures: u32, retry_at: Duration },
    Failed(String),
    Ended,
}

/// Milliseconds → seconds as whole seconds + nanoseconds / 10⁹, rounded to the nanosecond: the
/// arithmetic of a ROS `header.stamp` (what the pure-Rust readers compute), so a frame played by
/// librealsense (which hands out `300.00000000000006` ms) and the same frame read from the file
/// carry the same `timestamp_s`. Camera clocks tick in microseconds: nothing is lost.
pub fn ms_to_s(timestamp_ms: f64) -> f64 {
    let ns = (timestamp_ms * 1e6).round();
    if !ns.is_finite() || ns.abs() >= 2f64.powi(53) {
        return timestamp_ms / 1000.0;
    }
    let sec = (ns / 1e9).floor();
    sec + (ns - sec * 1e9) / 1e9
}

/// A supervised live stream as a [`DepthSource`].
pub struct LiveSource<B, C = WallClock> {
    backend: B,
    clock: C,
    policy: ReconnectPolicy,
    hardware_reset: bool,
    timeout: Duration,
    state: State,
    info: Option<StreamInfo>,
    duplicates: DuplicateFilter,
    rate: Option<RateLimiter>,
    rate_hz: Option<f64>,
    consecutive_timeouts: u32,
    stale_since: Option<Duration>,
    last_number: Option<u64>,
    stats: StreamStats,
}

impl<B: CameraBackend, C: Clock> LiveSource<B, C> {
    /// Supervises `backend`: `timeout` per frame, `rate_hz` output rate (`None`: all frames),
    /// `hardware_reset` before the first stream, reconnection by `policy`. Nothing is opened
    /// until [`LiveSource::start`] or the first [`DepthSource::next_frame`].
    pub fn new(
        backend: B,
        clock: C,
        timeout: Duration,
        rate_hz: Option<f64>,
        hardware_reset: bool,
        policy: ReconnectPolicy,
    ) -> Self {
        Self {
            backend,
            clock,
            policy,
            hardware_reset,
            timeout,
            state: State::Idle,
            info: None,
            duplicates: DuplicateFilter::default(),
            rate: None,
            rate_hz,
            consecutive_timeouts: 0,
            stale_since: None,
            last_number: None,
            stats: StreamStats::default(),
        }
    }

    /// Opens the camera now (or resets it, when asked), so that a missing camera or an
    /// unsupported profile is reported before the first frame is needed.
    pub fn start(&mut self) -> Result<(), SourceError> {
        if self.state != State::Idle {
            return Ok(());
        }
        if self.hardware_reset {
            self.backend
                .hardware_reset()
                .map_err(|e| self.error(format!("hardware reset failed: {e}"), false))?;
            self.state = State::Lost {
                failures: 0,
                retry_at: self.clock.now() + self.policy.reset_settle,
            };
            return Ok(());
        }
        match self.backend.open() {
            Ok(info) => {
                self.opened(info);
                Ok(())
            }
            Err(e) => {
                let err = self.error(e.to_string(), false);
                self.state = State::Failed(err.message.clone());
                Err(err)
            }
        }
    }

    /// The stream as last opened (`None` before the first successful open).
    pub fn info(&self) -> Option<&StreamInfo> {
        self.info.as_ref()
    }

    /// Counters so far.
    pub fn stats(&self) -> &StreamStats {
        &self.stats
    }

    /// The backend (for tests and diagnostics).
    pub fn backend(&self) -> &B {
        &self.backend
    }

    fn error(&self, message: String, recoverable: bool) -> SourceError {
        SourceError {
            origin: self.backend.origin(),
            message,
            recoverable,
        }
    }

    fn opened(&mut self, info: StreamInfo) {
        self.rate = self.rate_hz.map(|r| RateLimiter::new(r, info.fps));
        self.info = Some(info);
        self.duplicates.reset();
        self.consecutive_timeouts = 0;
        self.stale_since = None;
        self.last_number = None;
        self.state = State::Streaming { first_frame: true };
    }

    fn lose(&mut self, why: String) -> SourceError {
        self.backend.close();
        self.stats.disconnects += 1;
        if !self.policy.may_retry(0) {
            let message = format!("{why}; not reconnecting (reconnect=0)");
            self.state = State::Failed(message.clone());
            return self.error(message, false);
        }
        self.state = State::Lost {
            failures: 0,
            retry_at: self.clock.now(),
        };
        self.error(format!("{why}; reconnecting"), true)
    }

    fn timed_out(&mut self, waited: Duration) -> SourceError {
        self.stats.timeouts += 1;
        self.consecutive_timeouts += 1;
        self.stale_since = None;
        let why = format!(
            "no new frame within {} ms ({} in a row)",
            waited.as_millis(),
            self.consecutive_timeouts
        );
        if self.consecutive_timeouts >= self.policy.timeouts_before_reconnect {
            self.lose(format!("{why}: the stream is stalled"))
        } else {
            self.error(why, true)
        }
    }

    fn to_frame(&self, raw: RawFrame) -> Result<Frame, SourceError> {
        let origin = format!("{}#{}", self.backend.origin(), raw.frame_number);
        let depth = DepthImage::new(raw.width, raw.height, raw.depth_unit_m, raw.data)
            .map_err(|e| self.error(format!("frame {}: {e}", raw.frame_number), true))?;
        Ok(Frame {
            depth,
            intrinsics: raw.intrinsics,
            color: None,
            frame_number: raw.frame_number,
            timestamp_s: ms_to_s(raw.timestamp_ms),
            origin,
        })
    }
}

impl<B: CameraBackend, C: Clock> DepthSource for LiveSource<B, C> {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        loop {
            match self.state.clone() {
                State::Idle => self.start()?,
                State::Failed(message) => return Err(self.error(message, false)),
                State::Ended => return Ok(None),
                State::Lost { failures, retry_at } => {
                    let now = self.clock.now();
                    if retry_at > now {
                        self.clock.sleep(retry_at - now);
                    }
                    match self.backend.open() {
                        Ok(info) => {
                            self.stats.reconnects += u64::from(self.info.is_some());
                            self.opened(info);
                        }
                        Err(CameraError::Fatal(message)) => {
                            self.state = State::Failed(message.clone());
                            return Err(self.error(message, false));
                        }
                        Err(e) => {
                            self.stats.failed_reopens += 1;
                            let failures = failures + 1;
                            if !self.policy.may_retry(failures) {
                                let message = format!(
                                    "camera did not come back after {failures} reconnect \
                                     attempts: {e}"
                                );
                                self.state = State::Failed(message.clone());
                                return Err(self.error(message, false));
                            }
                            let wait = self.policy.backoff(failures);
                            self.state = State::Lost {
                                failures,
                                retry_at: self.clock.now() + wait,
                            };
                            return Err(self.error(
                                format!(
                                    "reconnect attempt {failures} failed ({e}); next in {} ms",
                                    wait.as_millis()
                                ),
                                true,
                            ));
                        }
                    }
                }
                State::Streaming { first_frame } => {
                    let timeout = if first_frame {
                        self.timeout.max(self.policy.first_frame_timeout)
                    } else {
                        self.timeout
                    };
                    match self.backend.wait_frame(timeout) {
                        Ok(raw) => {
                            self.state = State::Streaming { first_frame: false };
                            self.consecutive_timeouts = 0;
                            if self
                                .duplicates
                                .is_duplicate(raw.frame_number, raw.timestamp_ms)
                            {
                                self.stats.duplicates += 1;
                                let now = self.clock.now();
                                let since = *self.stale_since.get_or_insert(now);
                                if now - since >= self.timeout {
                                    return Err(self.timed_out(now - since));
                                }
                                continue;
                            }
                            self.stale_since = None;
                            // A counter that moves on by more than one skipped frames (a
                            // counter that restarts is a new stream, no gap).
                            if let Some(last) = self.last_number {
                                if raw.frame_number > last + 1 {
                                    self.stats.gaps += raw.frame_number - last - 1;
                                }
                            }
                            self.last_number = Some(raw.frame_number);
                            if let Some(rate) = &mut self.rate {
                                if !rate.admit(raw.timestamp_ms) {
                                    self.stats.rate_skipped += 1;
                                    continue;
                                }
                            }
                            let frame = self.to_frame(raw)?;
                            self.stats.delivered += 1;
                            return Ok(Some(frame));
                        }
                        Err(CameraError::Timeout) => return Err(self.timed_out(timeout)),
                        Err(CameraError::EndOfStream) => {
                            self.backend.close();
                            self.state = State::Ended;
                            return Ok(None);
                        }
                        Err(e) => return Err(self.lose(format!("stream lost: {e}"))),
                    }
                }
            }
        }
    }

    fn stream_stats(&self) -> Option<StreamStats> {
        Some(self.stats)
    }

    fn nominal_fps(&self) -> Option<f64> {
        self.rate_hz.or(self.info.as_ref().map(|i| i.fps))
    }
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;
    use std::collections::VecDeque;
    use std::rc::Rc;

    use super::*;

    /// A clock that only moves when someone sleeps or a fake wait passes.
    #[derive(Clone, Default)]
    struct FakeClock(Rc<Cell<Duration>>);

    impl FakeClock {
        fn advance(&self, d: Duration) {
            self.0.set(self.0.get() + d);
        }
    }

    impl Clock for FakeClock {
        fn now_ns(&self) -> u64 {
            u64::try_from(self.0.get().as_nanos()).unwrap_or(u64::MAX)
        }
        fn now(&self) -> Duration {
            self.0.get()
        }
        fn sleep(&mut self, d: Duration) {
            self.advance(d);
        }
    }

    /// What the fake camera does on the next call.
    #[derive(Debug, Clone)]
    enum Step {
        Frame(u64, f64),
        Timeout,
        Unplug,
        OpenFails,
        OpenFatal,
        End,
    }

    struct FakeCamera {
        clock: FakeClock,
        script: VecDeque<Step>,
        open: bool,
        opens: Vec<Duration>,
        resets: u32,
        closes: u32,
    }

    impl FakeCamera {
        fn new(clock: &FakeClock, script: impl IntoIterator<Item = Step>) -> Self {
            Self {
                clock: clock.clone(),
                script: script.into_iter().collect(),
                open: false,
                opens: Vec::new(),
                resets: 0,
                closes: 0,
            }
        }
    }

    fn k() -> Intrinsics {
        Intrinsics {
            width: 4,
            height: 2,
            fx: 600.0,
            fy: 600.0,
            cx: 2.0,
            cy: 1.0,
        }
    }

    impl CameraBackend for FakeCamera {
        fn open(&mut self) -> Result<StreamInfo, CameraError> {
            self.opens.push(self.clock.now());
            if matches!(self.script.front(), Some(Step::OpenFails)) {
                self.script.pop_front();
                return Err(CameraError::NotFound("no camera; connected: none".into()));
            }
            if matches!(self.script.front(), Some(Step::OpenFatal)) {
                self.script.pop_front();
                return Err(CameraError::Fatal("no 640x480 Z16 @ 7 fps profile".into()));
            }
            self.open = true;
            Ok(StreamInfo {
                serial: "123".into(),
                name: "fake".into(),
                fps: 30.0,
                intrinsics: k(),
                depth_unit_m: 0.001,
            })
        }

        fn wait_frame(&mut self, timeout: Duration) -> Result<RawFrame, CameraError> {
            assert!(self.open, "wait_frame on a closed camera");
            match self.script.pop_front() {
                Some(Step::Frame(n, t)) => {
                    self.clock.advance(Duration::from_millis(33));
                    Ok(RawFrame {
                        width: 4,
                        height: 2,
                        data: vec![n as u16; 8],
                        depth_unit_m: 0.001,
                        intrinsics: k(),
                        frame_number: n,
                        timestamp_ms: t,
                    })
                }
                Some(Step::Timeout) => {
                    self.clock.advance(timeout);
                    Err(CameraError::Timeout)
                }
                Some(Step::Unplug) => {
                    self.open = false;
                    Err(CameraError::Disconnected("device disconnected".into()))
                }
                Some(Step::End) | None => Err(CameraError::EndOfStream),
                Some(s) => panic!("script step {s:?} during wait_frame"),
            }
        }

        fn close(&mut self) {
            self.open = false;
            self.closes += 1;
        }

        fn hardware_reset(&mut self) -> Result<(), CameraError> {
            self.resets += 1;
            Ok(())
        }

        fn origin(&self) -> String {
            "realsense:123".into()
        }
    }

    fn source(
        script: impl IntoIterator<Item = Step>,
        policy: ReconnectPolicy,
    ) -> (LiveSource<FakeCamera, FakeClock>, FakeClock) {
        let clock = FakeClock::default();
        let cam = FakeCamera::new(&clock, script);
        let src = LiveSource::new(
            cam,
            clock.clone(),
            Duration::from_millis(100),
            None,
            false,
            policy,
        );
        (src, clock)
    }

    /// Frame numbers of every frame until the end, with recoverable errors counted.
    fn drain(src: &mut impl DepthSource) -> (Vec<u64>, Vec<SourceError>) {
        let (mut frames, mut errors) = (Vec::new(), Vec::new());
        for _ in 0..1000 {
            match src.next_frame() {
                Ok(Some(f)) => frames.push(f.frame_number),
                Ok(None) => return (frames, errors),
                Err(e) => {
                    let fatal = !e.recoverable;
                    errors.push(e);
                    if fatal {
                        return (frames, errors);
                    }
                }
            }
        }
        panic!("source never ended");
    }

    use Step::*;

    #[test]
    fn duplicates_are_dropped_and_counted() {
        let (mut src, _) = source(
            [
                Frame(1, 0.0),
                Frame(1, 0.0),
                Frame(2, 33.3),
                Frame(2, 33.3),
                Frame(2, 33.3),
                Frame(3, 66.6),
                // same timestamp, new counter: still the same exposure
                Frame(4, 66.6),
                Frame(5, 99.9),
                End,
            ],
            ReconnectPolicy::default(),
        );
        let (frames, errors) = drain(&mut src);
        assert_eq!(frames, vec![1, 2, 3, 5]);
        assert!(errors.is_empty(), "{errors:?}");
        assert_eq!(src.stats().duplicates, 4);
        assert_eq!(src.stats().delivered, 4);
        // the end of a played recording stays the end
        assert_eq!(src.next_frame(), Ok(None));
        assert_eq!(src.backend().closes, 1);
    }

    #[test]
    fn a_frame_handed_out_forever_is_a_timeout() {
        let script = std::iter::once(Frame(7, 1.0))
            .chain(std::iter::repeat_n(Frame(7, 1.0), 20))
            .chain([Frame(8, 34.0), End]);
        let (mut src, _) = source(script, ReconnectPolicy::default());
        let (frames, errors) = drain(&mut src);
        // 33 ms per fake wait, 100 ms timeout: the 4th repeat trips it.
        assert_eq!(frames, vec![7, 8]);
        assert!(!errors.is_empty());
        assert!(errors.iter().all(|e| e.recoverable));
        assert!(
            errors[0].message.contains("no new frame within"),
            "{}",
            errors[0]
        );
        assert_eq!(src.stats().duplicates, 20);
    }

    #[test]
    fn timeouts_are_recoverable_then_reopen_the_stream() {
        let (mut src, _) = source(
            [
                Frame(1, 0.0),
                Timeout,
                Timeout,
                Timeout,
                Frame(1, 0.0),
                Frame(2, 33.0),
                End,
            ],
            ReconnectPolicy::default(),
        );
        let (frames, errors) = drain(&mut src);
        // After the reopen the counter restarts: frame 1 again is not a duplicate.
        assert_eq!(frames, vec![1, 1, 2]);
        assert_eq!(errors.len(), 3);
        assert!(errors
            .iter()
            .all(|e| e.recoverable && e.origin == "realsense:123"));
        assert!(
            errors[2].message.contains("stalled; reconnecting"),
            "{}",
            errors[2]
        );
        let stats = src.stats();
        assert_eq!(
            (stats.timeouts, stats.disconnects, stats.reconnects),
            (3, 1, 1)
        );
        assert_eq!(src.backend().opens.len(), 2);
        // The same counters through the source interface (what `run` reports at the end).
        let boxed: Box<dyn DepthSource> = Box::new(src);
        let via_trait = boxed.stream_stats().unwrap();
        assert_eq!(
            (
                via_trait.timeouts,
                via_trait.disconnects,
                via_trait.reconnects
            ),
            (3, 1, 1)
        );
        assert_eq!(via_trait.delivered, 3);
    }

    #[test]
    fn the_first_frame_gets_a_longer_timeout() {
        let (mut src, clock) = source([Timeout], ReconnectPolicy::default());
        let err = src.next_frame().unwrap_err();
        assert!(err.message.contains("within 5000 ms"), "{err}");
        assert_eq!(clock.now(), Duration::from_secs(5));
    }

    #[test]
    fn unplug_reconnects_with_exponential_backoff() {
        let policy = ReconnectPolicy::default();
        let (mut src, _) = source(
            [
                Frame(10, 0.0),
                Unplug,
                OpenFails,
                OpenFails,
                OpenFails,
                OpenFails,
                Frame(1, 5.0),
                End,
            ],
            policy.clone(),
        );
        let (frames, errors) = drain(&mut src);
        assert_eq!(frames, vec![10, 1]);
        // one "lost" error, then one per failed reopen, all recoverable
        assert_eq!(errors.len(), 5, "{errors:?}");
        assert!(errors.iter().all(|e| e.recoverable));
        assert!(errors[0]
            .message
            .contains("device disconnected; reconnecting"));
        assert!(errors[1].message.contains("reconnect attempt 1 failed"));
        assert!(errors[1].message.contains("next in 250 ms"));
        assert!(errors[4].message.contains("next in 2000 ms"));
        // opens: initial, immediately after the loss, then +250, +500, +1000, +2000 ms
        let opens = &src.backend().opens;
        let gaps: Vec<u128> = opens[1..]
            .windows(2)
            .map(|w| (w[1] - w[0]).as_millis())
            .collect();
        assert_eq!(gaps, vec![250, 500, 1000, 2000]);
        let stats = src.stats();
        assert_eq!(
            (stats.disconnects, stats.reconnects, stats.failed_reopens),
            (1, 1, 4)
        );
    }

    #[test]
    fn timestamps_convert_like_a_ros_stamp() {
        assert_eq!(ms_to_s(300.00000000000006), 0.3);
        assert_eq!(ms_to_s(600.0000000000001), 0.6);
        assert_eq!(ms_to_s(1300.0), 1.0 + 300_000_000.0 / 1e9);
        assert_eq!(ms_to_s(0.0), 0.0);
        assert_eq!(ms_to_s(1234.5), 1.2345);
        let global_ms = 1.765e12;
        assert!((ms_to_s(global_ms) - 1.765e9).abs() < 1e-6);
    }

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let p = ReconnectPolicy::default();
        let ms: Vec<u128> = (1..=8).map(|a| p.backoff(a).as_millis()).collect();
        assert_eq!(ms, vec![250, 500, 1000, 2000, 4000, 4000, 4000, 4000]);
        assert_eq!(p.backoff(u32::MAX), p.max_backoff);
    }

    #[test]
    fn gives_up_after_the_last_attempt() {
        let policy = ReconnectPolicy {
            max_attempts: Some(2),
            ..ReconnectPolicy::default()
        };
        let (mut src, _) = source([Frame(1, 0.0), Unplug, OpenFails, OpenFails], policy);
        let (frames, errors) = drain(&mut src);
        assert_eq!(frames, vec![1]);
        let last = errors.last().unwrap();
        assert!(!last.recoverable);
        assert!(
            last.message.contains("after 2 reconnect attempts"),
            "{last}"
        );
        // and it stays finished
        assert!(!src.next_frame().unwrap_err().recoverable);
    }

    #[test]
    fn reconnect_zero_never_reconnects() {
        let policy = ReconnectPolicy {
            max_attempts: Some(0),
            ..ReconnectPolicy::default()
        };
        let (mut src, _) = source([Frame(1, 0.0), Unplug], policy);
        let (frames, errors) = drain(&mut src);
        assert_eq!(frames, vec![1]);
        assert_eq!(errors.len(), 1);
        assert!(!errors[0].recoverable);
        assert!(errors[0].message.contains("not reconnecting"));
        assert_eq!(src.backend().opens.len(), 1);
    }

    #[test]
    fn a_missing_camera_at_start_is_not_recoverable() {
        let (mut src, _) = source([OpenFails], ReconnectPolicy::default());
        let err = src.start().unwrap_err();
        assert!(!err.recoverable);
        assert!(err.message.contains("connected: none"));
        assert!(!src.next_frame().unwrap_err().recoverable);
    }

    #[test]
    fn a_fatal_reopen_ends_the_stream() {
        let (mut src, _) = source(
            [Frame(1, 0.0), Unplug, OpenFatal],
            ReconnectPolicy::default(),
        );
        let (frames, errors) = drain(&mut src);
        assert_eq!(frames, vec![1]);
        assert!(!errors.last().unwrap().recoverable);
        assert!(errors.last().unwrap().message.contains("profile"));
    }

    #[test]
    fn hardware_reset_waits_for_the_camera_to_come_back() {
        let clock = FakeClock::default();
        let cam = FakeCamera::new(&clock, [OpenFails, Frame(1, 0.0), End]);
        let mut src = LiveSource::new(
            cam,
            clock.clone(),
            Duration::from_millis(100),
            None,
            true,
            ReconnectPolicy::default(),
        );
        let (frames, errors) = drain(&mut src);
        assert_eq!(frames, vec![1]);
        assert_eq!(errors.len(), 1);
        assert!(errors[0].recoverable);
        assert_eq!(src.backend().resets, 1);
        // first reopen after the 3 s settle time, the second 250 ms later
        let opens: Vec<u128> = src.backend().opens.iter().map(|d| d.as_millis()).collect();
        assert_eq!(opens, vec![3000, 3250]);
        // a reset is not a reconnect
        assert_eq!(src.stats().reconnects, 0);
    }

    #[test]
    fn rate_takes_every_third_frame_of_30_fps_for_10() {
        let clock = FakeClock::default();
        let script = (0..31u64)
            .map(|i| Frame(i + 1, i as f64 * 1000.0 / 30.0))
            .chain([End]);
        let cam = FakeCamera::new(&clock, script);
        let mut src = LiveSource::new(
            cam,
            clock,
            Duration::from_millis(100),
            Some(10.0),
            false,
            ReconnectPolicy::default(),
        );
        let (frames, errors) = drain(&mut src);
        assert!(errors.is_empty());
        assert_eq!(frames, (0..11).map(|i| 3 * i + 1).collect::<Vec<u64>>());
        assert_eq!(src.stats().rate_skipped, 20);
        assert_eq!(src.nominal_fps(), Some(10.0));
    }

    #[test]
    fn rate_from_15_fps_averages_10() {
        let mut rate = RateLimiter::new(10.0, 15.0);
        let kept = (0..150)
            .filter(|&i| rate.admit(f64::from(i) * 1000.0 / 15.0))
            .count();
        assert!((99..=101).contains(&kept), "{kept} frames kept of 10 s");
        // a gap restarts the schedule instead of bursting
        let mut rate = RateLimiter::new(10.0, 30.0);
        assert!(rate.admit(0.0));
        assert!(rate.admit(5000.0));
        assert!(!rate.admit(5033.3));
        assert!(rate.admit(5100.0));
    }

    #[test]
    fn frames_carry_the_device_values() {
        let (mut src, _) = source([Frame(42, 1234.5), End], ReconnectPolicy::default());
        let f = src.next_frame().unwrap().unwrap();
        assert_eq!(f.frame_number, 42);
        assert_eq!(f.timestamp_s, 1.2345);
        assert_eq!(f.intrinsics, k());
        assert_eq!(f.depth.depth_unit_m, 0.001);
        assert_eq!(f.depth.data, vec![42; 8]);
        assert_eq!(f.origin, "realsense:123#42");
        assert_eq!(src.info().unwrap().serial, "123");
        assert_eq!(src.nominal_fps(), Some(30.0));
    }
}
