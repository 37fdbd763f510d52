//! A recording's colour stream: its description (read when the recording is opened), which
//! colour frame goes with which depth frame, and the alignment onto the depth image.
//!
//! librealsense records each stream with its own intrinsics (`…/Color_<n>/info/camera_info` or
//! its `.db3` string form) and its pose relative to a reference (`…/<Stream>_<n>/tf/<ref>`, the
//! transform reference → stream; the depth stream is usually the reference itself). The
//! depth → colour extrinsics are T_colour ∘ T_depth⁻¹ ([`depth_to_color`]).
//!
//! **Pairing.** A depth frame takes the colour frame whose timestamp is nearest to its own, if
//! they are at most half a frame period apart (the longer of the two streams' periods; 50 ms when
//! neither records its rate): a camera exposes its colour and depth sensors a few milliseconds
//! apart, never a whole frame. A colour frame may go with two depth frames when colour runs at
//! half the depth rate. A depth frame without such a colour frame has none ([`ColorMode::Auto`])
//! or is an error ([`ColorMode::Require`]).
//!
//! **Alignment** ([`crate::align`]): as librealsense's `rs2::align` to depth.

use exograsp_core::{ColorImage, DepthImage};
use exograsp_io::source::ColorMode;

use crate::align::{align_color_to_depth, Distortion, Extrinsics, StreamIntrinsics};

/// Largest gap between a depth frame and its colour frame when neither stream records its frame
/// rate, s (half a period at 10 fps, the slowest RealSense profile the project uses).
pub const DEFAULT_MAX_GAP_S: f64 = 0.05;

/// A recording's colour stream.
#[derive(Debug, Clone, PartialEq)]
pub struct ColorStream {
    /// Topic the colour images are on.
    pub topic: String,
    /// Pixel encoding as recorded (`rgb8`, `rgb8; png compressed bgr8`, …).
    pub encoding: String,
    /// Frame rate, if recorded.
    pub fps: Option<f64>,
    /// The colour camera's intrinsics.
    pub intrinsics: StreamIntrinsics,
    /// The depth camera's intrinsics, as alignment uses them (single precision, with their
    /// distortion model).
    pub depth_intrinsics: StreamIntrinsics,
    /// Depth camera → colour camera.
    pub depth_to_color: Extrinsics,
    /// Whether colour was asked for (`Off` never gets here).
    pub mode: ColorMode,
}

impl ColorStream {
    /// The largest timestamp gap of a depth frame and its colour frame (see the module
    /// documentation), s.
    pub fn max_gap_s(&self, depth_fps: Option<f64>) -> f64 {
        let period = |fps: Option<f64>| fps.filter(|f| *f > 0.0).map(|f| 1.0 / f);
        match (period(depth_fps), period(self.fps)) {
            (None, None) => DEFAULT_MAX_GAP_S,
            (a, b) => 0.5 * a.unwrap_or(0.0).max(b.unwrap_or(0.0)),
        }
    }

    /// The colour frame `pick`ed for depth frame `frame_number` at `t_s`: `Ok(None)` when there
    /// is none and colour is not required; an error saying so when it is.
    pub fn required(
        &self,
        pick: Option<usize>,
        frame_number: u64,
        t_s: f64,
        depth_fps: Option<f64>,
    ) -> Result<Option<usize>, String> {
        match pick {
            None if self.mode == ColorMode::Require => Err(format!(
                "no colour frame within {:.1} ms of depth frame {frame_number} ({t_s} s); colour \
                 is required (pass color=auto to accept depth alone)",
                self.max_gap_s(depth_fps) * 1000.0
            )),
            other => Ok(other),
        }
    }

