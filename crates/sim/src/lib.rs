//! # exograsp-sim
//!
//! Synthetic tabletop depth frames with ground truth, for scoring the detector where real
//! labelled depth of the paper's 15 objects does not exist.
//!
//! | stage | module |
//! |---|---|
//! | the 15 objects, sizes, grasp types | [`catalogue`] |
//! | table, floor, wall, placement, camera pose | [`scene`] |
//! | objects in contact, stacked, against the wall | [`layout`], [`contact`] (GJK distances) |
//! | closed-form ray casting | [`geometry`], [`render`] |
//! | RealSense D415-like sensor model | [`sensor`] |
//! | ground truth, target by eq. 14 | [`truth`] |
//! | approach sequences (RSR protocol) | [`approach`] |
//! | the whole grasp protocol, withdraw, pass-by, rest | [`protocol`] |
//! | a live [`exograsp_io::DepthSource`] of a sequence | [`source`] |
//! | approach sequences rendered from real captures | [`real`] |
//! | files (PNG, JSON) | [`output`] (I/O, with [`real::load`] which reads captures) |
//!
//! Everything is seeded: frame `i` of a set is a pure function of the set's seed and `i`
//! ([`frame_seed`]), so sets are reproducible bit for bit and can be generated in parallel.
#![deny(missing_docs)]

pub mod approach;
pub mod catalogue;
pub mod contact;
pub mod error;
pub mod geometry;
pub mod layout;
pub mod output;
pub mod protocol;
pub mod real;
pub mod render;
pub mod scene;
pub mod sensor;
pub mod source;
pub mod truth;

use exograsp_core::rng::Rng;
use exograsp_core::{DepthImage, Intrinsics};

pub use approach::{approach_sequence, ApproachConfig, ApproachSequence};
pub use catalogue::{object_by_name, object_set, Category, GraspType, ObjectSpec, CATALOGUE};
pub use error::SimError;
pub use layout::{ContactKind, Layout, LayoutConfig};
pub use protocol::{parse_count_range, Phase, Protocol, ProtocolConfig};
pub use scene::{generate_scene, Scene, SceneConfig};
pub use sensor::{d415_intrinsics, d435_intrinsics, SensorModel};
pub use source::ApproachSource;
pub use truth::{min_target_px, GroundTruth, DEFAULT_MIN_VISIBLE_PX};

use geometry::{Pose, Solid, Vec3};

/// One generated frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The sensor's depth image.
    pub depth: DepthImage,
    /// Label per pixel: 0 none (also wherever depth is 0), 1 table, 2 floor/background,
    /// 10 + k object k.
    pub label: Vec<u16>,
    /// Ground truth.
    pub truth: GroundTruth,
}

/// Seed of item `index` of stream `stream` of a set seeded with `seed` (SplitMix64 finaliser of
/// the combination), so items are independent of each other and of the set size.
pub fn frame_seed(seed: u64, stream: u64, index: u64) -> u64 {
    exograsp_core::rng::mix64(
        seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03)
            ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15),
    )
}

/// Renders a scene from `world_from_camera`, applies the sensor model and computes the ground
/// truth.
#[allow(clippy::too_many_arguments)]
pub fn render_frame(
    name: String,
    seed: u64,
    scene: &Scene,
    world_from_camera: &Pose,
    intr: &Intrinsics,
    sensor: &SensorModel,
    min_visible_px: usize,
    rng: &mut Rng,
) -> Result<Frame, SimError> {
    let centres: Vec<Vec3> = scene.objects.iter().map(|o| o.centre_m()).collect();
    render_solids(
        name,
        seed,
        scene,
        &scene.solids(),
        &centres,
        world_from_camera,
        intr,
        sensor,
        min_visible_px,
        rng,
    )
}

/// [`render_frame`] of the given solids (the scene's, moved and added to) with the objects'
/// centres where they are in this frame; the scene gives the planes, the table and the objects'
/// identities.
#[allow(clippy::too_many_arguments)]
fn render_solids(
    name: String,
    seed: u64,
    scene: &Scene,
    solids: &[Solid],
    centres_m: &[Vec3],
    world_from_camera: &Pose,
    intr: &Intrinsics,
    sensor: &SensorModel,
    min_visible_px: usize,
    rng: &mut Rng,
) -> Result<Frame, SimError> {
    intr.validate()?;
    sensor.validate()?;
    let ideal = render::render(solids, &scene.planes(), world_from_camera, intr);
    let (depth, label) = sensor.apply(&ideal, intr, rng)?;
    let truth = truth::ground_truth(
        name,
        seed,
        scene,
        centres_m,
        world_from_camera,
        intr,
        &ideal,
        &label,
        (sensor.min_range_m, sensor.max_range_m),
        sensor.depth_unit_m,
        min_visible_px,
    );
    Ok(Frame {
        depth,
        label,
        truth,
    })
}

