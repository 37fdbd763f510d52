//! Files of a labelled set — the only module of the crate that does I/O.
//!
//! A set is a directory of depth frames (`exograsp_io::list_depth_frames`: `NAME_depth.png` …)
//! with, beside each, its label image `NAME_label.png` (8- or 16-bit; `NAME.png` →
//! `NAME_label.png` for a frame without the `_depth` suffix) and, for the `sim` convention, an
//! optional `NAME_gt.json` (written by `exograsp sim`), and its colour image `NAME_color.png|jpg`
//! when the set has one (read, registered and checked: a bad one is an error naming it). Intrinsics come from `--intrinsics` or
//! the file beside the frame (`exograsp_io::find_intrinsics_entry_for`), as for `exograsp detect`.
//!
//! Choosing the convention ([`LabelsOption::Auto`]): `sim` when every frame has a
//! `NAME_gt.json`; when none has, the convention that defines every label value of the set
//! (sim: 0, 1, 2, ≥ 10; mOSD: 0, 1–9, ≥ 20); an error when only some frames have a JSON or when
//! both (or neither) conventions fit — then pass `--labels`.
//!
//! The ground-truth JSON is read defensively (only the fields below, each checked):
//! `objects[].label` (or `.index`, label = 10 + index), `objects[].name`, `objects[].category`
//! (`seen`/`unseen`), `objects[].visible_px` and `objects[].visible_centroid_mm` (optional: the
//! true-target candidates, [`crate::truth_target`]; from the labels when absent), `target.label`
//! (or `.index`; null = no target; checked, but the evaluation recomputes the target for the
//! detector configuration it scores), and for approach sequences `sequence.frame_index`,
//! `sequence.approached_index`, `sequence.camera_to_object_mm`; and, when present (layouts other
//! than `random` of `exograsp sim scenes`), `contacts[].kind` (`contact` or `stack`) with
//! `contacts[].objects` (two object indices k) and `wall_contacts[].object`, the pairs and wall
//! objects [`crate::touching`] scores.

use std::path::{Path, PathBuf};

use exograsp_core::config::TargetRule;
use exograsp_core::{ColorImage, DepthImage, Intrinsics};
use exograsp_io::{IntrinsicsFile, LabelImage};
use serde_json::Value;

use crate::aggregate::{Group, ObjectMeta};
use crate::convention::{LabelConvention, TruthImage};
use crate::error::EvalError;
use crate::touching::TruthPair;
use crate::truth_target::{label_candidates, pick_target, rule_distance_mm, Candidate};

/// `--labels`: the convention, or automatic choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelsOption {
    /// See the module documentation.
    Auto,
    /// A fixed convention.
    Fixed(LabelConvention),
}

impl std::str::FromStr for LabelsOption {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(Self::Auto),
            "sim" => Ok(Self::Fixed(LabelConvention::Sim)),
            "mosd" => Ok(Self::Fixed(LabelConvention::Mosd)),
            _ => Err(format!(
                "unknown label convention `{s}`: expected sim, mosd or auto"
            )),
        }
    }
}

/// How to load frames.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// Label convention.
    pub labels: LabelsOption,
    /// Intrinsics for every frame (else the file beside each frame).
    pub intrinsics: Option<IntrinsicsFile>,
    /// Metres per depth unit, overriding the intrinsics file and the PNG.
    pub depth_unit_m: Option<f64>,
}

/// Approach-sequence ground truth of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceTruth {
    /// Frame index in the sequence.
    pub frame_index: usize,
    /// Index (in the frame's truth) of the approached object.
    pub approached: usize,
    /// True camera → object distance, mm.
    pub camera_to_object_mm: Option<f64>,
}

/// A loaded, labelled frame.
#[derive(Debug, Clone)]
pub struct LabelledFrame {
    /// Frame name (file name of the depth image).
    pub name: String,
    /// Depth image (invalid values masked).
    pub depth: DepthImage,
    /// Colour registered to the depth image, when the set has it beside the frame
    /// (`NAME_color.png|jpg`, `exograsp_io::color`).
    pub color: Option<ColorImage>,
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Per-pixel truth.
    pub truth: TruthImage,
    /// Object names and groups, by truth index.
    pub objects: Vec<ObjectMeta>,
    /// True-target candidates by truth index ([`crate::truth_target`]).
    pub candidates: Vec<Candidate>,
    /// Sequence data (approach sets).
    pub sequence: Option<SequenceTruth>,
    /// Objects in contact or stacked, by truth index (empty when the ground truth has none).
    pub pairs: Vec<TruthPair>,
    /// Objects against the wall, by truth index.
    pub wall_objects: Vec<usize>,
}

