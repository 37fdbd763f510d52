//! # exograsp-recording
//!
//! Intel RealSense recordings as [`DepthSource`]s, in pure Rust (no librealsense):
//!
//! - ROS 1 `.bag` (librealsense ≤ 2.56, RealSense Viewer, `rs-record`): bag v2.0 records with
//!   uncompressed or LZ4 chunks ([`ros1::BagSource`]);
//! - ROS 2 `.db3` (librealsense ≥ 2.57): SQLite with CDR messages, raw or `compressedDepth png`
//!   depth images ([`ros2::Db3Source`]);
//!
//! with their colour stream, when they have one, paired with each depth frame and aligned to it
//! as librealsense's `rs2::align` does ([`color`], [`align`]): `Frame::color`.
//!
//! [`Recording::open`] tells the two apart by their first bytes. Frames keep the recording's own
//! frame numbers and timestamps. A truncated or damaged file yields every frame before the damage,
//! then an error naming the file; nothing here panics on any input.
//!
//! [`open_source`] parses the CLI's `--source` syntax (`bag:FILE`, `dir:PATH`,
//! `realsense[:SERIAL][?key=value&…]`, `realsense-bag:FILE`). Live cameras and librealsense's
//! own playback need the `realsense` feature ([`live`]); their supervision (timeouts,
//! reconnection with backoff, duplicate dropping, rate) is pure and built in every build.
#![deny(missing_docs)]

pub mod align;
pub mod bag;
pub mod color;
pub mod error;
pub mod info;
pub mod live;
pub mod lz4;
pub mod msg;
pub mod ros1;
pub mod ros2;
pub mod topics;
pub mod wire;

use std::io::Read;
use std::path::Path;

use exograsp_io::source::{split_path_options, ColorMode, DepthSource, Frame, SourceError};

pub use error::{ErrorKind, RecordingError};
pub use info::{Format, RecordingInfo, StreamProfile};

/// A RealSense recording of either format, read as a depth stream.
pub struct Recording {
    inner: Inner,
}

enum Inner {
    Bag(Box<ros1::BagSource>),
    Db3(Box<ros2::Db3Source>),
}

impl Recording {
    /// Opens a `.bag` or `.db3` recording, choosing the reader by the file's magic bytes
    /// (`#ROSBAG V2.0` or `SQLite format 3`), and reads its depth stream's description.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, RecordingError> {
        Self::open_with(path, ColorMode::Auto)
    }

    /// [`Recording::open`], reading the colour stream (aligned to depth) as `color` says.
    pub fn open_with(path: impl AsRef<Path>, color: ColorMode) -> Result<Self, RecordingError> {
        let path = path.as_ref();
        let inner = match sniff(path)? {
            Format::Ros1Bag => Inner::Bag(Box::new(ros1::BagSource::open_with(path, color)?)),
            Format::Ros2Db3 => Inner::Db3(Box::new(ros2::Db3Source::open_with(path, color)?)),
        };
        Ok(Self { inner })
    }

    /// The recording's metadata: format, stream profile, intrinsics, depth unit, frame count,
    /// duration.
    pub fn info(&self) -> &RecordingInfo {
        match &self.inner {
            Inner::Bag(s) => s.info(),
            Inner::Db3(s) => s.info(),
        }
    }

    /// The next depth frame, `Ok(None)` at the end of the recording.
    pub fn read_frame(&mut self) -> Result<Option<Frame>, RecordingError> {
        match &mut self.inner {
            Inner::Bag(s) => s.next_frame(),
            Inner::Db3(s) => s.next_frame(),
        }
    }
}

impl DepthSource for Recording {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        self.read_frame().map_err(SourceError::from)
    }

    fn nominal_fps(&self) -> Option<f64> {
        self.info().stream.fps
    }
}

/// Which recording format `path` holds, by its first bytes.
pub fn sniff(path: &Path) -> Result<Format, RecordingError> {
    let err = |kind| RecordingError::new(path, kind);
    let mut head = Vec::with_capacity(16);
    std::fs::File::open(path)
        .and_then(|f| f.take(16).read_to_end(&mut head))
        .map_err(|e| err(ErrorKind::Io(e)))?;
    if head.starts_with(bag::MAGIC) {
        Ok(Format::Ros1Bag)
    } else if head.starts_with(ros2::MAGIC) {
        Ok(Format::Ros2Db3)
    } else {
        Err(err(ErrorKind::UnknownFormat {
            found: format!("{:?}", String::from_utf8_lossy(&head)),
        }))
    }
}

