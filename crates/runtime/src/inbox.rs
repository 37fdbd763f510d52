//! Frame delivery to the control loop: always the newest frame, never a backlog.
//!
//! - [`ThreadInbox`] (real time): a producer thread reads / decodes / renders frames and, at each
//!   frame's due time, puts it into a single-slot mailbox. A frame the loop has not taken yet is
//!   overwritten by the next one and counted as dropped.
//! - [`VirtualInbox`] (simulated time): the same schedule without threads or sleeping; a frame
//!   is delivered at the first loop step at or after its due time (frames due at the same step:
//!   the newest wins, the others are dropped).
//!
//! Stall injection (`--stall-after-frames N`): after N delivered frames the stream goes on
//! (frames are still read on schedule) but none is delivered — a frozen camera.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use exograsp_io::source::{SourceError, StreamStats};

use crate::source::{Feed, FeedFrame, SourceSpec};

/// A frame handed to the loop.
#[derive(Debug)]
pub struct Delivered {
    /// The frame.
    pub frame: FeedFrame,
    /// When it entered the mailbox (start of the frame → command latency).
    pub arrived: Instant,
}

/// Counters of the delivery.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InboxStats {
    /// Frames read from the source.
    pub read: u64,
    /// Frames handed to the loop.
    pub delivered: u64,
    /// Frames overwritten before the loop took them.
    pub dropped: u64,
    /// Frames withheld by the stall injection.
    pub stalled: u64,
    /// Recoverable source errors (frames skipped).
    pub source_errors: u64,
    /// A live camera's own counters (duplicates, timeouts, reconnects), as of the last read.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<StreamStats>,
}

/// What the loop gets from one poll.
#[derive(Debug, Default)]
pub struct Poll {
    /// The newest frame, if one arrived since the last poll.
    pub frame: Option<Delivered>,
    /// Recoverable errors since the last poll, in words.
    pub errors: Vec<String>,
    /// The stream has ended (`Err` = ended by a fatal error) and no frame is pending.
    pub ended: Option<Result<(), String>>,
}

/// Frame delivery.
pub trait Inbox {
    /// The newest frame due by loop time `now_s`, errors, end of stream.
    fn poll(&mut self, now_s: f64) -> Poll;
    /// Real time: wait until `deadline` or until a frame arrives, whichever is first.
    fn wait(&mut self, deadline: Instant);
    /// Counters.
    fn stats(&self) -> InboxStats;
}

fn open(spec: &SourceSpec, fps: Option<f64>, looping: bool) -> Result<Feed, SourceError> {
    if looping {
        spec.open_feed_looping(fps)
    } else {
        spec.open_feed(fps)
    }
}

/// Simulated-time delivery (single thread, deterministic).
pub struct VirtualInbox {
    feed: Feed,
    next: Option<FeedFrame>,
    ended: Option<Result<(), String>>,
    stall_after: Option<u64>,
    stats: InboxStats,
    errors: Vec<String>,
}

impl VirtualInbox {
    /// Opens the feed.
    pub fn new(
        spec: &SourceSpec,
        fps: Option<f64>,
        looping: bool,
        stall_after: Option<u64>,
    ) -> anyhow::Result<Self> {
        Ok(Self::with_feed(open(spec, fps, looping)?, stall_after))
    }

    /// Delivers from an opened feed.
    pub fn with_feed(feed: Feed, stall_after: Option<u64>) -> Self {
        Self {
            feed,
            next: None,
            ended: None,
            stall_after,
            stats: InboxStats::default(),
            errors: Vec::new(),
        }
    }

    fn fill(&mut self) {
        while self.next.is_none() && self.ended.is_none() {
            let next = self.feed.next_frame();
            self.stats.camera = self.feed.stream_stats();
            match next {
                Ok(Some(f)) => {
                    self.stats.read += 1;
                    self.next = Some(f);
                }
                Ok(None) => self.ended = Some(Ok(())),
                Err(e) if e.recoverable => {
                    self.stats.source_errors += 1;
                    self.errors.push(e.to_string());
                }
                Err(e) => self.ended = Some(Err(e.to_string())),
            }
        }
    }
}

impl Inbox for VirtualInbox {
    fn poll(&mut self, now_s: f64) -> Poll {
        let mut newest: Option<FeedFrame> = None;
        loop {
            self.fill();
            let due = matches!(&self.next, Some(f) if f.due_s <= now_s + 1e-9);
            let Some(f) = self.next.take_if(|_| due) else {
                break;
            };
            if self.stall_after.is_some_and(|n| self.stats.delivered >= n) {
                self.stats.stalled += 1;
                continue;
            }
            if newest.replace(f).is_some() {
                self.stats.dropped += 1;
            } else {
                self.stats.delivered += 1;
            }
        }
        // The end is reported only once the last frame has been handed over.
        let ended = if self.next.is_none() && newest.is_none() {
            self.ended.clone()
        } else {
            None
        };
        Poll {
            frame: newest.map(|frame| Delivered {
                frame,
                arrived: Instant::now(),
            }),
            errors: std::mem::take(&mut self.errors),
            ended,
        }
    }