impl LabelledFrame {
    /// The frame's true target by `rule` among objects with at least `min_px` pixels
    /// ([`pick_target`]).
    pub fn true_target(&self, rule: TargetRule, min_px: usize) -> Option<usize> {
        pick_target(&self.candidates, rule, min_px)
    }

    /// Per object, the distance `rule` minimises ([`rule_distance_mm`]) of its true centroid.
    pub fn rule_distances_mm(&self, rule: TargetRule) -> Vec<Option<f64>> {
        self.candidates
            .iter()
            .map(|c| c.centroid_mm.map(|m| rule_distance_mm(m, rule)))
            .collect()
    }
}

/// The label image path of a depth frame: `NAME_depth.EXT` → `NAME_label.png`, else
/// `NAME.EXT` → `NAME_label.png`.
pub fn label_path_for(depth: &Path) -> PathBuf {
    depth.with_file_name(format!("{}_label.png", base_name(depth)))
}

/// The ground-truth JSON path of a depth frame: `NAME_gt.json`.
pub fn gt_path_for(depth: &Path) -> PathBuf {
    depth.with_file_name(format!("{}_gt.json", base_name(depth)))
}

fn base_name(depth: &Path) -> String {
    let stem = depth
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match stem.strip_suffix("_depth") {
        Some(b) if !b.is_empty() => b.to_string(),
        _ => stem,
    }
}

/// One object of a ground-truth JSON.
#[derive(Debug, Clone, PartialEq)]
pub struct GtObject {
    /// Object id (sim: k, label 10 + k).
    pub id: u32,
    /// Name.
    pub name: String,
    /// Group.
    pub group: Option<Group>,
    /// Noise-free visible pixels (`visible_px`), if given.
    pub visible_px: Option<usize>,
    /// Centroid of the visible points, camera frame, mm (`visible_centroid_mm`; null when not
    /// visible), if given.
    pub visible_centroid_mm: Option<Option<[f64; 3]>>,
}

/// What the evaluation reads from `NAME_gt.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct GtFile {
    /// Image size, if given.
    pub size: Option<(u32, u32)>,
    /// All objects.
    pub objects: Vec<GtObject>,
    /// Object id of the target (eq. 14) the generator wrote (for its `min_visible_px`).
    pub target: Option<u32>,
    /// Object id of the target by the optical-axis rule (`target_optical_axis`); `None` when
    /// the file has no such field.
    pub target_optical_axis: Option<Option<u32>>,
    /// Frame index and approached object id, and the true distance, for sequences.
    pub sequence: Option<(usize, u32, Option<f64>)>,
    /// Pairs of objects in contact (`contacts`): kind and the two object ids.
    pub contacts: Vec<(exograsp_sim::ContactKind, [u32; 2])>,
    /// Objects against the wall (`wall_contacts[].object`), ids.
    pub wall_objects: Vec<u32>,
}

