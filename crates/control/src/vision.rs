//! Vision mode: eq. 15 with Algorithm 1's `motor_state` gating, the paper's 3 s delay and
//! frame-count hysteresis.
//!
//! Eq. 15: S_{t+1} = v if z_o^{(t)} < τ, else 90 — evaluated only while `motor_state` is true
//! (Algorithm 1). The distance is z_o ([`ControlGate::Z`], eq. 15) or ‖c_G*‖₂
//! ([`ControlGate::Norm`], Algorithm 1), as in `exograsp_core`'s configuration. Section III-A:
//! once the centroid is nearer than τ, "a 3-second delay is triggered before the soft exoskeleton
//! closes".
//!
//! Each new frame is classified:
//!
//! * **in** — a target is present, has not jumped, and its distance d < τ (eq. 15 true);
//! * **out** — no target (*lost*), or d ≥ τ + `hysteresis_mm` (*moved away*), or its centroid
//!   is more than `jump_mm` from the tracked target's centroid (*jumped*: a different object
//!   became the nearest one; cluster ids are not stable across frames, so centroids are
//!   compared). The tracked centroid is the last non-jump target's; it survives lost frames, and
//!   a jump that persists for `cancel_frames` frames becomes the new tracked target;
//! * **band** — τ ≤ d < τ + `hysteresis_mm`: neither.
//!
//! Over a sliding window of the last `window_frames` frames (cleared at every phase change):
//!
//! * Idle → **Armed** when at least `trigger_frames` are *in* (and `motor_state`); the delay
//!   counts from the arming frame's time.
//! * Armed → Idle (**cancel**) when at least `cancel_frames` are *out*, or `motor_state` becomes
//!   false, or the release button/command arrives.
//! * Armed → **Closing** when `delay_s` has elapsed (checked every step, with or without a new
//!   frame): at `since + delay_s`, not before.
//! * After a grasp (once Closing has started) the mode is locked out: back in Idle it does not
//!   arm again until the target has been *out* in `cancel_frames` of the window (the user moved
//!   away or put the object down), so a release never re-triggers a close on the same object.
//!
//! With the defaults (3 of 5) one noisy frame neither arms nor cancels.
//!
//! The above is target rule `eq14` ([`VisionConfig::target_rule`], the paper's reading). Target
//! rule `intent`, the default, departs from the paper: clusters are tracked across frames
//! ([`crate::track`]) and the target is the object the hand is closing on over time
//! ([`crate::intent`]). With it, per frame ([`VisionMode::observe`], then
//! [`VisionMode::decide`]):
//!
//! * Idle → **Armed** (lock) when the selected track is *in* in `trigger_frames` of the window:
//!   seen, gated distance < τ (its extent), bearing ≤ `intent.max_bearing_deg`, approached by
//!   ≥ `intent.min_approach_mm` and not receding faster than `intent.withdraw_mm_per_s`. A new
//!   selection restarts the count. The lock then follows that **track id**, whatever the
//!   cluster ids, merges or splits.
//! * Armed → Idle (cancel) when `cancel_frames` of the window are *out* for the locked track:
//!   **withdraw** (range rate > `intent.withdraw_mm_per_s`), **pass-by** (bearing >
//!   `intent.pass_by_bearing_deg`, or its ray turned by > `intent.pass_by_sweep_deg` since the
//!   lock, while the hand is not closing in faster than `intent.commit_closing_mm_per_s`: near
//!   the object an approach turns the ray too), moved away (≥ τ + `hysteresis_mm`), or **lost** in a valid frame beyond
//!   `intent.contact_range_mm`. Within the contact range, and in frames with too few valid
//!   points, nothing counts against the lock (the hand hides the object, or it is inside the
//!   camera's minimum range). `motor_state` false and the release triggers cancel as with eq14.
//! * Armed → **Closing** (commit) when `delay_s` has elapsed *and* the hand is at the object
//!   (range ≤ `intent.commit_range_mm`) or still closing on it (faster than
//!   `intent.commit_closing_mm_per_s`); otherwise the close waits, Armed.
//! * Once Closing has started nothing in the vision mode cancels or releases: losing the target
//!   at close range is expected (releases come from the cycle, the buttons and the supervisor).
//! * Post-grasp **lockout**: back in Idle, no new lock until `cancel_frames` of the window are
//!   *away* frames: a valid frame with the table's normal within `intent.upright_max_deg` of its
//!   normal at the lock (palm-down, or no plane, is not away) and no seen object within
//!   τ + `hysteresis_mm` at a bearing ≤ `intent.pass_by_bearing_deg` (a held object, fixed in
//!   the camera frame near the lens, is not away).

use exograsp_core::config::{ControlGate, ControlLawConfig};
use exograsp_core::{Detection, Status};
use serde::{Deserialize, Serialize};

use crate::cycle::GraspCycle;
use crate::error::{check, finite_nonneg, finite_pos, ControlError};
use crate::event::{Phase, Reason, StepCtx};
use crate::intent::{
    evidence_of_track, ray_angle_deg, Evidence, IntentConfig, IntentReason, IntentRule,
};
use crate::tau::TauModel;
use crate::track::{Tracker, TrackerConfig};

/// Which rule chooses the target the vision mode arms on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum VisionTargetRule {
    /// `"eq14"`: the paper's rule, faithfully — each frame's eq. 14 target
    /// ([`exograsp_core::Detection::target`]) with the frame-count hysteresis and centroid-jump
    /// test described above. The tracker still runs, only to report the target's track id.
    #[serde(rename = "eq14")]
    Eq14,
    /// `"intent"` (the default; departs from the paper, measured better than eq. 14 on the
    /// whole grasp protocol): the object the hand is closing on over time
    /// ([`crate::intent`]) on tracked clusters ([`crate::track`]); the lock follows the track
    /// id, a pending grasp is cancelled on withdraw, pass-by or loss beyond the contact range,
    /// the close starts after the delay only once the hand is at the object or still closing on
    /// it, and the post-grasp lockout holds until the table is seen again upright with no object
    /// within τ + hysteresis near the optical axis (see the module documentation). A still hand
    /// never arms (`intent.min_approach_mm`); a hand that stops short of the commit range waits,
    /// Armed (set `intent.commit_range_mm` high to close after the delay wherever the hand is).
    #[default]
    #[serde(rename = "intent")]
    Intent,
}

/// The vision mode's current target, for logging (camera frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetIdentity {
    /// Track id ([`crate::track::Track::track_id`]), if the target is tracked.
    pub track_id: Option<u64>,
    /// Cluster id in the last frame (`None` when the locked track is hidden or coasting).
    pub cluster_id: Option<u32>,
    /// Centroid, mm, camera frame (estimated while hidden).
    pub centroid_mm: [f64; 3],
    /// Gated distance (z_o or ‖c‖₂ per [`VisionConfig::gate`]), mm.
    pub distance_mm: f64,
    /// Whether this is the locked target of a pending or committed grasp (target rule
    /// `intent`, phases Armed to Releasing), rather than the current candidate.
    pub locked: bool,
}

/// The locked track of the intent rule.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Lock {
    track_id: u64,
    ray_mm: [f64; 3],
    normal: Option<[f64; 3]>,
    centroid_mm: [f64; 3],
    cluster_id: Option<u32>,
    last_range_mm: f64,
    last_distance_mm: f64,
    last_range_rate_mm_per_s: f64,
    frames_missing: u32,
    /// While the locked object is hidden: an object seen ahead (near the optical axis) farther
    /// than it was — the hand has moved back from it (a large object that filled the view).
    ahead_farther: bool,
    /// When the locked object was last seen, s.
    last_seen_s: f64,
}

