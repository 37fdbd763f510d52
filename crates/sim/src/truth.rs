//! Ground truth of a rendered frame: per-object visibility and visible centroid, the table plane
//! and the true target by the paper's rule (eq. 14) and by the optical-axis rule, computed on the
//! true (noise-free) segmentation.

use exograsp_core::{DetectConfig, Intrinsics, Plane};
use serde::{Deserialize, Serialize};

use crate::catalogue::{Category, GraspType};
use crate::geometry::{dot, Pose, Vec3};
use crate::layout::ContactKind;
use crate::protocol::{Phase, Protocol};
use crate::render::IdealFrame;
use crate::scene::{Scene, LABEL_OBJECT0};

/// The fewest visible pixels an object needs to be a target candidate for a detector configured
/// with `cfg`: `target.min_cluster_points × cloud.decimation²`. The detector keeps one point per
/// `decimation × decimation` pixel block (eq. 3 with decimation) and never picks a cluster of
/// fewer than `min_cluster_points` points as target, so an object covering fewer pixels cannot
/// become its target; the ground truth applies eq. 14 among the objects that can. (Voxel
/// downsampling, `cloud.voxel_mm > 0`, merges points further and is not modelled.)
pub fn min_target_px(cfg: &DetectConfig) -> usize {
    let d = cfg.cloud.decimation.max(1) as usize;
    cfg.target.min_cluster_points.max(1).saturating_mul(d * d)
}

/// [`min_target_px`] of the detector's default configuration (30 points × 6² = 1080 px), for
/// callers that need a constant; a unit test keeps it equal to
/// `min_target_px(&DetectConfig::default())`. Prefer [`min_target_px`] with the configuration
/// actually scored.
pub const DEFAULT_MIN_VISIBLE_PX: usize = 1080;

/// The camera pose in the world (z up, floor at z = 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraTruth {
    /// Camera centre in the world, m.
    pub position_m: Vec3,
    /// `world_from_camera` rotation, row-major (columns: camera x right, y down, z forward).
    pub world_from_camera: [[f64; 3]; 3],
    /// Height of the camera centre above the table top, m.
    pub height_above_table_m: f64,
}

/// One object's ground truth in a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectTruth {
    /// Index k in the scene.
    pub index: usize,
    /// Its label in the label image (10 + k).
    pub label: u16,
    /// Catalogue name.
    pub name: String,
    /// Grasp type.
    pub grasp: GraspType,
    /// Seen / unseen.
    pub category: Category,
    /// Lying on its side (cans only).
    pub lying: bool,
    /// Pixels whose ray first hits the object at a depth within the sensor's range (true
    /// segmentation, before dropouts).
    pub visible_px: usize,
    /// Pixels labelled with the object in the label image (those with a measured depth).
    pub measured_px: usize,
    /// Mean of the true 3-D points of the visible pixels, camera frame, mm (None if not visible).
    pub visible_centroid_mm: Option<Vec3>,
    /// The object's geometric centre (bounding-box centre), camera frame, mm.
    pub centre_mm: Vec3,
    /// Whether the object is a target candidate (`visible_px >= min_visible_px`, see
    /// [`min_target_px`]).
    pub eligible: bool,
}

/// A true target (same fields as the core's `Target`, plus the object's identity).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetTruth {
    /// Object index k.
    pub index: usize,
    /// Its label (10 + k).
    pub label: u16,
    /// Catalogue name.
    pub name: String,
    /// Visible centroid (x_o, y_o, z_o), mm.
    pub centroid_mm: Vec3,
    /// ‖centroid‖₂, mm.
    pub distance_mm: f64,
    /// z_o, mm.
    pub z_mm: f64,
    /// √(x_o² + y_o²), mm.
    pub axis_distance_mm: f64,
}