fn gt_err(path: &Path, message: impl Into<String>) -> EvalError {
    EvalError::GroundTruth {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn object_id(path: &Path, v: &Value, field: &str) -> Result<u32, EvalError> {
    if let Some(l) = v.get("label").and_then(Value::as_u64) {
        return l
            .checked_sub(10)
            .and_then(|x| u32::try_from(x).ok())
            .ok_or_else(|| gt_err(path, format!("{field}.label: expected 10 + k, got {l}")));
    }
    if let Some(i) = v.get("index").and_then(Value::as_u64) {
        return u32::try_from(i)
            .map_err(|_| gt_err(path, format!("{field}.index: too large: {i}")));
    }
    Err(gt_err(
        path,
        format!("{field}: expected a `label` (10 + k) or `index` field"),
    ))
}

/// Parses the fields of a ground-truth JSON the evaluation needs (see the module
/// documentation); `path` names the file in errors.
pub fn parse_gt(path: &Path, text: &str) -> Result<GtFile, EvalError> {
    let v: Value =
        serde_json::from_str(text).map_err(|e| gt_err(path, format!("not valid JSON: {e}")))?;
    let size = match (
        v.get("width").and_then(Value::as_u64),
        v.get("height").and_then(Value::as_u64),
    ) {
        (Some(w), Some(h)) => Some((
            u32::try_from(w).map_err(|_| gt_err(path, "width: too large"))?,
            u32::try_from(h).map_err(|_| gt_err(path, "height: too large"))?,
        )),
        _ => None,
    };
    let list = v
        .get("objects")
        .and_then(Value::as_array)
        .ok_or_else(|| gt_err(path, "objects: expected an array of objects"))?;
    let mut objects = Vec::with_capacity(list.len());
    for (i, o) in list.iter().enumerate() {
        let field = format!("objects[{i}]");
        let id = object_id(path, o, &field)?;
        let name = o
            .get("name")
            .and_then(Value::as_str)
            .ok_or_else(|| gt_err(path, format!("{field}.name: expected a string")))?
            .to_string();
        let group = match o.get("category") {
            None | Some(Value::Null) => None,
            Some(Value::String(s)) if s == "seen" => Some(Group::Seen),
            Some(Value::String(s)) if s == "unseen" => Some(Group::Unseen),
            Some(other) => {
                return Err(gt_err(
                    path,
                    format!("{field}.category: expected \"seen\" or \"unseen\", got {other}"),
                ))
            }
        };
        if objects.iter().any(|x: &GtObject| x.id == id) {
            return Err(gt_err(
                path,
                format!("{field}: object id {id} listed twice"),
            ));
        }
        let visible_px = match o.get("visible_px") {
            None | Some(Value::Null) => None,
            Some(v) => Some(
                v.as_u64()
                    .and_then(|x| usize::try_from(x).ok())
                    .ok_or_else(|| {
                        gt_err(path, format!("{field}.visible_px: expected a pixel count"))
                    })?,
            ),
        };
        let visible_centroid_mm = match o.get("visible_centroid_mm") {
            None => None,
            Some(Value::Null) => Some(None),
            Some(v) => {
                let xyz: Option<Vec<f64>> = v
                    .as_array()
                    .filter(|a| a.len() == 3)
                    .map(|a| a.iter().filter_map(Value::as_f64).collect());
                match xyz.as_deref() {
                    Some(&[x, y, z]) if x.is_finite() && y.is_finite() && z.is_finite() => {
                        Some(Some([x, y, z]))
                    }
                    _ => {
                        return Err(gt_err(
                            path,
                            format!(
                                "{field}.visible_centroid_mm: expected [x, y, z] in mm or null"
                            ),
                        ))
                    }
                }
            }
        };
        objects.push(GtObject {
            id,
            name,
            group,
            visible_px,
            visible_centroid_mm,
        });
    }
    let known = |id: u32, field: &str| -> Result<u32, EvalError> {
        if objects.iter().any(|o| o.id == id) {
            Ok(id)
        } else {
            Err(gt_err(
                path,
                format!(
                    "{field}: object {id} (label {}) is not in `objects`",
                    id + 10
                ),
            ))
        }
    };
    let target = match v.get("target") {
        None | Some(Value::Null) => None,
        Some(t) => Some(known(object_id(path, t, "target")?, "target")?),
    };
    let target_optical_axis = match v.get("target_optical_axis") {
        None => None,
        Some(Value::Null) => Some(None),
        Some(t) => Some(Some(known(
            object_id(path, t, "target_optical_axis")?,
            "target_optical_axis",
        )?)),
    };
    let sequence = match v.get("sequence") {
        None | Some(Value::Null) => None,
        Some(s) => {
            let frame_index = s
                .get("frame_index")
                .and_then(Value::as_u64)
                .ok_or_else(|| gt_err(path, "sequence.frame_index: expected an integer"))?;
            let approached = s
                .get("approached_index")
                .and_then(Value::as_u64)
                .and_then(|x| u32::try_from(x).ok())
                .ok_or_else(|| gt_err(path, "sequence.approached_index: expected an integer"))?;
            let approached = known(approached, "sequence.approached_index")?;
            let dist = s.get("camera_to_object_mm").and_then(Value::as_f64);
            Some((frame_index as usize, approached, dist))
        }
    };
    let mut contacts = Vec::new();
    match v.get("contacts") {
        None | Some(Value::Null) => {}
        Some(Value::Array(list)) => {
            for (i, c) in list.iter().enumerate() {
                let field = format!("contacts[{i}]");
                let kind = match c.get("kind").and_then(Value::as_str) {
                    Some("contact") => exograsp_sim::ContactKind::Contact,
                    Some("stack") => exograsp_sim::ContactKind::Stack,
                    _ => {
                        return Err(gt_err(
                            path,
                            format!("{field}.kind: expected \"contact\" or \"stack\""),
                        ))
                    }
                };
                let ids: Option<Vec<u32>> = c.get("objects").and_then(Value::as_array).map(|a| {
                    a.iter()
                        .filter_map(|x| x.as_u64().and_then(|x| u32::try_from(x).ok()))
                        .collect()
                });
                let pair = match ids.as_deref() {
                    Some(&[a, b]) if a != b => [
                        known(a, &format!("{field}.objects"))?,
                        known(b, &format!("{field}.objects"))?,
                    ],
                    _ => {
                        return Err(gt_err(
                            path,
                            format!("{field}.objects: expected two different object indices"),
                        ))
                    }
                };
                contacts.push((kind, pair));
            }
        }
        Some(_) => return Err(gt_err(path, "contacts: expected an array")),
    }
    let mut wall_objects = Vec::new();
    match v.get("wall_contacts") {
        None | Some(Value::Null) => {}
        Some(Value::Array(list)) => {
            for (i, w) in list.iter().enumerate() {
                let field = format!("wall_contacts[{i}].object");
                let id = w
                    .get("object")
                    .and_then(Value::as_u64)
                    .and_then(|x| u32::try_from(x).ok())
                    .ok_or_else(|| gt_err(path, format!("{field}: expected an object index")))?;
                wall_objects.push(known(id, &field)?);
            }
        }
        Some(_) => return Err(gt_err(path, "wall_contacts: expected an array")),
    }
    Ok(GtFile {
        size,
        objects,
        target,
        target_optical_axis,
        sequence,
        contacts,
        wall_objects,
    })
}

fn read_gt(path: &Path) -> Result<GtFile, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|source| {
        EvalError::Io(exograsp_io::IoError::Read {
            path: path.to_path_buf(),
            source,
        })
    })?;
    parse_gt(path, &text)
}