/// Opens a depth source from the CLI's `--source` syntax:
///
/// - `bag:FILE[?color=MODE]` — a RealSense recording, `.bag` or `.db3` (told apart by content),
///   read in pure Rust, with its colour stream aligned to depth ([`color`], [`align`]);
/// - `dir:PATH[?color=MODE]` — a frame folder (`exograsp_io`'s folder reader);
/// - `realsense`, `realsense:SERIAL`, `realsense[:SERIAL]?key=value&…` — a live camera (options
///   in [`live::spec`]: `width`, `height`, `fps`, `rate`, `timeout_ms`, `reset`, `reconnect`);
/// - `realsense-bag:FILE` — a recording played by librealsense's own playback device.
///
/// The last two need the `realsense` feature; without it they are a clear error (after the
/// options have been checked).
pub fn open_source(spec: &str) -> Result<Box<dyn DepthSource>, SourceError> {
    let fail = |message: String| SourceError {
        origin: spec.to_string(),
        message,
        recoverable: false,
    };
    if let Some(file) = spec.strip_prefix("realsense-bag:") {
        if file.is_empty() {
            return Err(fail("expected `realsense-bag:FILE`".into()));
        }
        return open_playback(Path::new(file)).map_err(|e| fail(e.message));
    }
    if let Some(rest) = spec.strip_prefix("realsense") {
        if rest.is_empty() || rest.starts_with(':') || rest.starts_with('?') {
            let camera = live::spec::CameraSpec::parse_suffix(rest).map_err(|e| fail(e.0))?;
            return open_camera(camera);
        }
    }
    let (kind, arg) = spec.split_once(':').unwrap_or((spec, ""));
    let (arg, color) = split_path_options(arg).map_err(fail)?;
    match kind {
        "bag" if !arg.is_empty() => Ok(Box::new(Recording::open_with(arg, color)?)),
        "dir" if !arg.is_empty() => {
            let options = exograsp_io::folder::FolderOptions {
                color,
                ..Default::default()
            };
            let folder = exograsp_io::folder::FolderSource::open(arg, options)
                .map_err(|e| fail(e.to_string()))?;
            Ok(Box::new(folder))
        }
        _ => Err(fail(
            "unknown source: expected `bag:FILE` (a RealSense .bag or .db3), `dir:PATH` (a frame \
             folder), `realsense[:SERIAL][?key=value&…]` (a live camera) or `realsense-bag:FILE` \
             (librealsense playback)"
                .into(),
        )),
    }
}

#[cfg(feature = "realsense")]
fn open_camera(spec: live::spec::CameraSpec) -> Result<Box<dyn DepthSource>, SourceError> {
    Ok(Box::new(live::librealsense::open_camera(spec)?))
}

#[cfg(feature = "realsense")]
fn open_playback(path: &Path) -> Result<Box<dyn DepthSource>, SourceError> {
    Ok(Box::new(live::librealsense::open_playback(path)?))
}

#[cfg(not(feature = "realsense"))]
const NO_FEATURE: &str = "this binary was built without the `realsense` feature; rebuild with \
     `cargo build --release -p exograsp --features realsense` (needs librealsense2, see \
     docs/realsense.md), or read recordings in pure Rust with `bag:FILE`";

#[cfg(not(feature = "realsense"))]
fn open_camera(spec: live::spec::CameraSpec) -> Result<Box<dyn DepthSource>, SourceError> {
    Err(SourceError {
        origin: match spec.serial {
            Some(s) => format!("realsense:{s}"),
            None => "realsense".into(),
        },
        message: format!("live RealSense cameras need librealsense: {NO_FEATURE}"),
        recoverable: false,
    })
}

#[cfg(not(feature = "realsense"))]
fn open_playback(_path: &Path) -> Result<Box<dyn DepthSource>, SourceError> {
    Err(SourceError {
        origin: String::new(),
        message: format!("librealsense playback: {NO_FEATURE}"),
        recoverable: false,
    })
}
