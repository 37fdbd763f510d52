//! Scripted scenes for the vision mode: a table with objects, a wrist camera moving along a
//! scripted path with tremor and sway, and each frame's `Detection` built directly from the
//! objects' centroids in the camera frame (cluster ids shuffled every frame, a few missed
//! detections). No depth rendering: this exercises tracking, target selection and the mode.
//! With `SCENE_DEBUG` set in the environment, [`run`] prints every frame's target.

#![allow(dead_code)]

use exograsp_control::cycle::{CycleConfig, Feedback, GraspCycle};
use exograsp_control::event::{Event, EventKind, Phase, Reason, StepCtx};
use exograsp_control::vision::{VisionConfig, VisionMode, VisionTargetRule};
use exograsp_core::config::TargetConfig;
use exograsp_core::target::select_target;
use exograsp_core::{Cluster, Detection, Plane, PlaneFit, StageTimes, Status};

/// xorshift64*.
pub struct Rng(pub u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// An object on the table (world frame, mm; table z = 0, +z up).
#[derive(Debug, Clone, Copy)]
pub struct Object {
    pub centre_mm: [f64; 3],
    pub size_mm: [f64; 3],
}

/// Camera pose: position and look point (world, mm), roll about the optical axis, rad; `flip`
/// = palm-down (rotated 180° about the optical axis and looking up: no table).
#[derive(Debug, Clone, Copy)]
pub struct Pose {
    pub position_mm: [f64; 3],
    pub look_mm: [f64; 3],
    pub roll_rad: f64,
    pub palm_down: bool,
}

pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}
pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Camera axes (x right, y down, z forward) in the world.
fn axes(p: &Pose) -> [[f64; 3]; 3] {
    let z = unit(sub(p.look_mm, p.position_mm));
    let x0 = unit(cross(z, [0.0, 0.0, 1.0]));
    let y0 = cross(z, x0);
    let (s, c) = p.roll_rad.sin_cos();
    let x = [
        c * x0[0] + s * y0[0],
        c * x0[1] + s * y0[1],
        c * x0[2] + s * y0[2],
    ];
    let y = cross(z, x);
    [x, y, z]
}

pub fn to_camera(p: &Pose, w: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = axes(p);
    let d = sub(w, p.position_mm);
    [dot(x, d), dot(y, d), dot(z, d)]
}

/// Point on a circle around `look` at distance `d`, azimuth `az` and pitch below horizontal.
pub fn camera_at(look: [f64; 3], d: f64, az: f64, pitch: f64) -> [f64; 3] {
    [
        look[0] - d * pitch.cos() * az.cos(),
        look[1] - d * pitch.cos() * az.sin(),
        look[2] + d * pitch.sin(),
    ]
}