fn read_labels(depth_path: &Path) -> Result<(PathBuf, LabelImage), EvalError> {
    let p = label_path_for(depth_path);
    if !p.is_file() {
        return Err(EvalError::MissingLabels {
            depth: depth_path.to_path_buf(),
            expected: p,
        });
    }
    let img = exograsp_io::read_label_png(&p)?;
    Ok((p, img))
}

fn read_depth(path: &Path, opts: &LoadOptions) -> Result<(DepthImage, Intrinsics), EvalError> {
    let entry = match &opts.intrinsics {
        Some(f) => f.entry_for(path)?.clone(),
        None => exograsp_io::intrinsics::find_intrinsics_entry_for(path)?.0,
    };
    let unit = opts.depth_unit_m.or(entry.depth_unit_m);
    let (mut depth, _) = exograsp_io::read_depth_with_info(path, unit)?;
    entry.mask_invalid(&mut depth);
    Ok((depth, entry.intrinsics))
}

/// Chooses the convention of a set of frames (see the module documentation).
pub fn resolve_convention(
    set: &Path,
    depth_paths: &[PathBuf],
    option: LabelsOption,
) -> Result<LabelConvention, EvalError> {
    if let LabelsOption::Fixed(c) = option {
        return Ok(c);
    }
    let with_gt: Vec<bool> = depth_paths
        .iter()
        .map(|p| gt_path_for(p).is_file())
        .collect();
    if with_gt.iter().all(|&g| g) && !with_gt.is_empty() {
        return Ok(LabelConvention::Sim);
    }
    if let Some(i) = with_gt
        .iter()
        .position(|&g| !g)
        .filter(|_| with_gt.iter().any(|&g| g))
    {
        return Err(EvalError::Set {
            path: set.to_path_buf(),
            message: format!(
                "some frames have a ground-truth JSON and some do not (missing {}); \
                 pass --labels sim or --labels mosd",
                gt_path_for(&depth_paths[i]).display()
            ),
        });
    }
    let mut values = std::collections::BTreeSet::new();
    for p in depth_paths {
        let (_, img) = read_labels(p)?;
        values.extend(img.labels.iter().copied());
    }
    let values: Vec<u16> = values.into_iter().collect();
    match LabelConvention::infer_from_values(&values) {
        Ok(Some(c)) => Ok(c),
        Ok(None) => Err(EvalError::Set {
            path: set.to_path_buf(),
            message: format!(
                "no ground-truth JSON files and the label values {values:?} fit both the sim \
                 (0, 1 table, 2 background, 10+k objects) and the mosd (0, 1-9 table, 20.. \
                 objects) convention; pass --labels sim or --labels mosd"
            ),
        }),
        Err((s, m)) => Err(EvalError::Set {
            path: set.to_path_buf(),
            message: format!(
                "the label values fit neither convention: {s} is not a sim label (0, 1, 2, \
                 10+k) and {m} is not a mosd label (0, 1-9, 20..)"
            ),
        }),
    }
}