/// Everything that defines a set of single scenes.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenesSpec {
    /// Scene distribution.
    pub scene: SceneConfig,
    /// Sensor model.
    pub sensor: SensorModel,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// Minimum visible pixels of a target candidate.
    pub min_visible_px: usize,
    /// Set seed.
    pub seed: u64,
}

/// Draws [`ApproachSpec::sequence`] makes at most for an acceptable sequence.
pub const SEQUENCE_ATTEMPTS: usize = 200;

/// Stream ids of [`frame_seed`].
const STREAM_SCENE: u64 = 1;
const STREAM_SEQUENCE: u64 = 2;
const STREAM_SEQUENCE_FRAME: u64 = 3;

impl ScenesSpec {
    /// Frame `index` of the set, named `scene_NNNN`.
    pub fn frame(&self, index: usize) -> Result<Frame, SimError> {
        let seed = frame_seed(self.seed, STREAM_SCENE, index as u64);
        let mut rng = Rng::new(seed);
        let (scene, pose) = generate_scene(&self.scene, &mut rng)?;
        render_frame(
            format!("scene_{index:04}"),
            seed,
            &scene,
            &pose,
            &self.intrinsics,
            &self.sensor,
            self.min_visible_px,
            &mut rng,
        )
    }
}

/// Everything that defines a set of approach sequences.
#[derive(Debug, Clone, PartialEq)]
pub struct ApproachSpec {
    /// Table, distractor pool and placement.
    pub scene: SceneConfig,
    /// Trajectory parameters.
    pub approach: ApproachConfig,
    /// Sensor model.
    pub sensor: SensorModel,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// Minimum visible pixels of a target candidate.
    pub min_visible_px: usize,
    /// Set seed.
    pub seed: u64,
    /// The approached object of each sequence, in order.
    pub approached: Vec<&'static ObjectSpec>,
}

impl ApproachSpec {
    /// Name of sequence `index`: `seq_NNN_OBJECT`.
    pub fn sequence_name(&self, index: usize) -> String {
        let name = self.approached.get(index).map_or("none", |o| o.name);
        format!("seq_{index:03}_{name}")
    }

    /// Sequence `index` (its scene and trajectory). The draw is repeated (from the same seeded
    /// stream, up to [`SEQUENCE_ATTEMPTS`] times) until it is acceptable: with
    /// `approached_not_nearest`, the approached object is not the eq. 14 target of the first
    /// frame — another object is; for the protocols other than `approach`, the camera keeps
    /// clear of every object ([`ApproachSequence::camera_clear`]). A default `approach`
    /// sequence is the first draw, as it always was.
    pub fn sequence(&self, index: usize) -> Result<ApproachSequence, SimError> {
        let o = self.approached.get(index).ok_or_else(|| {
            error::invalid("sequence", "an index below the number of sequences", index)
        })?;
        let mut rng = Rng::new(frame_seed(self.seed, STREAM_SEQUENCE, index as u64));
        let not_nearest = self.approach.approached_not_nearest;
        let check_clear = self.approach.protocol != Protocol::Approach;
        if !not_nearest && !check_clear {
            return approach_sequence(o, &self.scene, &self.approach, &mut rng);
        }
        for _ in 0..SEQUENCE_ATTEMPTS {
            let seq = approach_sequence(o, &self.scene, &self.approach, &mut rng)?;
            if check_clear && !seq.camera_clear() {
                continue;
            }
            if not_nearest {
                let target = self.start_target(&seq)?;
                if target.is_none_or(|t| t == seq.approached_index) {
                    continue;
                }
            }
            return Ok(seq);
        }
        Err(error::invalid(
            if not_nearest {
                "approached_not_nearest"
            } else {
                "distractors"
            },
            "an arrangement in which the camera keeps clear of the objects (and, with \
             approached_not_nearest, another object is nearer at the start); fewer distractors \
             or a larger image may help",
            format!("none in {SEQUENCE_ATTEMPTS} draws"),
        ))
    }

    /// Index of the eq. 14 target of the first frame of `seq` (from the noise-free render, as
    /// the ground truth computes it).
    pub fn start_target(&self, seq: &ApproachSequence) -> Result<Option<usize>, SimError> {
        let pose = seq
            .poses
            .first()
            .ok_or_else(|| error::invalid("frames", "at least one frame", 0))?;
        let (solids, centres) = self.solids(seq, 0, pose);
        let ideal = render::render(&solids, &seq.scene.planes(), pose, &self.intrinsics);
        let truth = truth::ground_truth(
            String::new(),
            0,
            &seq.scene,
            &centres,
            pose,
            &self.intrinsics,
            &ideal,
            &ideal.label,
            (self.sensor.min_range_m, self.sensor.max_range_m),
            self.sensor.depth_unit_m,
            self.min_visible_px,
        );
        Ok(truth.target.map(|t| t.index))
    }

