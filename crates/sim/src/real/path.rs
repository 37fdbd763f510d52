//! The wrist camera's paths through a real capture, for every protocol, and the paths a real
//! hand could not take.
//!
//! The protocols and phases are the simulator's ([`crate::protocol`]): `grasp` (reach, contact,
//! hold 3 s, lift and pronate 180°, hold palm-down 3 s, release), `withdraw`, `pass-by`, `rest`,
//! with the same hand tremor, sway and fingers. What differs is where the hand goes:
//!
//! - **Where it comes from.** The capture saw one side of the scene, so the hand comes from that
//!   side: the last approach direction (object → camera) lies within `view_cone_deg` of the
//!   direction from the object to the capture's camera, at a pitch in `pitch_deg`; the reach
//!   starts `start_distance_m` from the object's centre, its gaze off the object by the drawn
//!   start bearing.
//! - **Where it stops** (`grasp`): with the camera `stand_off_m` (8–20 cm) from the **nearest
//!   captured point** of the object, whatever its size; how it stops is drawn ([`Stop`]).
//! - **How fast**: the reach lasts `timing.reach_s` (a minimum-jerk profile, whose peak speed is
//!   1.875 × the mean).
//! - `withdraw` reaches to `withdraw_near_m` from the surface and pulls back; `pass-by` sweeps
//!   across the scene on the capture's side at `pass_by_near_m` from the nearest surface;
//!   `rest` holds still at `rest_near_m` from the nearest surface.
//!
//! A path is rejected ([`Reject`]) when the camera comes within `hand_radius_m` of an object's
//! occupancy prism (another object's, or the approached one's before contact) or of the
//! background, or goes below the table top; and, in the reach, when the line of sight from the
//! camera to the point the hand is aimed at (the approached object's captured point nearest to
//! the camera at the end of the reach) passes through another object's prism. The view
//! test (unseen space) is the renderer's ([`crate::real::splat::unseen_share`]), applied by
//! [`crate::real::RealSpec`].

use std::f64::consts::TAU;

use exograsp_core::rng::Rng;
use serde::Serialize;

use crate::approach::{minimum_jerk, ApproachConfig};
use crate::error::{invalid, SimError};
use crate::geometry::{add, dot, norm, normalize, scale, sub, Pose, Vec3};
use crate::protocol::{
    holding_pose, lateral, look, preshape, towards_camera, HandNoise, Phase, Protocol, Timeline,
    Trajectory,
};
use crate::real::capture::Capture;
use crate::scene::Range;

/// How the hand comes to rest at the object it grasps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// One minimum-jerk reach to the stand-off.
    Smooth,
    /// The reach ends 2–5 cm short; the hand creeps the rest in 1–2.5 s.
    Creep,
    /// The reach goes 1–2 cm too far (never nearer than 7 cm) and comes back in 0.3–0.6 s.
    Overshoot,
    /// The reach ends 3–8 cm short, waits 0.3–1 s, and goes on to the stand-off in 0.6–1.2 s.
    Pause,
}

impl Stop {
    /// Every kind, drawn uniformly.
    pub const ALL: [Stop; 4] = [Stop::Smooth, Stop::Creep, Stop::Overshoot, Stop::Pause];
}

/// How the paths through a real capture are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RealConfig {
    /// Protocol, frame rate, durations (`timing`), tremor and sway, as for the simulator.
    pub approach: ApproachConfig,
    /// Camera → nearest captured point of the object at contact, m. Default 0.08–0.20.
    pub stand_off_m: Range,
    /// Camera → object centre at the start, m. Default 0.6–0.9.
    pub start_distance_m: Range,
    /// Largest angle between the last approach direction and the capture's, degrees. Default 35.
    pub view_cone_deg: f64,
    /// Pitch of the last approach direction below horizontal, degrees. Default 20–80.
    pub pitch_deg: Range,
    /// Nearest camera → surface distance of a withdraw, m. Default 0.15–0.30.
    pub withdraw_near_m: Range,
    /// Nearest camera → surface distance of a pass-by, m. Default 0.15–0.30.
    pub pass_by_near_m: Range,
    /// Camera → nearest surface of a rest, m. Default 0.15–0.35.
    pub rest_near_m: Range,
    /// The hand around the camera: the camera stays this far from every object's prism and
    /// from the background, m. Default 0.04.
    pub hand_radius_m: f64,
    /// Largest share of a view's rays through space the capture never saw. Default 0.25.
    pub max_unseen_share: f64,
}