/// Loads one labelled frame.
pub fn load_frame(
    depth_path: &Path,
    convention: LabelConvention,
    opts: &LoadOptions,
) -> Result<LabelledFrame, EvalError> {
    let (label_path, labels) = read_labels(depth_path)?;
    let (depth, intrinsics) = read_depth(depth_path, opts)?;
    let color = match exograsp_io::find_color_for(depth_path) {
        Some(c) => Some(exograsp_io::read_color_registered(
            &c,
            depth.width,
            depth.height,
        )?),
        None => None,
    };
    if (labels.width, labels.height) != (depth.width, depth.height) {
        return Err(EvalError::SizeMismatch {
            labels: label_path,
            depth: depth_path.to_path_buf(),
            label_w: labels.width,
            label_h: labels.height,
            depth_w: depth.width,
            depth_h: depth.height,
        });
    }
    let gt_path = gt_path_for(depth_path);
    let gt = if convention == LabelConvention::Sim && gt_path.is_file() {
        Some(read_gt(&gt_path)?)
    } else {
        None
    };
    if let Some((w, h)) = gt.as_ref().and_then(|g| g.size) {
        if (w, h) != (depth.width, depth.height) {
            return Err(gt_err(
                &gt_path,
                format!(
                    "width/height: {w}x{h}, but the depth frame is {}x{}",
                    depth.width, depth.height
                ),
            ));
        }
    }
    let extra: Vec<u32> = gt
        .as_ref()
        .map(|g| g.objects.iter().map(|o| o.id).collect())
        .unwrap_or_default();
    let truth = TruthImage::from_labels(
        depth.width,
        depth.height,
        &labels.labels,
        &depth.data,
        convention,
        &extra,
        &label_path.display().to_string(),
    )?;
    let name = depth_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let from_labels = label_candidates(&truth, &depth, &intrinsics);
    let (pairs, wall_objects) = match &gt {
        Some(g) => {
            let idx = |id: u32| {
                truth.object_index(id).ok_or_else(|| {
                    gt_err(
                        &gt_path,
                        format!("object {id} of `contacts` has no truth index"),
                    )
                })
            };
            let pairs = g
                .contacts
                .iter()
                .map(|&(kind, [a, b])| {
                    Ok(TruthPair {
                        kind,
                        objects: [idx(a)?, idx(b)?],
                    })
                })
                .collect::<Result<Vec<_>, EvalError>>()?;
            let wall = g
                .wall_objects
                .iter()
                .map(|&id| idx(id))
                .collect::<Result<Vec<_>, EvalError>>()?;
            (pairs, wall)
        }
        None => (Vec::new(), Vec::new()),
    };
    let (objects, candidates, sequence) = match &gt {
        Some(g) => {
            let mut objects = Vec::with_capacity(truth.objects());
            let mut candidates = Vec::with_capacity(truth.objects());
            for (j, &id) in truth.object_ids.iter().enumerate() {
                let o = g.objects.iter().find(|o| o.id == id).ok_or_else(|| {
                    gt_err(
                        &gt_path,
                        format!(
                            "label {} of {} has no entry in `objects`",
                            convention.object_label(id),
                            label_path.display()
                        ),
                    )
                })?;
                objects.push(ObjectMeta {
                    name: o.name.clone(),
                    group: o.group,
                });
                candidates.push(match (o.visible_px, o.visible_centroid_mm) {
                    (Some(px), Some(centroid_mm)) => Candidate { px, centroid_mm },
                    _ => from_labels[j],
                });
            }
            let idx = |id: u32| truth.object_index(id);
            let seq = g.sequence.and_then(|(frame_index, a, dist)| {
                idx(a).map(|approached| SequenceTruth {
                    frame_index,
                    approached,
                    camera_to_object_mm: dist,
                })
            });
            (objects, candidates, seq)
        }
        None => {
            let objects = truth
                .object_ids
                .iter()
                .map(|&id| ObjectMeta {
                    name: format!("object {id}"),
                    group: None,
                })
                .collect();
            (objects, from_labels, None)
        }
    };
    Ok(LabelledFrame {
        name,
        depth,
        color,
        intrinsics,
        truth,
        objects,
        candidates,
        sequence,
        pairs,
        wall_objects,
    })
}

/// The depth frames of a set directory (natural order).
pub fn list_frames(dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    Ok(exograsp_io::list_depth_frames(dir)?)
}