/// Frame period of the scripted scenes, s: 0.1 (the paper's 10 fps), or 1/`SCENE_FPS`.
pub fn frame_period_s() -> f64 {
    std::env::var("SCENE_FPS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|f| *f > 0.0)
        .map_or(0.1, |f| 1.0 / f)
}

/// Minimum-jerk profile s(τ), τ clamped to 0..=1.
pub fn min_jerk(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// What a frame shows besides the objects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Extra {
    None,
    /// A cluster fixed in the camera frame (e.g. the held object, or something seen palm-down).
    Fixed([f64; 3]),
}

/// One scripted frame.
pub struct FrameSpec {
    pub time_s: f64,
    pub pose: Pose,
    pub extra: Extra,
    /// Deliver the frame (false = dropped upstream).
    pub deliver: bool,
    /// These two objects form one cluster (at their point-weighted mean), if both are seen.
    pub merge: Option<(usize, usize)>,
    /// This object is seen as two clusters, 25 mm either side of its centroid.
    pub split: Option<usize>,
}

/// A cluster to be: (object, centroid, size, share of the object's points).
type Item = (Option<usize>, [f64; 3], [f64; 3], f64);

/// A frame's detection with its truth.
pub struct Detected {
    pub det: Detection,
    /// Camera-frame centroid of every object (visible or not).
    pub cams: Vec<[f64; 3]>,
    /// The object behind each cluster id.
    pub ids: Vec<Option<usize>>,
    /// The two objects merged into one cluster (reported as the first), if a merge took effect.
    pub merged_pair: Option<(usize, usize)>,
}

/// Builds the frame's detection.
pub fn detect(objects: &[Object], f: &FrameSpec, rng: &mut Rng, miss_p: f64) -> Detected {
    let cams: Vec<[f64; 3]> = objects
        .iter()
        .map(|o| {
            let c = to_camera(&f.pose, o.centre_mm);
            [
                c[0] + rng.range(-2.0, 2.0),
                c[1] + rng.range(-2.0, 2.0),
                c[2] + rng.range(-2.0, 2.0),
            ]
        })
        .collect();
    let near_range = cams.iter().any(|c| norm(*c) < 150.0);
    let mut items: Vec<Item> = Vec::new();
    if !f.pose.palm_down && !near_range {
        for (i, (o, c)) in objects.iter().zip(&cams).enumerate() {
            let in_fov = c[2] > 150.0 && (c[0] / c[2]).abs() < 0.62 && (c[1] / c[2]).abs() < 0.38;
            if in_fov && rng.unit() >= miss_p {
                items.push((Some(i), *c, o.size_mm, 1.0));
            }
        }
    }
    let mut merged_pair = None;
    if let Some((a, b)) = f.merge {
        let ia = items.iter().position(|x| x.0 == Some(a));
        let ib = items.iter().position(|x| x.0 == Some(b));
        if let (Some(ia), Some(ib)) = (ia, ib) {
            let (ca, cb) = (items[ia].1, items[ib].1);
            // The merged cluster reports the older object (for scoring, nearest wins later).
            items[ia].1 = [
                0.5 * (ca[0] + cb[0]),
                0.5 * (ca[1] + cb[1]),
                0.5 * (ca[2] + cb[2]),
            ];
            items[ia].2 = [
                items[ia].2[0] + items[ib].2[0],
                items[ia].2[1],
                items[ia].2[2],
            ];
            items[ia].3 += items[ib].3;
            items.remove(ib);
            merged_pair = Some((a, b));
        }
    }
    if let Some(a) = f.split {
        if let Some(ia) = items.iter().position(|x| x.0 == Some(a)) {
            let c = items[ia].1;
            let size = items[ia].2;
            items[ia].1 = [c[0] - 25.0, c[1], c[2]];
            items[ia].3 *= 0.5;
            items.push((Some(a), [c[0] + 25.0, c[1], c[2]], size, items[ia].3));
        }
    }
    if let Extra::Fixed(c) = f.extra {
        items.push((None, c, [80.0, 60.0, 40.0], 1.0));
    }
    // Shuffle: DBSCAN ids follow image order, not identity.
    for i in (1..items.len()).rev() {
        let j = rng.below(i + 1);
        items.swap(i, j);
    }
    // The object behind each cluster id (a merged cluster: the first object; a split piece:
    // its object; an extra: none).
    let ids: Vec<Option<usize>> = items.iter().map(|x| x.0).collect();
    let clusters: Vec<Cluster> = items
        .iter()
        .enumerate()
        .map(|(k, (_, c, size, share))| {
            let points = (share * (4.0e7 / (c[2] * c[2])).clamp(40.0, 5000.0)) as usize;
            let mut e = *size;
            e.sort_by(|a, b| b.total_cmp(a));
            Cluster {
                id: k as u32,
                points,
                centroid_mm: *c,
                axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                eigenvalues_mm2: [e[0] * e[0] / 12.0, e[1] * e[1] / 12.0, e[2] * e[2] / 12.0],
                extent_mm: e,
                bbox_px: [0, 0, 1, 1],
                near_mm: 0.0,
            }
        })
        .collect();
    let plane = (!f.pose.palm_down && !near_range).then(|| {
        let [x, y, z] = axes(&f.pose);
        let up = [0.0, 0.0, 1.0];
        PlaneFit {
            plane: Plane {
                normal: [-dot(x, up), -dot(y, up), -dot(z, up)].map(|v| -v),
                d_mm: f.pose.position_mm[2],
            },
            inliers: 20_000,
            iterations: 50,
        }
    });
    let target = select_target(&clusters, &TargetConfig::default());
    let status = match (plane.is_some(), near_range, target.is_some()) {
        (_, true, _) => Status::InvalidFrame,
        (false, _, _) => Status::NoPlane,
        (true, _, true) => Status::Ok,
        (true, _, false) => Status::NoObjects,
    };
    let (clusters, target) = if status == Status::InvalidFrame {
        (vec![], None)
    } else {
        (clusters, target)
    };
    let det = Detection {
        status,
        reason: None,
        points: 10_000,
        plane,
        clusters,
        edges: vec![],
        target,
        control_state: 90,
        timing_ms: StageTimes::default(),
        point_weight: 1.0,
    };
    Detected {
        det,
        cams,
        ids,
        merged_pair,
    }
}

/// Result of one run.
#[derive(Debug, Clone, Default)]
pub struct Outcome {
    /// Object index the glove started closing on (nearest object to the target centroid at
    /// Closing), one per close.
    pub closes: Vec<Option<usize>>,
    /// Number of arms and cancels.
    pub arms: usize,
    pub cancels: usize,
    /// Locked track id at each arm (intent) and at each close.
    pub lock_tracks: Vec<Option<u64>>,
    pub close_tracks: Vec<Option<u64>>,
    /// Phase transitions.
    pub events: Vec<Event>,
    /// Time of the first close.
    pub first_close_s: Option<f64>,
    /// Frames in which the locked track id differed from the one locked at arming.
    pub lock_switches: usize,
    /// The object behind the locked cluster at each arm.
    pub lock_objects: Vec<Option<usize>>,
    /// At each arm, the other object when the locked cluster was two objects merged into one.
    pub lock_partners: Vec<Option<usize>>,
}

/// Runs the vision mode (with the grasp cycle of the paper's protocol, no glove feedback) over
/// the frames; ticks at 100 Hz between frames.
pub fn run(
    objects: &[Object],
    frames: &[FrameSpec],
    cfg: &VisionConfig,
    seed: u64,
    miss_p: f64,
) -> Outcome {
    let mut rng = Rng::new(seed ^ 0x5151);
    let mut mode = VisionMode::new(cfg.clone());
    let cycle_cfg = CycleConfig::paper_protocol();
    let mut cycle = GraspCycle::new(0.0);
    let mut events = Vec::new();
    let mut out = Outcome::default();
    let mut last_target: Option<[f64; 3]> = None;
    let mut last_cams: Vec<[f64; 3]> = Vec::new();
    let mut frame_no = 0u64;
    let mut cur_lock: Option<Option<u64>> = None;
    let mut last_object: Option<usize> = None;
    let mut last_partner: Option<usize> = None;
    for (k, f) in frames.iter().enumerate() {
        let n_before = events.len();
        if f.deliver {
            frame_no += 1;
            let Detected {
                det,
                cams,
                ids,
                merged_pair,
            } = detect(objects, f, &mut rng, miss_p);
            last_cams = cams;
            let mut ctx = StepCtx {
                now_s: f.time_s,
                frame: Some(frame_no),
                events: &mut events,
            };
            mode.on_detection(&det, true, &mut cycle, &mut ctx);
            cycle.update(&cycle_cfg, &Feedback::default(), &mut ctx);
            if let Some(t) = mode.target() {
                last_target = Some(t.centroid_mm);
                // The object behind the target's cluster in this frame, if it was seen.
                if let Some(c) = t.cluster_id {
                    last_object = ids.get(c as usize).copied().flatten();
                    last_partner = merged_pair
                        .filter(|&(a, _)| last_object == Some(a))
                        .map(|(_, b)| b);
                }
            }
            if std::env::var_os("SCENE_DEBUG").is_some() {
                let t = mode.target();
                let e = t
                    .and_then(|t| t.track_id)
                    .and_then(|id| mode.intent().evidence_of(id).copied());
                eprintln!(
                    "{:.1} {:?} {:?} n={} obj0={:?} target={:?} evidence={:?}",
                    f.time_s,
                    cycle.phase(),
                    det.status,
                    det.clusters.len(),
                    last_cams[0].map(|v| v.round()),
                    t.map(|t| (t.track_id, t.cluster_id, t.centroid_mm.map(|v| v.round()))),
                    e.map(|e| (
                        e.visible,
                        e.bearing_deg.round(),
                        e.range_rate_mm_per_s.round()
                    ))
                );
                for t in mode.tracker().tracks() {
                    eprintln!(
                        "    track {} cluster {:?} at {:?} merged_into {:?} misses {} segmented {}",
                        t.track_id,
                        t.cluster_id,
                        t.centroid_mm.map(|v| v.round()),
                        t.merged_into,
                        t.misses,
                        t.segmented
                    );
                }
            }
            match mode.target().filter(|t| t.locked) {
                Some(t) => match cur_lock {
                    None => cur_lock = Some(t.track_id),
                    Some(id) if id != t.track_id => out.lock_switches += 1,
                    Some(_) => {}
                },
                None => cur_lock = None,
            }
        }
        // Ticks until the next frame.
        let next = frames.get(k + 1).map_or(f.time_s + 0.1, |n| n.time_s);
        let mut t = f.time_s + 0.01;
        while t < next - 1e-9 {
            let mut ctx = StepCtx {
                now_s: t,
                frame: None,
                events: &mut events,
            };
            mode.tick(true, &mut cycle, &mut ctx);
            cycle.update(&cycle_cfg, &Feedback::default(), &mut ctx);
            t += 0.01;
        }
        for e in &events[n_before..] {
            if let EventKind::Mode { from, to, .. } = &e.kind {
                match (from, to) {
                    (Phase::Idle, Phase::Armed) => {
                        out.arms += 1;
                        out.lock_tracks.push(mode.target().and_then(|t| t.track_id));
                        out.lock_objects.push(last_object);
                        out.lock_partners.push(last_partner);
                    }
                    (Phase::Armed, Phase::Idle) => out.cancels += 1,
                    (Phase::Armed, Phase::Closing) => {
                        // The object whose cluster was the target when last seen; failing
                        // that, the object nearest the target's centroid.
                        let tgt = mode.target().map(|t| t.centroid_mm).or(last_target);
                        let obj = last_object.or_else(|| {
                            tgt.and_then(|c| {
                                last_cams
                                    .iter()
                                    .enumerate()
                                    .map(|(i, o)| (i, norm(sub(*o, c))))
                                    .filter(|x| x.1 < 80.0)
                                    .min_by(|a, b| a.1.total_cmp(&b.1))
                                    .map(|x| x.0)
                            })
                        });
                        out.closes.push(obj);
                        out.close_tracks
                            .push(mode.target().and_then(|t| t.track_id));
                        out.first_close_s.get_or_insert(e.time_s);
                    }
                    _ => {}
                }
            }
        }
    }
    out.events = events;
    out
}

/// Mode-transition reasons of a run, for messages.
pub fn transitions(o: &Outcome) -> Vec<String> {
    o.events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::Mode { from, to, reason } => Some(format!(
                "{:.1}s {:?}->{:?} {}",
                e.time_s,
                from,
                to,
                match reason {
                    Reason::Intent(r) => r.to_string(),
                    r => format!("{r:?}"),
                }
            )),
            _ => None,
        })
        .collect()
}