impl Default for RealConfig {
    fn default() -> Self {
        Self {
            approach: ApproachConfig {
                protocol: Protocol::Grasp,
                timing: crate::protocol::ProtocolConfig {
                    reach_s: Range::new(2.5, 7.0),
                    ..Default::default()
                },
                ..ApproachConfig::default()
            },
            stand_off_m: Range::new(0.08, 0.20),
            start_distance_m: Range::new(0.6, 0.9),
            view_cone_deg: 35.0,
            pitch_deg: Range::new(20.0, 80.0),
            withdraw_near_m: Range::new(0.15, 0.30),
            pass_by_near_m: Range::new(0.15, 0.30),
            rest_near_m: Range::new(0.15, 0.35),
            hand_radius_m: 0.04,
            max_unseen_share: 0.25,
        }
    }
}

impl RealConfig {
    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.approach.protocol == Protocol::Approach {
            return Err(invalid(
                "protocol",
                "grasp, withdraw, pass-by or rest for a real capture (the whole protocol: \
                 `grasp` reaches to contact)",
                "approach",
            ));
        }
        self.approach.timing.validate()?;
        let fps = self.approach.fps;
        if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
            return Err(invalid("fps", "a value in (0, 1000] Hz", fps));
        }
        let check = |field: &'static str, r: &Range, lo: f64, hi: f64, expected: &'static str| {
            if r.min.is_finite()
                && r.max.is_finite()
                && r.min <= r.max
                && r.min >= lo
                && r.max <= hi
            {
                Ok(())
            } else {
                Err(invalid(field, expected, format!("{}..{}", r.min, r.max)))
            }
        };
        check("stand_off_m", &self.stand_off_m, 0.05, 0.5, "0.05..0.5 m")?;
        check(
            "start_distance_m",
            &self.start_distance_m,
            0.3,
            3.0,
            "0.3..3 m",
        )?;
        check("pitch_deg", &self.pitch_deg, 5.0, 89.0, "5..89 degrees")?;
        check(
            "withdraw_near_m",
            &self.withdraw_near_m,
            0.05,
            1.0,
            "0.05..1 m",
        )?;
        check(
            "pass_by_near_m",
            &self.pass_by_near_m,
            0.05,
            1.0,
            "0.05..1 m",
        )?;
        check("rest_near_m", &self.rest_near_m, 0.05, 1.0, "0.05..1 m")?;
        if self.start_distance_m.min <= self.withdraw_near_m.max + 0.1 {
            return Err(invalid(
                "start_distance_m",
                "a minimum at least 0.1 m beyond withdraw_near_m's maximum",
                self.start_distance_m.min,
            ));
        }
        if !(self.view_cone_deg.is_finite() && (1.0..=90.0).contains(&self.view_cone_deg)) {
            return Err(invalid(
                "view_cone_deg",
                "1..90 degrees",
                self.view_cone_deg,
            ));
        }
        if !(self.hand_radius_m.is_finite() && (0.0..0.15).contains(&self.hand_radius_m)) {
            return Err(invalid("hand_radius_m", "0..0.15 m", self.hand_radius_m));
        }
        if !(self.max_unseen_share.is_finite() && (0.0..=1.0).contains(&self.max_unseen_share)) {
            return Err(invalid("max_unseen_share", "0..1", self.max_unseen_share));
        }
        Ok(())
    }
}

/// A drawn path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RealPath {
    /// Index of the object the path is drawn around (approached in `grasp` and `withdraw`).
    pub object: usize,
    /// The protocol.
    pub protocol: Protocol,
    /// Poses, times, phases, the carried motion and the fingers per frame.
    pub trajectory: Trajectory,
    /// `grasp`: camera → nearest point at contact; `withdraw`: at the nearest point of the
    /// reach; `pass-by`, `rest`: to the nearest object's surface, m.
    pub near_m: f64,
    /// `grasp`: how the hand stopped.
    pub stop: Option<Stop>,
    /// Angle between the last approach direction and the capture's, degrees.
    pub view_angle_deg: f64,
    /// Duration of the reach (`grasp`, `withdraw`), s.
    pub reach_s: Option<f64>,
}

