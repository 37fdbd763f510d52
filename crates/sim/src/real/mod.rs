//! Approach sequences rendered from real captures (`exograsp sim approach --from-real DIR`): a
//! labelled (or unlabelled) real depth frame is back-projected once ([`capture`]), then rendered
//! from a moving wrist camera ([`splat`]) along the paths of every protocol ([`path`]), through
//! the D415 sensor model ([`crate::sensor`]: noise, dropouts, shadows, minimum range), with the
//! same ground truth per frame as the simulator's sequences (`NAME_gt.json`, so `exograsp eval
//! grasp` scores them) plus the approached object's near-surface distance and extent, the source
//! capture and the view's unseen share.
//!
//! | stage | module |
//! |---|---|
//! | label conventions, support plane, geometric segmentation | [`segment`] |
//! | back-projection, splat footprints, objects and their occupancy | [`capture`] |
//! | z-buffered splats, table fill, unseen space | [`splat`] |
//! | paths of every protocol, the paths a hand could not take | [`path`] |
//! | reading captures from disk | [`load`] (I/O) |
//!
//! **Accepting a path.** A path is drawn from the sequence's seeded stream (up to
//! [`PATH_ATTEMPTS`] times) until it passes the geometric checks of [`path::check_path`] and the
//! view test: rendered at a quarter of the output resolution (from the capture's coarse points),
//! every [`VIEW_CHECK_EVERY`]th frame
//! (and the last), no view may have more than `max_unseen_share` (default 25 %) of its rays through
//! space the capture never saw ([`splat::unseen_share`]). Frames are then rendered at full
//! resolution; the truth records each frame's own unseen share.
//!
//! Everything is seeded: sequence `i` is a pure function of the set's seed, `i` and the captures.

pub mod capture;
pub mod load;
pub mod path;
pub mod segment;
pub mod splat;

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};

use exograsp_core::rng::Rng;
use exograsp_core::{Intrinsics, Plane};
use serde::Serialize;

use crate::catalogue::{Category, GraspType};
use crate::error::{invalid, SimError};
use crate::geometry::{dot, norm, Pose, Vec3};
use crate::protocol::{hand_solids, Phase, Protocol};
use crate::real::capture::Capture;
use crate::real::path::{draw_path, RealConfig, RealPath, Reject};
use crate::real::splat::{Carried, Unseen};
use crate::render::IdealFrame;
use crate::scene::LABEL_OBJECT0;
use crate::sensor::SensorModel;
use crate::truth::{
    target_of, visible_stats, CameraTruth, GroundTruth, ObjectTruth, SequenceTruth, VisibleStats,
};
use crate::{frame_seed, Frame};

pub use capture::{CaptureInput, RealObject};
pub use load::{load_captures, LoadOptions};
pub use path::Stop;
pub use segment::Convention;

/// Draws made at most for one acceptable path.
pub const PATH_ATTEMPTS: usize = 60;
/// The view test renders every this many frames (and the last).
pub const VIEW_CHECK_EVERY: usize = 4;

const STREAM_REAL_SEQUENCE: u64 = 11;
const STREAM_REAL_FRAME: u64 = 12;
const STREAM_REAL_TARGETS: u64 = 13;

/// One sequence to draw: a capture and the object it is drawn around.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Target {
    /// Index in [`RealSpec::captures`].
    pub capture: usize,
    /// Object index in that capture.
    pub object: usize,
}

/// Everything that defines a set of sequences from real captures.
#[derive(Debug, Clone)]
pub struct RealSpec {
    /// The captures.
    pub captures: Vec<Capture>,
    /// How paths are drawn (the protocol included).
    pub config: RealConfig,
    /// The wrist camera's sensor model.
    pub sensor: SensorModel,
    /// The wrist camera's intrinsics (a D415 at 640×480 by default).
    pub intrinsics: Intrinsics,
    /// Minimum visible pixels of a ground-truth target candidate.
    pub min_visible_px: usize,
    /// Set seed.
    pub seed: u64,
    /// Sequence i is drawn around `targets[i]`.
    pub targets: Vec<Target>,
    /// The fingers' pixels per occlusion (they are fixed in the camera frame).
    pub fingers: FingerCache,
}