/// The vision configuration with a target rule.
pub fn config(rule: VisionTargetRule) -> VisionConfig {
    VisionConfig {
        target_rule: rule,
        ..VisionConfig::default()
    }
}

fn object(rng: &mut Rng, x: f64, y: f64) -> Object {
    let h = rng.range(60.0, 200.0);
    let w = rng.range(50.0, 100.0);
    Object {
        centre_mm: [x, y, h / 2.0],
        size_mm: [w, w * rng.range(0.6, 1.0), h],
    }
}

/// Places `n` distractors around the target (at the origin) with the camera approaching from
/// azimuth `az`; if `nearer_first`, one is placed between the camera and the target so that it
/// is nearer the camera than the target at the start.
fn distractors(rng: &mut Rng, n: usize, az: f64, nearer_first: bool) -> Vec<[f64; 2]> {
    spaced(rng, n, az, nearer_first, 120.0, (110.0, 200.0))
}

/// [`distractors`] with a minimum spacing and the lateral offset range of the nearer one, mm.
fn spaced(
    rng: &mut Rng,
    n: usize,
    az: f64,
    nearer_first: bool,
    spacing_mm: f64,
    lateral_mm: (f64, f64),
) -> Vec<[f64; 2]> {
    let mut pos: Vec<[f64; 2]> = vec![[0.0, 0.0]];
    let (ca, sa) = (az.cos(), az.sin());
    let mut tries = 0;
    while pos.len() < n + 1 && tries < 1000 {
        tries += 1;
        let (along, across) = if nearer_first && pos.len() == 1 {
            // Towards the camera (negative along) and to one side.
            (
                -rng.range(130.0, 250.0),
                rng.range(lateral_mm.0, lateral_mm.1) * if rng.unit() < 0.5 { -1.0 } else { 1.0 },
            )
        } else {
            (rng.range(-250.0, 250.0), rng.range(-300.0, 300.0))
        };
        let p = [along * ca - across * sa, along * sa + across * ca];
        if pos
            .iter()
            .all(|q| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() > spacing_mm)
        {
            pos.push(p);
        }
    }
    pos.remove(0);
    pos
}

