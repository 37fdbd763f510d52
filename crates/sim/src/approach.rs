//! Approach sequences: a wrist camera moving toward one object with hand tremor, at a fixed frame
//! rate, ending inside grasp range — the protocol of the paper's RSR experiment (Section III-C:
//! the user approaches the object; key frames are taken from the first 100 frames at 10 fps).
//!
//! Motion model: distance to the object's centre and pitch follow a minimum-jerk profile
//! s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ (Flash & Hogan 1985, the classic model of point-to-point reaching)
//! from the start to the end values. On top: physiological tremor, a sinusoid per axis at
//! 8–12 Hz (the band of physiological hand tremor) of amplitude `tremor_mm`, and slow postural
//! sway, a sinusoid per axis at 0.2–0.6 Hz of amplitude `sway_mm` applied to the gaze point, plus
//! a roll tremor. At 10 fps the 8–12 Hz tremor is aliased, as in a real camera.
//!
//! [`ApproachConfig::protocol`] selects the protocol: `approach` (the default) is the above,
//! unchanged; the whole grasp protocol and the no-grasp variants are in [`crate::protocol`].

use exograsp_core::rng::Rng;
use serde::Serialize;

use crate::catalogue::ObjectSpec;
use crate::error::{invalid, SimError};
use crate::geometry::{add, Pose};
use crate::protocol::{
    protocol_trajectory, HandNoise, Phase, Protocol, ProtocolConfig, Trajectory, TrajectoryInput,
};
use crate::scene::{
    camera_pose_looking_at, place_objects, PlacedObject, Range, Scene, SceneConfig,
};

/// How approach sequences are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ApproachConfig {
    /// The protocol the hand follows. Default `approach` (the RSR protocol: the fields below
    /// up to `grasp_range_mm`); the others take their durations and distances from `timing`.
    pub protocol: Protocol,
    /// Durations and distances of the protocols other than `approach`.
    pub timing: ProtocolConfig,
    /// The approached object is not the eq. 14 target (the eligible object of smallest visible
    /// centroid distance) in the first frame: the hand starts from behind a nearer distractor.
    /// Needs at least one distractor and a protocol that approaches an object; enforced by
    /// [`crate::ApproachSpec::sequence`], which knows the camera (redraws until it holds).
    pub approached_not_nearest: bool,
    /// Frames per sequence (≥ 2) of the `approach` protocol. Default 100 (the paper's first
    /// 100 frames). The other protocols' length follows from their durations and `fps`.
    pub frames: usize,
    /// Frame rate, Hz. Default 10 (the paper's camera rate).
    pub fps: f64,
    /// Start distance camera → object centre, m. Default 0.7–0.9.
    pub start_distance_m: Range,
    /// End distance camera → object centre, m (must be below `grasp_range_mm`; `approach`
    /// protocol only). Default 0.25–0.35.
    pub end_distance_m: Range,
    /// Start pitch below horizontal, degrees. Default 30–55.
    pub start_pitch_deg: Range,
    /// End pitch below horizontal, degrees. Default 45–75.
    pub end_pitch_deg: Range,
    /// Tremor amplitude per axis, mm. Default 1.5.
    pub tremor_mm: f64,
    /// Tremor frequency band, Hz. Default 8–12.
    pub tremor_hz: Range,
    /// Roll tremor amplitude, degrees. Default 0.5.
    pub tremor_roll_deg: f64,
    /// Postural sway of the gaze point per axis, mm. Default 15.
    pub sway_mm: f64,
    /// Sway frequency band, Hz. Default 0.2–0.6.
    pub sway_hz: Range,
    /// Grasp range τ, mm (eq. 15). Default 400 (the paper's banana grasping distance).
    pub grasp_range_mm: f64,
    /// Number of other objects on the table (min, max). Default 0: the paper's protocol — a
    /// researcher hands one object at a time, and Fig. 6 reconstructs each object alone. More
    /// (e.g. 1–4) is a harder, cluttered variant, in which eq. 14 (nearest centroid) may pick a
    /// distractor nearer the camera than the approached object in early frames.
    pub distractors: (usize, usize),
}

