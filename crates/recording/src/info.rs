//! What a recording holds, read when it is opened.

use std::path::PathBuf;

use exograsp_core::{DepthImage, Intrinsics};
use exograsp_io::source::Frame;

use crate::error::{ErrorKind, RecordingError};

/// The container of a RealSense recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// ROS 1 bag v2.0 (librealsense ≤ 2.56, RealSense Viewer, `rs-record`).
    Ros1Bag,
    /// ROS 2 bag in SQLite 3 (librealsense ≥ 2.57).
    Ros2Db3,
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Format::Ros1Bag => "ROS 1 bag",
            Format::Ros2Db3 => "ROS 2 bag (SQLite)",
        })
    }
}

/// The depth stream's profile as the recording states it.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamProfile {
    /// Topic the depth images are on.
    pub topic: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Pixel encoding as recorded (`mono16`, `16UC1; compressedDepth png`, `Z16`).
    pub encoding: String,
    /// Frame rate of the stream profile, if recorded.
    pub fps: Option<f64>,
}

/// Metadata of a recording's depth stream.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingInfo {
    /// The file.
    pub path: PathBuf,
    /// Its container.
    pub format: Format,
    /// The depth stream profile.
    pub stream: StreamProfile,
    /// Pinhole intrinsics Φ of the depth images (eq. 2).
    pub intrinsics: Intrinsics,
    /// Distortion model name as recorded (`Brown Conrady`, `plumb_bob`, …).
    pub distortion_model: String,
    /// Distortion coefficients as recorded (zero for rectified RealSense depth).
    pub distortion_coeffs: Vec<f64>,
    /// Metres per depth unit (the sensor's `Depth_Units` option).
    pub depth_unit_m: f64,
    /// Number of depth frames, from the file's index (`None` if it has none: a truncated or
    /// unclosed recording).
    pub frame_count: Option<u64>,
    /// Time from the first to the last depth frame on the recording's own clock, seconds
    /// (`None` without an index).
    pub duration_s: Option<f64>,
    /// librealsense's file-format version (`/file_version`), if recorded.
    pub file_version: Option<u32>,
    /// The colour stream aligned to the depth frames, if the recording has one and colour was
    /// asked for.
    pub color: Option<crate::color::ColorStream>,
}

impl RecordingInfo {
    /// Builds a [`Frame`] from decoded depth values, checking them against the stream's size.
    pub(crate) fn frame(
        &self,
        width: u32,
        height: u32,
        data: Vec<u16>,
        frame_number: u64,
        timestamp_s: f64,
    ) -> Result<Frame, RecordingError> {
        let bad = |detail: String| {
            RecordingError::new(
                &self.path,
                ErrorKind::BadMessage {
                    topic: self.stream.topic.clone(),
                    detail,
                },
            )
        };
        if (width, height) != (self.intrinsics.width, self.intrinsics.height) {
            return Err(bad(format!(
                "frame {frame_number} is {width}x{height} but the camera info says {}x{}",
                self.intrinsics.width, self.intrinsics.height
            )));
        }
        let depth = DepthImage::new(width, height, self.depth_unit_m, data)
            .map_err(|e| bad(format!("frame {frame_number}: {e}")))?;
        Ok(Frame {
            depth,
            intrinsics: self.intrinsics,
            color: None,
            frame_number,
            timestamp_s,
            origin: format!("bag:{}#{frame_number}", self.path.display()),
        })
    }
}

/// Pinhole intrinsics from a camera matrix `K = [fx 0 cx; 0 fy cy; 0 0 1]` (row-major), checked.
pub(crate) fn intrinsics_from(
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
) -> Result<Intrinsics, String> {
    let k = Intrinsics {
        width,
        height,
        fx,
        fy,
        cx,
        cy,
    };
    k.validate().map_err(|e| e.to_string())?;
    Ok(k)
}