/// The pixels the fingers cover ([`hand_solids`], rendered in the camera frame) per occlusion
/// fraction, computed once each: (pixel, depth m, label, |cos incidence|).
#[derive(Debug, Default)]
pub struct FingerCache(Mutex<HashMap<u64, Arc<Vec<FingerPixel>>>>);

/// One pixel of the fingers: index, depth (m), label, |cos incidence|.
pub type FingerPixel = (u32, f64, u16, f32);

impl Clone for FingerCache {
    fn clone(&self) -> Self {
        FingerCache::default()
    }
}

impl FingerCache {
    /// The fingers' pixels at occlusion `fraction` (none at 0).
    pub fn of(&self, fraction: f64, intr: &Intrinsics) -> Arc<Vec<FingerPixel>> {
        let key =
            fraction.to_bits() ^ (u64::from(intr.width) << 48) ^ (u64::from(intr.height) << 32);
        if let Some(hit) = self.0.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return hit;
        }
        let solids = hand_solids(&Pose::IDENTITY, fraction, intr);
        let pixels: Vec<FingerPixel> = if solids.is_empty() {
            Vec::new()
        } else {
            let h = crate::render::render(&solids, &[], &Pose::IDENTITY, intr);
            (0..h.depth_m.len())
                .filter(|&i| h.depth_m[i] > 0.0)
                .map(|i| (i as u32, h.depth_m[i], h.label[i], h.cos_incidence[i]))
                .collect()
        };
        let pixels = Arc::new(pixels);
        if let Ok(mut m) = self.0.lock() {
            if m.len() > 4096 {
                m.clear();
            }
            m.insert(key, pixels.clone());
        }
        pixels
    }
}

/// A drawn sequence: its path and how it was found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RealSequence {
    /// Its target.
    pub target: Target,
    /// The path.
    pub path: RealPath,
    /// Draws rejected before it, by reason.
    pub rejected: BTreeMap<&'static str, usize>,
    /// Largest unseen share of the views checked.
    pub max_unseen_share: f64,
}

/// No acceptable path in [`PATH_ATTEMPTS`] draws.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoPath {
    /// The target.
    pub target: Target,
    /// Draws rejected, by reason.
    pub rejected: BTreeMap<&'static str, usize>,
}

impl RealSpec {
    /// The targets: `sequences` times each approachable object of every capture, in capture
    /// order.
    pub fn every_object(captures: &[Capture], sequences: usize) -> Vec<Target> {
        let mut out = Vec::new();
        for (c, cap) in captures.iter().enumerate() {
            for (k, o) in cap.objects.iter().enumerate() {
                if o.approachable() {
                    out.extend(std::iter::repeat_n(
                        Target {
                            capture: c,
                            object: k,
                        },
                        sequences,
                    ));
                }
            }
        }
        out
    }

    /// At most `n` targets per capture: its approachable objects in turn from one drawn with
    /// `seed` (every object when it has no more than `n`).
    pub fn per_capture(captures: &[Capture], n: usize, seed: u64) -> Vec<Target> {
        let mut out = Vec::new();
        for (c, cap) in captures.iter().enumerate() {
            let ks: Vec<usize> = (0..cap.objects.len())
                .filter(|&k| cap.objects[k].approachable())
                .collect();
            if ks.is_empty() {
                continue;
            }
            let start = Rng::new(frame_seed(seed, STREAM_REAL_TARGETS, c as u64)).below(ks.len());
            out.extend((0..n.min(ks.len())).map(|j| Target {
                capture: c,
                object: ks[(start + j) % ks.len()],
            }));
        }
        out
    }

    /// Checks the parts of the spec.
    pub fn validate(&self) -> Result<(), SimError> {
        self.config.validate()?;
        self.sensor.validate()?;
        self.intrinsics.validate()?;
        for t in &self.targets {
            let ok = self
                .captures
                .get(t.capture)
                .is_some_and(|c| t.object < c.objects.len());
            if !ok {
                return Err(invalid(
                    "targets",
                    "objects of the captures",
                    format!("{t:?}"),
                ));
            }
        }
        Ok(())
    }