impl Default for ApproachConfig {
    fn default() -> Self {
        Self {
            frames: 100,
            fps: 10.0,
            start_distance_m: Range::new(0.7, 0.9),
            end_distance_m: Range::new(0.25, 0.35),
            start_pitch_deg: Range::new(30.0, 55.0),
            end_pitch_deg: Range::new(45.0, 75.0),
            tremor_mm: 1.5,
            tremor_hz: Range::new(8.0, 12.0),
            tremor_roll_deg: 0.5,
            sway_mm: 15.0,
            sway_hz: Range::new(0.2, 0.6),
            grasp_range_mm: 400.0,
            distractors: (0, 0),
            protocol: Protocol::Approach,
            timing: ProtocolConfig::default(),
            approached_not_nearest: false,
        }
    }
}

impl ApproachConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(2..=100_000).contains(&self.frames) {
            return Err(invalid("frames", "2..100000", self.frames));
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            return Err(invalid("fps", "a value in (0, 1000] Hz", self.fps));
        }
        let r = |field: &'static str, x: &Range, lo: f64, hi: f64, expected: &'static str| {
            if x.min.is_finite()
                && x.max.is_finite()
                && x.min <= x.max
                && x.min >= lo
                && x.max <= hi
            {
                Ok(())
            } else {
                Err(invalid(field, expected, format!("{}..{}", x.min, x.max)))
            }
        };
        r(
            "start_distance_m",
            &self.start_distance_m,
            0.1,
            5.0,
            "0.1..5 m",
        )?;
        r("end_distance_m", &self.end_distance_m, 0.1, 5.0, "0.1..5 m")?;
        r(
            "start_pitch_deg",
            &self.start_pitch_deg,
            5.0,
            89.0,
            "5..89 degrees",
        )?;
        r(
            "end_pitch_deg",
            &self.end_pitch_deg,
            5.0,
            89.0,
            "5..89 degrees",
        )?;
        r("tremor_hz", &self.tremor_hz, 0.0, 100.0, "0..100 Hz")?;
        r("sway_hz", &self.sway_hz, 0.0, 100.0, "0..100 Hz")?;
        for (field, v) in [
            ("tremor_mm", self.tremor_mm),
            ("tremor_roll_deg", self.tremor_roll_deg),
            ("sway_mm", self.sway_mm),
        ] {
            if !(v.is_finite() && (0.0..=100.0).contains(&v)) {
                return Err(invalid(field, "0..100", v));
            }
        }
        if !(self.grasp_range_mm.is_finite() && self.grasp_range_mm > 0.0) {
            return Err(invalid(
                "grasp_range_mm",
                "a value > 0 mm",
                self.grasp_range_mm,
            ));
        }
        if self.protocol == Protocol::Approach
            && self.end_distance_m.max * 1000.0 >= self.grasp_range_mm
        {
            return Err(invalid(
                "end_distance_m",
                "a maximum below grasp_range_mm (the approach must end inside grasp range)",
                format!(
                    "{} m vs grasp range {} mm",
                    self.end_distance_m.max, self.grasp_range_mm
                ),
            ));
        }
        if self.start_distance_m.min <= self.end_distance_m.max {
            return Err(invalid(
                "start_distance_m",
                "a minimum above end_distance_m's maximum",
                format!("{}", self.start_distance_m.min),
            ));
        }
        if self.distractors.0 > self.distractors.1 {
            return Err(invalid(
                "distractors",
                "min <= max",
                format!("{}..{}", self.distractors.0, self.distractors.1),
            ));
        }
        self.timing.validate()?;
        if self.approached_not_nearest {
            if !self.protocol.approaches_an_object() {
                return Err(invalid(
                    "approached_not_nearest",
                    "a protocol that approaches an object (approach, grasp, withdraw)",
                    self.protocol,
                ));
            }
            if self.distractors.0 == 0 {
                return Err(invalid(
                    "approached_not_nearest",
                    "at least one distractor (distractors min >= 1)",
                    format!("{}..{}", self.distractors.0, self.distractors.1),
                ));
            }
        }
        Ok(())
    }
}

