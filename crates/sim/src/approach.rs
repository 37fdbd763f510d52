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

use exograsp_core::rng::Rng;
use serde::Serialize;

use crate::catalogue::ObjectSpec;
use crate::error::{invalid, SimError};
use crate::geometry::{add, Pose};
use crate::scene::{
    camera_pose_looking_at, place_objects, PlacedObject, Range, Scene, SceneConfig,
};

/// How approach sequences are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ApproachConfig {
    /// Frames per sequence (≥ 2). Default 100 (the paper's first 100 frames).
    pub frames: usize,
    /// Frame rate, Hz. Default 10 (the paper's camera rate).
    pub fps: f64,
    /// Start distance camera → object centre, m. Default 0.7–0.9.
    pub start_distance_m: Range,
    /// End distance camera → object centre, m (must be below `grasp_range_mm`). Default 0.25–0.35.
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
        if self.end_distance_m.max * 1000.0 >= self.grasp_range_mm {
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
        Ok(())
    }
}

/// One approach: the static scene and the camera trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApproachSequence {
    /// The scene (static during the approach).
    pub scene: Scene,
    /// Index of the approached object in `scene.objects`.
    pub approached_index: usize,
    /// `world_from_camera` per frame.
    pub poses: Vec<Pose>,
    /// Time of each frame, s.
    pub times_s: Vec<f64>,
}

/// Minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ ∈ [0, 1].
pub fn minimum_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

struct Sine {
    amp: f64,
    hz: f64,
    phase: f64,
}

impl Sine {
    fn draw(amp: f64, band: &Range, rng: &mut Rng) -> Self {
        Self {
            amp,
            hz: band.sample(rng),
            phase: std::f64::consts::TAU * rng.unit_f64(),
        }
    }
    fn at(&self, t: f64) -> f64 {
        self.amp * (std::f64::consts::TAU * self.hz * t + self.phase).sin()
    }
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
    };
    let centre = scene.objects[approached_index].centre_m();

    let d0 = config.start_distance_m.sample(rng);
    let d1 = config.end_distance_m.sample(rng);
    let p0 = config.start_pitch_deg.sample(rng).to_radians();
    let p1 = config.end_pitch_deg.sample(rng).to_radians();
    let azimuth = std::f64::consts::TAU * rng.unit_f64();
    let aim_offset = [
        0.03 * (2.0 * rng.unit_f64() - 1.0),
        0.03 * (2.0 * rng.unit_f64() - 1.0),
        0.0,
    ];
    let tremor: Vec<Sine> = (0..3)
        .map(|_| Sine::draw(config.tremor_mm / 1000.0, &config.tremor_hz, rng))
        .collect();
    let sway: Vec<Sine> = (0..3)
        .map(|_| Sine::draw(config.sway_mm / 1000.0, &config.sway_hz, rng))
        .collect();
    let roll = Sine::draw(config.tremor_roll_deg.to_radians(), &config.tremor_hz, rng);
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
        let look = add(
            add(centre, aim_offset),
            [
                sway[0].at(t) * fade,
                sway[1].at(t) * fade,
                sway[2].at(t) * fade * 0.3,
            ],
        );
        let pose = camera_pose_looking_at(look, d, azimuth, pitch, roll0 + roll.at(t)).ok_or_else(
            || {
                invalid(
                    "pitch",
                    "not vertical (the camera roll is undefined)",
                    pitch.to_degrees(),
                )
            },
        )?;
        let pose = Pose {
            translation_m: add(
                pose.translation_m,
                [tremor[0].at(t), tremor[1].at(t), tremor[2].at(t)],
            ),
            ..pose
        };
        poses.push(pose);
        times_s.push(t);
    }
    Ok(ApproachSequence {
        scene,
        approached_index,
        poses,
        times_s,
    })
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
    }
}