/// Parameters of the vision mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisionConfig {
    /// Which distance gates eq. 15. Default z_o (eq. 15).
    pub gate: ControlGate,
    /// τ model. Default [`TauModel::HandReach`].
    pub tau: TauModel,
    /// Delay between arming and closing, s. Default 3.0 s (Section III-A).
    pub delay_s: f64,
    /// n: frames in the sliding window (1..=32). Default 5.
    pub window_frames: u32,
    /// k to arm: *in* frames needed in the window. Default 3.
    pub trigger_frames: u32,
    /// k to cancel (and to clear the post-grasp lockout): *out* frames needed. Default 3.
    pub cancel_frames: u32,
    /// Hysteresis band above τ, mm: *moved away* means d ≥ τ + this. Default 50 mm.
    pub hysteresis_mm: f64,
    /// A target centroid moving more than this between consecutive frames is a different
    /// object, mm. Default 100 mm (3 m/s at 30 fps, faster than a reaching hand). Target rule
    /// `eq14` only.
    pub jump_mm: f64,
    /// Target rule: `"intent"` (default; departs from the paper) or `"eq14"` (the paper); see
    /// [`VisionTargetRule`].
    pub target_rule: VisionTargetRule,
    /// Cluster tracker (both rules: with `eq14` only for the logged track id).
    pub tracker: TrackerConfig,
    /// Intent rule and its arming, cancelling and lockout thresholds (target rule `intent`).
    pub intent: IntentConfig,
}

impl Default for VisionConfig {
    fn default() -> Self {
        Self {
            gate: ControlGate::Z,
            tau: TauModel::default(),
            delay_s: 3.0,
            window_frames: 5,
            trigger_frames: 3,
            cancel_frames: 3,
            hysteresis_mm: 50.0,
            jump_mm: 100.0,
            target_rule: VisionTargetRule::default(),
            tracker: TrackerConfig::default(),
            intent: IntentConfig::default(),
        }
    }
}

impl VisionConfig {
    /// The vision mode with the perception core's eq. 15 settings: fixed τ = `law.tau_mm` and
    /// the same distance gate (the core's `v` is a servo command; here the closing velocity is
    /// [`crate::cycle::CycleConfig::close_velocity_per_s`]).
    pub fn from_core(law: &ControlLawConfig) -> Self {
        Self {
            gate: law.gate,
            tau: TauModel::Fixed { tau_mm: law.tau_mm },
            ..Self::default()
        }
    }

    /// Checks every field; `field` is the path of this value in the configuration.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        let f = |n: &str| format!("{field}.{n}");
        self.tau.validate(&f("tau"))?;
        check(
            finite_nonneg(self.delay_s),
            &f("delay_s"),
            "a finite value >= 0",
            self.delay_s,
        )?;
        check(
            (1..=32).contains(&self.window_frames),
            &f("window_frames"),
            "an integer in 1..=32",
            self.window_frames,
        )?;
        check(
            (1..=self.window_frames).contains(&self.trigger_frames),
            &f("trigger_frames"),
            "an integer in 1..=window_frames",
            self.trigger_frames,
        )?;
        check(
            (1..=self.window_frames).contains(&self.cancel_frames),
            &f("cancel_frames"),
            "an integer in 1..=window_frames",
            self.cancel_frames,
        )?;
        check(
            finite_nonneg(self.hysteresis_mm),
            &f("hysteresis_mm"),
            "a finite value >= 0",
            self.hysteresis_mm,
        )?;
        check(
            finite_pos(self.jump_mm),
            &f("jump_mm"),
            "a finite value > 0",
            self.jump_mm,
        )?;
        self.tracker.validate(&f("tracker"))?;
        self.intent.validate(&f("intent"))
    }
}

/// What the vision mode needs from a frame's [`Detection`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetObservation {
    /// The gated distance (z_o or ‖c‖₂), mm.
    pub distance_mm: f64,
    /// Target centroid, mm, camera frame.
    pub centroid_mm: [f64; 3],
    /// Largest PCA extent of the target's cluster, mm, if the cluster is present.
    pub max_extent_mm: Option<f64>,
}

impl TargetObservation {
    /// The target of a detection (none unless the status is `ok` and the distance is finite).
    pub fn from_detection(det: &Detection, gate: ControlGate) -> Option<Self> {
        if det.status != Status::Ok {
            return None;
        }
        let t = det.target?;
        let distance_mm = match gate {
            ControlGate::Z => t.z_mm,
            ControlGate::Norm => t.distance_mm,
        };
        if !distance_mm.is_finite() {
            return None;
        }
        let max_extent_mm = det
            .clusters
            .iter()
            .find(|c| c.id == t.id)
            .map(|c| c.extent_mm.iter().copied().fold(0.0, f64::max));
        Some(Self {
            distance_mm,
            centroid_mm: t.centroid_mm,
            max_extent_mm,
        })
    }
}

/// Classification of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Class {
    In,
    Band,
    Out(Reason2),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Reason2 {
    Lost,
    MovedAway { distance_mm: f64, tau_mm: f64 },
    Jumped { jump_mm: f64 },
}

impl Reason2 {
    fn reason(self) -> Reason {
        match self {
            Reason2::Lost => Reason::TargetLost,
            Reason2::MovedAway {
                distance_mm,
                tau_mm,
            } => Reason::TargetMovedAway {
                distance_mm,
                tau_mm,
            },
            Reason2::Jumped { jump_mm } => Reason::TargetJumped { jump_mm },
        }
    }
}

/// The vision-mode trigger (the grasp itself is a [`GraspCycle`]).
#[derive(Debug, Clone, PartialEq)]
pub struct VisionMode {
    cfg: VisionConfig,
    in_mask: u32,
    out_mask: u32,
    seen_phase: Phase,
    lockout: bool,
    last_centroid: Option<[f64; 3]>,
    jump_run: u32,
    tau_mm: f64,
    tracker: Tracker,
    intent: IntentRule,
    frame_obs: Option<TargetObservation>,
    frame_eq14_cluster: Option<u32>,
    frame_status: Status,
    frame_normal: Option<[f64; 3]>,
    frame_time_s: f64,
    lock: Option<Lock>,
    held: Option<Lock>,
    candidate: Option<u64>,
}