/// Loads every frame of a set directory; returns the convention used.
pub fn load_set(
    dir: &Path,
    opts: &LoadOptions,
) -> Result<(LabelConvention, Vec<LabelledFrame>), EvalError> {
    let paths = match list_frames(dir) {
        Ok(p) => p,
        // An approach set holds its frames one folder down: say so.
        Err(e) => match list_sequences(dir) {
            Ok(seqs) if seqs.first().is_some_and(|s| s != dir) => {
                return Err(EvalError::Set {
                    path: dir.to_path_buf(),
                    message: format!(
                        "no depth images here, but {} sub-folders of frames (an approach set of \
                         `exograsp sim approach`, scored by `eval rsr`, or several sets: give \
                         them to `eval accuracy` one by one)",
                        seqs.len()
                    ),
                })
            }
            _ => return Err(e),
        },
    };
    let convention = resolve_convention(dir, &paths, opts.labels)?;
    let frames = paths
        .iter()
        .map(|p| load_frame(p, convention, opts))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((convention, frames))
}

/// The sequence directories of an approach set: sub-directories holding depth frames, in natural
/// order; `dir` itself when it holds depth frames directly.
pub fn list_sequences(dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    if exograsp_io::list_depth_frames(dir).is_ok() {
        return Ok(vec![dir.to_path_buf()]);
    }
    let read_err = |source| {
        EvalError::Io(exograsp_io::IoError::Read {
            path: dir.to_path_buf(),
            source,
        })
    };
    let mut subs: Vec<(String, PathBuf)> = Vec::new();
    for e in std::fs::read_dir(dir).map_err(read_err)? {
        let p = e.map_err(read_err)?.path();
        if p.is_dir() && exograsp_io::list_depth_frames(&p).is_ok() {
            let n = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            subs.push((n, p));
        }
    }
    if subs.is_empty() {
        return Err(EvalError::Set {
            path: dir.to_path_buf(),
            message: "no approach sequences: expected sub-directories of depth frames \
                      (exograsp sim approach --out DIR) or depth frames here"
                .into(),
        });
    }
    subs.sort_by(|a, b| exograsp_io::frames::natural_cmp(&a.0, &b.0));
    Ok(subs.into_iter().map(|(_, p)| p).collect())
}

/// A sequence's keyframes, loaded.
#[derive(Debug, Clone)]
pub struct SequenceFrames {
    /// Sequence name (directory name).
    pub name: String,
    /// Name of the approached object.
    pub object: String,
    /// Its group.
    pub group: Option<Group>,
    /// The keyframes, in order.
    pub frames: Vec<LabelledFrame>,
}

/// Loads the keyframes `indices` of one approach sequence. The frame index is
/// `sequence.frame_index` of each ground-truth JSON (frames without one count by position in
/// natural order); every keyframe must exist and name the same approached object.
pub fn load_sequence(
    dir: &Path,
    indices: &[usize],
    opts: &LoadOptions,
) -> Result<SequenceFrames, EvalError> {
    let paths = list_frames(dir)?;
    let convention = resolve_convention(dir, &paths, opts.labels)?;
    let no_sequence = |p: &Path| EvalError::Set {
        path: p.to_path_buf(),
        message: "no approach-sequence ground truth (`sequence` in NAME_gt.json); eval rsr needs \
                  sets written by `exograsp sim approach` (single scenes: `eval accuracy`)"
            .into(),
    };
    // Single scenes (a `sim scenes` set) are told apart before the keyframes are looked for.
    if let Some(first) = paths.first() {
        let g = gt_path_for(first);
        if g.is_file() && read_gt(&g)?.sequence.is_none() {
            return Err(no_sequence(first));
        }
    }
    let mut chosen: Vec<Option<&PathBuf>> = vec![None; indices.len()];
    for (pos, p) in paths.iter().enumerate() {
        let g = gt_path_for(p);
        let index = if g.is_file() {
            read_gt(&g)?.sequence.map_or(pos, |s| s.0)
        } else {
            pos
        };
        if let Some(k) = indices.iter().position(|&i| i == index) {
            chosen[k] = Some(p);
        }
    }
    let mut frames = Vec::with_capacity(indices.len());
    for (k, c) in chosen.iter().enumerate() {
        let p = c.ok_or_else(|| EvalError::Set {
            path: dir.to_path_buf(),
            message: format!(
                "keyframe {} is missing ({} frames here); use --keyframe-step / --keyframe-span \
                 that fit the sequence",
                indices[k],
                paths.len()
            ),
        })?;
        frames.push(load_frame(p, convention, opts)?);
    }
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    let mut approached: Option<(String, Option<Group>)> = None;
    for f in &frames {
        let s = f
            .sequence
            .as_ref()
            .ok_or_else(|| no_sequence(&dir.join(&f.name)))?;
        let m = &f.objects[s.approached];
        match &approached {
            None => approached = Some((m.name.clone(), m.group)),
            Some((n, _)) if *n != m.name => {
                return Err(EvalError::Set {
                    path: dir.join(&f.name),
                    message: format!(
                        "approached object `{}` differs from `{n}` of earlier frames",
                        m.name
                    ),
                })
            }
            Some(_) => {}
        }
    }
    let (object, group) = approached.unwrap_or_else(|| ("?".into(), None));
    Ok(SequenceFrames {
        name,
        object,
        group,
        frames,
    })
}