/// One sequence: the scene, the camera trajectory and, per frame, the phase and what moves with
/// the hand. The per-frame vectors other than `poses` and `times_s` may be shorter than
/// `poses` (a caller appending dwell frames): their last value holds for the frames beyond.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApproachSequence {
    /// The scene as placed (the approached object moves with the hand where `carried` says so).
    pub scene: Scene,
    /// Index in `scene.objects` of the approached object (`pass-by` and `rest`: the object
    /// the sequence was drawn around, which the hand does not approach).
    pub approached_index: usize,
    /// `world_from_camera` per frame.
    pub poses: Vec<Pose>,
    /// Time of each frame, s.
    pub times_s: Vec<f64>,
    /// The protocol followed.
    pub protocol: Protocol,
    /// Phase of each frame.
    pub phases: Vec<Phase>,
    /// Per frame, the world motion applied to the approached object (`None`: at rest where it
    /// was placed).
    pub carried: Vec<Option<Pose>>,
    /// Per frame, the fraction of the image height the fingers cover.
    pub hand_occlusion: Vec<f64>,
}

impl ApproachSequence {
    /// Extends the sequence by `frames` frames at `fps` in which the camera stays at its last
    /// pose (the wearer holds still; each frame is rendered with its own sensor noise).
    pub fn dwell(&mut self, frames: usize, fps: f64) {
        let (Some(&pose), Some(&t_last)) = (self.poses.last(), self.times_s.last()) else {
            return;
        };
        let phase = self.phases.last().copied();
        let carried = self.carried.last().copied().flatten();
        let occlusion = self.hand_occlusion.last().copied().unwrap_or(0.0);
        for k in 1..=frames {
            self.poses.push(pose);
            self.times_s.push(t_last + k as f64 / fps);
            if let Some(p) = phase {
                self.phases.push(p);
            }
            self.carried.push(carried);
            self.hand_occlusion.push(occlusion);
        }
    }

    /// The object the hand approaches: `None` for `pass-by` and `rest`.
    pub fn approached(&self) -> Option<usize> {
        self.protocol
            .approaches_an_object()
            .then_some(self.approached_index)
    }

    /// Phase of frame `i` (the last phase beyond the end).
    pub fn phase(&self, i: usize) -> Phase {
        self.phases
            .get(i)
            .or(self.phases.last())
            .copied()
            .unwrap_or(Phase::Approach)
    }

    /// World motion of the approached object in frame `i` (the last value beyond the end).
    pub fn carried(&self, i: usize) -> Option<Pose> {
        self.carried
            .get(i)
            .or(self.carried.last())
            .copied()
            .flatten()
    }

    /// Whether the camera centre stays clear of every object in every frame: at least
    /// [`crate::protocol::contact_clearance_m`] from its centre (less 5 mm for the tremor),
    /// the approached object where the hand carries it.
    pub fn camera_clear(&self) -> bool {
        let clearance: Vec<f64> = self
            .scene
            .objects
            .iter()
            .map(|o| crate::protocol::contact_clearance_m(o) - 0.005)
            .collect();
        self.poses.iter().enumerate().all(|(i, pose)| {
            let carried = self.carried(i);
            self.scene.objects.iter().enumerate().all(|(k, o)| {
                let c = match carried {
                    Some(m) if k == self.approached_index => m.transform_point(o.centre_m()),
                    _ => o.centre_m(),
                };
                crate::geometry::norm(crate::geometry::sub(pose.translation_m, c)) >= clearance[k]
            })
        })
    }

    /// Fraction of the image height the fingers cover in frame `i`.
    pub fn hand_occlusion(&self, i: usize) -> f64 {
        self.hand_occlusion
            .get(i)
            .or(self.hand_occlusion.last())
            .copied()
            .unwrap_or(0.0)
    }
}

/// Minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ ∈ [0, 1].
pub fn minimum_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// Draws an approach toward `approached` on a table drawn with `scene_config` (distractors come
/// from its pool, without the approached object).
pub fn approach_sequence(
    approached: &'static ObjectSpec,
    scene_config: &SceneConfig,
    config: &ApproachConfig,
    rng: &mut Rng,
) -> Result<ApproachSequence, SimError> {
    scene_config.validate()?;
    config.validate()?;
    let table = crate::scene::Table {
        centre_xy_m: [0.0, 0.0],
        size_xy_m: [
            scene_config.table_x_m.sample(rng),
            scene_config.table_y_m.sample(rng),
        ],
        height_m: scene_config.table_height_m.sample(rng),
        thickness_m: 0.03,
    };
    let wall_x_m = scene_config
        .wall
        .then(|| table.size_xy_m[0] / 2.0 + 0.2 + 0.4 * rng.unit_f64());
    let others: Vec<&'static ObjectSpec> = scene_config
        .pool
        .iter()
        .copied()
        .filter(|o| o.name != approached.name)
        .collect();
    let (dmin, dmax) = (
        config.distractors.0.min(others.len()),
        config.distractors.1.min(others.len()),
    );
    let n = dmin + rng.below(dmax - dmin + 1);
    let mut idx: Vec<usize> = (0..others.len()).collect();
    for i in 0..n {
        let j = i + rng.below(idx.len() - i);
        idx.swap(i, j);
    }
    let mut list = vec![approached];
    list.extend(idx[..n].iter().map(|&i| others[i]));
    let mut objects: Vec<PlacedObject> = place_objects(&table, &list, scene_config, rng)?;
    // Put the approached object at a random index so its label is not always 10.
    let approached_index = rng.below(objects.len());
    objects.swap(0, approached_index);
    let scene = Scene {
        table,
        wall_x_m,
        objects,
        contacts: Vec::new(),
        wall_contacts: Vec::new(),
    };
    let centre = scene.objects[approached_index].centre_m();

    if config.protocol != Protocol::Approach {
        let azimuth = start_azimuth(&scene, approached_index, config, rng);
        let noise = hand_noise(config, rng);
        let input = TrajectoryInput {
            scene: &scene,
            approached_index,
            fps: config.fps,
            start_distance_m: config.start_distance_m,
            start_pitch_deg: config.start_pitch_deg,
            end_pitch_deg: config.end_pitch_deg,
            protocol: config.protocol,
            timing: &config.timing,
            azimuth_rad: azimuth,
        };
        let Trajectory {
            poses,
            times_s,
            phases,
            carried,
            hand_occlusion,
        } = protocol_trajectory(&input, &noise, rng)?;
        return Ok(ApproachSequence {
            scene,
            approached_index,
            poses,
            times_s,
            protocol: config.protocol,
            phases,
            carried,
            hand_occlusion,
        });
    }

    let d0 = config.start_distance_m.sample(rng);
    let d1 = config.end_distance_m.sample(rng);
    let p0 = config.start_pitch_deg.sample(rng).to_radians();
    let p1 = config.end_pitch_deg.sample(rng).to_radians();
    let azimuth = start_azimuth(&scene, approached_index, config, rng);
    let aim_offset = [
        0.03 * (2.0 * rng.unit_f64() - 1.0),
        0.03 * (2.0 * rng.unit_f64() - 1.0),
        0.0,
    ];
    let noise = hand_noise(config, rng);
    let roll0 = (2.0 * rng.unit_f64() - 1.0) * 5f64.to_radians();

    let mut poses = Vec::with_capacity(config.frames);
    let mut times_s = Vec::with_capacity(config.frames);
    for i in 0..config.frames {
        let t = i as f64 / config.fps;
        let s = minimum_jerk(i as f64 / (config.frames - 1) as f64);
        let d = d0 + (d1 - d0) * s;
        let pitch = p0 + (p1 - p0) * s;
        // Sway fades as the hand settles on the object.
        let fade = 1.0 - 0.7 * s;
        let look = add(add(centre, aim_offset), noise.sway(t, fade));
        let pose = camera_pose_looking_at(look, d, azimuth, pitch, roll0 + noise.roll(t))
            .ok_or_else(|| {
                invalid(
                    "pitch",
                    "not vertical (the camera roll is undefined)",
                    pitch.to_degrees(),
                )
            })?;
        let pose = Pose {
            translation_m: add(pose.translation_m, noise.tremor(t)),
            ..pose
        };
        poses.push(pose);
        times_s.push(t);
    }
    let n = poses.len();
    Ok(ApproachSequence {
        scene,
        approached_index,
        poses,
        times_s,
        protocol: Protocol::Approach,
        phases: vec![Phase::Approach; n],
        carried: vec![None; n],
        hand_occlusion: vec![0.0; n],
    })
}