/// Extra ground truth of a frame of an approach sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequenceTruth {
    /// Sequence name (its directory).
    pub sequence: String,
    /// Frame index in the sequence.
    pub frame_index: usize,
    /// Frames in the sequence.
    pub frames: usize,
    /// Frame rate, Hz.
    pub fps: f64,
    /// Time of this frame since the start, s.
    pub time_s: f64,
    /// Index of the object the hand approaches (`pass-by`, `rest`, which approach none: the
    /// object nearest the camera in this frame, the one `camera_to_object_mm` is measured to).
    pub approached_index: usize,
    /// Its name.
    pub approached_name: String,
    /// True distance from the camera centre to the approached object's geometric centre, mm
    /// (`pass-by`, `rest`: to the nearest object's, which `approached_index` then names).
    pub camera_to_object_mm: f64,
    /// z of that centre in the camera frame, mm.
    pub object_z_mm: f64,
    /// The grasp range τ used, mm (eq. 15).
    pub grasp_range_mm: f64,
    /// `camera_to_object_mm < grasp_range_mm`.
    pub within_grasp_range: bool,
    /// The protocol of the sequence (`approach` for files written before protocols existed).
    #[serde(default)]
    pub protocol: Protocol,
    /// What the hand is doing in this frame.
    #[serde(default = "default_phase")]
    pub phase: Phase,
    /// Index in `objects` of the object the hand approaches; `null` for `pass-by` and `rest`.
    #[serde(default)]
    pub approached_object: Option<usize>,
    /// Its label (10 + k); `null` for `pass-by` and `rest`.
    #[serde(default)]
    pub approached_label: Option<u16>,
    /// Whether a grasp is expected in this sequence: true only for the `grasp` protocol
    /// (`approach` sequences stop short of contact and are scored for neither).
    #[serde(default)]
    pub grasp_expected: bool,
    /// The approached object is in the hand (moves with the camera) in this frame.
    #[serde(default)]
    pub held: bool,
    /// Fraction of the image height, from the bottom, covered by the fingers.
    #[serde(default)]
    pub hand_occlusion: f64,
    /// Distance from the camera centre to the nearest point of that object's surface, mm (the
    /// protocols other than `approach`; for a real capture, to its captured points).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub near_surface_mm: Option<f64>,
    /// That object's size: length and width on the table (length ≥ width) and height, mm (a
    /// real capture's object: what the capture saw of it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object_extent_mm: Option<[f64; 3]>,
    /// Where the scene comes from: absent for the simulator's scenes; a real capture's set and
    /// frame (`mosd_learn/learn05`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Real captures: the share of the image whose rays pass through space the capture never saw
    /// before meeting a surface (see `exograsp_sim::real`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unseen_share: Option<f64>,
}

/// Two objects of the scene in contact ([`crate::layout`]): side by side or stacked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactTruth {
    /// `contact` (side by side) or `stack` (`objects[1]` rests on `objects[0]`'s top face).
    pub kind: ContactKind,
    /// Object indices k (a stack: lower, upper).
    pub objects: [usize; 2],
    /// Their labels (10 + k).
    pub labels: [u16; 2],
    /// Their catalogue names.
    pub names: [String; 2],
    /// Distance between their surfaces on the placed geometry, mm (a stack: 0, the upper's base
    /// on the lower's top face).
    pub gap_mm: f64,
}

/// An object standing against the wall ([`crate::layout`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallContactTruth {
    /// Object index k.
    pub object: usize,
    /// Its label (10 + k).
    pub label: u16,
    /// Its catalogue name.
    pub name: String,
    /// Distance from its farthest point to the wall, mm.
    pub gap_mm: f64,
}

fn default_phase() -> Phase {
    Phase::Approach
}