/// Why a path was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reject {
    /// The camera would go through an object (within the hand's radius of its prism).
    ThroughObject,
    /// … through the background (a wall, a bin's side).
    ThroughBackground,
    /// … below the table top.
    BelowTable,
    /// Another object blocks the line of sight to the point of the approached one the hand is
    /// aimed at, during the reach.
    LineOfSight,
    /// A view shows too much space the capture never saw.
    Unseen,
    /// No approach direction within the view cone has room for the stand-off.
    NoRoom,
    /// Rest: no place where the drawn object is the nearest.
    NoRestPlace,
}

impl Reject {
    /// Its name in the manifest.
    pub fn name(self) -> &'static str {
        match self {
            Reject::ThroughObject => "through_object",
            Reject::ThroughBackground => "through_background",
            Reject::BelowTable => "below_table",
            Reject::LineOfSight => "line_of_sight",
            Reject::Unseen => "unseen",
            Reject::NoRoom => "no_room",
            Reject::NoRestPlace => "no_rest_place",
        }
    }
}

/// Draws a path of `cfg`'s protocol around object `k` of `cap` (geometric checks included; the
/// view test is the caller's).
pub fn draw_path(
    cap: &Capture,
    k: usize,
    cfg: &RealConfig,
    rng: &mut Rng,
) -> Result<RealPath, Reject> {
    let a = &cfg.approach;
    let noise = HandNoise::draw(
        a.tremor_mm,
        &a.tremor_hz,
        a.sway_mm,
        &a.sway_hz,
        a.tremor_roll_deg,
        rng,
    );
    let path = match a.protocol {
        Protocol::Grasp | Protocol::Withdraw => reach(cap, k, cfg, &noise, rng)?,
        Protocol::PassBy => pass_by(cap, k, cfg, &noise, rng)?,
        Protocol::Rest => rest(cap, k, cfg, &noise, rng)?,
        Protocol::Approach => return Err(Reject::NoRoom),
    };
    check_path(cap, &path, cfg)?;
    Ok(path)
}

/// The object's direction as the capture saw it: (azimuth of the view from the capture's camera
/// to the object, pitch below horizontal), rad, and the unit vector object → capture camera.
fn capture_view(cap: &Capture, k: usize) -> (f64, f64, Vec3) {
    let c = cap.objects[k].centre_m;
    let to_cam = normalize(sub(cap.camera_m(), c));
    let azimuth = (-to_cam[1]).atan2(-to_cam[0]);
    (azimuth, to_cam[2].clamp(-1.0, 1.0).asin(), to_cam)
}

/// A last approach direction (azimuth, pitch, rad) within the view cone and the pitch range.
fn draw_direction(cap: &Capture, k: usize, cfg: &RealConfig, rng: &mut Rng) -> (f64, f64, f64) {
    let (az_cap, _, to_cam) = capture_view(cap, k);
    let cone = cfg.view_cone_deg.to_radians();
    let mut best = (
        az_cap,
        cfg.pitch_deg.sample(rng).to_radians(),
        f64::INFINITY,
    );
    for _ in 0..32 {
        let az = az_cap + cone * (2.0 * rng.unit_f64() - 1.0);
        let pitch = cfg.pitch_deg.sample(rng).to_radians();
        let angle = dot(towards_camera(az, pitch), to_cam)
            .clamp(-1.0, 1.0)
            .acos();
        if angle <= cone {
            return (az, pitch, angle);
        }
        if angle < best.2 {
            best = (az, pitch, angle);
        }
    }
    best
}

