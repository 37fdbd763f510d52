//! Reading real captures from disk (the only I/O of [`crate::real`] besides the writer).
//!
//! A capture is a depth image (16-bit PNG or `.npy`, any unit: the intrinsics file's
//! `depth_scale` / `mm_per_unit` / `depth_unit_m`, else the PNG's own unit chunk, else 1 mm; 0 and
//! the file's `invalid` values = no depth), its intrinsics (`NAME.json` or `intrinsics.json`
//! beside it, any form `exograsp-io` reads), and, if there is one, its label image, found beside
//! it by replacing `depth` in the file name with `label`, `labels`, `instance`, `instances`,
//! `mask` or `seg`, or as `PREFIX-mask.png` / `PREFIX_mask.png` (ClearGrasp) where PREFIX is the
//! name up to its first `-` or `_`.
//!
//! A frame with an empty-scene frame beside it ([`background_of`]: ARC 2017's `…-input-N` and
//! `…-background-N`) gets a mask of what stands where the empty scene had nothing
//! ([`background_mask`], read as [`Convention::Foreground`]: every object is in it); the
//! empty-scene frames are not captures themselves.
//!
//! The convention, unless given: `sim` when `NAME_gt.json` is beside the frame; `mask` when the
//! image has one non-zero value; `mosd` when every label is 0, 1–9 or ≥ 20 and some is ≥ 20;
//! `instance` otherwise; `none` without a label image.

use std::path::{Path, PathBuf};

use exograsp_io::intrinsics::{find_intrinsics_entry_for, glob_match};
use exograsp_io::{list_depth_frames, read_depth, read_intrinsics, read_label_png};

use crate::error::SimError;
use crate::real::capture::CaptureInput;
use crate::real::segment::Convention;

/// How captures are read.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// The label convention of every frame (default: detected per frame).
    pub convention: Option<Convention>,
    /// Only depth files whose name matches this glob (`*`, `?`), e.g. `*-opaque-depth-img-mm.png`.
    pub frames: Option<String>,
    /// The label image of a single-frame input.
    pub labels: Option<PathBuf>,
    /// An intrinsics file for every frame.
    pub intrinsics: Option<PathBuf>,
    /// Metres per depth unit of every frame (overrides the files).
    pub depth_unit_m: Option<f64>,
    /// The set's name (default: the directory's name).
    pub set: Option<String>,
}