/// Ground truth of one frame (written as `NAME_gt.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Frame name (file prefix).
    pub frame: String,
    /// Seed the frame was generated from.
    pub seed: u64,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Metres per depth unit of the depth PNG.
    pub depth_unit_m: f64,
    /// Camera pose.
    pub camera: CameraTruth,
    /// Table-top plane in the camera frame (mm; normal towards the camera).
    pub table_plane: Plane,
    /// Minimum visible pixels for a target candidate (default [`min_target_px`] of the
    /// detector's default configuration).
    pub min_visible_px: usize,
    /// All objects of the scene, visible or not.
    pub objects: Vec<ObjectTruth>,
    /// The target by eq. 14: argmin over eligible objects of ‖visible centroid‖₂.
    pub target: Option<TargetTruth>,
    /// The target by the optical-axis rule: argmin √(x² + y²) of the visible centroid.
    pub target_optical_axis: Option<TargetTruth>,
    /// Approach-sequence data (None for single scenes).
    pub sequence: Option<SequenceTruth>,
    /// Pairs of objects side by side or stacked (layouts `contact`, `stack`, `mixed`; absent
    /// when there are none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactTruth>,
    /// Objects standing against the wall (layouts `wall`, `mixed`; absent when there are none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub wall_contacts: Vec<WallContactTruth>,
}

fn to_camera_mm(camera_from_world: &Pose, p_world_m: Vec3) -> Vec3 {
    let p = camera_from_world.transform_point(p_world_m);
    [p[0] * 1000.0, p[1] * 1000.0, p[2] * 1000.0]
}

/// The eligible object minimising `key` of its visible centroid (ties: the lower index).
pub(crate) fn target_of(objects: &[ObjectTruth], key: impl Fn(Vec3) -> f64) -> Option<TargetTruth> {
    objects
        .iter()
        .filter(|o| o.eligible)
        .filter_map(|o| o.visible_centroid_mm.map(|c| (o, c, key(c))))
        .min_by(|a, b| a.2.total_cmp(&b.2).then(a.0.index.cmp(&b.0.index)))
        .map(|(o, c, _)| TargetTruth {
            index: o.index,
            label: o.label,
            name: o.name.clone(),
            centroid_mm: c,
            distance_mm: dot(c, c).sqrt(),
            z_mm: c[2],
            axis_distance_mm: c[0].hypot(c[1]),
        })
}

/// Per object k of `n`: pixels whose ideal surface is k within the sensor's range, the sum of
/// their true camera-frame points (mm), and the pixels labelled k in the measured labels.
pub(crate) struct VisibleStats {
    pub count: Vec<usize>,
    pub sum: Vec<Vec3>,
    pub measured: Vec<usize>,
}

/// [`VisibleStats`] of an ideal render and its measured labels.
pub(crate) fn visible_stats(
    n: usize,
    intr: &Intrinsics,
    ideal: &IdealFrame,
    measured_label: &[u16],
    range_m: (f64, f64),
) -> VisibleStats {
    let mut count = vec![0usize; n];
    let mut sum = vec![[0.0f64; 3]; n];
    let mut measured = vec![0usize; n];
    let w = intr.width as usize;
    for (i, (&l, &z)) in ideal.label.iter().zip(&ideal.depth_m).enumerate() {
        if l >= LABEL_OBJECT0 && z >= range_m.0 && z <= range_m.1 {
            let k = usize::from(l - LABEL_OBJECT0);
            if k < n {
                let u = (i % w) as f64;
                let v = (i / w) as f64;
                let z_mm = z * 1000.0;
                count[k] += 1;
                sum[k][0] += (u - intr.cx) * z_mm / intr.fx;
                sum[k][1] += (v - intr.cy) * z_mm / intr.fy;
                sum[k][2] += z_mm;
            }
        }
    }
    for &l in measured_label {
        if l >= LABEL_OBJECT0 {
            let k = usize::from(l - LABEL_OBJECT0);
            if k < n {
                measured[k] += 1;
            }
        }
    }
    VisibleStats {
        count,
        sum,
        measured,
    }
}