impl VisionMode {
    /// A new vision mode; `cfg` should be validated.
    pub fn new(cfg: VisionConfig) -> Self {
        let tau_mm = cfg.tau.tau_mm(None);
        Self {
            in_mask: 0,
            out_mask: 0,
            seen_phase: Phase::Idle,
            lockout: false,
            last_centroid: None,
            jump_run: 0,
            tau_mm,
            tracker: Tracker::new(cfg.tracker.clone()),
            intent: IntentRule::new(cfg.intent.clone()),
            frame_obs: None,
            frame_eq14_cluster: None,
            frame_status: Status::NoObjects,
            frame_normal: None,
            frame_time_s: 0.0,
            lock: None,
            held: None,
            candidate: None,
            cfg,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &VisionConfig {
        &self.cfg
    }

    /// τ of the last frame, mm.
    pub fn tau_mm(&self) -> f64 {
        self.tau_mm
    }

    /// Whether the post-grasp lockout is on (no arming until the target is out).
    pub fn locked_out(&self) -> bool {
        self.lockout
    }

    /// Forgets the frame window and the previous target (used while the supervisor is not
    /// armed, so frames seen before a fault never count after a re-arm).
    pub fn reset_window(&mut self) {
        self.in_mask = 0;
        self.out_mask = 0;
        self.last_centroid = None;
        self.jump_run = 0;
        self.candidate = None;
        // Not armed: the cycle has cancelled a pending grasp, so no lock remains.
        self.lock = None;
    }

    /// The cluster tracker (updated by [`VisionMode::observe`]).
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// The intent rule's state (updated by [`VisionMode::observe`] with either target rule, so
    /// that both can be compared on the same frames).
    pub fn intent(&self) -> &IntentRule {
        &self.intent
    }

    /// The intent rule holds a lock whose object was last seen within
    /// `intent.contact_range_mm`: the hand is at the object and blind frames are expected.
    /// Always false with `eq14` (the paper's rule cancels a lost target).
    pub fn at_close_range(&self) -> bool {
        self.cfg.target_rule == VisionTargetRule::Intent
            && self
                .lock
                .is_some_and(|l| l.last_range_mm <= self.cfg.intent.contact_range_mm)
    }

    /// The current target: with `eq14`, the last frame's eq. 14 target; with `intent`, the
    /// locked track from arming until the end of the grasp (as of the last
    /// [`VisionMode::decide`] or [`VisionMode::tick`]), else the selected candidate.
    pub fn target(&self) -> Option<TargetIdentity> {
        match self.cfg.target_rule {
            VisionTargetRule::Eq14 => self.frame_obs.map(|o| TargetIdentity {
                track_id: self
                    .frame_eq14_cluster
                    .and_then(|c| self.tracker.track_of_cluster(c))
                    .map(|t| t.track_id),
                cluster_id: self.frame_eq14_cluster,
                centroid_mm: o.centroid_mm,
                distance_mm: o.distance_mm,
                locked: false,
            }),
            VisionTargetRule::Intent => {
                if let Some(l) = self.lock.or(self.held.filter(|_| {
                    matches!(
                        self.seen_phase,
                        Phase::Closing | Phase::Holding | Phase::Releasing
                    )
                })) {
                    Some(TargetIdentity {
                        track_id: Some(l.track_id),
                        cluster_id: l.cluster_id,
                        centroid_mm: l.centroid_mm,
                        distance_mm: l.last_distance_mm,
                        locked: true,
                    })
                } else {
                    self.intent.selected().map(|e| TargetIdentity {
                        track_id: Some(e.track_id),
                        cluster_id: e.cluster_id,
                        centroid_mm: e.centroid_mm,
                        distance_mm: self.gated(e.centroid_mm),
                        locked: false,
                    })
                }
            }
        }
    }

    /// The gated distance (z_o or ‖c‖₂) of a centroid, mm.
    fn gated(&self, c: [f64; 3]) -> f64 {
        gated_distance(self.cfg.gate, c)
    }

    /// Takes in a new frame at `now_s`: updates the tracker and the intent rule and keeps the
    /// frame's eq. 14 target and table plane for [`VisionMode::decide`]. Call it for every
    /// frame, also while the supervisor is not armed (the tracks then stay current).
    pub fn observe(&mut self, det: &Detection, now_s: f64) {
        self.tracker.update(det, now_s);
        self.intent.update(&self.tracker, now_s);
        self.frame_obs = TargetObservation::from_detection(det, self.cfg.gate);
        self.frame_eq14_cluster = self.frame_obs.and(det.target.map(|t| t.id));
        self.frame_status = det.status;
        self.frame_normal = det.plane.map(|p| p.plane.normal);
        self.frame_time_s = now_s;
        // The locked (or held) track's last seen centroid, for the log; a track that ended
        // (hidden for longer than the tracker coasts) keeps its id and last seen centroid.
        let gate = self.cfg.gate;
        for l in [self.lock.as_mut(), self.held.as_mut()]
            .into_iter()
            .flatten()
        {
            match self.tracker.track(l.track_id).filter(|t| t.visible()) {
                Some(t) => {
                    l.centroid_mm = t.centroid_mm;
                    l.cluster_id = t.cluster_id;
                    l.last_distance_mm = gated_distance(gate, t.centroid_mm);
                }
                None => l.cluster_id = None,
            }
        }
    }

    /// Decides on the frame last passed to [`VisionMode::observe`] under `motor_state`: the
    /// configured target rule may arm, cancel or clear the lockout; then the time rules of
    /// [`VisionMode::tick`] run.
    pub fn decide(&mut self, motor_state: bool, cycle: &mut GraspCycle, ctx: &mut StepCtx<'_>) {
        match self.cfg.target_rule {
            VisionTargetRule::Eq14 => {
                let obs = self.frame_obs;
                self.on_frame(obs.as_ref(), motor_state, cycle, ctx);
            }
            VisionTargetRule::Intent => self.on_frame_intent(motor_state, cycle, ctx),
        }
    }

    /// [`VisionMode::observe`] then [`VisionMode::decide`], at the step's time.
    pub fn on_detection(
        &mut self,
        det: &Detection,
        motor_state: bool,
        cycle: &mut GraspCycle,
        ctx: &mut StepCtx<'_>,
    ) {
        self.observe(det, ctx.now_s);
        self.decide(motor_state, cycle, ctx);
    }

    fn push_in(&mut self, is_in: bool) -> u32 {
        let w = self.window();
        self.in_mask = ((self.in_mask << 1) | is_in as u32) & w;
        self.in_mask.count_ones()
    }

    fn push_out(&mut self, is_out: bool) -> u32 {
        let w = self.window();
        self.out_mask = ((self.out_mask << 1) | is_out as u32) & w;
        self.out_mask.count_ones()
    }

    /// Post-grasp lockout (intent): the table is seen upright again (the plane normal within
    /// `upright_max_deg` of the normal at the lock) and no confirmed object is within
    /// τ + hysteresis near the optical axis.
    fn away_frame(&self) -> bool {
        if !matches!(self.frame_status, Status::Ok | Status::NoObjects) {
            return false;
        }
        let reference = self.held.and_then(|h| h.normal);
        if let (Some(n), Some(r)) = (self.frame_normal, reference) {
            if ray_angle_deg(n, r) > self.cfg.intent.upright_max_deg {
                return false;
            }
        }
        !self.intent.evidence().iter().any(|e| {
            e.visible
                && e.bearing_deg <= self.cfg.intent.pass_by_bearing_deg
                && self.gated(e.centroid_mm)
                    < self.cfg.tau.tau_mm(Some(e.max_extent_mm)) + self.cfg.hysteresis_mm
        })
    }

    /// Whether `e` counts as *in* for arming (intent).
    fn intent_in(&mut self, e: &Evidence) -> bool {
        let ic = &self.cfg.intent;
        let tau = self.cfg.tau.tau_mm(Some(e.max_extent_mm));
        self.tau_mm = tau;
        e.visible
            && !e.segmented
            && self.gated(e.centroid_mm) < tau
            && e.bearing_deg <= ic.max_bearing_deg
            && e.approached_mm >= ic.min_approach_mm
            && e.range_rate_mm_per_s <= ic.withdraw_mm_per_s
    }

    /// Classifies the locked track in this frame: `Some(reason)` = *out*, `None` = not out.
    fn locked_out_reason(&mut self) -> Option<IntentReason> {
        let ic = self.cfg.intent.clone();
        let lock = self.lock?;
        let frames = 1 + (ic.window_s * 1000.0) as usize; // only persistence uses it
        let evidence = self.intent.evidence_of(lock.track_id).copied().or_else(|| {
            self.tracker
                .track(lock.track_id)
                .map(|t| evidence_of_track(t, self.frame_time_s, ic.window_s, frames))
        });
        // A frame with too few valid points (something within the camera's minimum range, the
        // hand occluding) says nothing about where the locked object went.
        let blind = self.frame_status == Status::InvalidFrame;
        let lost = |l: &Lock| {
            (!blind && l.last_range_mm > ic.contact_range_mm).then_some(IntentReason::Lost {
                track_id: l.track_id,
                last_range_mm: l.last_range_mm,
                frames_missing: l.frames_missing,
            })
        };
        let Some(e) = evidence.filter(|e| e.visible) else {
            // Hidden. The nearest object now seen ahead (within the lock's bearing limit): if it
            // is farther than the locked one was, the hand has moved back from it — a large
            // object that filled the view comes back into range as the hand withdraws.
            let ahead_mm = self
                .tracker
                .tracks()
                .iter()
                .filter(|t| t.cluster_id.is_some() && t.track_id != lock.track_id)
                .filter(|t| crate::intent::bearing_deg(t.centroid_mm) <= ic.max_bearing_deg)
                .map(|t| crate::track::norm(t.centroid_mm))
                .fold(f64::INFINITY, f64::min);
            let l = self.lock.as_mut()?;
            l.frames_missing = l.frames_missing.saturating_add(1);
            l.ahead_farther =
                ahead_mm.is_finite() && ahead_mm > l.last_range_mm + ic.min_approach_mm;
            let l = *l;
            if l.ahead_farther {
                return Some(IntentReason::Withdrawn {
                    track_id: l.track_id,
                    cluster_id: None,
                    distance_mm: ahead_mm,
                    range_rate_mm_per_s: (ahead_mm - l.last_range_mm)
                        / (self.frame_time_s - l.last_seen_s).max(1e-3),
                    withdraw_mm_per_s: ic.withdraw_mm_per_s,
                });
            }
            return lost(&l);
        };
        let distance_mm = self.gated(e.centroid_mm);
        let tau_mm = self.cfg.tau.tau_mm(Some(e.max_extent_mm));
        self.tau_mm = tau_mm;
        if let Some(l) = self.lock.as_mut() {
            l.frames_missing = 0;
            l.ahead_farther = false;
            l.last_seen_s = self.frame_time_s;
            l.last_range_mm = e.range_mm;
            l.last_distance_mm = distance_mm;
            l.last_range_rate_mm_per_s = e.range_rate_mm_per_s;
        }
        // Within the contact range, or while the object's cluster is merged with another or
        // re-segmented, its centroid says little about where the hand is going.
        if e.range_mm <= ic.contact_range_mm || e.segmented {
            return None;
        }
        let sweep_deg = ray_angle_deg(lock.ray_mm, e.centroid_mm);
        if e.range_rate_mm_per_s > ic.withdraw_mm_per_s {
            Some(IntentReason::Withdrawn {
                track_id: e.track_id,
                cluster_id: e.cluster_id,
                distance_mm,
                range_rate_mm_per_s: e.range_rate_mm_per_s,
                withdraw_mm_per_s: ic.withdraw_mm_per_s,
            })
        } else if (e.bearing_deg > ic.pass_by_bearing_deg || sweep_deg > ic.pass_by_sweep_deg)
            && e.range_rate_mm_per_s > -ic.commit_closing_mm_per_s
        {
            Some(IntentReason::PassedBy {
                track_id: e.track_id,
                cluster_id: e.cluster_id,
                distance_mm,
                bearing_deg: e.bearing_deg,
                sweep_deg,
            })
        } else if distance_mm >= tau_mm + self.cfg.hysteresis_mm {
            Some(IntentReason::MovedAway {
                track_id: e.track_id,
                cluster_id: e.cluster_id,
                distance_mm,
                tau_mm,
            })
        } else {
            None
        }
    }

    /// Target rule `intent` on the observed frame (see [`VisionTargetRule::Intent`]).
    fn on_frame_intent(
        &mut self,
        motor_state: bool,
        cycle: &mut GraspCycle,
        ctx: &mut StepCtx<'_>,
    ) {
        self.sync_phase(cycle);
        match cycle.phase() {
            Phase::Idle => {
                if !motor_state {
                    self.in_mask = 0;
                } else if self.lockout {
                    let away = self.away_frame();
                    if self.push_out(away) >= self.cfg.cancel_frames {
                        self.lockout = false;
                        self.held = None;
                        self.in_mask = 0;
                        self.out_mask = 0;
                    }
                } else {
                    let sel = self.intent.selected().copied();
                    let id = sel.map(|e| e.track_id);
                    if id != self.candidate {
                        self.in_mask = 0;
                        self.candidate = id;
                    }
                    let is_in = sel.is_some_and(|e| self.intent_in(&e));
                    if self.push_in(is_in) >= self.cfg.trigger_frames {
                        if let Some(e) = sel {
                            let distance_mm = self.gated(e.centroid_mm);
                            self.lock = Some(Lock {
                                track_id: e.track_id,
                                ray_mm: e.centroid_mm,
                                normal: self.frame_normal,
                                centroid_mm: e.centroid_mm,
                                cluster_id: e.cluster_id,
                                last_range_mm: e.range_mm,
                                last_distance_mm: distance_mm,
                                last_range_rate_mm_per_s: e.range_rate_mm_per_s,
                                frames_missing: 0,
                                ahead_farther: false,
                                last_seen_s: self.frame_time_s,
                            });
                            let reason = IntentReason::Locked {
                                track_id: e.track_id,
                                cluster_id: e.cluster_id,
                                distance_mm,
                                tau_mm: self.tau_mm,
                                bearing_deg: e.bearing_deg,
                                range_rate_mm_per_s: e.range_rate_mm_per_s,
                                approached_mm: e.approached_mm,
                                time_to_contact_s: e.time_to_contact_s,
                                score: e.smoothed_score,
                            };
                            cycle.transition(Phase::Armed, Reason::Intent(reason), ctx);
                        }
                    }
                }
            }
            Phase::Armed => {
                let out = self.locked_out_reason();
                if self.push_out(out.is_some()) >= self.cfg.cancel_frames {
                    if let Some(r) = out {
                        cycle.transition(Phase::Idle, Reason::Intent(r), ctx);
                    }
                }
            }
            Phase::Closing | Phase::Holding | Phase::Releasing => {}
        }
        self.tick(motor_state, cycle, ctx);
    }

    fn window(&self) -> u32 {
        if self.cfg.window_frames >= 32 {
            u32::MAX
        } else {
            (1u32 << self.cfg.window_frames) - 1
        }
    }

    fn sync_phase(&mut self, cycle: &GraspCycle) {
        let p = cycle.phase();
        if p != self.seen_phase {
            self.in_mask = 0;
            self.out_mask = 0;
            if matches!(p, Phase::Closing | Phase::Holding | Phase::Releasing) {
                self.lockout = true;
                if let Some(l) = self.lock.take() {
                    self.held = Some(l);
                }
            }
            if p == Phase::Idle {
                self.lock = None;
            }
            self.seen_phase = p;
        }
    }

    /// Processes a new frame's target (`None` = no target) under `motor_state`; may arm, cancel
    /// or clear the lockout. Call [`VisionMode::tick`] afterwards in the same step.
    pub fn on_frame(
        &mut self,
        target: Option<&TargetObservation>,
        motor_state: bool,
        cycle: &mut GraspCycle,
        ctx: &mut StepCtx<'_>,
    ) {
        self.sync_phase(cycle);
        let class = match target {
            None => Class::Out(Reason2::Lost),
            Some(t) => {
                let tau = self.cfg.tau.tau_mm(t.max_extent_mm);
                self.tau_mm = tau;
                let jump = self.last_centroid.map(|c| dist(c, t.centroid_mm));
                match jump {
                    Some(j) if j > self.cfg.jump_mm => Class::Out(Reason2::Jumped { jump_mm: j }),
                    _ if t.distance_mm < tau => Class::In,
                    _ if t.distance_mm >= tau + self.cfg.hysteresis_mm => {
                        Class::Out(Reason2::MovedAway {
                            distance_mm: t.distance_mm,
                            tau_mm: tau,
                        })
                    }
                    _ => Class::Band,
                }
            }
        };
        // Track the target: a jump frame does not move the anchor (so one outlier frame counts
        // once, not twice), unless the jump persists for `cancel_frames` frames, in which case
        // the new object is accepted as the tracked one.
        if let Some(t) = target {
            if matches!(class, Class::Out(Reason2::Jumped { .. })) {
                self.jump_run += 1;
                if self.jump_run >= self.cfg.cancel_frames {
                    self.last_centroid = Some(t.centroid_mm);
                    self.jump_run = 0;
                }
            } else {
                self.last_centroid = Some(t.centroid_mm);
                self.jump_run = 0;
            }
        }
        let w = self.window();
        self.in_mask = ((self.in_mask << 1) | (class == Class::In) as u32) & w;
        self.out_mask = ((self.out_mask << 1) | matches!(class, Class::Out(_)) as u32) & w;
        let n_in = self.in_mask.count_ones();
        let n_out = self.out_mask.count_ones();

        match cycle.phase() {
            Phase::Idle => {
                if !motor_state {
                    self.in_mask = 0;
                } else if self.lockout {
                    if n_out >= self.cfg.cancel_frames {
                        self.lockout = false;
                        self.in_mask = 0;
                        self.out_mask = 0;
                    }
                } else if n_in >= self.cfg.trigger_frames {
                    let distance_mm = target.map(|t| t.distance_mm).unwrap_or(f64::NAN);
                    cycle.transition(
                        Phase::Armed,
                        Reason::TargetWithinTau {
                            distance_mm,
                            tau_mm: self.tau_mm,
                        },
                        ctx,
                    );
                }
            }
            Phase::Armed => {
                if let Class::Out(r) = class {
                    if n_out >= self.cfg.cancel_frames {
                        cycle.transition(Phase::Idle, r.reason(), ctx);
                    }
                }
            }
            Phase::Closing | Phase::Holding | Phase::Releasing => {}
        }
        self.tick(motor_state, cycle, ctx);
    }

    /// Time-driven rules, every step: cancel when `motor_state` is false, close when the delay
    /// has elapsed.
    pub fn tick(&mut self, motor_state: bool, cycle: &mut GraspCycle, ctx: &mut StepCtx<'_>) {
        self.sync_phase(cycle);
        if cycle.phase() != Phase::Armed {
            return;
        }
        if !motor_state {
            cycle.transition(Phase::Idle, Reason::MotorStateFalse, ctx);
        } else if ctx.now_s - cycle.state().since_s >= self.cfg.delay_s - crate::TIME_EPS_S {
            let ic = &self.cfg.intent;
            if self.cfg.target_rule == VisionTargetRule::Intent
                && self.lock.is_some_and(|l| {
                    l.last_range_mm > ic.commit_range_mm
                        && (l.last_range_rate_mm_per_s > -ic.commit_closing_mm_per_s
                            // Hidden, and the view ahead farther than it was: the closing
                            // speed seen before is stale, the hand has moved back.
                            || l.ahead_farther)
                })
            {
                // The hand has stopped short of the locked object (or is moving away): the close
                // waits, Armed, until the hand goes on to the object; the withdraw, pass-by and
                // moved-away rules cancel it otherwise.
                return;
            }
            let reason = match (self.cfg.target_rule, self.lock) {
                (VisionTargetRule::Intent, Some(l)) => Reason::Intent(IntentReason::DelayElapsed {
                    delay_s: self.cfg.delay_s,
                    track_id: l.track_id,
                    cluster_id: l.cluster_id,
                    distance_mm: l.last_distance_mm,
                }),
                _ => Reason::DelayElapsed {
                    delay_s: self.cfg.delay_s,
                },
            };
            cycle.transition(Phase::Closing, reason, ctx);
        }
        self.sync_phase(cycle);
    }
}

/// The distance eq. 15 gates on: z_o, or ‖c‖₂ (Algorithm 1), mm.
fn gated_distance(gate: ControlGate, c: [f64; 3]) -> f64 {
    match gate {
        ControlGate::Z => c[2],
        ControlGate::Norm => crate::track::norm(c),
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::{Event, EventKind};

    struct Rig {
        mode: VisionMode,
        cycle: GraspCycle,
        events: Vec<Event>,
        frame: u64,
    }

    impl Rig {
        fn new(cfg: VisionConfig) -> Self {
            Self {
                mode: VisionMode::new(cfg),
                cycle: GraspCycle::new(0.0),
                events: Vec::new(),
                frame: 0,
            }
        }
        fn fixed(tau_mm: f64) -> Self {
            Self::new(VisionConfig {
                tau: TauModel::Fixed { tau_mm },
                ..VisionConfig::default()
            })
        }
        fn frame_at(&mut self, t: f64, target: Option<TargetObservation>, motor: bool) -> Phase {
            self.frame += 1;
            let mut ctx = StepCtx {
                now_s: t,
                frame: Some(self.frame),
                events: &mut self.events,
            };
            self.mode
                .on_frame(target.as_ref(), motor, &mut self.cycle, &mut ctx);
            self.cycle.phase()
        }
        fn dist(&mut self, t: f64, d: f64) -> Phase {
            self.frame_at(t, Some(obs(d)), true)
        }
        fn tick(&mut self, t: f64, motor: bool) -> Phase {
            let mut ctx = StepCtx {
                now_s: t,
                frame: None,
                events: &mut self.events,
            };
            self.mode.tick(motor, &mut self.cycle, &mut ctx);
            self.cycle.phase()
        }
        fn last_reason(&self) -> Option<Reason> {
            self.events.iter().rev().find_map(|e| match &e.kind {
                EventKind::Mode { reason, .. } => Some(reason.clone()),
                _ => None,
            })
        }
    }

    fn obs(d: f64) -> TargetObservation {
        TargetObservation {
            distance_mm: d,
            centroid_mm: [0.0, 0.0, d],
            max_extent_mm: Some(100.0),
        }
    }

    /// Arms with three in-frames at 0.0, 0.1, 0.2 s; returns the arming time.
    fn arm(r: &mut Rig) -> f64 {
        assert_eq!(r.dist(0.0, 300.0), Phase::Idle);
        assert_eq!(r.dist(0.1, 300.0), Phase::Idle);
        assert_eq!(r.dist(0.2, 300.0), Phase::Armed);
        0.2
    }

    #[test]
    fn closes_after_exactly_the_3_s_delay() {
        let mut r = Rig::fixed(400.0);
        let t0 = arm(&mut r);
        assert!(matches!(
            r.last_reason(),
            Some(Reason::TargetWithinTau { tau_mm, .. }) if tau_mm == 400.0
        ));
        // Frames keep arriving every 0.1 s; the delay is counted from the arming frame.
        let mut t = t0;
        for _ in 0..28 {
            t += 0.1;
            assert_eq!(r.dist(t, 300.0), Phase::Armed, "t={t}");
        }
        assert_eq!(r.tick(t0 + 2.9, true), Phase::Armed, "not at 2.9 s");
        assert_eq!(r.tick(t0 + 2.999, true), Phase::Armed);
        assert_eq!(r.tick(t0 + 3.0, true), Phase::Closing, "at 3.0 s");
        assert_eq!(r.last_reason(), Some(Reason::DelayElapsed { delay_s: 3.0 }));
        let e = r.events.last().unwrap();
        assert_eq!(e.time_s, t0 + 3.0);
    }

    #[test]
    fn delay_is_configurable() {
        let mut r = Rig::new(VisionConfig {
            tau: TauModel::Fixed { tau_mm: 400.0 },
            delay_s: 1.0,
            ..VisionConfig::default()
        });
        let t0 = arm(&mut r);
        assert_eq!(r.tick(t0 + 0.99, true), Phase::Armed);
        assert_eq!(r.tick(t0 + 1.0, true), Phase::Closing);
    }

    #[test]
    fn one_noisy_frame_does_not_trigger() {
        let mut r = Rig::fixed(400.0);
        // Out at 460 mm (≥ τ + 50), one in-frame at 380 mm every 10 frames.
        for k in 0..50 {
            let d = if k % 10 == 5 { 380.0 } else { 460.0 };
            assert_eq!(r.dist(k as f64 * 0.1, d), Phase::Idle);
        }
        // Two in-frames within the 5-frame window are still not enough.
        r.dist(5.0, 380.0);
        r.dist(5.1, 460.0);
        r.dist(5.2, 380.0);
        assert_eq!(r.dist(5.3, 460.0), Phase::Idle);
        // A third one is.
        assert_eq!(r.dist(5.4, 380.0), Phase::Armed);
    }

    #[test]
    fn one_noisy_frame_does_not_cancel() {
        let mut r = Rig::fixed(400.0);
        let t0 = arm(&mut r);
        assert_eq!(
            r.frame_at(t0 + 0.1, None, true),
            Phase::Armed,
            "one lost frame"
        );
        assert_eq!(r.dist(t0 + 0.2, 300.0), Phase::Armed);
        assert_eq!(r.dist(t0 + 0.3, 300.0), Phase::Armed);
        assert_eq!(
            r.dist(t0 + 0.4, 900.0),
            Phase::Armed,
            "one far outlier frame"
        );
        assert_eq!(
            r.dist(t0 + 0.5, 300.0),
            Phase::Armed,
            "counted once, not as a jump back"
        );
        assert_eq!(r.dist(t0 + 0.6, 300.0), Phase::Armed);
        assert_eq!(
            r.tick(t0 + 3.0, true),
            Phase::Closing,
            "the delay is not restarted"
        );
    }

    #[test]
    fn cancels_when_target_lost_during_delay() {
        let mut r = Rig::fixed(400.0);
        let t0 = arm(&mut r);
        assert_eq!(r.frame_at(t0 + 0.1, None, true), Phase::Armed);
        assert_eq!(r.frame_at(t0 + 0.2, None, true), Phase::Armed);
        assert_eq!(r.frame_at(t0 + 0.3, None, true), Phase::Idle);
        assert_eq!(r.last_reason(), Some(Reason::TargetLost));
        assert_eq!(
            r.tick(t0 + 3.0, true),
            Phase::Idle,
            "no close after a cancel"
        );
    }

    #[test]
    fn cancels_when_target_moves_away_but_not_inside_the_band() {
        let mut r = Rig::fixed(400.0);
        let t0 = arm(&mut r);
        // τ ≤ d < τ + 50: the hysteresis band neither cancels nor counts as in.
        assert_eq!(r.dist(t0 + 0.1, 360.0), Phase::Armed);
        assert_eq!(r.dist(t0 + 0.2, 400.0), Phase::Armed);
        for k in 3..=10 {
            assert_eq!(r.dist(t0 + 0.1 * k as f64, 440.0), Phase::Armed);
        }
        let t1 = t0 + 1.0;
        assert_eq!(r.dist(t1 + 0.1, 450.0), Phase::Armed);
        assert_eq!(r.dist(t1 + 0.2, 460.0), Phase::Armed);
        assert_eq!(r.dist(t1 + 0.3, 470.0), Phase::Idle);
        assert_eq!(
            r.last_reason(),
            Some(Reason::TargetMovedAway {
                distance_mm: 470.0,
                tau_mm: 400.0
            })
        );
    }

    #[test]
    fn cancels_when_the_target_jumps_to_another_object() {
        let mut r = Rig::fixed(400.0);
        let t0 = arm(&mut r);
        let other = |x: f64| TargetObservation {
            distance_mm: 300.0,
            centroid_mm: [x, 0.0, 300.0],
            max_extent_mm: None,
        };
        // Another object 250 mm to the side becomes the nearest one, at the same distance.
        assert_eq!(r.frame_at(t0 + 0.1, Some(other(250.0)), true), Phase::Armed);
        assert_eq!(r.frame_at(t0 + 0.2, Some(other(250.0)), true), Phase::Armed);
        assert_eq!(r.frame_at(t0 + 0.3, Some(other(250.0)), true), Phase::Idle);
        assert!(
            matches!(r.last_reason(), Some(Reason::TargetJumped { jump_mm }) if (jump_mm - 250.0).abs() < 1e-9)
        );
    }

    #[test]
    fn motor_state_gates_the_law() {
        let mut r = Rig::fixed(400.0);
        for k in 0..10 {
            assert_eq!(
                r.frame_at(k as f64 * 0.1, Some(obs(300.0)), false),
                Phase::Idle,
                "eq. 15 is not evaluated while motor_state is false"
            );
        }
        // Becoming true: the window starts afresh, so it takes k frames to arm.
        assert_eq!(r.dist(1.0, 300.0), Phase::Idle);
        assert_eq!(r.dist(1.1, 300.0), Phase::Idle);
        assert_eq!(r.dist(1.2, 300.0), Phase::Armed);
        assert_eq!(r.tick(1.5, false), Phase::Idle);
        assert_eq!(r.last_reason(), Some(Reason::MotorStateFalse));
    }

    #[test]
    fn no_rearm_on_the_same_object_after_a_grasp() {
        let mut r = Rig::fixed(400.0);
        let t0 = arm(&mut r);
        assert_eq!(r.tick(t0 + 3.0, true), Phase::Closing);
        let mut ctx = StepCtx {
            now_s: t0 + 4.0,
            frame: None,
            events: &mut r.events,
        };
        r.cycle
            .transition(Phase::Releasing, Reason::ReleaseButton, &mut ctx);
        r.cycle.transition(Phase::Idle, Reason::Opened, &mut ctx);
        let mut t = t0 + 4.0;
        for _ in 0..20 {
            t += 0.1;
            assert_eq!(r.dist(t, 300.0), Phase::Idle, "locked out");
        }
        assert!(r.mode.locked_out());
        // The user moves away (80 mm per frame) ...
        for d in [380.0, 460.0, 540.0, 620.0] {
            t += 0.1;
            r.dist(t, d);
        }
        assert!(!r.mode.locked_out(), "moving away clears the lockout");
        // ... and comes back.
        for d in [540.0, 460.0, 380.0, 300.0] {
            t += 0.1;
            assert_eq!(r.dist(t, d), Phase::Idle);
        }
        t += 0.1;
        assert_eq!(r.dist(t, 300.0), Phase::Armed);
    }

    #[test]
    fn adaptive_tau_uses_the_target_extent() {
        let mut r = Rig::new(VisionConfig::default());
        let banana = |d: f64| TargetObservation {
            distance_mm: d,
            centroid_mm: [0.0, 0.0, d],
            max_extent_mm: Some(190.0),
        };
        for k in 0..3 {
            r.frame_at(k as f64 * 0.1, Some(banana(395.0)), true);
        }
        assert_eq!(r.cycle.phase(), Phase::Armed);
        assert!((r.mode.tau_mm() - 400.0).abs() < 1e-9);
        let mut r = Rig::new(VisionConfig::default());
        let small = |d: f64| TargetObservation {
            max_extent_mm: Some(40.0),
            ..banana(d)
        };
        for k in 0..5 {
            r.frame_at(k as f64 * 0.1, Some(small(395.0)), true);
        }
        assert_eq!(
            r.cycle.phase(),
            Phase::Idle,
            "τ = 325 mm for a 40 mm object"
        );
    }

    #[test]
    fn observation_follows_the_configured_gate() {
        use exograsp_core::{Cluster, StageTimes, Target};
        let det = Detection {
            status: Status::Ok,
            reason: None,
            points: 5000,
            plane: None,
            clusters: vec![Cluster {
                id: 3,
                points: 100,
                centroid_mm: [30.0, 40.0, 300.0],
                axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                eigenvalues_mm2: [1.0, 1.0, 1.0],
                extent_mm: [80.0, 120.0, 10.0],
                bbox_px: [0, 0, 1, 1],
                near_mm: 0.0,
            }],
            edges: vec![],
            target: Some(Target {
                id: 3,
                centroid_mm: [30.0, 40.0, 300.0],
                distance_mm: 304.138,
                z_mm: 300.0,
                axis_distance_mm: 50.0,
            }),
            control_state: 90,
            timing_ms: StageTimes::default(),
            point_weight: 1.0,
        };
        let z = TargetObservation::from_detection(&det, ControlGate::Z).unwrap();
        assert_eq!(z.distance_mm, 300.0);
        assert_eq!(z.max_extent_mm, Some(120.0));
        let n = TargetObservation::from_detection(&det, ControlGate::Norm).unwrap();
        assert_eq!(n.distance_mm, 304.138);
        let mut bad = det.clone();
        bad.status = Status::NoPlane;
        assert!(TargetObservation::from_detection(&bad, ControlGate::Z).is_none());
        let from_core = VisionConfig::from_core(&ControlLawConfig::default());
        assert_eq!(from_core.tau, TauModel::Fixed { tau_mm: 400.0 });
        assert_eq!(from_core.gate, ControlGate::Z);
    }

    /// Target rule `intent`: a rig driven by detections.
    mod intent_rule {
        use super::*;
        use crate::intent::IntentReason;
        use exograsp_core::{Cluster, Plane, PlaneFit, StageTimes};

        /// The table's normal seen by a camera pitched 45° down (pointing to the camera side).
        const UP: [f64; 3] = [
            0.0,
            -std::f64::consts::FRAC_1_SQRT_2,
            -std::f64::consts::FRAC_1_SQRT_2,
        ];

        fn det(objects: &[[f64; 3]], normal: Option<[f64; 3]>) -> Detection {
            // Ids in reverse order of the input, so they differ from the tracks' order.
            let n = objects.len() as u32;
            let clusters: Vec<Cluster> = objects
                .iter()
                .enumerate()
                .map(|(k, c)| Cluster {
                    id: n - 1 - k as u32,
                    points: 400,
                    centroid_mm: *c,
                    axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    eigenvalues_mm2: [300.0, 200.0, 100.0],
                    extent_mm: [100.0, 70.0, 60.0],
                    bbox_px: [0, 0, 1, 1],
                    near_mm: 0.0,
                })
                .collect();
            let target = exograsp_core::target::select_target(
                &clusters,
                &exograsp_core::config::TargetConfig::default(),
            );
            let status = match (normal.is_some(), target.is_some()) {
                (false, _) => Status::NoPlane,
                (true, true) => Status::Ok,
                (true, false) => Status::NoObjects,
            };
            Detection {
                status,
                reason: None,
                points: 10_000,
                plane: normal.map(|normal| PlaneFit {
                    plane: Plane {
                        normal,
                        d_mm: 300.0,
                    },
                    inliers: 10_000,
                    iterations: 10,
                }),
                clusters: if normal.is_some() { clusters } else { vec![] },
                edges: vec![],
                target,
                control_state: 90,
                timing_ms: StageTimes::default(),
                point_weight: 1.0,
            }
        }

        fn blind() -> Detection {
            Detection {
                status: Status::InvalidFrame,
                ..det(&[], None)
            }
        }

        struct R {
            mode: VisionMode,
            cycle: GraspCycle,
            events: Vec<crate::event::Event>,
            t: f64,
        }

        impl R {
            fn new() -> Self {
                Self {
                    mode: VisionMode::new(VisionConfig {
                        target_rule: VisionTargetRule::Intent,
                        tau: TauModel::Fixed { tau_mm: 400.0 },
                        ..VisionConfig::default()
                    }),
                    cycle: GraspCycle::new(0.0),
                    events: Vec::new(),
                    t: 0.0,
                }
            }
            /// One frame at 10 fps, then ticks to the next frame.
            fn frame(&mut self, d: &Detection) -> Phase {
                let mut ctx = StepCtx {
                    now_s: self.t,
                    frame: Some((self.t * 10.0).round() as u64),
                    events: &mut self.events,
                };
                self.mode.on_detection(d, true, &mut self.cycle, &mut ctx);
                for k in 1..10 {
                    let mut ctx = StepCtx {
                        now_s: self.t + 0.01 * k as f64,
                        frame: None,
                        events: &mut self.events,
                    };
                    self.mode.tick(true, &mut self.cycle, &mut ctx);
                }
                self.t += 0.1;
                self.cycle.phase()
            }
            fn objects(&mut self, o: &[[f64; 3]]) -> Phase {
                self.frame(&det(o, Some(UP)))
            }
            fn reasons(&self) -> Vec<(Phase, Reason)> {
                self.events
                    .iter()
                    .filter_map(|e| match &e.kind {
                        crate::event::EventKind::Mode { to, reason, .. } => {
                            Some((*to, reason.clone()))
                        }
                        _ => None,
                    })
                    .collect()
            }
            /// The end of a grasp as the cycle would do it.
            fn finish_grasp(&mut self) {
                let mut ctx = StepCtx {
                    now_s: self.t,
                    frame: None,
                    events: &mut self.events,
                };
                self.cycle
                    .transition(Phase::Holding, Reason::CloseTimeout, &mut ctx);
                self.cycle
                    .transition(Phase::Releasing, Reason::ReleaseButton, &mut ctx);
                self.cycle.transition(Phase::Idle, Reason::Opened, &mut ctx);
            }
        }

        /// Approach along the axis at 100 mm/s from `from` down to `to`, mm.
        fn approach(r: &mut R, from: f64, to: f64) -> Vec<Phase> {
            let mut z = from;
            let mut v = Vec::new();
            while z > to {
                v.push(r.objects(&[[5.0, -3.0, z]]));
                z -= 10.0;
            }
            v
        }

        #[test]
        fn one_object_approach_arms_and_closes_with_the_track() {
            let mut r = R::new();
            let phases = approach(&mut r, 700.0, 150.0);
            let armed_at = phases.iter().position(|p| *p == Phase::Armed).unwrap();
            // τ = 400 mm: z < 400 from frame 31 (390 mm); the third in-frame arms (frame 33,
            // 370 mm), as eq. 14 would with one object.
            assert_eq!(armed_at, 33, "{:?}", r.reasons());
            let (_, lock) = &r.reasons()[0];
            let Reason::Intent(IntentReason::Locked {
                track_id,
                cluster_id,
                distance_mm,
                range_rate_mm_per_s,
                bearing_deg,
                ..
            }) = lock
            else {
                panic!("{lock:?}")
            };
            assert_eq!(*cluster_id, Some(0));
            assert!(*distance_mm < 400.0 && *range_rate_mm_per_s < -80.0 && *bearing_deg < 1.0);
            let tgt = r.mode.target().unwrap();
            assert_eq!((tgt.track_id, tgt.locked), (Some(*track_id), true));
            // The hand at the object: hidden (blind frames) — no cancel, the close comes 3 s
            // after the lock.
            while r.cycle.phase() == Phase::Armed {
                r.frame(&blind());
                assert!(r.t < 10.0);
            }
            let (to, why) = r.reasons()[1].clone();
            assert_eq!(to, Phase::Closing);
            assert!(
                matches!(why, Reason::Intent(IntentReason::DelayElapsed { delay_s, track_id: t, .. })
                    if delay_s == 3.0 && t == *track_id),
                "{why:?}"
            );
            let closing = r.cycle.state().since_s;
            let armed = r.events[0].time_s;
            assert!((closing - armed - 3.0).abs() < 1e-9, "{armed} {closing}");
            // While closing, the held target keeps its track id and its last seen centroid.
            let held = r.mode.target().unwrap();
            assert_eq!((held.track_id, held.locked), (Some(*track_id), true));
            assert_eq!(held.cluster_id, None);
            assert!(
                held.centroid_mm[2] >= 150.0 && held.centroid_mm[2] < 200.0,
                "{held:?}"
            );
            assert_eq!(held.distance_mm, held.centroid_mm[2]);
            // Closing, then the object out of sight for long: nothing cancels or releases.
            for _ in 0..30 {
                assert_eq!(r.frame(&det(&[], None)), Phase::Closing);
            }
            assert_eq!(r.mode.target().unwrap().track_id, Some(*track_id));
        }

        #[test]
        fn the_approached_object_wins_over_a_nearer_one() {
            let mut r = R::new();
            // A sits nearer the camera but to the side; B is straight ahead: the camera moves
            // towards B, so every centroid comes 12 mm nearer per frame, with tremor.
            let mut k = 0;
            while r.cycle.phase() != Phase::Closing {
                let s = 12.0 * k as f64;
                let tremor = 3.0 * (k as f64 * 2.1).sin();
                let a = [150.0 + tremor, 80.0, 470.0 - s];
                let b = [tremor, 2.0, 700.0 - s];
                let o: Vec<[f64; 3]> = if a[2] > 250.0 { vec![a, b] } else { vec![b] };
                r.objects(&o);
                // eq. 14 would take A all along (‖A‖ < ‖B‖ until late).
                k += 1;
                assert!(k < 80, "{:?}", r.reasons());
            }
            let tgt = r.mode.target().unwrap();
            assert!(tgt.centroid_mm[0].abs() < 10.0, "locked on B: {tgt:?}");
            assert_eq!(
                r.reasons().len(),
                2,
                "one lock, one close: {:?}",
                r.reasons()
            );
        }

        #[test]
        fn withdraw_cancels_and_never_closes() {
            let mut r = R::new();
            approach(&mut r, 700.0, 300.0);
            assert_eq!(r.cycle.phase(), Phase::Armed);
            for _ in 0..3 {
                r.objects(&[[5.0, -3.0, 300.0]]);
            }
            let mut z: f64 = 300.0;
            for _ in 0..30 {
                z += 20.0;
                assert_ne!(r.objects(&[[5.0, -3.0, z]]), Phase::Closing);
            }
            let (to, why) = r.reasons()[1].clone();
            assert_eq!(to, Phase::Idle);
            assert!(
                matches!(why, Reason::Intent(IntentReason::Withdrawn { range_rate_mm_per_s, distance_mm, .. })
                    if range_rate_mm_per_s > 40.0 && distance_mm < 400.0),
                "{why:?}"
            );
        }

        #[test]
        fn hidden_at_contact_range_then_a_farther_object_ahead_cancels() {
            // A large object fills the view at 290 mm, within the contact range (its cluster is
            // lost, which is no reason to cancel there) and the hand withdraws: what comes into
            // view straight ahead is the background 650 mm away. The closing speed seen before
            // the object was hidden is stale: no close.
            let mut r = R::new();
            approach(&mut r, 700.0, 285.0);
            assert_eq!(r.cycle.phase(), Phase::Armed);
            for _ in 0..40 {
                assert_ne!(r.objects(&[[-8.0, 4.0, 650.0]]), Phase::Closing);
            }
            let (to, why) = r.reasons()[1].clone();
            assert_eq!(to, Phase::Idle);
            assert!(
                matches!(why, Reason::Intent(IntentReason::Withdrawn { cluster_id: None, distance_mm, .. })
                    if distance_mm > 600.0),
                "{why:?}"
            );
        }

        #[test]
        fn stopping_short_waits_and_going_on_commits() {
            let mut r = R::new();
            approach(&mut r, 700.0, 280.0);
            // 5 s still at 280 mm (beyond the commit range): armed, not closing.
            for _ in 0..50 {
                assert_eq!(r.objects(&[[5.0, -3.0, 280.0]]), Phase::Armed);
            }
            // Going on to the object commits.
            let mut z: f64 = 280.0;
            while r.cycle.phase() == Phase::Armed {
                z -= 15.0;
                r.objects(&[[5.0, -3.0, z]]);
                assert!(z > 150.0, "{:?}", r.reasons());
            }
            assert_eq!(r.cycle.phase(), Phase::Closing);
        }

        #[test]
        fn pass_by_cancels_and_never_closes() {
            let mut r = R::new();
            // The hand sweeps sideways at 250 mm/s, 300 mm from a row of objects 250 mm apart.
            let mut x: f64 = -500.0;
            while x < 800.0 {
                let o: Vec<[f64; 3]> = [-250.0, 0.0, 250.0]
                    .iter()
                    .map(|p| [p - x, 20.0, 300.0])
                    .filter(|c| (c[0] / c[2]).abs() < 0.62)
                    .collect();
                assert_ne!(r.objects(&o), Phase::Closing, "{:?}", r.reasons());
                x += 25.0;
            }
            for (to, why) in r.reasons() {
                if to == Phase::Idle {
                    assert!(
                        matches!(
                            why,
                            Reason::Intent(
                                IntentReason::PassedBy { .. } | IntentReason::Withdrawn { .. }
                            )
                        ),
                        "{why:?}"
                    );
                }
            }
        }

        #[test]
        fn no_new_lock_while_palm_down_or_holding_until_the_hand_moves_away() {
            let mut r = R::new();
            approach(&mut r, 700.0, 200.0);
            while r.cycle.phase() == Phase::Armed {
                r.frame(&blind());
            }
            assert_eq!(r.cycle.phase(), Phase::Closing);
            // Palm-down: no plane, then the table seen upside down, with something within τ.
            for _ in 0..20 {
                assert_ne!(r.frame(&det(&[[0.0, 20.0, 250.0]], None)), Phase::Armed);
            }
            r.finish_grasp();
            let flipped = UP.map(|v| -v);
            for _ in 0..20 {
                assert_eq!(
                    r.frame(&det(&[[0.0, 20.0, 250.0]], Some(flipped))),
                    Phase::Idle
                );
            }
            // Upright again, the object still at the hand (fixed in the camera frame).
            for _ in 0..20 {
                assert_eq!(r.objects(&[[0.0, 10.0, 200.0]]), Phase::Idle);
            }
            assert!(r.mode.locked_out());
            // The hand moves away: the lockout clears; a new approach locks again.
            let mut z = 200.0;
            while r.mode.locked_out() {
                z += 40.0;
                r.objects(&[[0.0, 10.0, z]]);
                assert!(z < 800.0);
            }
            assert!(z > 400.0, "cleared at {z} mm");
            let again = approach(&mut r, z, 250.0);
            assert!(again.contains(&Phase::Armed));
        }

        #[test]
        fn eq14_reports_the_track_of_its_target() {
            let mut mode = VisionMode::new(VisionConfig {
                target_rule: VisionTargetRule::Eq14,
                ..VisionConfig::default()
            });
            let mut cycle = GraspCycle::new(0.0);
            let mut events = Vec::new();
            let mut ids = Vec::new();
            for k in 0..5 {
                let z = 600.0 - 10.0 * k as f64;
                let d = det(&[[200.0, 0.0, z], [0.0, 0.0, z + 100.0]], Some(UP));
                let mut ctx = StepCtx {
                    now_s: k as f64 * 0.1,
                    frame: Some(k),
                    events: &mut events,
                };
                mode.on_detection(&d, true, &mut cycle, &mut ctx);
                let t = mode.target().unwrap();
                assert_eq!(t.cluster_id, Some(1), "eq. 14: the nearest, listed first");
                assert_eq!(t.distance_mm, z);
                assert!(!t.locked);
                ids.push(t.track_id.unwrap());
            }
            assert!(ids.iter().all(|&i| i == ids[0]));
        }

        #[test]
        fn reasons_serialise_and_the_rule_is_configurable() {
            let why = Reason::Intent(IntentReason::Withdrawn {
                track_id: 3,
                cluster_id: Some(1),
                distance_mm: 310.0,
                range_rate_mm_per_s: 95.0,
                withdraw_mm_per_s: 40.0,
            });
            let json = serde_json::to_string(&why).unwrap();
            assert!(
                json.contains("\"code\":\"intent\"") && json.contains("\"why\":\"withdrawn\""),
                "{json}"
            );
            assert_eq!(serde_json::from_str::<Reason>(&json).unwrap(), why);
            let cfg: VisionConfig = toml::from_str(
                "target_rule = \"intent\"\n[intent]\nmax_bearing_deg = 20.0\n[tracker]\ngate_mm = 50.0\n",
            )
            .unwrap();
            assert_eq!(cfg.target_rule, VisionTargetRule::Intent);
            assert_eq!(cfg.intent.max_bearing_deg, 20.0);
            assert_eq!(cfg.tracker.gate_mm, 50.0);
            assert!(cfg.validate("vision").is_ok());
            let eq14: VisionConfig = toml::from_str("target_rule = \"eq14\"\n").unwrap();
            assert_eq!(
                eq14,
                VisionConfig {
                    target_rule: VisionTargetRule::Eq14,
                    ..VisionConfig::default()
                }
            );
            let intent: VisionConfig = toml::from_str("target_rule = \"intent\"\n").unwrap();
            assert_eq!(intent, VisionConfig::default(), "intent is the default");
            assert!(toml::from_str::<VisionConfig>("target_rule = \"nearest\"\n").is_err());
            for (key, bad) in [
                ("window_s", "0.0"),
                ("switch_ratio", "0.5"),
                ("max_bearing_deg", "91.0"),
                ("commit_range_mm", "-1.0"),
            ] {
                let c: VisionConfig =
                    toml::from_str(&format!("[intent]\n{key} = {bad}\n")).unwrap();
                let e = c.validate("vision").unwrap_err().to_string();
                assert!(e.contains(&format!("vision.intent.{key}")), "{e}");
            }
        }
    }
}
