//! Rendering off the control loop's thread: a worker that takes the newest snapshot when it is
//! free and drops snapshots that arrive while it is busy, so visualisation can never hold up a
//! real-time loop (the loop pays only for the `try_send` of a snapshot it already owns).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

/// A background worker applying `handle` to submitted items, one at a time, dropping items
/// submitted while it is busy (queue depth 1).
pub struct Offload<T: Send + 'static> {
    tx: Option<SyncSender<T>>,
    worker: Option<JoinHandle<()>>,
    dropped: Arc<AtomicU64>,
    done: Arc<AtomicU64>,
    submitted: AtomicU64,
}

impl<T: Send + 'static> Offload<T> {
    /// Starts the worker thread (named `name`).
    pub fn spawn(name: &str, mut handle: impl FnMut(T) + Send + 'static) -> std::io::Result<Self> {
        let (tx, rx) = sync_channel::<T>(1);
        let done = Arc::new(AtomicU64::new(0));
        let done_w = Arc::clone(&done);
        let worker = std::thread::Builder::new()
            .name(name.to_string())
            .spawn(move || {
                for item in rx {
                    handle(item);
                    done_w.fetch_add(1, Ordering::Release);
                }
            })?;
        Ok(Self {
            tx: Some(tx),
            worker: Some(worker),
            dropped: Arc::new(AtomicU64::new(0)),
            done,
            submitted: AtomicU64::new(0),
        })
    }

    /// Hands `item` to the worker without blocking. Returns `false` (and counts a drop) if the
    /// worker is busy with a full queue, or has stopped.
    pub fn submit(&self, item: T) -> bool {
        let Some(tx) = &self.tx else {
            return false;
        };
        match tx.try_send(item) {
            Ok(()) => {
                self.submitted.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Whether the worker has handled everything submitted so far (nothing queued, nothing in
    /// hand): an item submitted now is taken at once.
    pub fn is_idle(&self) -> bool {
        self.tx.is_some()
            && self.done.load(Ordering::Acquire) >= self.submitted.load(Ordering::Relaxed)
    }

    /// Builds an item with `make` and submits it only if the worker is idle
    /// ([`Offload::is_idle`]); otherwise counts a drop without calling `make`. For snapshots
    /// that cost something to build: a busy worker costs the caller nothing. Returns whether
    /// the item was handed over.
    pub fn submit_if_idle(&self, make: impl FnOnce() -> T) -> bool {
        if !self.is_idle() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        self.submit(make())
    }

    /// Hands `item` to the worker, waiting for room if it is busy: for callers that must not
    /// lose items and may wait (e.g. a loop in simulated time). Returns `false` if the worker
    /// has stopped.
    pub fn submit_blocking(&self, item: T) -> bool {
        let Some(tx) = &self.tx else {
            return false;
        };
        if tx.send(item).is_ok() {
            self.submitted.fetch_add(1, Ordering::Relaxed);
            true
        } else {
            false
        }
    }

    /// Items dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Items handled so far.
    pub fn handled(&self) -> u64 {
        self.done.load(Ordering::Relaxed)
    }

    /// Lets the worker finish the queued item and stops it. Returns (handled, dropped), or an
    /// error if the handler panicked.
    pub fn finish(mut self) -> Result<(u64, u64), String> {
        self.tx = None;
        if let Some(w) = self.worker.take() {
            w.join()
                .map_err(|_| "the visualisation worker panicked".to_string())?;
        }
        Ok((self.handled(), self.dropped()))
    }
}

impl<T: Send + 'static> Drop for Offload<T> {
    fn drop(&mut self) {
        self.tx = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc::channel;
    use std::time::Duration;

    #[test]
    fn a_slow_worker_drops_instead_of_blocking() {
        let (gate_tx, gate_rx) = channel::<()>();
        let (seen_tx, seen_rx) = channel::<u32>();
        let w = Offload::spawn("test-viz", move |i: u32| {
            let _ = gate_rx.recv();
            let _ = seen_tx.send(i);
        })
        .unwrap();
        assert!(w.submit(0)); // taken by the worker, which now waits at the gate
                              // Wait until the worker holds item 0 (queue empty again), then fill the queue.
        let mut queued = false;
        for _ in 0..1000 {
            if w.submit(1) {
                queued = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(queued);
        // The worker is busy and the queue full: these return at once, dropped.
        for i in 2..50 {
            assert!(!w.submit(i));
        }
        gate_tx.send(()).unwrap();
        gate_tx.send(()).unwrap();
        let (handled, dropped) = w.finish().unwrap();
        assert_eq!(handled, 2);
        assert!(dropped >= 48);
        assert_eq!(seen_rx.iter().collect::<Vec<_>>(), vec![0, 1]);
    }

    #[test]
    fn submit_if_idle_builds_nothing_for_a_busy_worker() {
        let (gate_tx, gate_rx) = channel::<()>();
        let w = Offload::spawn("test-viz-idle", move |_: u32| {
            let _ = gate_rx.recv();
        })
        .unwrap();
        assert!(w.is_idle());
        assert!(w.submit_if_idle(|| 0));
        // Busy (at the gate) until released: nothing is built.
        let mut built = 0;
        for i in 1..20 {
            assert!(!w.submit_if_idle(|| {
                built += 1;
                i
            }));
        }
        assert_eq!(built, 0);
        assert_eq!(w.dropped(), 19);
        gate_tx.send(()).unwrap();
        for _ in 0..1000 {
            if w.is_idle() {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(w.is_idle());
        drop(gate_tx);
        assert!(w.submit_if_idle(|| 5));
        assert_eq!(w.finish().unwrap(), (2, 19));
    }

    #[test]
    fn submit_blocking_loses_nothing() {
        let (seen_tx, seen_rx) = channel::<u32>();
        let w = Offload::spawn("test-viz-block", move |i: u32| {
            std::thread::sleep(Duration::from_micros(200));
            let _ = seen_tx.send(i);
        })
        .unwrap();
        for i in 0..50 {
            assert!(w.submit_blocking(i));
        }
        assert_eq!(w.finish().unwrap(), (50, 0));
        assert_eq!(
            seen_rx.iter().collect::<Vec<_>>(),
            (0..50).collect::<Vec<_>>()
        );
    }
}