/// Computes the ground truth of a frame from its ideal render and the measured labels;
/// `centres_m` are the objects' centres in this frame (world frame, m, one per object of
/// `scene`: where the scene placed them, or where the hand holds one).
#[allow(clippy::too_many_arguments)]
pub fn ground_truth(
    frame: String,
    seed: u64,
    scene: &Scene,
    centres_m: &[Vec3],
    world_from_camera: &Pose,
    intr: &Intrinsics,
    ideal: &IdealFrame,
    measured_label: &[u16],
    range_m: (f64, f64),
    depth_unit_m: f64,
    min_visible_px: usize,
) -> GroundTruth {
    let camera_from_world = world_from_camera.inverse();
    let n = scene.objects.len();
    let VisibleStats {
        count,
        sum,
        measured,
    } = visible_stats(n, intr, ideal, measured_label, range_m);
    let objects: Vec<ObjectTruth> = scene
        .objects
        .iter()
        .enumerate()
        .map(|(k, o)| ObjectTruth {
            index: k,
            label: crate::scene::object_label(k),
            name: o.spec.name.to_string(),
            grasp: o.spec.grasp,
            category: o.spec.category,
            lying: o.lying,
            visible_px: count[k],
            measured_px: measured[k],
            visible_centroid_mm: (count[k] > 0).then(|| {
                let c = count[k] as f64;
                [sum[k][0] / c, sum[k][1] / c, sum[k][2] / c]
            }),
            centre_mm: to_camera_mm(
                &camera_from_world,
                centres_m.get(k).copied().unwrap_or_else(|| o.centre_m()),
            ),
            eligible: count[k] >= min_visible_px.max(1),
        })
        .collect();
    // Table plane z = h (world, normal +z) in the camera frame.
    let n_c = camera_from_world.rotation.apply([0.0, 0.0, 1.0]);
    let p_c = to_camera_mm(&camera_from_world, [0.0, 0.0, scene.table.height_m]);
    let mut plane = Plane {
        normal: n_c,
        d_mm: -dot(n_c, p_c),
    };
    if plane.d_mm < 0.0 {
        plane = Plane {
            normal: [-n_c[0], -n_c[1], -n_c[2]],
            d_mm: -plane.d_mm,
        };
    }
    let target = target_of(&objects, |c| dot(c, c));
    let target_optical_axis = target_of(&objects, |c| c[0].hypot(c[1]));
    let position = world_from_camera.translation_m;
    let name = |k: usize| {
        scene
            .objects
            .get(k)
            .map_or_else(String::new, |o| o.spec.name.to_string())
    };
    let contacts = scene
        .contacts
        .iter()
        .map(|c| ContactTruth {
            kind: c.kind,
            objects: c.objects,
            labels: c.objects.map(crate::scene::object_label),
            names: c.objects.map(name),
            gap_mm: c.gap_m * 1000.0,
        })
        .collect();
    let wall_contacts = scene
        .wall_contacts
        .iter()
        .map(|w| WallContactTruth {
            object: w.object,
            label: crate::scene::object_label(w.object),
            name: name(w.object),
            gap_mm: w.gap_m * 1000.0,
        })
        .collect();
    GroundTruth {
        frame,
        seed,
        width: intr.width,
        height: intr.height,
        depth_unit_m,
        camera: CameraTruth {
            position_m: position,
            world_from_camera: world_from_camera.rotation.0,
            height_above_table_m: position[2] - scene.table.height_m,
        },
        table_plane: plane,
        min_visible_px,
        objects,
        target,
        target_optical_axis,
        sequence: None,
        contacts,
        wall_contacts,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_eligibility_threshold_follows_the_detector_config() {
        let cfg = DetectConfig::default();
        assert_eq!(DEFAULT_MIN_VISIBLE_PX, min_target_px(&cfg));
        let mut c = cfg.clone();
        c.cloud.decimation = 4;
        c.target.min_cluster_points = 30;
        assert_eq!(min_target_px(&c), 480);
        c.cloud.decimation = 1;
        c.target.min_cluster_points = 20;
        assert_eq!(min_target_px(&c), 20);
        c.target.min_cluster_points = 0;
        assert_eq!(min_target_px(&c), 1);
    }
}