    fn wait(&mut self, _deadline: Instant) {}

    fn stats(&self) -> InboxStats {
        self.stats
    }
}

#[derive(Default)]
struct Slot {
    frame: Option<Delivered>,
    errors: Vec<String>,
    ended: Option<Result<(), String>>,
    stats: InboxStats,
}

struct Shared {
    slot: Mutex<Slot>,
    ready: Condvar,
    stop: AtomicBool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        self.slot.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Real-time delivery: a producer thread and a single-slot mailbox.
pub struct ThreadInbox {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl ThreadInbox {
    /// Opens the feed in a producer thread (errors opening it are returned here) and starts
    /// playback: frame n is put into the mailbox at `start + due_s(n)`.
    pub fn spawn(
        spec: SourceSpec,
        fps: Option<f64>,
        looping: bool,
        stall_after: Option<u64>,
        start: Instant,
    ) -> anyhow::Result<Self> {
        Self::spawn_opening(move || open(&spec, fps, looping), stall_after, start)
    }

    /// [`ThreadInbox::spawn`] with the feed opened by `open_feed` in the producer thread. A
    /// panic of the producer is not lost: opening, it is this function's error; later, the end
    /// of the stream, with the panic's message ([`Poll::ended`]).
    pub fn spawn_opening(
        open_feed: impl FnOnce() -> Result<Feed, SourceError> + Send + 'static,
        stall_after: Option<u64>,
        start: Instant,
    ) -> anyhow::Result<Self> {
        let shared = Arc::new(Shared {
            slot: Mutex::new(Slot::default()),
            ready: Condvar::new(),
            stop: AtomicBool::new(false),
        });
        let (opened_tx, opened_rx) = std::sync::mpsc::channel::<Result<(), String>>();
        let sh = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("exograsp-frames".into())
            .spawn(move || {
                let run = std::panic::AssertUnwindSafe(|| {
                    let mut feed = match open_feed() {
                        Ok(f) => {
                            let _ = opened_tx.send(Ok(()));
                            f
                        }
                        Err(e) => {
                            let _ = opened_tx.send(Err(format!("{e:#}")));
                            return;
                        }
                    };
                    produce(&sh, &mut feed, stall_after, start);
                });
                if let Err(payload) = std::panic::catch_unwind(run) {
                    let mut slot = sh.lock();
                    slot.ended = Some(Err(format!(
                        "the frame producer panicked: {}",
                        panic_message(payload.as_ref())
                    )));
                    drop(slot);
                    sh.ready.notify_all();
                }
            })?;
        // The thread catches its own panics (reported in the mailbox), so joining it cannot
        // lose one.
        let opened = opened_rx.recv();
        let failed = match opened {
            Ok(Ok(())) => None,
            Ok(Err(e)) => Some(e),
            Err(_) => Some(
                shared
                    .lock()
                    .ended
                    .clone()
                    .and_then(Result::err)
                    .unwrap_or_else(|| {
                        "the frame producer thread ended before opening the source".into()
                    }),
            ),
        };
        if let Some(e) = failed {
            let _ = thread.join();
            anyhow::bail!("{e}");
        }
        Ok(Self {
            shared,
            thread: Some(thread),
        })
    }
}

fn produce(sh: &Shared, feed: &mut Feed, stall_after: Option<u64>, start: Instant) {
    loop {
        if sh.stop.load(Ordering::SeqCst) {
            return;
        }
        let next = feed.next_frame();
        let mut slot = sh.lock();
        slot.stats.camera = feed.stream_stats();
        match next {
            Ok(Some(f)) => {
                slot.stats.read += 1;
                drop(slot);
                let due = start + Duration::from_secs_f64(f.due_s.max(0.0));
                // Sleep until the frame is due, in slices so that a stop is noticed.
                loop {
                    if sh.stop.load(Ordering::SeqCst) {
                        return;
                    }
                    let now = Instant::now();
                    if now >= due {
                        break;
                    }
                    std::thread::sleep((due - now).min(Duration::from_millis(20)));
                }
                let mut slot = sh.lock();
                if stall_after.is_some_and(|n| slot.stats.delivered >= n) {
                    slot.stats.stalled += 1;
                    continue;
                }
                let old = slot.frame.replace(Delivered {
                    frame: f,
                    arrived: Instant::now(),
                });
                if old.is_some() {
                    slot.stats.dropped += 1;
                }
                slot.stats.delivered += 1;
                drop(slot);
                sh.ready.notify_all();
            }
            Ok(None) => {
                slot.ended = Some(Ok(()));
                drop(slot);
                sh.ready.notify_all();
                return;
            }
            Err(e) if e.recoverable => {
                slot.stats.source_errors += 1;
                slot.errors.push(e.to_string());
            }
            Err(e) => {
                slot.ended = Some(Err(e.to_string()));
                drop(slot);
                sh.ready.notify_all();
                return;
            }
        }
    }
}

impl Inbox for ThreadInbox {
    fn poll(&mut self, _now_s: f64) -> Poll {
        let mut slot = self.shared.lock();
        let frame = slot.frame.take();
        let ended = if frame.is_none() {
            slot.ended.clone()
        } else {
            None
        };
        Poll {
            frame,
            errors: std::mem::take(&mut slot.errors),
            ended,
        }
    }

