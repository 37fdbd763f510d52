//! The paper's whole grasp protocol and its no-grasp counterparts, as camera trajectories with
//! a phase per frame (Section III-D: the wearer reaches for the object and grasps it, holds it
//! for 3 s, rotates the hand 180° to palm-down, holds another 3 s, and the system releases).
//!
//! | protocol | phases | grasp expected |
//! |---|---|---|
//! | `approach` | approach (stops at 0.25–0.35 m, the RSR protocol of [`crate::approach`]) | no (not scored) |
//! | `grasp` | approach → contact → hold → lift_pronate → palm_down → release | yes |
//! | `withdraw` | approach (to 0.25–0.35 m) → withdraw (to ≥ 0.6 m) | no |
//! | `pass-by` | pass_by (a sweep across the table at grasp height, never stopping) | no |
//! | `rest` | rest (a still hand near the objects: tremor and sway only) | no |
//!
//! Motion model of the new protocols: the camera centre is placed at the drawn distance from
//! the approached object's centre (so the true distance follows the profile exactly, up to
//! tremor), along a direction given by the azimuth and the pitch below horizontal; the gaze is
//! steered separately — it starts off the object by a drawn bearing (the object is not in the
//! image centre at the start) and turns onto it during the reach. Distances and pitch follow
//! minimum-jerk profiles as in [`crate::approach`]; physiological tremor (8–12 Hz) moves the
//! camera centre, postural sway (0.2–0.6 Hz) the gaze point.
//!
//! Grasp: from the first `hold` frame to the last `palm_down` frame the approached object is
//! rigidly attached to the camera (it stays fixed in the camera frame while the table moves
//! away); the lift raises the hand by `lift_m` while it rolls by `pronation_deg` about the optical
//! axis; at `release` the object is back on the table where it was. Near contact the fingers
//! come into the lower part of the image ([`hand_solids`]); they are nearer than the sensor's
//! minimum range, so the pixels they cover have no depth, like the parts of the object nearer
//! than the minimum range (the D400's stereo search finds no match there and returns 0).

use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

use exograsp_core::rng::Rng;
use exograsp_core::Intrinsics;
use serde::{Deserialize, Serialize};

use crate::approach::minimum_jerk;
use crate::error::{invalid, SimError};
use crate::geometry::{
    add, cross, dot, norm, normalize, scale, sub, Pose, Rot3, Shape, Solid, Vec3,
};
use crate::scene::{Range, Scene, LABEL_BACKGROUND};

/// Which protocol a sequence follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Protocol {
    /// Today's approach: ends 0.25–0.35 m from the object (the RSR protocol).
    #[default]
    Approach,
    /// The whole protocol: approach to contact, hold, lift and pronate, palm-down, release.
    Grasp,
    /// Reach to 0.25–0.35 m of the object, then pull back.
    Withdraw,
    /// A sweep across the table at grasp height that stops at no object.
    PassBy,
    /// A still hand resting near the objects.
    Rest,
}

/// Parses a count `N` or a range `MIN..MAX` of whole numbers (e.g. distractors: `3..5`).
pub fn parse_count_range(s: &str) -> Result<(usize, usize), String> {
    let num = |t: &str| {
        t.trim()
            .parse::<usize>()
            .map_err(|_| format!("expected N or MIN..MAX (whole numbers), got `{s}`"))
    };
    let (lo, hi) = match s.split_once("..").or_else(|| s.split_once('-')) {
        Some((a, b)) => (num(a)?, num(b)?),
        None => {
            let n = num(s)?;
            (n, n)
        }
    };
    if lo > hi {
        return Err(format!("MIN must not exceed MAX, got `{s}`"));
    }
    Ok((lo, hi))
}

impl Protocol {
    /// Every protocol, in documentation order.
    pub const ALL: [Protocol; 5] = [
        Protocol::Approach,
        Protocol::Grasp,
        Protocol::Withdraw,
        Protocol::PassBy,
        Protocol::Rest,
    ];

    /// The command-line name (`approach`, `grasp`, `withdraw`, `pass-by`, `rest`).
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Approach => "approach",
            Protocol::Grasp => "grasp",
            Protocol::Withdraw => "withdraw",
            Protocol::PassBy => "pass-by",
            Protocol::Rest => "rest",
        }
    }

    /// Whether a grasp is expected in a sequence of this protocol: only `grasp`. (`approach`
    /// sequences stop short of contact and are not scored for closes either way.)
    pub fn grasp_expected(self) -> bool {
        self == Protocol::Grasp
    }

    /// Whether the hand goes to one object (`approach`, `grasp`, `withdraw`); `pass-by` and
    /// `rest` approach none.
    pub fn approaches_an_object(self) -> bool {
        matches!(
            self,
            Protocol::Approach | Protocol::Grasp | Protocol::Withdraw
        )
    }
}

impl fmt::Display for Protocol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Protocol {
    type Err = SimError;

    fn from_str(s: &str) -> Result<Self, SimError> {
        let k = s.trim().to_ascii_lowercase().replace('_', "-");
        Protocol::ALL
            .into_iter()
            .find(|p| p.name() == k || (k == "passby" && *p == Protocol::PassBy))
            .ok_or_else(|| {
                invalid(
                    "protocol",
                    "one of approach, grasp, withdraw, pass-by, rest",
                    s,
                )
            })
    }
}

/// What the hand is doing in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Reaching towards the approached object.
    Approach,
    /// At the object, the fingers closing on it (the object still rests on the table).
    Contact,
    /// Holding the grasped object (the first 3 s of the protocol).
    Hold,
    /// Lifting the held object while rotating the hand 180° to palm-down.
    LiftPronate,
    /// Holding the object palm-down (the second 3 s).
    PalmDown,
    /// The hand opens; the object is back on the table.
    Release,
    /// Pulling the hand back from the object.
    Withdraw,
    /// Sweeping across the table past the objects.
    PassBy,
    /// A still hand near the objects.
    Rest,
}

impl Phase {
    /// Whether the approached object is in the hand (moves with the camera) in this phase.
    pub fn holding(self) -> bool {
        matches!(self, Phase::Hold | Phase::LiftPronate | Phase::PalmDown)
    }
}