    /// Name of sequence `i`: `seq_NNN_OBJECT` (the object's name starts with its capture's).
    pub fn sequence_name(&self, i: usize) -> String {
        let name = self.targets.get(i).map_or("none", |t| {
            self.captures[t.capture].objects[t.object].name.as_str()
        });
        let safe: String = name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!("seq_{i:03}_{safe}")
    }

    /// The intrinsics the view test renders at: a quarter of the output's size.
    fn check_intrinsics(&self) -> Intrinsics {
        let s = 4.0;
        let i = &self.intrinsics;
        Intrinsics {
            width: (i.width / 4).max(16),
            height: (i.height / 4).max(12),
            fx: i.fx / s,
            fy: i.fy / s,
            cx: (i.cx + 0.5) / s - 0.5,
            cy: (i.cy + 0.5) / s - 0.5,
        }
    }

    /// Draws sequence `i` (see the module documentation for the acceptance).
    pub fn sequence(&self, i: usize) -> Result<Result<RealSequence, NoPath>, SimError> {
        let target = *self
            .targets
            .get(i)
            .ok_or_else(|| invalid("sequence", "an index below the number of targets", i))?;
        let cap = &self.captures[target.capture];
        let mut rng = Rng::new(frame_seed(self.seed, STREAM_REAL_SEQUENCE, i as u64));
        let mut rejected: BTreeMap<&'static str, usize> = BTreeMap::new();
        for _ in 0..PATH_ATTEMPTS {
            let path = match draw_path(cap, target.object, &self.config, &mut rng) {
                Ok(p) => p,
                Err(r) => {
                    *rejected.entry(r.name()).or_default() += 1;
                    continue;
                }
            };
            let worst = self.worst_view(cap, &path);
            if worst > self.config.max_unseen_share {
                *rejected.entry(Reject::Unseen.name()).or_default() += 1;
                continue;
            }
            return Ok(Ok(RealSequence {
                target,
                path,
                rejected,
                max_unseen_share: worst,
            }));
        }
        Ok(Err(NoPath { target, rejected }))
    }

    /// The largest unseen share of the checked views of `path` (quarter resolution).
    fn worst_view(&self, cap: &Capture, path: &RealPath) -> f64 {
        let intr = self.check_intrinsics();
        let n = path.trajectory.poses.len();
        let mut worst: f64 = 0.0;
        for f in (0..n)
            .step_by(VIEW_CHECK_EVERY)
            .chain(std::iter::once(n - 1))
        {
            let pose = &path.trajectory.poses[f];
            let carried = self.carried(path, f);
            let ideal = splat::render_coarse(cap, pose, &intr, carried);
            let u = splat::unseen_share(cap, &ideal, pose, &intr, Some(path.object), carried);
            worst = worst.max(u.share);
            if worst > self.config.max_unseen_share {
                break;
            }
        }
        worst
    }

    fn carried(&self, path: &RealPath, frame: usize) -> Option<Carried> {
        path.trajectory
            .carried
            .get(frame)
            .copied()
            .flatten()
            .map(|motion| Carried {
                object: path.object,
                motion,
            })
    }

    /// The ideal render of frame `frame` of `seq`: the splats, then the fingers.
    pub fn ideal(&self, seq: &RealSequence, frame: usize) -> Result<IdealFrame, SimError> {
        let cap = &self.captures[seq.target.capture];
        let pose = seq
            .path
            .trajectory
            .poses
            .get(frame)
            .ok_or_else(|| invalid("frame", "an index below the number of frames", frame))?;
        let mut f = splat::render(cap, pose, &self.intrinsics, self.carried(&seq.path, frame));
        let occ = seq
            .path
            .trajectory
            .hand_occlusion
            .get(frame)
            .copied()
            .unwrap_or(0.0);
        for &(i, z, label, cos) in self.fingers.of(occ, &self.intrinsics).iter() {
            let i = i as usize;
            if f.depth_m[i] == 0.0 || z < f.depth_m[i] {
                f.depth_m[i] = z;
                f.label[i] = label;
                f.cos_incidence[i] = cos;
            }
        }
        Ok(f)
    }