/// The timing file a predicted-label folder may hold: CSV with a header naming at least the
/// columns `frame` (the depth frame's file name) and `total_ms` (the method's wall time).
pub const PREDICTED_TIMING_FILE: &str = "timing.csv";

/// Reads the predictions of a folder for `frames` (`--predicted-labels DIR`): for each frame
/// `NAME_depth.EXT` (or `NAME.EXT`) the label image `DIR/NAME_label.png` (8- or 16-bit; values as
/// in [`crate::predicted`]) and, when `DIR/timing.csv` exists ([`PREDICTED_TIMING_FILE`]), the
/// frame's `total_ms`. A missing label image is an error naming it.
pub fn load_predictions(
    dir: &Path,
    frames: &[LabelledFrame],
) -> Result<Vec<crate::predicted::PredictedFrame>, EvalError> {
    if !dir.is_dir() {
        return Err(EvalError::Set {
            path: dir.to_path_buf(),
            message: "not a directory of predicted label images".into(),
        });
    }
    let timing_path = dir.join(PREDICTED_TIMING_FILE);
    let times = if timing_path.is_file() {
        let text = std::fs::read_to_string(&timing_path).map_err(|source| {
            EvalError::Io(exograsp_io::IoError::Read {
                path: timing_path.clone(),
                source,
            })
        })?;
        parse_timing_csv(&timing_path, &text)?
    } else {
        std::collections::BTreeMap::new()
    };
    frames
        .iter()
        .map(|f| {
            let path = label_path_for(&dir.join(&f.name));
            if !path.is_file() {
                return Err(EvalError::Set {
                    path: dir.to_path_buf(),
                    message: format!(
                        "no predicted label image for frame {}: expected {}",
                        f.name,
                        path.display()
                    ),
                });
            }
            let img = exograsp_io::read_label_png(&path)?;
            Ok(crate::predicted::PredictedFrame {
                file: path.display().to_string(),
                width: img.width,
                height: img.height,
                labels: img.labels,
                total_ms: times.get(&f.name).copied(),
            })
        })
        .collect()
}