/// Durations and distances of the protocols other than `approach` (ranges are drawn uniformly
/// per sequence; a range with min = max is a fixed value).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ProtocolConfig {
    /// Duration of the reach (`grasp`, `withdraw`), s. Default 4–7.
    pub reach_s: Range,
    /// Camera → object-centre distance at contact, m (raised where the object is too large for
    /// the camera to come that near, see [`contact_clearance_m`]). Default 0.11–0.13.
    pub contact_distance_m: Range,
    /// Time at contact while the fingers close, s. Default 0.5–1.
    pub contact_s: Range,
    /// Hold before the lift, s. Default 3 (the paper's protocol).
    pub hold_s: Range,
    /// Duration of the lift with pronation, s. Default 0.8–1.2.
    pub lift_s: Range,
    /// Height of the lift, m. Default 0.13–0.17.
    pub lift_m: Range,
    /// Pronation during the lift (roll about the optical axis), degrees. Default 180.
    pub pronation_deg: f64,
    /// Hold palm-down, s. Default 3 (the paper's protocol).
    pub palm_down_s: Range,
    /// Duration of the release (the hand opens), s. Default 1.
    pub release_s: Range,
    /// Nearest distance of a `withdraw` reach, m. Default 0.26–0.34 (inside 25–35 cm).
    pub withdraw_distance_m: Range,
    /// Pause at the nearest distance before pulling back, s. Default 0–0.5.
    pub withdraw_pause_s: Range,
    /// Duration of the pull-back, s. Default 1.5–3.
    pub withdraw_s: Range,
    /// Distance at the end of the pull-back, m. Default 0.65–0.8 (beyond 60 cm).
    pub withdraw_end_m: Range,
    /// Nearest camera → object-centre distance of a `pass-by` sweep, m. Default 0.26–0.39.
    pub pass_by_distance_m: Range,
    /// Camera height above the table top during a `pass-by`, m. Default 0.12–0.22.
    pub pass_by_height_m: Range,
    /// Mean speed of a `pass-by` sweep, m/s (it varies by ±20 % and never drops below 80 % of
    /// it). Default 0.15–0.35.
    pub pass_by_speed_m_s: Range,
    /// Duration of a `rest`, s. Default 4–8.
    pub rest_s: Range,
    /// Camera → nearest object-centre distance of a `rest`, m. Default 0.26–0.39.
    pub rest_distance_m: Range,
    /// Angle between the optical axis and the direction to the approached object at the start,
    /// degrees. Default 6–15.
    pub start_bearing_deg: Range,
    /// Fraction of the image height, from the bottom, the fingers cover when closed. Default 0.3.
    pub hand_occlusion: f64,
}

impl Default for ProtocolConfig {
    fn default() -> Self {
        Self {
            reach_s: Range::new(4.0, 7.0),
            contact_distance_m: Range::new(0.11, 0.13),
            contact_s: Range::new(0.5, 1.0),
            hold_s: Range::new(3.0, 3.0),
            lift_s: Range::new(0.8, 1.2),
            lift_m: Range::new(0.13, 0.17),
            pronation_deg: 180.0,
            palm_down_s: Range::new(3.0, 3.0),
            release_s: Range::new(1.0, 1.0),
            withdraw_distance_m: Range::new(0.26, 0.34),
            withdraw_pause_s: Range::new(0.0, 0.5),
            withdraw_s: Range::new(1.5, 3.0),
            withdraw_end_m: Range::new(0.65, 0.8),
            pass_by_distance_m: Range::new(0.26, 0.39),
            pass_by_height_m: Range::new(0.12, 0.22),
            pass_by_speed_m_s: Range::new(0.15, 0.35),
            rest_s: Range::new(4.0, 8.0),
            rest_distance_m: Range::new(0.26, 0.39),
            start_bearing_deg: Range::new(6.0, 15.0),
            hand_occlusion: 0.3,
        }
    }
}

/// Checks a range: finite, min ≤ max, within [lo, hi].
fn check_range(
    field: &'static str,
    r: &Range,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<(), SimError> {
    if !(r.min.is_finite() && r.max.is_finite()) {
        return Err(invalid(field, expected, format!("{}..{}", r.min, r.max)));
    }
    if r.min > r.max {
        return Err(invalid(
            field,
            "min <= max",
            format!("{}..{}", r.min, r.max),
        ));
    }
    if r.min < lo || r.max > hi {
        return Err(invalid(field, expected, format!("{}..{}", r.min, r.max)));
    }
    Ok(())
}

impl ProtocolConfig {
    /// Checks every field; errors name the field and what was expected.
    pub fn validate(&self) -> Result<(), SimError> {
        let dur = "a duration in 0..600 s (min <= max)";
        for (field, r) in [
            ("reach_s", &self.reach_s),
            ("contact_s", &self.contact_s),
            ("hold_s", &self.hold_s),
            ("lift_s", &self.lift_s),
            ("palm_down_s", &self.palm_down_s),
            ("release_s", &self.release_s),
            ("withdraw_pause_s", &self.withdraw_pause_s),
            ("withdraw_s", &self.withdraw_s),
            ("rest_s", &self.rest_s),
        ] {
            check_range(field, r, 0.0, 600.0, dur)?;
        }
        for (field, r) in [
            ("reach_s", &self.reach_s),
            ("lift_s", &self.lift_s),
            ("withdraw_s", &self.withdraw_s),
            ("rest_s", &self.rest_s),
        ] {
            if r.min <= 0.0 {
                return Err(invalid(
                    field,
                    "a duration > 0 s",
                    format!("{}..{}", r.min, r.max),
                ));
            }
        }
        check_range(
            "contact_distance_m",
            &self.contact_distance_m,
            0.05,
            0.3,
            "0.05..0.3 m",
        )?;
        check_range("lift_m", &self.lift_m, 0.0, 1.0, "0..1 m")?;
        if !(self.pronation_deg.is_finite() && (-360.0..=360.0).contains(&self.pronation_deg)) {
            return Err(invalid(
                "pronation_deg",
                "-360..360 degrees",
                self.pronation_deg,
            ));
        }
        for (field, r, lo, hi, expected) in [
            (
                "withdraw_distance_m",
                &self.withdraw_distance_m,
                0.1,
                2.0,
                "0.1..2 m",
            ),
            (
                "pass_by_distance_m",
                &self.pass_by_distance_m,
                0.1,
                2.0,
                "0.1..2 m",
            ),
            (
                "pass_by_height_m",
                &self.pass_by_height_m,
                0.05,
                1.0,
                "0.05..1 m",
            ),
            (
                "pass_by_speed_m_s",
                &self.pass_by_speed_m_s,
                0.02,
                3.0,
                "0.02..3 m/s",
            ),
            (
                "rest_distance_m",
                &self.rest_distance_m,
                0.1,
                2.0,
                "0.1..2 m",
            ),
        ] {
            check_range(field, r, lo, hi, expected)?;
        }
        check_range("withdraw_end_m", &self.withdraw_end_m, 0.1, 5.0, "0.1..5 m")?;
        if self.withdraw_end_m.min <= self.withdraw_distance_m.max {
            return Err(invalid(
                "withdraw_end_m",
                "a minimum above withdraw_distance_m's maximum (the hand pulls back)",
                format!("{}", self.withdraw_end_m.min),
            ));
        }
        if self.pass_by_height_m.max + 0.02 >= self.pass_by_distance_m.min {
            return Err(invalid(
                "pass_by_height_m",
                "a maximum at least 0.02 m below pass_by_distance_m's minimum",
                format!("{}", self.pass_by_height_m.max),
            ));
        }
        check_range(
            "start_bearing_deg",
            &self.start_bearing_deg,
            0.0,
            18.0,
            "0..18 degrees (the object stays in the 40° vertical field of view)",
        )?;
        if !(self.hand_occlusion.is_finite() && (0.0..=0.6).contains(&self.hand_occlusion)) {
            return Err(invalid("hand_occlusion", "0..0.6", self.hand_occlusion));
        }
        Ok(())
    }
}

/// A camera trajectory with the phase of each frame and what moves with the hand.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    /// `world_from_camera` per frame.
    pub poses: Vec<Pose>,
    /// Time of each frame, s.
    pub times_s: Vec<f64>,
    /// Phase of each frame.
    pub phases: Vec<Phase>,
    /// Per frame, the world motion applied to the approached object (`None`: it rests where it
    /// was placed).
    pub carried: Vec<Option<Pose>>,
    /// Per frame, the fraction of the image height the fingers cover (0 = out of view).
    pub hand_occlusion: Vec<f64>,
}