fn capture_error(path: &Path, message: impl Into<String>) -> SimError {
    SimError::Capture {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The frame's name: its file stem up to `depth` (`learn05_depth.png` → `learn05`,
/// `000000080-opaque-depth-img-mm.png` → `000000080-opaque`), else the whole stem.
pub fn frame_name(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = stem.strip_suffix(".depth").unwrap_or(&stem).to_string();
    match stem.to_ascii_lowercase().find("depth") {
        Some(0) | None => stem,
        Some(i) => stem[..i].trim_end_matches(['_', '-', '.']).to_string(),
    }
}

/// The label files that may belong to the depth file `path`, in the order tried.
pub fn label_candidates(path: &Path) -> Vec<PathBuf> {
    let dir = path.parent().unwrap_or_else(|| Path::new(""));
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut out = Vec::new();
    if let Some(i) = name.to_ascii_lowercase().find("depth") {
        for word in ["label", "labels", "instance", "instances", "mask", "seg"] {
            let candidate = format!("{}{word}{}", &name[..i], &name[i + 5..]);
            out.push(dir.join(candidate));
            // `learn05_depth.png` → `learn05_label.png`; the ClearGrasp opaque / transparent
            // frames share one mask named by their number.
        }
    }
    let base = frame_name(path);
    for sep in ["_", "-"] {
        for word in ["label", "mask"] {
            out.push(dir.join(format!("{base}{sep}{word}.png")));
        }
    }
    if let Some(prefix) = name.split(['-', '_']).next().filter(|p| !p.is_empty()) {
        out.push(dir.join(format!("{prefix}-mask.png")));
        out.push(dir.join(format!("{prefix}_mask.png")));
    }
    out.retain(|p| p != path);
    out.dedup();
    out
}

/// The convention of a label image by its values (see the module documentation); `gt` says
/// whether a simulator ground truth sits beside the frame.
pub fn detect_convention(labels: &[u16], gt: bool) -> Convention {
    if gt {
        return Convention::Sim;
    }
    let mut values: Vec<u16> = labels.to_vec();
    values.sort_unstable();
    values.dedup();
    let nonzero: Vec<u16> = values.iter().copied().filter(|&v| v != 0).collect();
    let mosd_like = values
        .iter()
        .all(|&v| v == 0 || (1..=9).contains(&v) || v >= 20);
    if nonzero.len() == 1 {
        Convention::Mask
    } else if mosd_like && nonzero.iter().any(|&v| v >= 20) {
        Convention::Mosd
    } else {
        Convention::Instance
    }
}

/// The depth files of `path` (a directory, or one file), filtered by `options.frames`.
fn depth_files(path: &Path, options: &LoadOptions) -> Result<Vec<PathBuf>, SimError> {
    let files = if path.is_dir() {
        list_depth_frames(path)?
    } else if path.is_file() {
        vec![path.to_path_buf()]
    } else {
        return Err(capture_error(path, "no such file or directory"));
    };
    let files: Vec<PathBuf> = match &options.frames {
        Some(glob) => files
            .into_iter()
            .filter(|f| {
                f.file_name()
                    .is_some_and(|n| glob_match(glob, &n.to_string_lossy()))
            })
            .collect(),
        None => files,
    };
    if files.is_empty() {
        return Err(capture_error(
            path,
            format!(
                "no depth images{}",
                options
                    .frames
                    .as_ref()
                    .map_or(String::new(), |g| format!(" matching `{g}`"))
            ),
        ));
    }
    if options.labels.is_some() && files.len() > 1 {
        return Err(capture_error(
            path,
            format!(
                "a label file was given for {} frames; it belongs to one frame (give the depth \
                 file itself, or let each frame's label file be found beside it)",
                files.len()
            ),
        ));
    }
    Ok(files)
}

/// Reads every capture of `path` (a directory of frames, or one depth file).
pub fn load_captures(path: &Path, options: &LoadOptions) -> Result<Vec<CaptureInput>, SimError> {
    let files = depth_files(path, options)?;
    let set = options.set.clone().unwrap_or_else(|| {
        let dir = if path.is_dir() {
            path
        } else {
            path.parent().unwrap_or(path)
        };
        dir.canonicalize()
            .ok()
            .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "capture".into())
    });
    let shared = options
        .intrinsics
        .as_ref()
        .map(read_intrinsics)
        .transpose()?;
    // A frame that is another's empty scene is its background, not a capture.
    let backgrounds: Vec<PathBuf> = files.iter().filter_map(|f| background_of(f)).collect();
    files
        .iter()
        .filter(|f| !backgrounds.contains(f))
        .map(|f| load_one(f, &set, shared.as_ref(), options))
        .collect()
}

/// The empty-scene frame of `file`, if one is beside it: its name with `input` or `image`
/// replaced by `background` (ARC 2017's `paralleljaw-input-0.depth.png` and
/// `paralleljaw-background-0.depth.png`).
pub fn background_of(file: &Path) -> Option<PathBuf> {
    let name = file.file_name()?.to_string_lossy().into_owned();
    ["input", "image"].iter().find_map(|word| {
        let candidate = file.with_file_name(name.replacen(word, "background", 1));
        (name.contains(word) && candidate != file && candidate.is_file()).then_some(candidate)
    })
}

/// The objects of a frame against its empty scene: 1 where the frame has depth nearer than the
/// background's by more than [`BACKGROUND_STEP_M`] plus 1 % of the depth (something stands
/// there that the empty scene did not have), 0 elsewhere — a mask of every object
/// ([`Convention::Foreground`]).
pub fn background_mask(
    depth: &exograsp_core::DepthImage,
    background: &exograsp_core::DepthImage,
) -> Vec<u16> {
    depth
        .data
        .iter()
        .zip(&background.data)
        .map(|(&d, &b)| {
            let (z, zb) = (
                f64::from(d) * depth.depth_unit_m,
                f64::from(b) * background.depth_unit_m,
            );
            u16::from(d != 0 && b != 0 && zb - z > BACKGROUND_STEP_M + 0.01 * z)
        })
        .collect()
}

/// A frame's pixel is an object's when nearer than its empty scene by this (plus 1 % of the
/// depth), m.
pub const BACKGROUND_STEP_M: f64 = 0.008;

fn load_one(
    file: &Path,
    set: &str,
    shared: Option<&exograsp_io::IntrinsicsFile>,
    options: &LoadOptions,
) -> Result<CaptureInput, SimError> {
    let entry = match shared {
        Some(s) => s.entry_for(file)?.clone(),
        None => find_intrinsics_entry_for(file)?.0,
    };
    let unit = options.depth_unit_m.or(entry.depth_unit_m);
    let mut depth = read_depth(file, unit)?;
    entry.mask_invalid(&mut depth);
    let name = frame_name(file);
    let gt_path = file.with_file_name(format!("{name}_gt.json"));
    if options.labels.is_none() && matches!(options.convention, None | Some(Convention::Foreground))
    {
        if let Some(bg) = background_of(file) {
            let mut background = read_depth(&bg, unit)?;
            entry.mask_invalid(&mut background);
            if (background.width, background.height) != (depth.width, depth.height) {
                return Err(capture_error(
                    &bg,
                    "a background of another size than its frame",
                ));
            }
            return Ok(CaptureInput {
                set: set.to_string(),
                name,
                labels: Some(background_mask(&depth, &background)),
                depth,
                intrinsics: entry.intrinsics,
                convention: Convention::Foreground,
                sim_names: Vec::new(),
            });
        }
    }
    let label_path = match &options.labels {
        Some(p) => Some(p.clone()),
        None if options.convention == Some(Convention::None) => None,
        None => label_candidates(file).into_iter().find(|p| p.is_file()),
    };
    let labels = match &label_path {
        Some(p) => {
            let img = read_label_png(p)?;
            if (img.width, img.height) != (depth.width, depth.height) {
                return Err(capture_error(
                    p,
                    format!(
                        "a {}x{} label image for a {}x{} depth image ({}); expected the same size",
                        img.width,
                        img.height,
                        depth.width,
                        depth.height,
                        file.display()
                    ),
                ));
            }
            Some(img.labels)
        }
        None => None,
    };
    let convention = match (options.convention, &labels) {
        (Some(c), _) => c,
        (None, Some(l)) => detect_convention(l, gt_path.is_file()),
        (None, None) => Convention::None,
    };
    if convention != Convention::None && labels.is_none() {
        return Err(capture_error(
            file,
            format!(
                "labels `{}` need a label image; none found beside the frame (looked for {})",
                convention.name(),
                label_candidates(file)
                    .iter()
                    .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    let sim_names = if convention == Convention::Sim {
        sim_object_names(&gt_path)?
    } else {
        Vec::new()
    };
    Ok(CaptureInput {
        set: set.to_string(),
        name,
        depth,
        intrinsics: entry.intrinsics,
        convention,
        labels,
        sim_names,
    })
}

/// `objects[k].name` of a simulator ground truth (empty when the file is absent).
fn sim_object_names(gt: &Path) -> Result<Vec<String>, SimError> {
    if !gt.is_file() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(gt).map_err(|e| capture_error(gt, e.to_string()))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| capture_error(gt, format!("not a ground-truth JSON: {e}")))?;
    Ok(v["objects"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|o| o["name"].as_str().unwrap_or("object").to_string())
                .collect()
        })
        .unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names_and_label_files() {
        assert_eq!(frame_name(Path::new("a/learn05_depth.png")), "learn05");
        assert_eq!(
            frame_name(Path::new("000000080-opaque-depth-img-mm.png")),
            "000000080-opaque"
        );
        assert_eq!(
            frame_name(Path::new("paralleljaw-input-0.depth.png")),
            "paralleljaw-input-0"
        );
        assert_eq!(frame_name(Path::new("image_0003_depth.png")), "image_0003");
        assert_eq!(frame_name(Path::new("depth.png")), "depth");
        let c = label_candidates(Path::new("d/learn05_depth.png"));
        assert_eq!(c[0], Path::new("d/learn05_label.png"));
        let c = label_candidates(Path::new("d/000000080-opaque-depth-img-mm.png"));
        assert!(c.contains(&PathBuf::from("d/000000080-mask.png")));
    }

    #[test]
    fn a_frame_with_its_empty_scene_gets_a_mask_and_the_empty_scene_is_no_capture() {
        let dir = tempfile::tempdir().unwrap();
        // Depth in 0.1 mm (ARC's unit): a floor at 0.8 m, a 6 cm high object in the frame.
        let (w, h) = (96u32, 72u32);
        // Something of the empty scene itself (a block standing in the bin) is in both.
        let mut floor = vec![8000u16; (w * h) as usize];
        for v in 40..60 {
            for u in 8..28 {
                floor[v * w as usize + u] = 7400;
            }
        }
        let mut frame = floor.clone();
        for v in 30..50 {
            for u in 40..60 {
                frame[v * w as usize + u] = 7400;
            }
        }
        let write = |name: &str, data: &[u16]| {
            let img = exograsp_core::DepthImage::new(w, h, 1e-4, data.to_vec()).unwrap();
            exograsp_io::write_depth_png(
                dir.path().join(name),
                &img,
                exograsp_io::Overwrite::Allow,
            )
            .unwrap();
        };
        write("bin-input-0.depth.png", &frame);
        write("bin-background-0.depth.png", &floor);
        std::fs::write(
            dir.path().join("intrinsics.json"),
            r#"{"width":96,"height":72,"fx":90,"fy":90,"cx":47.5,"cy":35.5,"mm_per_unit":0.1}"#,
        )
        .unwrap();
        let caps = load_captures(dir.path(), &LoadOptions::default()).unwrap();
        assert_eq!(caps.len(), 1, "the empty scene is not a capture");
        let c = &caps[0];
        assert_eq!(
            (c.name.as_str(), c.convention),
            ("bin-input-0", Convention::Foreground)
        );
        assert_eq!(c.depth.depth_unit_m, 1e-4);
        let mask = c.labels.as_ref().unwrap();
        assert_eq!(mask.iter().filter(|&&m| m == 1).count(), 400);
        // The mask names every object: the floor is table, the empty scene's block is not looked
        // for as an object (`mask` would take it by geometry).
        let cap = crate::real::capture::Capture::build(c, 1).unwrap();
        assert_eq!(cap.objects.len(), 1, "{:?}", cap.objects.len());
        assert_eq!(cap.objects[0].name, "bin-input-0-m1");
    }

    #[test]
    fn conventions_by_their_values() {
        assert_eq!(
            detect_convention(&[0, 1, 20, 21, 30], false),
            Convention::Mosd
        );
        assert_eq!(detect_convention(&[0, 255, 255], false), Convention::Mask);
        assert_eq!(
            detect_convention(&[0, 3, 4, 5], false),
            Convention::Instance
        );
        assert_eq!(
            detect_convention(&[0, 1, 2, 10, 11], false),
            Convention::Instance
        );
        assert_eq!(detect_convention(&[0, 1, 2, 10], true), Convention::Sim);
    }
}