/// The distance t from object k's centre along `u` at which the camera is `near_m` from the
/// nearest captured point of the object and outside its prism (steps of 5 mm, then bisection).
fn distance_for_near(cap: &Capture, k: usize, u: Vec3, near_m: f64) -> Option<f64> {
    let o = &cap.objects[k];
    let sample: Vec<Vec3> = {
        let n = o.range.len();
        let step = n.div_ceil(3000).max(1);
        o.range
            .clone()
            .step_by(step)
            .map(|i| cap.points.at(i))
            .collect()
    };
    let near = |t: f64| {
        let q = add(o.centre_m, scale(u, t));
        let d = sample
            .iter()
            .map(|p| norm(sub(*p, q)))
            .fold(f64::INFINITY, f64::min);
        (d, o.prism_distance_m(q) > 0.0)
    };
    let mut t = 0.0;
    while t < 2.0 {
        let (d, outside) = near(t);
        if outside && d >= near_m {
            let (mut lo, mut hi) = ((t - 0.005).max(0.0), t);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                let (dm, om) = near(mid);
                if om && dm >= near_m {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(hi);
        }
        t += 0.005;
    }
    None
}

/// Distance profile of the reach: segments (duration s, from m, to m), minimum-jerk each.
struct Profile(Vec<(f64, f64, f64)>);

impl Profile {
    fn duration_s(&self) -> f64 {
        self.0.iter().map(|s| s.0).sum()
    }
    fn at(&self, t: f64) -> f64 {
        let mut start = 0.0;
        for &(dur, from, to) in &self.0 {
            if t < start + dur {
                let tau = if dur > 0.0 { (t - start) / dur } else { 1.0 };
                return from + (to - from) * minimum_jerk(tau);
            }
            start += dur;
        }
        self.0.last().map_or(0.0, |s| s.2)
    }
}

/// The grasp's stop: the profile from `d0` to `d_end` (the stand-off `near_m` from the surface)
/// after a reach of `reach_s`.
fn stop_profile(
    stop: Stop,
    d0: f64,
    d_end: f64,
    near_m: f64,
    reach_s: f64,
    rng: &mut Rng,
) -> Profile {
    let u = |rng: &mut Rng, lo: f64, hi: f64| lo + (hi - lo) * rng.unit_f64();
    Profile(match stop {
        Stop::Smooth => vec![(reach_s, d0, d_end)],
        Stop::Creep => {
            let c = u(rng, 0.02, 0.05);
            vec![
                (reach_s, d0, d_end + c),
                (u(rng, 1.0, 2.5), d_end + c, d_end),
            ]
        }
        Stop::Overshoot => {
            let o = u(rng, 0.01, 0.02).min((near_m - 0.07).max(0.0));
            vec![
                (reach_s, d0, d_end - o),
                (u(rng, 0.3, 0.6), d_end - o, d_end),
            ]
        }
        Stop::Pause => {
            let c = u(rng, 0.03, 0.08);
            vec![
                (reach_s, d0, d_end + c),
                (u(rng, 0.3, 1.0), d_end + c, d_end + c),
                (u(rng, 0.6, 1.2), d_end + c, d_end),
            ]
        }
    })
}

/// `grasp` and `withdraw`.
fn reach(
    cap: &Capture,
    k: usize,
    cfg: &RealConfig,
    noise: &HandNoise,
    rng: &mut Rng,
) -> Result<RealPath, Reject> {
    let t = &cfg.approach.timing;
    let grasp = cfg.approach.protocol == Protocol::Grasp;
    let c = cap.objects[k].centre_m;
    let (az, p1, view_angle) = draw_direction(cap, k, cfg, rng);
    let p0 = (p1 - (20f64.to_radians() * rng.unit_f64())).max(15f64.to_radians());
    let near_m = if grasp {
        cfg.stand_off_m.sample(rng)
    } else {
        cfg.withdraw_near_m.sample(rng)
    };
    let d_end = distance_for_near(cap, k, towards_camera(az, p1), near_m).ok_or(Reject::NoRoom)?;
    let d0 = cfg.start_distance_m.sample(rng).max(d_end + 0.2);
    let reach_s = t.reach_s.sample(rng);
    let bearing = t.start_bearing_deg.sample(rng).to_radians();
    let bearing_angle = TAU * rng.unit_f64();
    let roll0 = (2.0 * rng.unit_f64() - 1.0) * 5f64.to_radians();
    let (profile, stop, timeline, lift_m, back) = if grasp {
        let stop = Stop::ALL[rng.below(Stop::ALL.len())];
        let profile = stop_profile(stop, d0, d_end, near_m, reach_s, rng);
        let timeline = Timeline(vec![
            (Phase::Approach, profile.duration_s()),
            (Phase::Contact, t.contact_s.sample(rng)),
            (Phase::Hold, t.hold_s.sample(rng)),
            (Phase::LiftPronate, t.lift_s.sample(rng)),
            (Phase::PalmDown, t.palm_down_s.sample(rng)),
            (Phase::Release, t.release_s.sample(rng)),
        ]);
        (profile, Some(stop), timeline, t.lift_m.sample(rng), None)
    } else {
        let pause = t.withdraw_pause_s.sample(rng);
        let back_s = t.withdraw_s.sample(rng);
        let d_back = t.withdraw_end_m.sample(rng).max(d_end + 0.3);
        let profile = Profile(vec![
            (reach_s, d0, d_end),
            (pause, d_end, d_end),
            (back_s, d_end, d_back),
        ]);
        let timeline = Timeline(vec![
            (Phase::Approach, reach_s + pause),
            (Phase::Withdraw, back_s),
        ]);
        (profile, None, timeline, 0.0, Some(TAU * rng.unit_f64()))
    };
    let forward0 = scale(towards_camera(az, p0), -1.0);
    let offset0 = lateral(forward0, d0 * bearing.tan(), bearing_angle);
    let offset_back = back.map(|a| lateral(forward0, d0 * 0.5 * bearing.tan(), a));
    let occ_max = t.hand_occlusion;
    let frames = timeline.frames(cfg.approach.fps);
    let mut out = empty_trajectory(frames);
    let mut attach: Option<Pose> = None;
    let pronation = t.pronation_deg.to_radians();
    for i in 0..frames {
        let time = i as f64 / cfg.approach.fps;
        let (_, phase, tau) = timeline.at(time);
        let s = minimum_jerk((time / reach_s).min(1.0));
        let d = profile.at(time);
        let mut pitch = p0 + (p1 - p0) * s;
        let mut offset = scale(offset0, 1.0 - minimum_jerk(time / (0.7 * reach_s)));
        let near_now = d - d_end + near_m;
        let (mut lift, mut roll) = (0.0, 0.0);
        let mut occ = occ_max * preshape(near_now + 0.04);
        match phase {
            Phase::Contact => {
                let p = preshape(near_m + 0.04);
                occ = occ_max * (p + (1.0 - p) * minimum_jerk(tau));
            }
            Phase::Hold | Phase::LiftPronate | Phase::PalmDown | Phase::Release => {
                (lift, roll, occ) = holding_pose(phase, tau, lift_m, pronation, occ_max);
            }
            Phase::Withdraw => {
                let sw = minimum_jerk(tau);
                pitch = p1 + (p0 - p1) * sw;
                if let Some(b) = offset_back {
                    offset = scale(b, sw);
                }
                occ = occ_max * preshape(near_m + 0.04) * (1.0 - sw);
            }
            _ => {}
        }
        let fade = 1.0 - 0.7 * s;
        let eye = add(
            add(c, scale(towards_camera(az, pitch), d)),
            add(noise.tremor(time), [0.0, 0.0, lift]),
        );
        let gaze = add(
            add(add(c, offset), noise.sway(time, fade)),
            [0.0, 0.0, lift],
        );
        let pose = look(eye, gaze, roll0 + roll + noise.roll(time)).map_err(|_| Reject::NoRoom)?;
        let carried = phase.holding().then(|| {
            let a = *attach.get_or_insert(pose);
            pose.compose(&a.inverse())
        });
        push(&mut out, pose, time, phase, carried, occ);
    }
    Ok(RealPath {
        object: k,
        protocol: cfg.approach.protocol,
        trajectory: out,
        near_m,
        stop,
        view_angle_deg: view_angle.to_degrees(),
        reach_s: Some(reach_s),
    })
}

fn empty_trajectory(frames: usize) -> Trajectory {
    Trajectory {
        poses: Vec::with_capacity(frames),
        times_s: Vec::with_capacity(frames),
        phases: Vec::with_capacity(frames),
        carried: Vec::with_capacity(frames),
        hand_occlusion: Vec::with_capacity(frames),
    }
}

fn push(
    out: &mut Trajectory,
    pose: Pose,
    time: f64,
    phase: Phase,
    carried: Option<Pose>,
    occ: f64,
) {
    out.poses.push(pose);
    out.times_s.push(time);
    out.phases.push(phase);
    out.carried.push(carried);
    out.hand_occlusion.push(occ);
}

/// Up to 3000 captured points of each approachable object.
fn object_samples(cap: &Capture) -> Vec<Vec<Vec3>> {
    cap.objects
        .iter()
        .map(|o| {
            let step = o.range.len().div_ceil(3000).max(1);
            o.range
                .clone()
                .step_by(step)
                .map(|i| cap.points.at(i))
                .collect()
        })
        .collect()
}

/// A sweep across the scene on the capture's side, `pass_by_near_m` from the nearest surface,
/// never stopping (the simulator's pass-by with surfaces instead of centres).
fn pass_by(
    cap: &Capture,
    k: usize,
    cfg: &RealConfig,
    noise: &HandNoise,
    rng: &mut Rng,
) -> Result<RealPath, Reject> {
    let t = &cfg.approach.timing;
    let (az_cap, _, _) = capture_view(cap, k);
    let near = cfg.pass_by_near_m.sample(rng);
    let speed = t.pass_by_speed_m_s.sample(rng);
    let wobble_hz = 0.3 + 0.3 * rng.unit_f64();
    let wobble_phase = TAU * rng.unit_f64();
    let sign = if rng.unit_f64() < 0.5 { 1.0 } else { -1.0 };
    let heading = az_cap + sign * (0.25 * TAU + 25f64.to_radians() * (2.0 * rng.unit_f64() - 1.0));
    let m = [heading.cos(), heading.sin(), 0.0];
    let mut n = [-heading.sin(), heading.cos(), 0.0];
    let scene_c = cap.objects[k].centre_m;
    if dot(n, sub(cap.camera_m(), scene_c)) < 0.0 {
        n = scale(n, -1.0);
    }
    let roll0 = (2.0 * rng.unit_f64() - 1.0) * 5f64.to_radians();
    let samples = object_samples(cap);
    let top = cap.objects.iter().map(|o| o.top_m).fold(0.0, f64::max);
    let z_cam = t.pass_by_height_m.sample(rng).max(top.min(0.3) + 0.02);
    // The line at lateral b passes every captured point at ≥ `near`, the nearest at it.
    let b = samples
        .iter()
        .flatten()
        .map(|q| dot(*q, n) + (near * near - (z_cam - q[2]).powi(2)).max(0.0).sqrt())
        .fold(f64::NEG_INFINITY, f64::max);
    let along: Vec<f64> = cap.objects.iter().map(|o| dot(o.centre_m, m)).collect();
    let lat_mean =
        cap.objects.iter().map(|o| dot(o.centre_m, n)).sum::<f64>() / cap.objects.len() as f64;
    let s_start = along.iter().copied().fold(f64::INFINITY, f64::min) - 0.3;
    let s_end = along.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.3;
    let duration = (s_end - s_start) / speed;
    let w = TAU * wobble_hz;
    let timeline = Timeline(vec![(Phase::PassBy, duration)]);
    let frames = timeline.frames(cfg.approach.fps);
    let mut out = empty_trajectory(frames);
    for i in 0..frames {
        let time = i as f64 / cfg.approach.fps;
        let s = s_start
            + speed * time
            + 0.2 * speed * (wobble_phase.cos() - (w * time + wobble_phase).cos()) / w;
        let eye = add(
            add(scale(m, s), add(scale(n, b), [0.0, 0.0, z_cam])),
            noise.tremor(time),
        );
        let gaze = add(
            add(scale(m, s), add(scale(n, lat_mean), [0.0, 0.0, 0.03])),
            noise.sway(time, 1.0),
        );
        let pose = look(eye, gaze, roll0 + noise.roll(time)).map_err(|_| Reject::NoRoom)?;
        push(&mut out, pose, time, Phase::PassBy, None, 0.0);
    }
    Ok(RealPath {
        object: k,
        protocol: Protocol::PassBy,
        trajectory: out,
        near_m: near,
        stop: None,
        view_angle_deg: 90.0,
        reach_s: None,
    })
}

/// A still hand `rest_near_m` from object k's surface, no other object nearer.
fn rest(
    cap: &Capture,
    k: usize,
    cfg: &RealConfig,
    noise: &HandNoise,
    rng: &mut Rng,
) -> Result<RealPath, Reject> {
    let t = &cfg.approach.timing;
    let samples = object_samples(cap);
    let nearest = |q: Vec3, j: usize| {
        samples[j]
            .iter()
            .map(|p| norm(sub(*p, q)))
            .fold(f64::INFINITY, f64::min)
    };
    let c = cap.objects[k].centre_m;
    let roll0 = (2.0 * rng.unit_f64() - 1.0) * 5f64.to_radians();
    let duration = t.rest_s.sample(rng);
    let mut found = None;
    for _ in 0..16 {
        let (az, pitch, angle) = draw_direction(cap, k, cfg, rng);
        let near = cfg.rest_near_m.sample(rng);
        let u = towards_camera(az, pitch);
        let Some(d) = distance_for_near(cap, k, u, near) else {
            continue;
        };
        let eye = add(c, scale(u, d));
        let others_farther = (0..cap.objects.len())
            .filter(|&j| j != k)
            .all(|j| nearest(eye, j) >= near + 0.01);
        if others_farther {
            let bearing = 0.5 * t.start_bearing_deg.sample(rng).to_radians();
            let forward = scale(u, -1.0);
            found = Some((
                eye,
                lateral(forward, d * bearing.tan(), TAU * rng.unit_f64()),
                near,
                angle,
            ));
            break;
        }
    }
    let (eye0, offset, near, angle) = found.ok_or(Reject::NoRestPlace)?;
    let timeline = Timeline(vec![(Phase::Rest, duration)]);
    let frames = timeline.frames(cfg.approach.fps);
    let mut out = empty_trajectory(frames);
    for i in 0..frames {
        let time = i as f64 / cfg.approach.fps;
        let eye = add(eye0, noise.tremor(time));
        let gaze = add(add(c, offset), noise.sway(time, 1.0));
        let pose = look(eye, gaze, roll0 + noise.roll(time)).map_err(|_| Reject::NoRoom)?;
        push(&mut out, pose, time, Phase::Rest, None, 0.0);
    }
    Ok(RealPath {
        object: k,
        protocol: Protocol::Rest,
        trajectory: out,
        near_m: near,
        stop: None,
        view_angle_deg: angle.to_degrees(),
        reach_s: None,
    })
}

/// The geometric checks of a path (see the module documentation).
pub fn check_path(cap: &Capture, path: &RealPath, cfg: &RealConfig) -> Result<(), Reject> {
    let r = cfg.hand_radius_m;
    let k = path.object;
    let background = crate::real::capture::PointGrid::background(cap);
    let traj = &path.trajectory;
    // The hand is aimed at the point of the object it reaches: the nearest to the camera at the
    // end of the reach.
    let reach_end = traj
        .phases
        .iter()
        .rposition(|&p| p == Phase::Approach)
        .unwrap_or(0);
    let aim = cap.nearest_point_m(k, traj.poses[reach_end].translation_m);
    for (i, pose) in traj.poses.iter().enumerate() {
        let eye = pose.translation_m;
        let phase = traj.phases.get(i).copied().unwrap_or(Phase::Rest);
        if eye[2] < r.min(0.03) {
            return Err(Reject::BelowTable);
        }
        let held = traj.carried.get(i).copied().flatten().is_some();
        for (j, o) in cap.objects.iter().enumerate() {
            let approached_here = j == k && (held || phase != Phase::Approach);
            if approached_here && path.protocol == Protocol::Grasp {
                // At contact and after, the hand is at (and then around) the object.
                continue;
            }
            if o.prism_distance_m(eye) < r {
                return Err(Reject::ThroughObject);
            }
        }
        if background.any_within(eye, r) {
            return Err(Reject::ThroughBackground);
        }
        let reaching = phase == Phase::Approach && path.protocol.approaches_an_object();
        if reaching {
            let blocked = cap
                .objects
                .iter()
                .enumerate()
                .any(|(j, o)| j != k && o.blocks(eye, aim));
            if blocked {
                return Err(Reject::LineOfSight);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::capture::tests::synthetic_capture;

    fn cfg(protocol: Protocol) -> RealConfig {
        let mut c = RealConfig::default();
        c.approach.protocol = protocol;
        c
    }

    #[test]
    fn a_grasp_stops_at_the_drawn_stand_off_from_the_surface() {
        let cap = Capture::build(&synthetic_capture(), 1).unwrap();
        for seed in 0..12 {
            let p = draw_path(&cap, 0, &cfg(Protocol::Grasp), &mut Rng::new(seed)).unwrap();
            assert!((0.08..=0.20).contains(&p.near_m), "{}", p.near_m);
            let traj = &p.trajectory;
            let first = traj
                .phases
                .iter()
                .position(|&ph| ph == Phase::Contact)
                .unwrap();
            let eye = traj.poses[first].translation_m;
            let near = cap.near_surface_m(0, eye, None);
            // Tremor moves the camera by up to 2.6 mm.
            assert!(
                (near - p.near_m).abs() < 0.004,
                "seed {seed}: {near} vs {}",
                p.near_m
            );
            assert!(p.view_angle_deg <= 35.0 + 1e-9);
            let start = cap.near_surface_m(0, traj.poses[0].translation_m, None);
            assert!(start > 0.35, "start {start}");
            let mut order = traj.phases.clone();
            order.dedup();
            assert_eq!(order.len(), 6, "{order:?}");
        }
    }

    /// A hand-made reach from `from` straight to `to`, gazing at `gaze`, 30 frames.
    fn straight_path(object: usize, from: Vec3, to: Vec3, gaze: Vec3) -> RealPath {
        let mut out = empty_trajectory(30);
        for i in 0..30 {
            let s = i as f64 / 29.0;
            let eye = add(from, scale(sub(to, from), s));
            let pose = look(eye, gaze, 0.0).unwrap();
            push(&mut out, pose, i as f64 / 10.0, Phase::Approach, None, 0.0);
        }
        RealPath {
            object,
            protocol: Protocol::Grasp,
            trajectory: out,
            near_m: 0.1,
            stop: Some(Stop::Smooth),
            view_angle_deg: 0.0,
            reach_s: Some(3.0),
        }
    }

    #[test]
    fn paths_through_an_object_or_behind_a_blocked_line_of_sight_are_rejected() {
        // A tall box (index 0) in front of a low one (index 1), both on the capture's line of
        // sight.
        let input = crate::real::capture::tests::synthetic_boxes(&[
            ([0.45, 0.0], 0.05, 0.12),
            ([0.75, 0.0], 0.05, 0.03),
        ]);
        let cap = Capture::build(&input, 1).unwrap();
        let cfg = cfg(Protocol::Grasp);
        let target = cap.objects[1].centroid_m;
        // Sideways through the front box (its line of sight to the low box clear until then).
        let through = straight_path(1, [0.45, -0.3, 0.12], [0.45, 0.3, 0.12], target);
        assert_eq!(check_path(&cap, &through, &cfg), Err(Reject::ThroughObject));
        // In front of a wide tall box, reaching for a low box that peeks out behind it.
        let wide = Capture::build(
            &crate::real::capture::tests::synthetic_boxes(&[
                ([0.45, 0.0], 0.12, 0.12),
                ([0.75, 0.15], 0.05, 0.03),
            ]),
            1,
        )
        .unwrap();
        assert_eq!(wide.objects.len(), 2);
        let goal = wide.objects[1].centroid_m;
        let hidden = straight_path(1, [0.05, -0.05, 0.15], [0.2, -0.05, 0.15], goal);
        assert_eq!(check_path(&wide, &hidden, &cfg), Err(Reject::LineOfSight));
        // From above, over the front box: clear.
        let above = straight_path(1, [0.45, 0.0, 0.6], [0.72, 0.0, 0.25], target);
        assert_eq!(check_path(&cap, &above, &cfg), Ok(()));
        // Below the table.
        let below = straight_path(1, [0.2, 0.4, 0.1], [0.2, 0.4, -0.05], target);
        assert_eq!(check_path(&cap, &below, &cfg), Err(Reject::BelowTable));
        // Every drawn path to the low box keeps clear of the tall one and sees its target.
        for seed in 0..16 {
            let Ok(p) = draw_path(&cap, 1, &cfg, &mut Rng::new(seed)) else {
                continue;
            };
            for (i, pose) in p.trajectory.poses.iter().enumerate() {
                let eye = pose.translation_m;
                assert!(cap.objects[0].prism_distance_m(eye) >= cfg.hand_radius_m);
                if p.trajectory.phases[i] == Phase::Approach {
                    assert!(!cap.objects[0].blocks(eye, target), "seed {seed} frame {i}");
                }
            }
        }
    }

    #[test]
    fn paths_are_deterministic_per_seed() {
        let cap = Capture::build(&synthetic_capture(), 1).unwrap();
        for protocol in [
            Protocol::Grasp,
            Protocol::Withdraw,
            Protocol::PassBy,
            Protocol::Rest,
        ] {
            let a = draw_path(&cap, 0, &cfg(protocol), &mut Rng::new(5));
            let b = draw_path(&cap, 0, &cfg(protocol), &mut Rng::new(5));
            assert_eq!(a, b, "{protocol}");
        }
    }
}