/// Sinusoid of random phase.
pub(crate) struct Sine {
    amp: f64,
    hz: f64,
    phase: f64,
}

impl Sine {
    pub(crate) fn draw(amp: f64, band: &Range, rng: &mut Rng) -> Self {
        Self {
            amp,
            hz: band.sample(rng),
            phase: TAU * rng.unit_f64(),
        }
    }
    pub(crate) fn at(&self, t: f64) -> f64 {
        self.amp * (TAU * self.hz * t + self.phase).sin()
    }
}

/// Tremor of the camera centre, sway of the gaze point and roll tremor.
pub(crate) struct HandNoise {
    tremor: Vec<Sine>,
    sway: Vec<Sine>,
    roll: Sine,
}

impl HandNoise {
    /// Draws the sinusoids (in the order `approach_sequence` always has).
    pub(crate) fn draw(
        tremor_mm: f64,
        tremor_hz: &Range,
        sway_mm: f64,
        sway_hz: &Range,
        tremor_roll_deg: f64,
        rng: &mut Rng,
    ) -> Self {
        let tremor = (0..3)
            .map(|_| Sine::draw(tremor_mm / 1000.0, tremor_hz, rng))
            .collect();
        let sway = (0..3)
            .map(|_| Sine::draw(sway_mm / 1000.0, sway_hz, rng))
            .collect();
        let roll = Sine::draw(tremor_roll_deg.to_radians(), tremor_hz, rng);
        Self { tremor, sway, roll }
    }
    /// Tremor of the camera centre at `t`, m.
    pub(crate) fn tremor(&self, t: f64) -> Vec3 {
        [
            self.tremor[0].at(t),
            self.tremor[1].at(t),
            self.tremor[2].at(t),
        ]
    }
    /// Sway of the gaze point at `t` scaled by `fade`, m (vertical sway is 0.3 of horizontal).
    pub(crate) fn sway(&self, t: f64, fade: f64) -> Vec3 {
        [
            self.sway[0].at(t) * fade,
            self.sway[1].at(t) * fade,
            self.sway[2].at(t) * fade * 0.3,
        ]
    }
    /// Roll tremor at `t`, rad.
    pub(crate) fn roll(&self, t: f64) -> f64 {
        self.roll.at(t)
    }
}

/// Unit vector from a point towards a camera looking at it from `azimuth_rad` (the horizontal
/// view direction) and `pitch_rad` below horizontal.
pub(crate) fn towards_camera(azimuth_rad: f64, pitch_rad: f64) -> Vec3 {
    let (sp, cp) = pitch_rad.sin_cos();
    let (sa, ca) = azimuth_rad.sin_cos();
    [-cp * ca, -cp * sa, sp]
}

/// A vector of length `len` perpendicular to the view direction `forward` (unit), at angle
/// `angle_rad` in the image plane.
pub(crate) fn lateral(forward: Vec3, len: f64, angle_rad: f64) -> Vec3 {
    let right = normalize(cross(forward, [0.0, 0.0, 1.0]));
    let up = cross(right, forward);
    let (s, c) = angle_rad.sin_cos();
    add(scale(right, len * c), scale(up, len * s))
}

/// How far the camera centre must stay from an object's centre, m: the farthest point of its
/// parts from its centre plus 2 cm.
pub fn contact_clearance_m(o: &crate::scene::PlacedObject) -> f64 {
    let c = o.spec.centre_height_m(o.lying);
    o.spec
        .parts(o.lying)
        .iter()
        .map(|(shape, p)| norm(sub(p.translation_m, [0.0, 0.0, c])) + shape.bounding_radius_m())
        .fold(0.0, f64::max)
        + 0.02
}

/// Phase boundaries: consecutive (phase, duration) pairs.
pub(crate) struct Timeline(pub(crate) Vec<(Phase, f64)>);

impl Timeline {
    pub(crate) fn total_s(&self) -> f64 {
        self.0.iter().map(|p| p.1).sum()
    }
    /// The phase at `t`, its index and the progress τ ∈ [0, 1] within it.
    pub(crate) fn at(&self, t: f64) -> (usize, Phase, f64) {
        let mut start = 0.0;
        for (k, &(phase, d)) in self.0.iter().enumerate() {
            if t < start + d || k + 1 == self.0.len() {
                let tau = if d > 0.0 {
                    ((t - start) / d).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                return (k, phase, tau);
            }
            start += d;
        }
        (0, Phase::Rest, 1.0)
    }
    /// Frames covering the timeline at `fps` (both ends included).
    pub(crate) fn frames(&self, fps: f64) -> usize {
        (self.total_s() * fps).floor() as usize + 1
    }
}

/// Everything a protocol trajectory needs from the sequence.
pub(crate) struct TrajectoryInput<'a> {
    pub scene: &'a Scene,
    pub approached_index: usize,
    pub fps: f64,
    pub start_distance_m: Range,
    pub start_pitch_deg: Range,
    pub end_pitch_deg: Range,
    pub protocol: Protocol,
    pub timing: &'a ProtocolConfig,
    /// Horizontal view direction at the start, rad (drawn by the caller).
    pub azimuth_rad: f64,
}

pub(crate) fn look(eye: Vec3, gaze: Vec3, roll: f64) -> Result<Pose, SimError> {
    Pose::look_at(eye, gaze, roll).ok_or_else(|| {
        invalid(
            "pitch",
            "not vertical (the camera roll is undefined)",
            "a vertical view",
        )
    })
}