    /// The solids of frame `frame` of `seq` (the approached object where the hand holds it,
    /// the fingers in view) and the objects' centres, world frame.
    fn solids(&self, seq: &ApproachSequence, frame: usize, pose: &Pose) -> (Vec<Solid>, Vec<Vec3>) {
        let mut solids = seq.scene.solids();
        let mut centres: Vec<Vec3> = seq.scene.objects.iter().map(|o| o.centre_m()).collect();
        if let Some(m) = seq.carried(frame) {
            let label = scene::object_label(seq.approached_index);
            for s in solids.iter_mut().filter(|s| s.label == label) {
                s.pose = m.compose(&s.pose);
            }
            if let Some(c) = centres.get_mut(seq.approached_index) {
                *c = m.transform_point(*c);
            }
        }
        solids.extend(protocol::hand_solids(
            pose,
            seq.hand_occlusion(frame),
            &self.intrinsics,
        ));
        (solids, centres)
    }

    /// Frame `frame` of a sequence drawn by [`Self::sequence`], named `frame_NNNN`.
    pub fn frame(
        &self,
        index: usize,
        seq: &ApproachSequence,
        frame: usize,
    ) -> Result<Frame, SimError> {
        let pose = seq
            .poses
            .get(frame)
            .ok_or_else(|| error::invalid("frame", "an index below the number of frames", frame))?;
        let seed = frame_seed(
            frame_seed(self.seed, STREAM_SEQUENCE_FRAME, index as u64),
            STREAM_SEQUENCE_FRAME,
            frame as u64,
        );
        let mut rng = Rng::new(seed);
        let (solids, centres) = self.solids(seq, frame, pose);
        let mut f = render_solids(
            format!("frame_{frame:04}"),
            seed,
            &seq.scene,
            &solids,
            &centres,
            pose,
            &self.intrinsics,
            &self.sensor,
            self.min_visible_px,
            &mut rng,
        )?;
        let camera_from_world = pose.inverse();
        let in_camera: Vec<Vec3> = centres
            .iter()
            .map(|&c| camera_from_world.transform_point(c))
            .collect();
        // The object the distance is measured to: the approached one, else the nearest.
        let k = seq.approached().unwrap_or_else(|| {
            (0..in_camera.len())
                .min_by(|&a, &b| {
                    geometry::norm(in_camera[a]).total_cmp(&geometry::norm(in_camera[b]))
                })
                .unwrap_or(seq.approached_index)
        });
        let c = in_camera
            .get(k)
            .copied()
            .ok_or_else(|| error::invalid("approached_index", "an object of the scene", k))?;
        let dist_mm = geometry::norm(c) * 1000.0;
        // The whole protocol's sequences also give the near surface and the size (the `approach`
        // sets stay as they were).
        let (near_surface_mm, object_extent_mm) = if seq.protocol == Protocol::Approach {
            (None, None)
        } else {
            let o = &seq.scene.objects[k];
            let carried = seq.carried(frame).filter(|_| k == seq.approached_index);
            (
                Some(near_surface_m(o, carried, pose.translation_m) * 1000.0),
                Some(extent_mm(o)),
            )
        };
        let phase = seq.phase(frame);
        let time_s = seq
            .times_s
            .get(frame)
            .copied()
            .unwrap_or(frame as f64 / self.approach.fps);
        f.truth.sequence = Some(truth::SequenceTruth {
            sequence: self.sequence_name(index),
            frame_index: frame,
            frames: seq.poses.len(),
            fps: self.approach.fps,
            time_s,
            approached_index: k,
            approached_name: seq.scene.objects[k].spec.name.to_string(),
            camera_to_object_mm: dist_mm,
            object_z_mm: c[2] * 1000.0,
            grasp_range_mm: self.approach.grasp_range_mm,
            within_grasp_range: dist_mm < self.approach.grasp_range_mm,
            protocol: seq.protocol,
            phase,
            approached_object: seq.approached(),
            approached_label: seq.approached().map(scene::object_label),
            grasp_expected: seq.protocol.grasp_expected(),
            held: seq.carried(frame).is_some(),
            hand_occlusion: seq.hand_occlusion(frame),
            near_surface_mm,
            object_extent_mm,
            source: None,
            unseen_share: None,
        });
        Ok(f)
    }
}