    /// The colour image (`width` × `height` RGB bytes) aligned to `depth`; an error says what
    /// does not fit the recorded colour stream.
    pub fn align(
        &self,
        depth: &DepthImage,
        width: u32,
        height: u32,
        rgb: &[u8],
    ) -> Result<ColorImage, String> {
        let k = &self.intrinsics;
        if (width, height) != (k.width, k.height) {
            return Err(format!(
                "colour frame is {width}x{height} but its camera info says {}x{}",
                k.width, k.height
            ));
        }
        if rgb.len() != 3 * width as usize * height as usize {
            return Err(format!(
                "colour frame holds {} bytes; a {width}x{height} RGB image needs {}",
                rgb.len(),
                3 * width as usize * height as usize
            ));
        }
        let mut out = Vec::new();
        align_color_to_depth(
            &depth.data,
            depth.depth_unit_m as f32,
            &self.depth_intrinsics,
            rgb,
            k,
            &self.depth_to_color,
            &mut out,
        );
        ColorImage::new(depth.width, depth.height, out).map_err(|e| e.to_string())
    }
}

/// Depth → colour from the streams' recorded poses (reference → stream): the inverse of
/// colour → depth = T_depth ∘ T_colour⁻¹, in single precision, which is how librealsense's
/// extrinsics graph arrives at it (its translation can differ from T_colour ∘ T_depth⁻¹ in the
/// last bit, and a depth pixel's corner can fall on the other side of a colour pixel's edge).
pub fn depth_to_color(ref_to_depth: &Extrinsics, ref_to_color: &Extrinsics) -> Extrinsics {
    ref_to_depth.after(&ref_to_color.inverse()).inverse()
}

/// Single-precision intrinsics of a stream from its recorded values.
pub(crate) fn stream_intrinsics(
    k: &exograsp_core::Intrinsics,
    model: &str,
    coeffs: &[f64],
) -> Result<StreamIntrinsics, String> {
    Ok(StreamIntrinsics {
        width: k.width,
        height: k.height,
        fx: k.fx as f32,
        fy: k.fy as f32,
        ppx: k.cx as f32,
        ppy: k.cy as f32,
        model: Distortion::parse(model, coeffs)?,
    })
}

/// The index of the candidate (index, timestamp s) nearest to `t_s`, if within `max_gap_s`; the
/// earlier one on a tie.
pub fn nearest(
    candidates: impl IntoIterator<Item = (usize, f64)>,
    t_s: f64,
    max_gap_s: f64,
) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, t) in candidates {
        let gap = (t - t_s).abs();
        if gap <= max_gap_s && best.is_none_or(|(_, g)| gap < g) {
            best = Some((i, gap));
        }
    }
    best.map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_colour_frame_within_half_a_period() {
        let c = [(0, 0.003), (1, 0.103), (2, 0.203)];
        assert_eq!(nearest(c, 0.1, 0.05), Some(1));
        assert_eq!(nearest(c, 0.153, 0.05), Some(1));
        assert_eq!(nearest(c, 0.1531, 0.05), Some(2));
        assert_eq!(nearest(c, 0.4, 0.05), None);
        assert_eq!(nearest([], 0.0, 1.0), None);
    }

    #[test]
    fn the_gap_follows_the_slower_stream() {
        let k = StreamIntrinsics {
            width: 1,
            height: 1,
            fx: 1.0,
            fy: 1.0,
            ppx: 0.0,
            ppy: 0.0,
            model: Distortion::None,
        };
        let mut s = ColorStream {
            topic: String::new(),
            encoding: "rgb8".into(),
            fps: Some(15.0),
            intrinsics: k,
            depth_intrinsics: k,
            depth_to_color: Extrinsics::IDENTITY,
            mode: ColorMode::Auto,
        };
        assert!((s.max_gap_s(Some(30.0)) - 1.0 / 30.0).abs() < 1e-12);
        s.fps = None;
        assert!((s.max_gap_s(Some(30.0)) - 1.0 / 60.0).abs() < 1e-12);
        assert_eq!(s.max_gap_s(None), DEFAULT_MAX_GAP_S);
    }
}
