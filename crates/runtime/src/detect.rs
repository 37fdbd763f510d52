//! `exograsp detect` as a library: one frame file with its intrinsics, and the documented JSON
//! object of a frame's detection (the README's "Output of `exograsp detect`"); the detector
//! configuration is [`crate::config::DetectorSources::resolve`]. The CLI and the Python bindings
//! share these, so a frame gives the same JSON line whichever of them ran it.

use std::path::Path;

use exograsp_core::{ColorImage, DepthImage, Detection, Intrinsics};
use exograsp_io::intrinsics::{find_intrinsics_entry_for, IntrinsicsEntry, IntrinsicsFile};
use exograsp_io::read_depth_with_info;
use exograsp_io::source::ColorMode;
use serde_json::{json, Value};

/// The monotonic wall clock that times the detector's stages (`timing_ms`), from its creation.
pub use exograsp_io::clock::WallClock;

/// The detection of one frame as the documented JSON object; `frame` names it (a path or a
/// source's origin).
pub fn detection_json(frame: &str, d: &Detection) -> Value {
    let plane = d.plane.map(|p| {
        json!({
            "normal": p.plane.normal,
            "d_mm": p.plane.d_mm,
            "inliers": p.inliers,
            "iterations": p.iterations,
        })
    });
    let clusters: Vec<Value> = d
        .clusters
        .iter()
        .map(|c| {
            json!({
                "id": c.id,
                "points": c.points,
                "centroid_mm": c.centroid_mm,
                "axes": c.axes,
                "eigenvalues_mm2": c.eigenvalues_mm2,
                "extent_mm": c.extent_mm,
                "bbox_px": c.bbox_px,
            })
        })
        .collect();
    let edges: Vec<Value> = d
        .edges
        .iter()
        .map(|e| json!({"a": e.a, "b": e.b, "distance_mm": e.distance_mm}))
        .collect();
    json!({
        "frame": frame,
        "status": d.status,
        "reason": d.reason,
        "points": d.points,
        "plane": plane,
        "clusters": clusters,
        "edges": edges,
        "target": d.target.map(|t| json!({
            "id": t.id,
            "centroid_mm": t.centroid_mm,
            "distance_mm": t.distance_mm,
            "z_mm": t.z_mm,
            "axis_distance_mm": t.axis_distance_mm,
        })),
        "control_state": d.control_state,
        "point_weight": d.point_weight,
        "timing_ms": d.timing_ms,
    })
}

/// The JSON object of a frame that could not be processed.
pub fn error_json(frame: &str, message: &str) -> Value {
    json!({"frame": frame, "status": "error", "reason": message})
}

/// Intrinsics and depth unit for one frame file, from `--intrinsics` or beside the frame.
pub fn frame_intrinsics(
    given: Option<&IntrinsicsFile>,
    frame: &Path,
) -> Result<IntrinsicsEntry, String> {
    match given {
        Some(f) => f.entry_for(frame).cloned().map_err(|e| e.to_string()),
        None => find_intrinsics_entry_for(frame)
            .map(|(e, _)| e)
            .map_err(|e| format!("{e} (pass --intrinsics FILE)")),
    }
}

/// Loads one frame file: depth (with the unit chosen as documented: `depth_unit`, else the
/// intrinsics file's, else the file's own, else 0.001 m) and its intrinsics; raw values the
/// intrinsics list as invalid become 0.
pub fn load_frame(
    given: Option<&IntrinsicsFile>,
    path: &Path,
    depth_unit: Option<f64>,
) -> Result<(DepthImage, Intrinsics), String> {
    let entry = frame_intrinsics(given, path)?;
    let unit = depth_unit.or(entry.depth_unit_m);
    let (mut depth, _info) = read_depth_with_info(path, unit).map_err(|e| e.to_string())?;
    entry.mask_invalid(&mut depth);
    Ok((depth, entry.intrinsics))
}

/// [`load_frame`] with the frame's colour image (`exograsp_io::color::find_color_for`:
/// `NAME_depth.png` → `NAME_color.png|jpg`), registered to the depth image, as `color` asks:
/// none with `Off`; none when there is no colour file with `Auto`; an error naming the file when
/// it cannot be read or registered, or (with `Require`) when there is none.
pub fn load_frame_with_color(
    given: Option<&IntrinsicsFile>,
    path: &Path,
    depth_unit: Option<f64>,
    color: ColorMode,
) -> Result<(DepthImage, Intrinsics, Option<ColorImage>), String> {
    let (depth, intrinsics) = load_frame(given, path, depth_unit)?;
    let rgb = match (color, exograsp_io::find_color_for(path)) {
        (ColorMode::Off, _) | (ColorMode::Auto, None) => None,
        (_, Some(c)) => Some(
            exograsp_io::read_color_registered(&c, depth.width, depth.height)
                .map_err(|e| format!("colour image: {e}"))?,
        ),
        (ColorMode::Require, None) => {
            return Err(format!(
                "{}: no colour image beside it (colour is required); looked for {}",
                path.display(),
                exograsp_io::color::color_candidates(path)
                    .iter()
                    .filter_map(|c| c.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        }
    };
    Ok((depth, intrinsics, rgb))
}

/// The error and its causes joined by ": ", leaving out a cause whose text ends the one before
/// it (errors that print their source, such as "FILE: cannot read: OS ERROR", would otherwise say
/// the OS error twice).
pub fn render_error(e: &anyhow::Error) -> String {
    let mut out = String::new();
    let mut prev = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if prev.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
        prev = text;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_line_has_frame_status_and_reason() {
        assert_eq!(
            error_json("a.png", "bad").to_string(),
            r#"{"frame":"a.png","status":"error","reason":"bad"}"#
        );
    }

    #[test]
    fn causes_already_in_the_message_are_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = anyhow::Error::new(exograsp_io::IoError::Read {
            path: "x.png".into(),
            source: io,
        });
        assert_eq!(render_error(&e), "x.png: cannot read: No such file");
        // A context and a cause the message does not hold are kept.
        let e = anyhow::anyhow!("inner").context("reading --control c.toml");
        assert_eq!(render_error(&e), "reading --control c.toml: inner");
        // A cause that only appears somewhere inside the message is still said.
        let e = anyhow::anyhow!("timed out").context("no reply (timed out) from the board");
        assert_eq!(
            render_error(&e),
            "no reply (timed out) from the board: timed out"
        );
    }
}