/// Distance from `q` to the surface of placed object `o` moved by `carried` (world), m: GJK
/// from the point to each of its convex parts ([`contact::convex_distance_m`]).
pub fn near_surface_m(o: &scene::PlacedObject, carried: Option<Pose>, q: Vec3) -> f64 {
    let world_from_object = match carried {
        Some(m) => m.compose(&o.pose()),
        None => o.pose(),
    };
    let point = contact::ConvexPart {
        shape: geometry::Shape::Sphere { radius_m: 0.0 },
        pose: Pose {
            rotation: geometry::Rot3::IDENTITY,
            translation_m: q,
        },
    };
    o.spec
        .parts(o.lying)
        .iter()
        .map(|(shape, p)| {
            let part = contact::ConvexPart {
                shape: *shape,
                pose: world_from_object.compose(p),
            };
            contact::convex_distance_m(&point, &part)
        })
        .fold(f64::INFINITY, f64::min)
}

/// A placed object's size: length and width on the table (length ≥ width) and height, mm.
pub fn extent_mm(o: &scene::PlacedObject) -> [f64; 3] {
    use catalogue::ObjectShape as S;
    let [a, b, h] = match o.spec.shape {
        S::Sphere { diameter_mm: d } => [d, d, d],
        S::Ellipsoid {
            length_mm,
            width_mm,
            height_mm,
        } => [length_mm, width_mm, height_mm],
        S::Pear {
            diameter_mm,
            height_mm,
            ..
        } => [diameter_mm, diameter_mm, height_mm],
        S::Cylinder {
            diameter_mm,
            height_mm,
            may_lie,
        } => {
            if o.lying && may_lie {
                [height_mm, diameter_mm, diameter_mm]
            } else {
                [diameter_mm, diameter_mm, height_mm]
            }
        }
        S::Cuboid {
            length_mm,
            width_mm,
            height_mm,
        } => [length_mm, width_mm, height_mm],
    };
    [a.max(b), a.min(b), h]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{LABEL_NONE, LABEL_OBJECT0};

    fn spec(seed: u64) -> ScenesSpec {
        ScenesSpec {
            scene: SceneConfig::default(),
            sensor: SensorModel::d415(),
            intrinsics: d415_intrinsics(160, 120).unwrap(),
            min_visible_px: 30,
            seed,
        }
    }

    #[test]
    fn frames_are_deterministic_per_seed_and_differ_across_seeds() {
        let a = spec(7).frame(3).unwrap();
        let b = spec(7).frame(3).unwrap();
        assert_eq!(a, b);
        let c = spec(8).frame(3).unwrap();
        assert_ne!(a.depth.data, c.depth.data);
        assert_ne!(a.depth.data, spec(7).frame(4).unwrap().depth.data);
    }

    #[test]
    fn labels_and_depth_agree_and_truth_counts_match() {
        for i in 0..8 {
            let f = spec(11).frame(i).unwrap();
            for (&d, &l) in f.depth.data.iter().zip(&f.label) {
                assert_eq!(d == 0, l == LABEL_NONE, "depth {d} label {l}");
            }
            for o in &f.truth.objects {
                let n = f.label.iter().filter(|&&l| l == o.label).count();
                assert_eq!(n, o.measured_px, "{}", o.name);
                assert!(o.measured_px <= o.visible_px);
                assert!(o.label >= LABEL_OBJECT0);
            }
            // The eq. 14 target is the eligible object with the nearest visible centroid.
            if let Some(t) = &f.truth.target {
                for o in f.truth.objects.iter().filter(|o| o.eligible) {
                    let c = o.visible_centroid_mm.unwrap();
                    assert!(
                        t.distance_mm <= (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt() + 1e-9
                    );
                }
            }
            // Most table-labelled pixels (the top; legs and edges are the rest) lie on the
            // ground-truth plane within the noise, and the camera is above it.
            let p = f.truth.table_plane;
            assert!((p.d_mm - 1000.0 * f.truth.camera.height_above_table_m).abs() < 1e-6);
            let intr = spec(11).intrinsics;
            let (mut on, mut all) = (0usize, 0usize);
            for (k, (&d, &l)) in f.depth.data.iter().zip(&f.label).enumerate() {
                if l == 1 && d < 1500 {
                    let z = f64::from(d);
                    let u = (k % 160) as f64;
                    let v = (k / 160) as f64;
                    let pt = [(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z];
                    all += 1;
                    on += usize::from(p.signed_distance_mm(pt).abs() < 10.0);
                }
            }
            assert!(
                all == 0 || on as f64 >= 0.9 * all as f64,
                "{on} of {all} table pixels on the plane"
            );
        }
    }
}