/// Draws the trajectory of a `grasp`, `withdraw`, `pass-by` or `rest` sequence.
pub(crate) fn protocol_trajectory(
    input: &TrajectoryInput<'_>,
    noise: &HandNoise,
    rng: &mut Rng,
) -> Result<Trajectory, SimError> {
    match input.protocol {
        Protocol::Grasp | Protocol::Withdraw => reach_trajectory(input, noise, rng),
        Protocol::PassBy => pass_by_trajectory(input, noise, rng),
        Protocol::Rest => rest_trajectory(input, noise, rng),
        Protocol::Approach => Err(invalid(
            "protocol",
            "grasp, withdraw, pass-by or rest (approach has its own generator)",
            "approach",
        )),
    }
}

/// The hand while it holds the object (hold, lift and pronate, palm down, release), at `tau`
/// (0..1) into the phase: its lift, m, its roll, rad, and the hand's occlusion of the view.
/// The lift and the pronation follow a minimum-jerk profile; the release opens the fingers
/// halfway. Other phases are not holding ones: `(0, 0, occ_max)`.
pub(crate) fn holding_pose(
    phase: Phase,
    tau: f64,
    lift_m: f64,
    pronation_rad: f64,
    occ_max: f64,
) -> (f64, f64, f64) {
    match phase {
        Phase::LiftPronate => {
            let sl = minimum_jerk(tau);
            (lift_m * sl, pronation_rad * sl, occ_max)
        }
        Phase::PalmDown => (lift_m, pronation_rad, occ_max),
        Phase::Release => (
            lift_m,
            pronation_rad,
            occ_max * (1.0 - 0.5 * minimum_jerk(tau)),
        ),
        _ => (0.0, 0.0, occ_max),
    }
}

/// Fingers' share of the image for a hand at `distance_m` from an object while reaching, as a
/// fraction of the closed hand's: the preshape brings them into view from 0.3 m on, to half
/// of the closed hand's share at 0.12 m.
pub(crate) fn preshape(distance_m: f64) -> f64 {
    0.5 * minimum_jerk((0.3 - distance_m) / (0.3 - 0.12))
}

fn reach_trajectory(
    input: &TrajectoryInput<'_>,
    noise: &HandNoise,
    rng: &mut Rng,
) -> Result<Trajectory, SimError> {
    let t = input.timing;
    let o = &input.scene.objects[input.approached_index];
    let centre = o.centre_m();
    let d0 = input.start_distance_m.sample(rng);
    let p0 = input.start_pitch_deg.sample(rng).to_radians();
    let p1 = input.end_pitch_deg.sample(rng).to_radians();
    let bearing = t.start_bearing_deg.sample(rng).to_radians();
    let bearing_angle = TAU * rng.unit_f64();
    let roll0 = (2.0 * rng.unit_f64() - 1.0) * 5f64.to_radians();
    let reach_s = t.reach_s.sample(rng);
    let grasp = input.protocol == Protocol::Grasp;
    let timeline;
    let (d_near, lift_m, pronation, d_end, back_bearing_angle);
    if grasp {
        d_near = t.contact_distance_m.sample(rng).max(contact_clearance_m(o));
        lift_m = t.lift_m.sample(rng);
        pronation = t.pronation_deg.to_radians();
        d_end = d_near;
        back_bearing_angle = 0.0;
        timeline = Timeline(vec![
            (Phase::Approach, reach_s),
            (Phase::Contact, t.contact_s.sample(rng)),
            (Phase::Hold, t.hold_s.sample(rng)),
            (Phase::LiftPronate, t.lift_s.sample(rng)),
            (Phase::PalmDown, t.palm_down_s.sample(rng)),
            (Phase::Release, t.release_s.sample(rng)),
        ]);
    } else {
        d_near = t.withdraw_distance_m.sample(rng);
        lift_m = 0.0;
        pronation = 0.0;
        d_end = t.withdraw_end_m.sample(rng);
        back_bearing_angle = TAU * rng.unit_f64();
        let pause = t.withdraw_pause_s.sample(rng);
        timeline = Timeline(vec![
            (Phase::Approach, reach_s + pause),
            (Phase::Withdraw, t.withdraw_s.sample(rng)),
        ]);
    }
    let forward0 = scale(towards_camera(input.azimuth_rad, p0), -1.0);
    let offset0 = lateral(forward0, d0 * bearing.tan(), bearing_angle);
    let offset_back = lateral(forward0, d_end * bearing.tan(), back_bearing_angle);
    let occ_max = t.hand_occlusion;
    let frames = timeline.frames(input.fps);
    let mut out = Trajectory {
        poses: Vec::with_capacity(frames),
        times_s: Vec::with_capacity(frames),
        phases: Vec::with_capacity(frames),
        carried: Vec::with_capacity(frames),
        hand_occlusion: Vec::with_capacity(frames),
    };
    let mut attach: Option<Pose> = None;
    for i in 0..frames {
        let time = i as f64 / input.fps;
        let (_, phase, tau) = timeline.at(time);
        // Reach progress (the reach proper, without the withdraw pause).
        let s = minimum_jerk((time / reach_s).min(1.0));
        let (mut d, mut pitch) = (d0 + (d_near - d0) * s, p0 + (p1 - p0) * s);
        // The gaze turns onto the object during the first 70 % of the reach.
        let mut offset = scale(offset0, 1.0 - minimum_jerk(time / (0.7 * reach_s)));
        let (mut lift, mut roll) = (0.0, 0.0);
        let mut occ = occ_max * preshape(d);
        match phase {
            Phase::Approach => {}
            Phase::Contact => {
                let p = preshape(d_near);
                occ = occ_max * (p + (1.0 - p) * minimum_jerk(tau));
            }
            Phase::Hold | Phase::LiftPronate | Phase::PalmDown | Phase::Release => {
                (lift, roll, occ) = holding_pose(phase, tau, lift_m, pronation, occ_max);
            }
            Phase::Withdraw => {
                let sw = minimum_jerk(tau);
                d = d_near + (d_end - d_near) * sw;
                pitch = p1 + (p0 - p1) * sw;
                offset = scale(offset_back, sw);
                // The fingers of the preshape at the nearest point draw back out of view.
                occ = occ_max * preshape(d_near) * (1.0 - sw);
            }
            Phase::PassBy | Phase::Rest => {}
        }
        let fade = 1.0 - 0.7 * s;
        let eye = add(
            add(centre, scale(towards_camera(input.azimuth_rad, pitch), d)),
            add(noise.tremor(time), [0.0, 0.0, lift]),
        );
        let gaze = add(
            add(add(centre, offset), noise.sway(time, fade)),
            [0.0, 0.0, lift],
        );
        let pose = look(eye, gaze, roll0 + roll + noise.roll(time))?;
        let carried = if phase.holding() {
            let a = *attach.get_or_insert(pose);
            Some(pose.compose(&a.inverse()))
        } else {
            None
        };
        out.poses.push(pose);
        out.times_s.push(time);
        out.phases.push(phase);
        out.carried.push(carried);
        out.hand_occlusion.push(occ);
    }
    Ok(out)
}