    /// Frame `frame` of sequence `index` (drawn as `seq`), named `frame_NNNN`.
    pub fn frame(&self, index: usize, seq: &RealSequence, frame: usize) -> Result<Frame, SimError> {
        let seed = frame_seed(
            frame_seed(self.seed, STREAM_REAL_FRAME, index as u64),
            STREAM_REAL_FRAME,
            frame as u64,
        );
        let mut rng = Rng::new(seed);
        let ideal = self.ideal(seq, frame)?;
        let (depth, label) = self.sensor.apply(&ideal, &self.intrinsics, &mut rng)?;
        let truth = self.truth(index, seq, frame, seed, &ideal, &label);
        Ok(Frame {
            depth,
            label,
            truth,
        })
    }

    /// The ground truth of a frame (the simulator's schema).
    fn truth(
        &self,
        index: usize,
        seq: &RealSequence,
        frame: usize,
        seed: u64,
        ideal: &IdealFrame,
        label: &[u16],
    ) -> GroundTruth {
        let cap = &self.captures[seq.target.capture];
        let traj = &seq.path.trajectory;
        let pose = traj.poses[frame];
        let carried = self.carried(&seq.path, frame);
        let camera_from_world = pose.inverse();
        let range = (self.sensor.min_range_m, self.sensor.max_range_m);
        let n = cap.objects.len();
        let VisibleStats {
            count,
            sum,
            measured,
        } = visible_stats(n, &self.intrinsics, ideal, label, range);
        let centre_world = |k: usize| {
            let c = cap.objects[k].centre_m;
            match carried {
                Some(m) if m.object == k => m.motion.transform_point(c),
                _ => c,
            }
        };
        let objects: Vec<ObjectTruth> = cap
            .objects
            .iter()
            .enumerate()
            .map(|(k, o)| ObjectTruth {
                index: k,
                label: LABEL_OBJECT0 + k as u16,
                name: o.name.clone(),
                grasp: grasp_type(o.extent_m),
                category: Category::Unseen,
                lying: false,
                visible_px: count[k],
                measured_px: measured[k],
                visible_centroid_mm: (count[k] > 0).then(|| {
                    let c = count[k] as f64;
                    [sum[k][0] / c, sum[k][1] / c, sum[k][2] / c]
                }),
                centre_mm: mm(camera_from_world.transform_point(centre_world(k))),
                eligible: count[k] >= self.min_visible_px.max(1),
            })
            .collect();
        let eye = pose.translation_m;
        let near = |k: usize| {
            let m = carried.filter(|c| c.object == k).map(|c| c.motion);
            cap.near_surface_m(k, eye, m.as_ref())
        };
        let protocol = seq.path.protocol;
        let k = if protocol.approaches_an_object() {
            seq.path.object
        } else {
            (0..n)
                .filter(|&j| cap.objects[j].approachable())
                .min_by(|&a, &b| near(a).total_cmp(&near(b)))
                .unwrap_or(seq.path.object)
        };
        let c = camera_from_world.transform_point(centre_world(k));
        let dist_mm = norm(c) * 1000.0;
        let phase = traj.phases.get(frame).copied().unwrap_or(Phase::Rest);
        let unseen: Unseen =
            splat::unseen_share(cap, ideal, &pose, &self.intrinsics, Some(k), carried);
        let o = &cap.objects[k];
        let fps = self.config.approach.fps;
        let sequence = SequenceTruth {
            sequence: self.sequence_name(index),
            frame_index: frame,
            frames: traj.poses.len(),
            fps,
            time_s: traj
                .times_s
                .get(frame)
                .copied()
                .unwrap_or(frame as f64 / fps),
            approached_index: k,
            approached_name: o.name.clone(),
            camera_to_object_mm: dist_mm,
            object_z_mm: c[2] * 1000.0,
            grasp_range_mm: self.config.approach.grasp_range_mm,
            within_grasp_range: dist_mm < self.config.approach.grasp_range_mm,
            protocol,
            phase,
            approached_object: protocol.approaches_an_object().then_some(k),
            approached_label: protocol
                .approaches_an_object()
                .then_some(LABEL_OBJECT0 + k as u16),
            grasp_expected: protocol.grasp_expected(),
            held: carried.is_some(),
            hand_occlusion: traj.hand_occlusion.get(frame).copied().unwrap_or(0.0),
            near_surface_mm: Some(near(k) * 1000.0),
            object_extent_mm: Some(o.extent_m.map(|e| e * 1000.0)),
            source: Some(format!("{}/{}", cap.set, cap.name)),
            unseen_share: Some(unseen.share),
        };
        GroundTruth {
            frame: format!("frame_{frame:04}"),
            seed,
            width: self.intrinsics.width,
            height: self.intrinsics.height,
            depth_unit_m: self.sensor.depth_unit_m,
            camera: CameraTruth {
                position_m: eye,
                world_from_camera: pose.rotation.0,
                height_above_table_m: eye[2],
            },
            table_plane: table_plane(&camera_from_world),
            min_visible_px: self.min_visible_px,
            target: target_of(&objects, |c| dot(c, c)),
            target_optical_axis: target_of(&objects, |c| c[0].hypot(c[1])),
            objects,
            sequence: Some(sequence),
            contacts: Vec::new(),
            wall_contacts: Vec::new(),
        }
    }
}