    fn wait(&mut self, deadline: Instant) {
        let mut slot = self.shared.lock();
        while slot.frame.is_none() && slot.ended.is_none() {
            let now = Instant::now();
            if now >= deadline {
                return;
            }
            slot = match self.shared.ready.wait_timeout(slot, deadline - now) {
                Ok((s, _)) => s,
                Err(e) => e.into_inner().0,
            };
        }
    }

    fn stats(&self) -> InboxStats {
        let s = self.shared.lock().stats;
        // `delivered` counts mailbox deposits; the loop took those not overwritten.
        InboxStats {
            delivered: s.delivered - s.dropped,
            ..s
        }
    }
}

/// The message of a panic's payload (a `&str` or `String`, as `panic!` makes).
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(a panic without a message)".into())
}

impl Drop for ThreadInbox {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            // Not a lost panic: the thread catches its own (see `spawn_opening`).
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use exograsp_core::{DepthImage, Intrinsics};
    use exograsp_io::source::{DepthSource, Frame, SourceError};

    use super::*;

    /// Three frames at 10 Hz from a "camera" that counts one duplicate per frame handed on.
    struct FakeCamera {
        sent: u64,
    }

    impl DepthSource for FakeCamera {
        fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
            if self.sent == 3 {
                return Ok(None);
            }
            self.sent += 1;
            let frame = Frame {
                depth: DepthImage::new(2, 1, 0.001, vec![500, 500]).unwrap(),
                intrinsics: Intrinsics {
                    width: 2,
                    height: 1,
                    fx: 1.0,
                    fy: 1.0,
                    cx: 0.5,
                    cy: 0.0,
                },
                color: None,
                frame_number: self.sent,
                timestamp_s: self.sent as f64 / 10.0,
                origin: "fake".into(),
            };
            Ok(Some(frame))
        }

        fn stream_stats(&self) -> Option<StreamStats> {
            Some(StreamStats {
                delivered: self.sent,
                duplicates: self.sent,
                ..StreamStats::default()
            })
        }
    }

    #[test]
    fn the_cameras_counters_reach_the_delivery_stats() {
        let mut inbox = VirtualInbox::with_feed(
            Feed::new(Box::new(FakeCamera { sent: 0 }), Some(10.0)),
            None,
        );
        let mut frames = 0;
        for step in 0..5 {
            let poll = inbox.poll(step as f64 / 10.0);
            frames += usize::from(poll.frame.is_some());
        }
        assert_eq!(frames, 3);
        let stats = inbox.stats();
        assert_eq!(stats.delivered, 3);
        let camera = stats.camera.expect("camera counters");
        assert_eq!((camera.delivered, camera.duplicates), (3, 3));
    }

    /// The same frames from a feed without counters (files, recordings, the simulator).
    struct Plain(FakeCamera);

    impl DepthSource for Plain {
        fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
            self.0.next_frame()
        }
    }

    /// A source that panics reading its `n`-th frame.
    struct Panics(u64);

    impl DepthSource for Panics {
        fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
            assert!(self.0 > 0, "the decoder hit a bug");
            self.0 -= 1;
            FakeCamera { sent: 0 }.next_frame()
        }
    }

    #[test]
    fn a_panicking_producer_ends_the_stream_with_its_message() {
        let start = Instant::now();
        let mut inbox = ThreadInbox::spawn_opening(
            || Ok(Feed::new(Box::new(Panics(2)), Some(100.0))),
            None,
            start,
        )
        .unwrap();
        let deadline = start + Duration::from_secs(10);
        let ended = loop {
            let poll = inbox.poll(0.0);
            if let Some(e) = poll.ended {
                break e;
            }
            assert!(Instant::now() < deadline, "the stream never ended");
            inbox.wait(Instant::now() + Duration::from_millis(50));
        };
        let e = ended.unwrap_err();
        assert!(
            e.contains("the frame producer panicked: the decoder hit a bug"),
            "{e}"
        );
        // Opening: the error of the spawn.
        let e = ThreadInbox::spawn_opening(
            || -> Result<Feed, SourceError> { panic!("no such camera") },
            None,
            Instant::now(),
        )
        .err()
        .unwrap()
        .to_string();
        assert!(
            e.contains("the frame producer panicked: no such camera"),
            "{e}"
        );
    }

    #[test]
    fn feeds_without_counters_report_none() {
        let mut inbox = VirtualInbox::with_feed(
            Feed::new(Box::new(Plain(FakeCamera { sent: 0 })), Some(10.0)),
            None,
        );
        for step in 0..5 {
            inbox.poll(step as f64 / 10.0);
        }
        assert_eq!(inbox.stats().delivered, 3);
        assert_eq!(inbox.stats().camera, None);
    }
}