fn pass_by_trajectory(
    input: &TrajectoryInput<'_>,
    noise: &HandNoise,
    rng: &mut Rng,
) -> Result<Trajectory, SimError> {
    let t = input.timing;
    let scene = input.scene;
    let table_z = scene.table.height_m;
    let distance = t.pass_by_distance_m.sample(rng);
    let z_cam = table_z + t.pass_by_height_m.sample(rng);
    let speed = t.pass_by_speed_m_s.sample(rng);
    let wobble_hz = 0.3 + 0.3 * rng.unit_f64();
    let wobble_phase = TAU * rng.unit_f64();
    let heading = input.azimuth_rad;
    let m = [heading.cos(), heading.sin(), 0.0];
    let n = [-heading.sin(), heading.cos(), 0.0];
    let roll0 = (2.0 * rng.unit_f64() - 1.0) * 5f64.to_radians();
    let centres: Vec<Vec3> = scene.objects.iter().map(|o| o.centre_m()).collect();
    // The line at lateral coordinate b passes every object at ≥ `distance`, the nearest at it.
    let b = centres
        .iter()
        .map(|c| {
            dot(*c, n)
                + (distance * distance - (z_cam - c[2]).powi(2))
                    .max(0.0)
                    .sqrt()
        })
        .fold(f64::NEG_INFINITY, f64::max);
    let along: Vec<f64> = centres.iter().map(|c| dot(*c, m)).collect();
    let lat_mean = centres.iter().map(|c| dot(*c, n)).sum::<f64>() / centres.len().max(1) as f64;
    let s_start = along.iter().copied().fold(f64::INFINITY, f64::min) - 0.45;
    let s_end = along.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.45;
    let duration = (s_end - s_start) / speed;
    let w = TAU * wobble_hz;
    one_phase(Phase::PassBy, duration, input.fps, |time| {
        // Speed v(1 + 0.2 sin(ωt + φ)) ≥ 0.8 v: s = v t + 0.2 v (cos φ − cos(ωt + φ)) / ω.
        let s = s_start
            + speed * time
            + 0.2 * speed * (wobble_phase.cos() - (w * time + wobble_phase).cos()) / w;
        let eye = add(
            add(scale(m, s), add(scale(n, b), [0.0, 0.0, z_cam])),
            noise.tremor(time),
        );
        let gaze = add(
            add(
                scale(m, s),
                add(scale(n, lat_mean), [0.0, 0.0, table_z + 0.03]),
            ),
            noise.sway(time, 1.0),
        );
        look(eye, gaze, roll0 + noise.roll(time))
    })
}

/// A trajectory of one phase lasting `duration_s`, the pose at time t given by `pose_at`;
/// nothing carried, no fingers in view.
fn one_phase(
    phase: Phase,
    duration_s: f64,
    fps: f64,
    mut pose_at: impl FnMut(f64) -> Result<Pose, SimError>,
) -> Result<Trajectory, SimError> {
    let frames = Timeline(vec![(phase, duration_s)]).frames(fps);
    let times_s: Vec<f64> = (0..frames).map(|i| i as f64 / fps).collect();
    Ok(Trajectory {
        poses: times_s
            .iter()
            .map(|&t| pose_at(t))
            .collect::<Result<_, _>>()?,
        times_s,
        phases: vec![phase; frames],
        carried: vec![None; frames],
        hand_occlusion: vec![0.0; frames],
    })
}

fn rest_trajectory(
    input: &TrajectoryInput<'_>,
    noise: &HandNoise,
    rng: &mut Rng,
) -> Result<Trajectory, SimError> {
    let t = input.timing;
    let scene = input.scene;
    let centre = scene.objects[input.approached_index].centre_m();
    let roll0 = (2.0 * rng.unit_f64() - 1.0) * 5f64.to_radians();
    let duration = t.rest_s.sample(rng);
    let min_distance = t.rest_distance_m.min;
    let mut found = None;
    for attempt in 0..crate::scene::PLACEMENT_ATTEMPTS {
        let azimuth = if attempt == 0 {
            input.azimuth_rad
        } else {
            TAU * rng.unit_f64()
        };
        let d = t.rest_distance_m.sample(rng);
        let pitch = input.end_pitch_deg.sample(rng).to_radians();
        let eye = add(centre, scale(towards_camera(azimuth, pitch), d));
        // No other object nearer than the range's minimum (with 3 mm for the tremor) and the
        // camera outside every object.
        let ok = scene.objects.iter().all(|o| {
            let dist = norm(sub(eye, o.centre_m()));
            dist >= min_distance + 0.003 && dist >= contact_clearance_m(o)
        });
        if ok {
            let bearing = 0.5 * t.start_bearing_deg.sample(rng).to_radians();
            let forward = scale(towards_camera(azimuth, pitch), -1.0);
            found = Some((
                eye,
                lateral(forward, d * bearing.tan(), TAU * rng.unit_f64()),
            ));
            break;
        }
    }
    let (eye0, offset) = found.ok_or_else(|| {
        invalid(
            "rest_distance_m",
            "a distance range at which the hand can rest without another object nearer",
            format!("{}..{}", t.rest_distance_m.min, t.rest_distance_m.max),
        )
    })?;
    one_phase(Phase::Rest, duration, input.fps, |time| {
        let eye = add(eye0, noise.tremor(time));
        let gaze = add(add(centre, offset), noise.sway(time, 1.0));
        look(eye, gaze, roll0 + noise.roll(time))
    })
}