/// Tremor (8–12 Hz per axis, 1.5 mm) and sway of the look point (0.2–0.6 Hz, 15 mm).
pub struct Shake {
    f: [f64; 6],
    ph: [f64; 6],
}

impl Shake {
    pub fn new(rng: &mut Rng) -> Self {
        let mut f = [0.0; 6];
        let mut ph = [0.0; 6];
        for i in 0..6 {
            f[i] = if i < 3 {
                rng.range(8.0, 12.0)
            } else {
                rng.range(0.2, 0.6)
            };
            ph[i] = rng.range(0.0, std::f64::consts::TAU);
        }
        Self { f, ph }
    }
    fn s(&self, i: usize, t: f64) -> f64 {
        (std::f64::consts::TAU * self.f[i] * t + self.ph[i]).sin()
    }
    pub fn tremor(&self, t: f64) -> [f64; 3] {
        [1.5 * self.s(0, t), 1.5 * self.s(1, t), 1.5 * self.s(2, t)]
    }
    pub fn sway(&self, t: f64, fade: f64) -> [f64; 3] {
        [
            15.0 * fade * self.s(3, t),
            15.0 * fade * self.s(4, t),
            4.5 * fade * self.s(5, t),
        ]
    }
}

/// An upright frame without extras.
fn upright(time_s: f64, position_mm: [f64; 3], look_mm: [f64; 3]) -> FrameSpec {
    FrameSpec {
        time_s,
        pose: Pose {
            position_mm,
            look_mm,
            roll_rad: 0.0,
            palm_down: false,
        },
        extra: Extra::None,
        deliver: true,
        merge: None,
        split: None,
    }
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// A scripted sequence: objects, frames and the approached object (if any).
pub struct Scene {
    pub objects: Vec<Object>,
    pub frames: Vec<FrameSpec>,
    pub approached: Option<usize>,
    pub name: String,
}

/// The paper's whole protocol (Section III-D) towards object 0, with `n` distractors: approach
/// from 700–900 mm to contact (~120 mm), hold 3 s, lift and pronate, hold 3 s palm-down (with a
/// spurious cluster in view), turn back and move away. 10 fps.
pub fn protocol(seed: u64, n: usize, nearer_first: bool) -> Scene {
    protocol_spaced(seed, n, nearer_first, 120.0, (110.0, 200.0))
}

/// [`protocol`] with objects at least `spacing_mm` apart and the nearer distractor
/// `lateral_mm` to the side of the approach line (dense clutter: 100 mm, 80–130 mm).
pub fn protocol_spaced(
    seed: u64,
    n: usize,
    nearer_first: bool,
    spacing_mm: f64,
    lateral_mm: (f64, f64),
) -> Scene {
    let mut rng = Rng::new(seed);
    let az = rng.range(0.0, std::f64::consts::TAU);
    let target = object(&mut rng, 0.0, 0.0);
    let mut objects = vec![target];
    for p in spaced(&mut rng, n, az, nearer_first, spacing_mm, lateral_mm) {
        objects.push(object(&mut rng, p[0], p[1]));
    }
    let d0 = rng.range(700.0, 900.0);
    let p0 = rng.range(30.0, 55.0).to_radians();
    let p1 = rng.range(45.0, 75.0).to_radians();
    let aim = [rng.range(-30.0, 30.0), rng.range(-30.0, 30.0), 0.0];
    let roll0 = rng.range(-5.0, 5.0).to_radians();
    let shake = Shake::new(&mut rng);
    let c = target.centre_mm;
    let mut frames = Vec::new();
    let mut t = 0.0;
    while t < 26.0 {
        let (d, s, palm_down, extra) = if t < 8.0 {
            let s = min_jerk(t / 8.0);
            (d0 + (300.0 - d0) * s, s, false, Extra::None)
        } else if t < 10.0 {
            (
                300.0 - 180.0 * min_jerk((t - 8.0) / 2.0),
                1.0,
                false,
                Extra::None,
            )
        } else if t < 13.0 {
            (120.0, 1.0, false, Extra::None)
        } else if t < 17.0 {
            // Lift and pronate (the held object stays fixed in the camera frame, too near to be
            // seen); something else in view palm-down.
            (120.0, 1.0, true, Extra::Fixed([30.0, -20.0, 320.0]))
        } else {
            let s = min_jerk((t - 17.0) / 3.0);
            (150.0 + 600.0 * s, 1.0, false, Extra::None)
        };
        let pitch = p0 + (p1 - p0) * s;
        let fade = 1.0 - 0.7 * s;
        let look = add(add(c, aim), shake.sway(t, fade));
        let pos = add(camera_at(look, d, az, pitch), shake.tremor(t));
        frames.push(FrameSpec {
            time_s: t,
            pose: Pose {
                position_mm: pos,
                look_mm: look,
                roll_rad: roll0 + 0.5f64.to_radians() * shake.s(0, t + 0.3),
                palm_down,
            },
            extra,
            deliver: true,
            merge: None,
            split: None,
        });
        t += frame_period_s();
    }
    Scene {
        objects,
        frames,
        approached: Some(0),
        name: format!("protocol n={n} seed={seed}"),
    }
}

/// Reach towards object 0 among `n` distractors to 260–300 mm, dwell 0–0.8 s, pull back to
/// 700 mm in 2 s, stay there.
pub fn withdraw(seed: u64, n: usize) -> Scene {
    let mut rng = Rng::new(seed);
    let az = rng.range(0.0, std::f64::consts::TAU);
    let mut objects = vec![object(&mut rng, 0.0, 0.0)];
    for p in distractors(&mut rng, n, az, false) {
        objects.push(object(&mut rng, p[0], p[1]));
    }
    let d0 = rng.range(700.0, 900.0);
    let d1 = rng.range(260.0, 300.0);
    let t1 = rng.range(6.0, 8.0);
    let dwell = rng.range(0.0, 0.8);
    let pitch = rng.range(40.0, 65.0).to_radians();
    let aim = [rng.range(-30.0, 30.0), rng.range(-30.0, 30.0), 0.0];
    let shake = Shake::new(&mut rng);
    let c = objects[0].centre_mm;
    let mut frames = Vec::new();
    let mut t = 0.0;
    while t < t1 + dwell + 6.0 {
        let d = if t < t1 {
            d0 + (d1 - d0) * min_jerk(t / t1)
        } else if t < t1 + dwell {
            d1
        } else {
            d1 + (700.0 - d1) * min_jerk((t - t1 - dwell) / 2.0)
        };
        let look = add(add(c, aim), shake.sway(t, 0.6));
        let pos = add(camera_at(look, d, az, pitch), shake.tremor(t));
        frames.push(upright(t, pos, look));
        t += frame_period_s();
    }
    Scene {
        objects,
        frames,
        approached: None,
        name: format!("withdraw n={n} seed={seed}"),
    }
}

/// The hand sweeps across a row of 3 objects at grasp height (camera 250–330 mm from the row)
/// at 150–400 mm/s without stopping.
pub fn pass_by(seed: u64) -> Scene {
    let mut rng = Rng::new(seed);
    let mut objects = Vec::new();
    for i in 0..3 {
        let x = -250.0 + 250.0 * i as f64 + rng.range(-40.0, 40.0);
        let y = rng.range(-30.0, 30.0);
        objects.push(object(&mut rng, x, y));
    }
    let standoff = rng.range(250.0, 330.0);
    let pitch = rng.range(35.0, 60.0).to_radians();
    let speed = rng.range(150.0, 400.0);
    let shake = Shake::new(&mut rng);
    let x0 = -700.0;
    let x1 = 700.0;
    let mut frames = Vec::new();
    let mut t = 0.0;
    let dur = (x1 - x0) / speed;
    while t < dur {
        let x = x0 + speed * t;
        let look = add([x, 0.0, 40.0], shake.sway(t, 0.5));
        let pos = add(
            camera_at(look, standoff, std::f64::consts::FRAC_PI_2, pitch),
            shake.tremor(t),
        );
        frames.push(upright(t, pos, look));
        t += frame_period_s();
    }
    Scene {
        objects,
        frames,
        approached: None,
        name: format!("pass-by seed={seed}"),
    }
}

/// A still hand (tremor and sway only) 260–340 mm from object 0 among 2 others, for 10 s.
pub fn rest(seed: u64) -> Scene {
    let mut rng = Rng::new(seed);
    let az = rng.range(0.0, std::f64::consts::TAU);
    let mut objects = vec![object(&mut rng, 0.0, 0.0)];
    for p in distractors(&mut rng, 2, az, false) {
        objects.push(object(&mut rng, p[0], p[1]));
    }
    let d = rng.range(260.0, 340.0);
    let pitch = rng.range(40.0, 65.0).to_radians();
    let shake = Shake::new(&mut rng);
    let c = objects[0].centre_mm;
    let mut frames = Vec::new();
    let mut t = 0.0;
    while t < 10.0 {
        let look = add(c, shake.sway(t, 0.5));
        let pos = add(camera_at(look, d, az, pitch), shake.tremor(t));
        frames.push(upright(t, pos, look));
        t += frame_period_s();
    }
    Scene {
        objects,
        frames,
        approached: None,
        name: format!("rest seed={seed}"),
    }
}

/// Whether object 0 is nearer the camera (‖c‖₂) than every other object in the first frame.
pub fn approached_nearest_at_start(s: &Scene) -> bool {
    let f = &s.frames[0];
    let d: Vec<f64> = s
        .objects
        .iter()
        .map(|o| norm(to_camera(&f.pose, o.centre_mm)))
        .collect();
    d.iter().skip(1).all(|&x| x > d[0])
}