fn mm(p: Vec3) -> Vec3 {
    [p[0] * 1000.0, p[1] * 1000.0, p[2] * 1000.0]
}

/// The table plane z = 0 in the camera frame, mm, normal towards the camera.
fn table_plane(camera_from_world: &Pose) -> Plane {
    let n = camera_from_world.rotation.apply([0.0, 0.0, 1.0]);
    let p = mm(camera_from_world.transform_point([0.0; 3]));
    let d = -dot(n, p);
    if d < 0.0 {
        Plane {
            normal: [-n[0], -n[1], -n[2]],
            d_mm: -d,
        }
    } else {
        Plane { normal: n, d_mm: d }
    }
}

/// The grasp a hand takes for an object of visible extent `[length, width, height]` (m): a pinch
/// below 5 cm, a spherical grasp for a round object (length, width and height within 30 % of each
/// other), else cylindrical. A real capture does not say; this is what the size implies.
pub fn grasp_type(extent_m: [f64; 3]) -> GraspType {
    let [l, w, h] = extent_m;
    let largest = l.max(w).max(h);
    let smallest = l.min(w).min(h);
    if largest < 0.05 {
        GraspType::Pinch
    } else if smallest >= 0.7 * largest {
        GraspType::Spherical
    } else {
        GraspType::Cylindrical
    }
}

impl RealSequence {
    /// Frames of the sequence.
    pub fn frames(&self) -> usize {
        self.path.trajectory.poses.len()
    }