/// The fingers in the camera frame covering the lower `fraction` of the image (0: none): four
/// capped cylinders of radius 9 mm along the optical axis, 3–10 cm in front of the camera, side
/// by side across the image, the tops of their far ends (the highest point each shows) at the
/// row `(1 − fraction)·height`. World frame, for a camera at `world_from_camera`; labelled as
/// background (neither table nor object).
pub fn hand_solids(world_from_camera: &Pose, fraction: f64, intr: &Intrinsics) -> Vec<Solid> {
    if fraction.is_nan() || fraction <= 0.0 {
        return Vec::new();
    }
    const RADIUS_M: f64 = 0.009;
    const NEAR_M: f64 = 0.03;
    const HALF_LENGTH_M: f64 = 0.035;
    let far_m = NEAR_M + 2.0 * HALF_LENGTH_M;
    // The top of a finger's far end sits on the ray through row v_top.
    let v_top = (1.0 - fraction.min(1.0)) * f64::from(intr.height);
    let y = (v_top - intr.cy) / intr.fy * far_m + RADIUS_M;
    let z = NEAR_M + HALF_LENGTH_M;
    [-0.03, -0.01, 0.01, 0.03]
        .iter()
        .enumerate()
        .map(|(k, &x)| {
            // Fingers of slightly different lengths (the middle ones longest).
            let curl = if k == 1 || k == 2 { 0.0 } else { 0.002 };
            let camera_from_finger = Pose {
                rotation: Rot3::IDENTITY,
                translation_m: [x, y + curl, z],
            };
            Solid {
                shape: Shape::CappedCylinder {
                    radius_m: RADIUS_M,
                    half_height_m: HALF_LENGTH_M,
                },
                pose: world_from_camera.compose(&camera_from_finger),
                label: LABEL_BACKGROUND,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalogue::object_by_name;
    use crate::geometry::norm;
    use crate::{d415_intrinsics, ApproachConfig, ApproachSpec, SceneConfig, SensorModel};

    fn spec(
        protocol: Protocol,
        object: &str,
        seed: u64,
        distractors: (usize, usize),
    ) -> ApproachSpec {
        ApproachSpec {
            scene: SceneConfig {
                min_objects: 1,
                ..SceneConfig::default()
            },
            approach: ApproachConfig {
                protocol,
                distractors,
                ..ApproachConfig::default()
            },
            sensor: SensorModel::d415(),
            intrinsics: d415_intrinsics(160, 120).unwrap(),
            min_visible_px: 60,
            seed,
            approached: vec![object_by_name(object).unwrap()],
        }
    }

    /// Camera → object-centre distance per frame, mm.
    fn distances_mm(seq: &crate::ApproachSequence, k: usize) -> Vec<f64> {
        (0..seq.poses.len())
            .map(|i| {
                let c = seq.scene.objects[k].centre_m();
                let c = seq.carried(i).map_or(c, |m| m.transform_point(c));
                1000.0 * norm(sub(seq.poses[i].translation_m, c))
            })
            .collect()
    }

    fn nearest_mm(seq: &crate::ApproachSequence) -> Vec<f64> {
        (0..seq.scene.objects.len())
            .map(|k| distances_mm(seq, k))
            .reduce(|a, b| a.iter().zip(&b).map(|(x, y)| x.min(*y)).collect())
            .unwrap()
    }

    #[test]
    fn protocol_names_parse_and_unknown_ones_are_named() {
        for p in Protocol::ALL {
            assert_eq!(p.name().parse::<Protocol>().unwrap(), p);
        }
        assert_eq!("pass_by".parse::<Protocol>().unwrap(), Protocol::PassBy);
        let e = "hover".parse::<Protocol>().unwrap_err().to_string();
        assert!(
            e.contains("protocol") && e.contains("pass-by") && e.contains("hover"),
            "{e}"
        );
        assert!(Protocol::Grasp.grasp_expected());
        assert!(Protocol::ALL
            .iter()
            .filter(|p| **p != Protocol::Grasp)
            .all(|p| !p.grasp_expected()));
    }

    #[test]
    fn grasp_goes_to_contact_holds_lifts_pronates_and_releases_in_order() {
        let s = spec(Protocol::Grasp, "banana", 3, (0, 0));
        let seq = s.sequence(0).unwrap();
        let k = seq.approached_index;
        let d = distances_mm(&seq, k);
        assert!(d[0] > 650.0, "start {}", d[0]);
        let min = d.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(min <= 130.0, "nearest {min} mm");
        // Phases appear once each, in the protocol's order.
        let mut order = seq.phases.clone();
        order.dedup();
        assert_eq!(
            order,
            [
                Phase::Approach,
                Phase::Contact,
                Phase::Hold,
                Phase::LiftPronate,
                Phase::PalmDown,
                Phase::Release
            ]
        );
        let count = |p: Phase| seq.phases.iter().filter(|&&q| q == p).count();
        // 3 s holds at 10 fps, the lift about 1 s.
        assert!(
            (29..=31).contains(&count(Phase::Hold)),
            "{}",
            count(Phase::Hold)
        );
        assert!((29..=31).contains(&count(Phase::PalmDown)));
        assert!((7..=13).contains(&count(Phase::LiftPronate)));
        // Times at 10 fps; the held object is carried exactly while holding.
        for (i, t) in seq.times_s.iter().enumerate() {
            assert!((t - i as f64 / 10.0).abs() < 1e-12);
            assert_eq!(
                seq.carried(i).is_some(),
                seq.phase(i).holding(),
                "frame {i}"
            );
        }
        // Lifted by 13–17 cm and rolled by 180° about the optical axis between the hold and
        // palm-down.
        let first = |p: Phase| seq.phases.iter().position(|&q| q == p).unwrap();
        let (h, pd) = (first(Phase::Hold), first(Phase::PalmDown) + 5);
        let rise = seq.poses[pd].translation_m[2] - seq.poses[h].translation_m[2];
        assert!((0.12..=0.18).contains(&rise), "lift {rise} m");
        let x_h = seq.poses[h].rotation.column(0);
        let x_p = seq.poses[pd].rotation.column(0);
        assert!(
            dot(x_h, x_p) < -0.95,
            "camera x after pronation {x_p:?} vs {x_h:?}"
        );
    }

    #[test]
    fn the_held_object_stays_fixed_in_the_camera_while_the_table_recedes() {
        // A sensor that sees down to 2 cm, so the held object has depth pixels to check.
        let mut s = spec(Protocol::Grasp, "cup", 5, (0, 0));
        s.sensor.min_range_m = 0.02;
        let seq = s.sequence(0).unwrap();
        let k = seq.approached_index;
        let label = crate::scene::object_label(k);
        let held: Vec<usize> = (0..seq.poses.len())
            .filter(|&i| matches!(seq.phase(i), Phase::LiftPronate | Phase::PalmDown))
            .collect();
        let (a, b) = (held[0], *held.last().unwrap());
        let fa = s.frame(0, &seq, a).unwrap();
        let fb = s.frame(0, &seq, b).unwrap();
        // Ground truth: the object's centre in camera coordinates does not move.
        let ca = fa.truth.objects[k].centre_mm;
        let cb = fb.truth.objects[k].centre_mm;
        assert!(norm(sub(ca, cb)) < 1e-6, "{ca:?} vs {cb:?}");
        assert!(fb.truth.sequence.as_ref().unwrap().held);
        // Measured: the object's pixels and their centroid agree up to noise and dropouts.
        let centroid = |f: &crate::Frame| {
            let intr = &s.intrinsics;
            let w = intr.width as usize;
            let (mut n, mut sum) = (0.0, [0.0; 3]);
            for (i, (&dz, &l)) in f.depth.data.iter().zip(&f.label).enumerate() {
                if l == label {
                    let z = f64::from(dz);
                    let (u, v) = ((i % w) as f64, (i / w) as f64);
                    sum = add(
                        sum,
                        [(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z],
                    );
                    n += 1.0;
                }
            }
            (n, scale(sum, 1.0 / n))
        };
        let (na, ma) = centroid(&fa);
        let (nb, mb) = centroid(&fb);
        assert!(na > 300.0 && (na - nb).abs() < 0.1 * na, "{na} vs {nb} px");
        assert!(norm(sub(ma, mb)) < 3.0, "centroid {ma:?} vs {mb:?} mm");
        // The table recedes: the camera rises above it.
        let rise = fb.truth.camera.height_above_table_m - fa.truth.camera.height_above_table_m;
        assert!(rise > 0.12, "table receded by {rise} m");
    }

    #[test]
    fn near_contact_the_camera_is_blinded_and_the_fingers_cover_the_bottom() {
        let s = spec(Protocol::Grasp, "apple", 8, (0, 0));
        let seq = s.sequence(0).unwrap();
        let i = seq.phases.iter().position(|&p| p == Phase::Hold).unwrap();
        let f = s.frame(0, &seq, i).unwrap();
        let k = seq.approached_index;
        // The apple at ~12 cm is nearer than the D415's minimum range: no depth, not visible.
        assert_eq!(f.truth.objects[k].measured_px, 0);
        assert_eq!(f.truth.objects[k].visible_px, 0);
        let sq = f.truth.sequence.as_ref().unwrap();
        assert_eq!(sq.phase, Phase::Hold);
        assert!(sq.camera_to_object_mm < 140.0);
        assert!((sq.hand_occlusion - 0.3).abs() < 1e-12);
        // The bottom 30 % of the image is covered by the fingers: no depth there.
        let (w, h) = (160usize, 120usize);
        let bottom = &f.depth.data[(h - 30) * w..];
        let valid = bottom.iter().filter(|&&d| d != 0).count();
        assert!(
            valid < bottom.len() / 10,
            "{valid} of {} valid",
            bottom.len()
        );
        // Far from contact the fingers are out of view.
        assert_eq!(seq.hand_occlusion(0), 0.0);
    }

    #[test]
    fn whole_protocol_truth_gives_the_near_surface_and_the_size() {
        // The softball (a 96 mm sphere): its surface is its centre distance less 48 mm, held or
        // not.
        let s = spec(Protocol::Grasp, "softball", 4, (0, 0));
        let seq = s.sequence(0).unwrap();
        for f in [0, seq.poses.len() / 2, seq.poses.len() - 1] {
            let t = s.frame(0, &seq, f).unwrap().truth.sequence.unwrap();
            let near = t.near_surface_mm.unwrap();
            assert!(
                (near - (t.camera_to_object_mm - 48.0)).abs() < 1e-3,
                "frame {f}: {near}"
            );
            assert_eq!(t.object_extent_mm, Some([96.0, 96.0, 96.0]));
        }
        // A box: the near surface is nearer than the centre by at most its half diagonal.
        let s = spec(Protocol::Withdraw, "small_storage_box", 5, (0, 0));
        let seq = s.sequence(0).unwrap();
        let t = s.frame(0, &seq, 10).unwrap().truth.sequence.unwrap();
        let e = t.object_extent_mm.unwrap();
        let half_diagonal = 0.5 * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        let gap = t.camera_to_object_mm - t.near_surface_mm.unwrap();
        assert!(
            gap > 0.0 && gap <= half_diagonal + 1e-6,
            "{gap} vs {half_diagonal}"
        );
        // The RSR approach sets keep their files as they were.
        let s = spec(Protocol::Approach, "softball", 4, (0, 0));
        let seq = s.sequence(0).unwrap();
        let t = s.frame(0, &seq, 0).unwrap().truth.sequence.unwrap();
        assert_eq!((t.near_surface_mm, t.object_extent_mm), (None, None));
    }

    #[test]
    fn every_object_can_be_grasped() {
        for (n, o) in crate::CATALOGUE.iter().enumerate() {
            let s = spec(Protocol::Grasp, o.name, 100 + n as u64, (0, 0));
            let seq = s.sequence(0).unwrap();
            let k = seq.approached_index;
            let min = distances_mm(&seq, k)
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            let clearance = 1000.0 * contact_clearance_m(&seq.scene.objects[k]);
            assert!(min <= 130f64.max(clearance + 3.0), "{}: {min} mm", o.name);
            assert!(min >= clearance - 3.0, "{}: inside at {min} mm", o.name);
            eprintln!(
                "{}: nearest {min:.0} mm, clearance {clearance:.0} mm",
                o.name
            );
        }
    }

    #[test]
    fn withdraw_reaches_to_25_35_cm_and_pulls_back_beyond_60_cm() {
        for seed in 0..20 {
            let s = spec(Protocol::Withdraw, "pear", seed, (0, 2));
            let seq = s.sequence(0).unwrap();
            let d = distances_mm(&seq, seq.approached_index);
            let min = d.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(
                (250.0..=350.0).contains(&min),
                "seed {seed}: nearest {min} mm"
            );
            assert!(
                *d.last().unwrap() >= 600.0,
                "seed {seed}: end {:?}",
                d.last()
            );
            let mut order = seq.phases.clone();
            order.dedup();
            assert_eq!(order, [Phase::Approach, Phase::Withdraw]);
            // The preshaped fingers come and go smoothly.
            for w in seq.hand_occlusion.windows(2) {
                assert!((w[1] - w[0]).abs() < 0.05, "seed {seed}: {w:?}");
            }
            // Gone by the end (the last frame falls within 0.1 s of the pull-back's end).
            assert!(*seq.hand_occlusion.last().unwrap() < 1e-3);
            assert!(seq.carried.iter().all(Option::is_none));
        }
    }

    #[test]
    fn pass_by_never_stops_and_passes_the_objects_at_grasp_distance() {
        for seed in 0..20 {
            for tremor_mm in [0.0, 1.5] {
                let mut s = spec(Protocol::PassBy, "orange", seed, (1, 3));
                s.approach.tremor_mm = tremor_mm;
                let seq = s.sequence(0).unwrap();
                assert!(seq.phases.iter().all(|&p| p == Phase::PassBy));
                assert_eq!(seq.approached(), None);
                // Speed between frames: ≥ 80 % of the slowest mean speed (0.15 m/s) without
                // tremor; tremor (≤ 2.6 mm per frame each way) cannot bring it near a stop.
                let floor = if tremor_mm == 0.0 {
                    0.8 * 0.15 - 1e-9
                } else {
                    0.06
                };
                for w in seq.poses.windows(2) {
                    let v = norm(sub(w[1].translation_m, w[0].translation_m)) * 10.0;
                    assert!(v >= floor, "seed {seed}: {v} m/s");
                }
                let near = nearest_mm(&seq);
                let min = near.iter().copied().fold(f64::INFINITY, f64::min);
                assert!(
                    (250.0..=400.0).contains(&min),
                    "seed {seed}: nearest {min} mm"
                );
            }
        }
    }

    #[test]
    fn rest_is_a_still_hand_near_the_objects() {
        for seed in 0..20 {
            let s = spec(Protocol::Rest, "plum", seed, (0, 3));
            let seq = s.sequence(0).unwrap();
            assert!(seq.poses.len() >= 41, "{} frames", seq.poses.len());
            assert!(seq.phases.iter().all(|&p| p == Phase::Rest));
            let p0 = seq.poses[0].translation_m;
            for p in &seq.poses {
                assert!(norm(sub(p.translation_m, p0)) < 0.006, "the hand moved");
            }
            for d in nearest_mm(&seq) {
                assert!((250.0..=400.0).contains(&d), "seed {seed}: {d} mm");
            }
        }
        // Its truth names no approached object and expects no grasp.
        let s = spec(Protocol::Rest, "plum", 1, (2, 2));
        let seq = s.sequence(0).unwrap();
        let t = s.frame(0, &seq, 3).unwrap().truth.sequence.unwrap();
        assert_eq!((t.approached_object, t.approached_label), (None, None));
        assert!(!t.grasp_expected && t.phase == Phase::Rest);
        let nearest = nearest_mm(&seq)[3];
        assert!((t.camera_to_object_mm - nearest).abs() < 1e-6);
    }

    #[test]
    fn the_approached_object_is_not_the_nearest_at_the_start_on_many_seeds() {
        let objects = [
            "banana",
            "cup",
            "softball",
            "small_storage_box",
            "peach_can",
        ];
        for seed in 0..40 {
            let protocol = [Protocol::Grasp, Protocol::Withdraw, Protocol::Approach][seed % 3];
            let mut s = spec(protocol, objects[seed % objects.len()], seed as u64, (2, 4));
            s.approach.approached_not_nearest = true;
            let seq = s.sequence(0).unwrap();
            let f = s.frame(0, &seq, 0).unwrap();
            let t = f.truth.target.as_ref().map(|t| t.index);
            assert!(
                t.is_some() && t != Some(seq.approached_index),
                "seed {seed}: {t:?}"
            );
            assert!((3..=5).contains(&seq.scene.objects.len()));
            let st = f.truth.sequence.unwrap();
            assert_eq!(st.approached_object, Some(seq.approached_index));
            // The hand reaches past the nearer objects without going through them.
            if protocol != Protocol::Approach {
                assert!(seq.camera_clear(), "seed {seed}");
            }
        }
    }

    #[test]
    fn clutter_of_3_to_5_objects_draws_for_every_object() {
        for (n, o) in crate::CATALOGUE.iter().enumerate() {
            for (seed, protocol) in [(0, Protocol::Grasp), (1, Protocol::Withdraw)] {
                let mut s = spec(protocol, o.name, 1000 + 2 * n as u64 + seed, (2, 4));
                s.approach.approached_not_nearest = true;
                let seq = s.sequence(0).unwrap_or_else(|e| panic!("{}: {e}", o.name));
                assert!(seq.camera_clear());
                assert!(s.start_target(&seq).unwrap().is_some());
            }
        }
    }

    #[test]
    fn sequences_are_deterministic_by_seed_and_vary_across_seeds() {
        let a = spec(Protocol::Grasp, "cup", 11, (1, 2))
            .sequence(0)
            .unwrap();
        let b = spec(Protocol::Grasp, "cup", 11, (1, 2))
            .sequence(0)
            .unwrap();
        assert_eq!(a, b);
        let lengths: std::collections::BTreeSet<usize> = (0..8)
            .map(|seed| {
                spec(Protocol::Grasp, "cup", seed, (0, 0))
                    .sequence(0)
                    .unwrap()
                    .poses
                    .len()
            })
            .collect();
        assert!(lengths.len() >= 4, "{lengths:?}");
        // The approached object starts off the image centre (the start bearing, 6–15°).
        for seed in 0..10 {
            let s = spec(Protocol::Grasp, "cup", seed, (0, 0));
            let seq = s.sequence(0).unwrap();
            let c = s.frame(0, &seq, 0).unwrap().truth.objects[seq.approached_index].centre_mm;
            let off_deg = c[0].hypot(c[1]).atan2(c[2]).to_degrees();
            assert!((4.0..=17.0).contains(&off_deg), "seed {seed}: {off_deg}°");
        }
        let f1 = spec(Protocol::Withdraw, "cup", 2, (0, 0));
        let s1 = f1.sequence(0).unwrap();
        assert_eq!(f1.frame(0, &s1, 4).unwrap(), f1.frame(0, &s1, 4).unwrap());
    }

    #[test]
    fn bad_protocol_parameters_name_the_field() {
        let bad = |f: &dyn Fn(&mut ProtocolConfig)| {
            let mut c = ProtocolConfig::default();
            f(&mut c);
            c.validate().unwrap_err().to_string()
        };
        let e = bad(&|c| c.hold_s = Range::new(-1.0, -1.0));
        assert!(e.contains("hold_s") && e.contains("0..600 s"), "{e}");
        let e = bad(&|c| c.reach_s = Range::new(6.0, 4.0));
        assert!(e.contains("reach_s") && e.contains("min <= max"), "{e}");
        let e = bad(&|c| c.lift_s = Range::new(0.0, 0.0));
        assert!(e.contains("lift_s") && e.contains("> 0"), "{e}");
        let e = bad(&|c| c.withdraw_end_m = Range::new(0.3, 0.4));
        assert!(e.contains("withdraw_end_m"), "{e}");
        let e = bad(&|c| c.palm_down_s = Range::new(f64::NAN, 3.0));
        assert!(e.contains("palm_down_s"), "{e}");
        let e = bad(&|c| c.hand_occlusion = 2.0);
        assert!(e.contains("hand_occlusion"), "{e}");
        let cfg = ApproachConfig {
            protocol: Protocol::Grasp,
            approached_not_nearest: true,
            ..ApproachConfig::default()
        };
        let e = cfg.validate().unwrap_err().to_string();
        assert!(
            e.contains("approached_not_nearest") && e.contains("distractor"),
            "{e}"
        );
        let cfg = ApproachConfig {
            protocol: Protocol::PassBy,
            approached_not_nearest: true,
            distractors: (2, 2),
            ..ApproachConfig::default()
        };
        assert!(cfg
            .validate()
            .unwrap_err()
            .to_string()
            .contains("approached_not_nearest"));
    }
}
