//! One interface for every depth source: frame folders, RealSense recordings, live cameras,
//! the simulator.

use exograsp_core::{DepthImage, Intrinsics};

/// One frame from a source.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Depth values and their unit.
    pub depth: DepthImage,
    /// Intrinsics of this frame's depth image.
    pub intrinsics: Intrinsics,
    /// Frame number as the source counts it (a camera's own counter, or 0, 1, 2 … for files).
    pub frame_number: u64,
    /// Capture time, seconds, on the source's own clock (monotonic within a stream).
    pub timestamp_s: f64,
    /// Where the frame came from, for messages and JSON output (file path, `bag:FILE#12`, …).
    pub origin: String,
}

/// An error from a depth source; `origin` names the file / device and `message` says what was
/// wrong and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {message}")]
pub struct SourceError {
    /// File, device or stream the error concerns.
    pub origin: String,
    /// What went wrong.
    pub message: String,
    /// Whether the source can go on after this error (a bad frame in a folder) or is finished
    /// (a truncated recording, an unplugged camera that could not be reopened).
    pub recoverable: bool,
}

/// A stream of depth frames. `Ok(None)` is the explicit end of the stream.
pub trait DepthSource {
    /// The next frame, `Ok(None)` at the end of the stream, or an error.
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError>;

    /// Nominal frame rate, if the source has one (a camera profile, a playback rate).
    fn nominal_fps(&self) -> Option<f64> {
        None
    }

    /// Counters of a live stream so far (frames delivered, duplicates, timeouts, reconnects);
    /// `None` for sources that have none (files, recordings).
    fn stream_stats(&self) -> Option<StreamStats> {
        None
    }
}

/// Counters of a live stream, for logs and the end-of-run summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct StreamStats {
    /// Frames handed on.
    pub delivered: u64,
    /// Frames dropped as duplicates of the previous one.
    pub duplicates: u64,
    /// Frames missing from the source's frame numbers (gaps between consecutive frames).
    pub gaps: u64,
    /// Frames dropped to keep to `rate`.
    pub rate_skipped: u64,
    /// Frame waits that timed out.
    pub timeouts: u64,
    /// Times the stream was lost (disconnect or repeated timeouts).
    pub disconnects: u64,
    /// Successful reopens after a loss.
    pub reconnects: u64,
    /// Failed reopen attempts.
    pub failed_reopens: u64,
}