/// The tremor, sway and roll-tremor sinusoids of `config`.
fn hand_noise(config: &ApproachConfig, rng: &mut Rng) -> HandNoise {
    HandNoise::draw(
        config.tremor_mm,
        &config.tremor_hz,
        config.sway_mm,
        &config.sway_hz,
        config.tremor_roll_deg,
        rng,
    )
}

/// The horizontal view direction at the start, rad: uniform, or — with
/// `approached_not_nearest` — from behind a random distractor towards the approached object
/// (±30°), so that the distractor is nearer the camera at the start.
fn start_azimuth(
    scene: &Scene,
    approached_index: usize,
    config: &ApproachConfig,
    rng: &mut Rng,
) -> f64 {
    let n = scene.objects.len();
    if !config.approached_not_nearest || n < 2 {
        return std::f64::consts::TAU * rng.unit_f64();
    }
    let k = (approached_index + 1 + rng.below(n - 1)) % n;
    let a = scene.objects[approached_index].base_m;
    let d = scene.objects[k].base_m;
    (a[1] - d[1]).atan2(a[0] - d[0]) + (2.0 * rng.unit_f64() - 1.0) * 30f64.to_radians()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalogue::object_by_name;
    use crate::geometry::{norm, sub};

    #[test]
    fn approach_ends_inside_grasp_range_and_gets_closer() {
        let cfg = ApproachConfig::default();
        for (seed, name) in [(1, "banana"), (2, "coffee_can"), (3, "plum")] {
            let o = object_by_name(name).unwrap();
            let seq =
                approach_sequence(o, &SceneConfig::default(), &cfg, &mut Rng::new(seed)).unwrap();
            assert_eq!(seq.poses.len(), 100);
            assert!((seq.times_s[99] - 9.9).abs() < 1e-12);
            let c = seq.scene.objects[seq.approached_index].centre_m();
            let dist: Vec<f64> = seq
                .poses
                .iter()
                .map(|p| norm(sub(p.translation_m, c)))
                .collect();
            assert!(dist[0] > 0.65 && dist[0] < 0.95, "{}", dist[0]);
            assert!(dist[99] * 1000.0 < cfg.grasp_range_mm, "{}", dist[99]);
            assert_eq!(seq.scene.objects[seq.approached_index].spec.name, name);
        }
    }

    #[test]
    fn the_default_approach_has_one_object_and_distractors_are_an_option() {
        let o = object_by_name("cup").unwrap();
        let scene = SceneConfig::default();
        let one =
            approach_sequence(o, &scene, &ApproachConfig::default(), &mut Rng::new(4)).unwrap();
        assert_eq!(one.scene.objects.len(), 1);
        assert_eq!(one.approached_index, 0);
        let cluttered = ApproachConfig {
            distractors: (3, 3),
            ..ApproachConfig::default()
        };
        let four = approach_sequence(o, &scene, &cluttered, &mut Rng::new(4)).unwrap();
        assert_eq!(four.scene.objects.len(), 4);
        assert_eq!(four.scene.objects[four.approached_index].spec.name, "cup");
        let names: std::collections::BTreeSet<_> =
            four.scene.objects.iter().map(|p| p.spec.name).collect();
        assert_eq!(names.len(), 4, "distractors are distinct and not the cup");
    }

    #[test]
    fn bad_approach_parameters_are_rejected() {
        let bad = ApproachConfig {
            frames: 0,
            ..ApproachConfig::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("frames"));
        let bad = ApproachConfig {
            grasp_range_mm: 200.0,
            ..ApproachConfig::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("grasp range"));
        let bad = ApproachConfig {
            fps: f64::NAN,
            ..ApproachConfig::default()
        };
        assert!(bad.validate().is_err());
        // The end-distance bound is the approach protocol's; a grasp goes to contact anyway.
        let grasp = ApproachConfig {
            grasp_range_mm: 200.0,
            protocol: Protocol::Grasp,
            ..ApproachConfig::default()
        };
        assert!(grasp.validate().is_ok());
    }
}