    /// Its protocol.
    pub fn protocol(&self) -> Protocol {
        self.path.protocol
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::d415_intrinsics;
    use crate::protocol::Trajectory;
    use crate::real::capture::tests::synthetic_boxes;

    fn spec(input: &CaptureInput, protocol: Protocol, seed: u64) -> RealSpec {
        let captures = vec![Capture::build(input, 1).unwrap()];
        let mut config = RealConfig::default();
        config.approach.protocol = protocol;
        RealSpec {
            targets: RealSpec::every_object(&captures, 1),
            captures,
            config,
            sensor: SensorModel::d415(),
            intrinsics: d415_intrinsics(160, 120).unwrap(),
            min_visible_px: 30,
            seed,
            fingers: FingerCache::default(),
        }
    }

    /// A still camera at `eye` looking at `gaze`, 12 frames.
    fn still(object: usize, eye: Vec3, gaze: Vec3) -> RealPath {
        let pose = Pose::look_at(eye, gaze, 0.0).unwrap();
        RealPath {
            object,
            protocol: Protocol::Grasp,
            trajectory: Trajectory {
                poses: vec![pose; 12],
                times_s: (0..12).map(|i| f64::from(i) / 10.0).collect(),
                phases: vec![Phase::Approach; 12],
                carried: vec![None; 12],
                hand_occlusion: vec![0.0; 12],
            },
            near_m: 0.2,
            stop: None,
            view_angle_deg: 0.0,
            reach_s: None,
        }
    }

    #[test]
    fn views_of_what_the_capture_never_saw_are_rejected() {
        // A tall box: the capture (from x < 0) saw its front and top, not the table behind it.
        let input = synthetic_boxes(&[([0.6, 0.0], 0.08, 0.15)]);
        let s = spec(&input, Protocol::Grasp, 1);
        let cap = &s.captures[0];
        let max = s.config.max_unseen_share;
        let front = s.worst_view(cap, &still(0, [0.25, 0.0, 0.45], [0.6, 0.0, 0.1]));
        let behind = s.worst_view(cap, &still(0, [1.0, 0.0, 0.2], [0.6, 0.0, 0.1]));
        assert!(front <= 0.05, "front {front}");
        assert!(behind > max, "behind {behind} vs {max}");
        // Drawn paths come from the capture's side and pass.
        for i in 0..4 {
            let seq = s.sequence(i % s.targets.len()).unwrap().unwrap();
            assert!(seq.max_unseen_share <= max);
            assert!(seq.path.view_angle_deg <= s.config.view_cone_deg + 1e-9);
        }
    }

    #[test]
    fn sequences_and_frames_are_deterministic_per_seed() {
        let input = synthetic_boxes(&[([0.6, 0.0], 0.05, 0.05), ([0.6, 0.2], 0.04, 0.08)]);
        for protocol in [
            Protocol::Grasp,
            Protocol::Withdraw,
            Protocol::PassBy,
            Protocol::Rest,
        ] {
            let a = spec(&input, protocol, 7);
            let b = spec(&input, protocol, 7);
            let (sa, sb) = (
                a.sequence(0).unwrap().unwrap(),
                b.sequence(0).unwrap().unwrap(),
            );
            assert_eq!(sa, sb, "{protocol}");
            let f = sa.frames() / 2;
            assert_eq!(
                a.frame(0, &sa, f).unwrap(),
                b.frame(0, &sb, f).unwrap(),
                "{protocol}"
            );
            let c = spec(&input, protocol, 8);
            let sc = c.sequence(0).unwrap().unwrap();
            assert_ne!(
                sa.path.trajectory.poses, sc.path.trajectory.poses,
                "{protocol}"
            );
        }
    }

    #[test]
    fn the_truth_follows_the_simulators_schema_with_the_near_surface() {
        let input = synthetic_boxes(&[([0.6, 0.0], 0.05, 0.05)]);
        let s = spec(&input, Protocol::Grasp, 3);
        let seq = s.sequence(0).unwrap().unwrap();
        let contact = seq
            .path
            .trajectory
            .phases
            .iter()
            .position(|&p| p == Phase::Contact)
            .unwrap();
        let f = s.frame(0, &seq, contact).unwrap();
        let text = serde_json::to_string(&f.truth).unwrap();
        let back: GroundTruth = serde_json::from_str(&text).unwrap();
        let sq = back.sequence.unwrap();
        assert_eq!(sq.protocol, Protocol::Grasp);
        assert_eq!(sq.phase, Phase::Contact);
        assert_eq!(sq.approached_object, Some(0));
        assert!(sq.grasp_expected);
        assert_eq!(sq.source.as_deref(), Some("synthetic/box"));
        let near = sq.near_surface_mm.unwrap();
        assert!((near - seq.path.near_m * 1000.0).abs() < 4.0, "{near}");
        let e = sq.object_extent_mm.unwrap();
        assert!((e[2] - 100.0).abs() < 5.0, "{e:?}");
        // Held frames carry the object with the camera.
        let held = seq
            .path
            .trajectory
            .phases
            .iter()
            .position(|&p| p == Phase::PalmDown)
            .unwrap();
        let h = s.frame(0, &seq, held).unwrap().truth;
        assert!(h.sequence.as_ref().unwrap().held);
        let c0 = f.truth.objects[0].centre_mm;
        let c1 = h.objects[0].centre_mm;
        let hold0 = seq
            .path
            .trajectory
            .phases
            .iter()
            .position(|&p| p == Phase::Hold)
            .unwrap();
        let c_hold = s.frame(0, &seq, hold0).unwrap().truth.objects[0].centre_mm;
        let d = |a: Vec3, b: Vec3| norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
        assert!(d(c_hold, c1) < 1e-6, "{c_hold:?} vs {c1:?}");
        assert!(d(c0, c_hold) < 10.0, "{c0:?} vs {c_hold:?}");
    }
}