/// Parses a [`PREDICTED_TIMING_FILE`]: frame name → `total_ms`.
pub fn parse_timing_csv(
    path: &Path,
    text: &str,
) -> Result<std::collections::BTreeMap<String, f64>, EvalError> {
    let err = |line: usize, message: String| EvalError::Set {
        path: path.to_path_buf(),
        message: format!("line {line}: {message}"),
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(err(
            1,
            "empty; expected a header with `frame` and `total_ms`".into(),
        ));
    };
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| {
        columns.iter().position(|c| *c == name).ok_or_else(|| {
            err(
                1,
                format!(
                    "no `{name}` column in the header (columns: {})",
                    columns.join(", ")
                ),
            )
        })
    };
    let (frame_col, ms_col) = (col("frame")?, col("total_ms")?);
    let mut out = std::collections::BTreeMap::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |c: usize| {
            fields.get(c).copied().ok_or_else(|| {
                err(
                    i + 1,
                    format!("{} fields, expected {}", fields.len(), columns.len()),
                )
            })
        };
        let frame = get(frame_col)?;
        let ms_text = get(ms_col)?;
        let ms: f64 = ms_text
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| {
                err(
                    i + 1,
                    format!("total_ms `{ms_text}`: expected a time in ms (>= 0)"),
                )
            })?;
        if out.insert(frame.to_string(), ms).is_some() {
            return Err(err(i + 1, format!("frame {frame} listed twice")));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names() {
        let d = Path::new("/x/scene_0001_depth.png");
        assert_eq!(label_path_for(d), Path::new("/x/scene_0001_label.png"));
        assert_eq!(gt_path_for(d), Path::new("/x/scene_0001_gt.json"));
        assert_eq!(
            label_path_for(Path::new("a/f.png")),
            Path::new("a/f_label.png")
        );
    }

    #[test]
    fn parses_gt_and_names_bad_fields() {
        let p = Path::new("f_gt.json");
        let ok = r#"{"width":4,"height":2,"objects":[
            {"index":0,"label":10,"name":"banana","category":"seen","extra":1},
            {"index":1,"label":11,"name":"cup","category":"unseen"}],
            "target":{"index":1,"label":11,"name":"cup"},
            "sequence":{"frame_index":20,"approached_index":0,"camera_to_object_mm":512.5}}"#;
        let g = parse_gt(p, ok).unwrap();
        assert_eq!(g.size, Some((4, 2)));
        assert_eq!(g.objects[1].group, Some(Group::Unseen));
        assert_eq!(g.target, Some(1));
        assert_eq!(g.sequence, Some((20, 0, Some(512.5))));
        let bad = ok.replace("\"unseen\"", "\"new\"");
        let e = parse_gt(p, &bad).unwrap_err().to_string();
        assert!(
            e.contains("objects[1].category: expected \"seen\" or \"unseen\""),
            "{e}"
        );
        let bad = ok.replace(
            "\"label\":11,\"name\":\"cup\"}",
            "\"label\":17,\"name\":\"cup\"}",
        );
        let e = parse_gt(p, &bad).unwrap_err().to_string();
        assert!(
            e.contains("target: object 7 (label 17) is not in `objects`"),
            "{e}"
        );
        let e = parse_gt(p, r#"{"objects":3}"#).unwrap_err().to_string();
        assert!(e.contains("objects: expected an array"), "{e}");
        let e = parse_gt(p, "{").unwrap_err().to_string();
        assert!(e.contains("f_gt.json: not valid JSON"), "{e}");
    }

    #[test]
    fn parses_contacts_and_names_bad_ones() {
        use exograsp_sim::ContactKind;
        let p = Path::new("f_gt.json");
        let base = r#"{"objects":[{"index":0,"name":"cup"},{"index":1,"name":"plum"},
            {"index":2,"name":"purse"}]"#;
        let with = |tail: &str| format!("{base},{tail}}}");
        let g = parse_gt(
            p,
            &with(
                r#""contacts":[{"kind":"stack","objects":[2,1],"gap_mm":0},
                {"kind":"contact","objects":[0,2]}],"wall_contacts":[{"object":1}]"#,
            ),
        )
        .unwrap();
        assert_eq!(
            g.contacts,
            vec![(ContactKind::Stack, [2, 1]), (ContactKind::Contact, [0, 2])]
        );
        assert_eq!(g.wall_objects, vec![1]);
        assert!(parse_gt(p, &format!("{base}}}"))
            .unwrap()
            .contacts
            .is_empty());
        let e = |tail: &str| parse_gt(p, &with(tail)).unwrap_err().to_string();
        assert!(e(r#""contacts":[{"kind":"touch","objects":[0,1]}]"#)
            .contains("contacts[0].kind: expected \"contact\" or \"stack\""));
        assert!(e(r#""contacts":[{"kind":"stack","objects":[1,1]}]"#)
            .contains("contacts[0].objects: expected two different object indices"));
        assert!(e(r#""contacts":[{"kind":"stack","objects":[0,7]}]"#)
            .contains("contacts[0].objects: object 7 (label 17) is not in `objects`"));
        assert!(e(r#""contacts":{}"#).contains("contacts: expected an array"));
        assert!(e(r#""wall_contacts":[{"object":"x"}]"#)
            .contains("wall_contacts[0].object: expected an object index"));
    }

    #[test]
    fn labels_option_parses() {
        assert_eq!("auto".parse::<LabelsOption>(), Ok(LabelsOption::Auto));
        assert_eq!(
            "mosd".parse::<LabelsOption>(),
            Ok(LabelsOption::Fixed(LabelConvention::Mosd))
        );
        assert!("pcl"
            .parse::<LabelsOption>()
            .unwrap_err()
            .contains("expected sim, mosd or auto"));
    }

    #[test]
    fn parses_timing_csv_and_names_bad_lines() {
        let p = Path::new("pred/timing.csv");
        let t = parse_timing_csv(
            p,
            "frame,points,total_ms\na_depth.png,10,12.5\n\nb_depth.png,3,0\n",
        )
        .unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t["a_depth.png"], 12.5);
        assert_eq!(t["b_depth.png"], 0.0);
        let e = parse_timing_csv(p, "frame,ms\na,1\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("pred/timing.csv: line 1: no `total_ms` column"),
            "{e}"
        );
        let e = parse_timing_csv(p, "frame,total_ms\na,1\nb,-3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3: total_ms `-3`"), "{e}");
        let e = parse_timing_csv(p, "frame,total_ms\na\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2: 1 fields, expected 2"), "{e}");
        let e = parse_timing_csv(p, "frame,total_ms\na,1\na,2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3: frame a listed twice"), "{e}");
        assert!(parse_timing_csv(p, "").is_err());
    }
}
