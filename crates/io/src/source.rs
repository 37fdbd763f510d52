//! One interface for every depth source: frame folders, RealSense recordings, live cameras,
//! the simulator.

use exograsp_core::{ColorImage, DepthImage, Intrinsics};

/// One frame from a source.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Depth values and their unit.
    pub depth: DepthImage,
    /// Intrinsics of this frame's depth image.
    pub intrinsics: Intrinsics,
    /// Colour registered to the depth image (same size and pixel grid: pixel (u, v) sees what
    /// depth pixel (u, v) measures), when the source has colour and was asked for it.
    pub color: Option<ColorImage>,
    /// Frame number as the source counts it (a camera's own counter, or 0, 1, 2 … for files).
    pub frame_number: u64,
    /// Capture time, seconds, on the source's own clock (monotonic within a stream).
    pub timestamp_s: f64,
    /// Where the frame came from, for messages and JSON output (file path, `bag:FILE#12`, …).
    pub origin: String,
}

/// Whether a source reads colour alongside depth.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ColorMode {
    /// Colour where the source has it (a frame folder's `NAME_color.*`, a recording's colour
    /// stream), none where it has not.
    #[default]
    Auto,
    /// Depth only: colour is neither read nor decoded.
    Off,
    /// Every frame must come with colour: a frame without is an error naming it.
    Require,
}

impl ColorMode {
    /// Whether colour is read at all.
    pub fn wanted(self) -> bool {
        self != ColorMode::Off
    }
}

impl std::str::FromStr for ColorMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(Self::Auto),
            "off" | "no" | "false" | "0" => Ok(Self::Off),
            "require" | "on" | "yes" | "true" | "1" => Ok(Self::Require),
            _ => Err(format!(
                "`{s}`: expected auto (colour where the source has it), off (depth only) or \
                 require (every frame with colour)"
            )),
        }
    }
}

impl std::fmt::Display for ColorMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Auto => "auto",
            Self::Off => "off",
            Self::Require => "require",
        })
    }
}

/// Splits a file or folder argument of a source spec (`dir:PATH`, `bag:FILE`) from its options,
/// `PATH?color=MODE`: an argument that names an existing file or folder as a whole has no
/// options (a `?` in a file name stays), else the text after the last `?` holds `KEY=VALUE`
/// pairs joined by `&`. The one key is `color` ([`ColorMode`]); another key is an error.
pub fn split_path_options(arg: &str) -> Result<(&str, ColorMode), String> {
    if std::path::Path::new(arg).exists() {
        return Ok((arg, ColorMode::Auto));
    }
    let Some((path, query)) = arg.rsplit_once('?') else {
        return Ok((arg, ColorMode::Auto));
    };
    let mut color = ColorMode::Auto;
    for pair in query.split('&').filter(|p| !p.is_empty()) {
        match pair.split_once('=') {
            Some(("color", value)) => color = value.parse().map_err(|e| format!("color: {e}"))?,
            Some((key, _)) => {
                return Err(format!(
                    "unknown option `{key}` after `?`; expected color=auto|off|require"
                ))
            }
            None => return Err(format!("`{pair}`: expected KEY=VALUE after `?`")),
        }
    }
    Ok((path, color))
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
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_options_split_at_the_last_question_mark_unless_the_path_exists() {
        assert_eq!(
            split_path_options("a/b.bag").unwrap(),
            ("a/b.bag", ColorMode::Auto)
        );
        assert_eq!(
            split_path_options("a/b.bag?color=off").unwrap(),
            ("a/b.bag", ColorMode::Off)
        );
        assert_eq!(
            split_path_options("d?x?color=require").unwrap(),
            ("d?x", ColorMode::Require)
        );
        let dir = std::env::temp_dir().join("exograsp?odd");
        std::fs::create_dir_all(&dir).unwrap();
        let text = dir.display().to_string();
        assert_eq!(split_path_options(&text).unwrap().0, text);
        assert!(split_path_options("a?colour=off")
            .unwrap_err()
            .contains("unknown option `colour`"));
        assert!(split_path_options("a?color=blue")
            .unwrap_err()
            .contains("expected auto"));
        assert!(split_path_options("a?color")
            .unwrap_err()
            .contains("KEY=VALUE"));
    }
}
