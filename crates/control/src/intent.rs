//! The intent rule: the target is the object the hand is closing on over time — departs from
//! the paper's eq. 14, which takes the centroid nearest the camera in each frame.
//!
//! For every confirmed [`Track`] the rule gathers [`Evidence`] over the last `window_s`:
//!
//! * **bearing** b: the angle between the ray to the centroid and the optical axis +z, degrees
//!   (the wrist camera points where the hand goes);
//! * **range rate** ṙ: least-squares slope of ‖c‖₂ over the seen samples of the window, mm/s
//!   (negative = closing), leaving out merged or re-segmented samples;
//! * **time to contact** ‖c‖₂ / (−ṙ), s, when closing;
//! * **persistence**: the fraction of the window's frames in which the track was seen;
//! * **approach**: how much nearer the object is now than at its farthest in the track's history
//!   (`tracker.history_s`), mm.
//!
//! Each frame's score is `persistence · exp(−½ (b/σ_b)²) · (½ + ½ · clamp(−ṙ / v_ref, 0, 1))`;
//! it is smoothed over frames (exponential moving average, gain `score_smoothing`) and the track
//! with the highest smoothed score is selected. The selection changes only when another track's
//! smoothed score exceeds the selected one's by `switch_ratio` (or the selected track is gone),
//! so one frame never switches the target.
//!
//! The vision mode ([`crate::vision`]) arms on the selected track and then follows the *locked*
//! track by id; the thresholds of arming and cancelling are in [`IntentConfig`].

use std::collections::VecDeque;
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::error::{check, finite_nonneg, finite_pos, ControlError};
use crate::track::{norm, Track, Tracker};

/// Parameters of the intent rule and of the vision mode's tracked arming, cancelling and
/// post-grasp lockout (departs from the paper: see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntentConfig {
    /// Evidence window for the range rate and the persistence, s (0.1..=5). Default 0.5 s
    /// (5 frames at the paper's 10 fps).
    pub window_s: f64,
    /// σ_b of the bearing weight, degrees (> 0, ≤ 90). Default 10°.
    pub bearing_sigma_deg: f64,
    /// Closing speed at which the closing weight saturates, mm/s (> 0). Default 100 mm/s.
    pub closing_ref_mm_per_s: f64,
    /// Gain of the per-frame exponential smoothing of the score, in (0, 1]. Default 0.3.
    pub score_smoothing: f64,
    /// Another track replaces the selected one when its smoothed score is this many times
    /// higher (≥ 1). Default 1.25.
    pub switch_ratio: f64,
    /// To arm, the selected object's bearing must be at most this, degrees (0..=90). Default 25°.
    pub max_bearing_deg: f64,
    /// To arm, the object must have come at least this much nearer within the track's history,
    /// mm (≥ 0; 0 = a still hand may arm, as with eq. 14). Default 30 mm: a hand resting near an
    /// object never arms.
    pub min_approach_mm: f64,
    /// Withdraw: a range rate above this (the hand moving away from the locked object) counts
    /// against a pending grasp, mm/s (> 0). Default 40 mm/s.
    pub withdraw_mm_per_s: f64,
    /// Commit: when the delay has elapsed, the close starts only if the locked object is within
    /// this range (‖c‖₂; or was hidden at the contact range), or the hand is still closing on it
    /// at `commit_closing_mm_per_s`; otherwise it waits, Armed, mm (> 0). Default 230 mm (a
    /// hand at the object: camera to wrist, palm, half the object).
    pub commit_range_mm: f64,
    /// Commit: closing speed that counts as still approaching, mm/s (≥ 0). Default 50 mm/s (the
    /// slow end of a reach that stops short does not commit).
    pub commit_closing_mm_per_s: f64,
    /// Pass-by: a locked object whose bearing exceeds this counts against a pending grasp
    /// (unless the hand is closing in on it faster than `commit_closing_mm_per_s`), degrees
    /// (0..=90). Default 35°.
    pub pass_by_bearing_deg: f64,
    /// Pass-by: a locked object whose ray has turned by more than this since the lock counts
    /// against a pending grasp, degrees (0..=180). Default 20°.
    pub pass_by_sweep_deg: f64,
    /// A locked object lost at or below this range is taken as hidden by the approaching hand or
    /// inside the camera's minimum range, and does not count against a pending grasp; invalid
    /// frames there are an alert, not a stop (the supervisor), mm (≥ 0). Default 300 mm: the
    /// D415 sees nothing nearer than 0.11–0.2 m (its minimum range by resolution; the simulator's
    /// default 0.2 m) to the object's near surface, and an object's visible centroid lies up to
    /// ~100 mm beyond that surface.
    pub contact_range_mm: f64,
    /// Post-grasp lockout: the table counts as seen again only when its normal is within this
    /// angle of the normal at the lock, degrees (0..=180). Default 45° (palm-down flips it).
    pub upright_max_deg: f64,
}

impl Default for IntentConfig {
    fn default() -> Self {
        Self {
            window_s: 0.5,
            bearing_sigma_deg: 10.0,
            closing_ref_mm_per_s: 100.0,
            score_smoothing: 0.3,
            switch_ratio: 1.25,
            max_bearing_deg: 25.0,
            min_approach_mm: 30.0,
            withdraw_mm_per_s: 40.0,
            commit_range_mm: 230.0,
            commit_closing_mm_per_s: 50.0,
            pass_by_bearing_deg: 35.0,
            pass_by_sweep_deg: 20.0,
            contact_range_mm: 300.0,
            upright_max_deg: 45.0,
        }
    }
}

impl IntentConfig {
    /// Checks every field; `field` is the path of this value in the configuration.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        let f = |n: &str| format!("{field}.{n}");
        let within = |x: f64, lo: f64, hi: f64| x.is_finite() && x >= lo && x <= hi;
        check(
            within(self.window_s, 0.1, 5.0),
            &f("window_s"),
            "a value in 0.1..=5 s",
            self.window_s,
        )?;
        check(
            finite_pos(self.bearing_sigma_deg) && self.bearing_sigma_deg <= 90.0,
            &f("bearing_sigma_deg"),
            "a value in (0, 90] degrees",
            self.bearing_sigma_deg,
        )?;
        check(
            finite_pos(self.closing_ref_mm_per_s),
            &f("closing_ref_mm_per_s"),
            "a finite value > 0",
            self.closing_ref_mm_per_s,
        )?;
        check(
            finite_pos(self.score_smoothing) && self.score_smoothing <= 1.0,
            &f("score_smoothing"),
            "a value in (0, 1]",
            self.score_smoothing,
        )?;
        check(
            self.switch_ratio.is_finite() && self.switch_ratio >= 1.0,
            &f("switch_ratio"),
            "a finite value >= 1",
            self.switch_ratio,
        )?;
        for (n, v, hi, expected) in [
            (
                "max_bearing_deg",
                self.max_bearing_deg,
                90.0,
                "a value in 0..=90 degrees",
            ),
            (
                "pass_by_bearing_deg",
                self.pass_by_bearing_deg,
                90.0,
                "a value in 0..=90 degrees",
            ),
            (
                "pass_by_sweep_deg",
                self.pass_by_sweep_deg,
                180.0,
                "a value in 0..=180 degrees",
            ),
            (
                "upright_max_deg",
                self.upright_max_deg,
                180.0,
                "a value in 0..=180 degrees",
            ),
        ] {
            check(within(v, 0.0, hi), &f(n), expected, v)?;
        }

        check(
            finite_nonneg(self.min_approach_mm),
            &f("min_approach_mm"),
            "a finite value >= 0",
            self.min_approach_mm,
        )?;
        check(
            finite_pos(self.withdraw_mm_per_s),
            &f("withdraw_mm_per_s"),
            "a finite value > 0",
            self.withdraw_mm_per_s,
        )?;
        check(
            finite_pos(self.commit_range_mm),
            &f("commit_range_mm"),
            "a finite value > 0",
            self.commit_range_mm,
        )?;
        check(
            finite_nonneg(self.commit_closing_mm_per_s),
            &f("commit_closing_mm_per_s"),
            "a finite value >= 0",
            self.commit_closing_mm_per_s,
        )?;
        check(
            finite_nonneg(self.contact_range_mm),
            &f("contact_range_mm"),
            "a finite value >= 0",
            self.contact_range_mm,
        )
    }
}

/// What the intent rule knows of one track in the current frame (departs from the paper).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evidence {
    /// The track.
    pub track_id: u64,
    /// Its cluster in this frame (`None` when coasting).
    pub cluster_id: Option<u32>,
    /// Whether it was seen in this frame.
    pub visible: bool,
    /// Whether this frame's cluster was a merge or a re-segmentation
    /// ([`crate::track::Track::segmented`]).
    pub segmented: bool,
    /// Centroid estimate, mm, camera frame.
    pub centroid_mm: [f64; 3],
    /// ‖c‖₂, mm.
    pub range_mm: f64,
    /// Angle between the ray to the centroid and +z, degrees.
    pub bearing_deg: f64,
    /// Slope of ‖c‖₂ over the window, mm/s (negative = closing; 0 with fewer than 3 samples).
    pub range_rate_mm_per_s: f64,
    /// ‖c‖₂ / closing speed, s, when closing faster than 1 mm/s.
    pub time_to_contact_s: Option<f64>,
    /// Fraction of the window's frames in which the track was seen, 0..=1.
    pub persistence: f64,
    /// Farthest ‖c‖₂ of the track's history minus the current one, mm.
    pub approached_mm: f64,
    /// Largest PCA extent of its last cluster, mm.
    pub max_extent_mm: f64,
    /// This frame's score.
    pub score: f64,
    /// Smoothed score.
    pub smoothed_score: f64,
}

/// The intent rule's state: smoothed scores and the current selection.
#[derive(Debug, Clone, PartialEq)]
pub struct IntentRule {
    cfg: IntentConfig,
    frame_times: VecDeque<f64>,
    smoothed: Vec<(u64, f64)>,
    evidence: Vec<Evidence>,
    selected: Option<u64>,
}

impl IntentRule {
    /// A rule without history; `cfg` should be validated.
    pub fn new(cfg: IntentConfig) -> Self {
        Self {
            cfg,
            frame_times: VecDeque::new(),
            smoothed: Vec::new(),
            evidence: Vec::new(),
            selected: None,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &IntentConfig {
        &self.cfg
    }

    /// Forgets the scores and the selection.
    pub fn reset(&mut self) {
        self.frame_times.clear();
        self.smoothed.clear();
        self.evidence.clear();
        self.selected = None;
    }

    /// The evidence of every confirmed track in the last frame.
    pub fn evidence(&self) -> &[Evidence] {
        &self.evidence
    }

    /// The evidence of one track in the last frame.
    pub fn evidence_of(&self, track_id: u64) -> Option<&Evidence> {
        self.evidence.iter().find(|e| e.track_id == track_id)
    }

    /// The selected track's evidence, if any.
    pub fn selected(&self) -> Option<&Evidence> {
        self.selected.and_then(|id| self.evidence_of(id))
    }

    /// Scores the tracker's tracks after its update for the frame at `now_s` and updates the
    /// selection.
    pub fn update(&mut self, tracker: &Tracker, now_s: f64) {
        self.frame_times.push_back(now_s);
        while self
            .frame_times
            .front()
            .is_some_and(|&t| now_s - t > self.cfg.window_s + crate::TIME_EPS_S)
        {
            self.frame_times.pop_front();
        }
        let frames = self.frame_times.len().max(1);
        let tcfg = tracker.config();
        let mut evidence = Vec::with_capacity(tracker.tracks().len());
        for t in tracker.tracks().iter().filter(|t| t.confirmed(tcfg)) {
            let mut e = evidence_of_track(t, now_s, self.cfg.window_s, frames);
            e.score = e.persistence
                * (-0.5 * (e.bearing_deg / self.cfg.bearing_sigma_deg).powi(2)).exp()
                * (0.5
                    + 0.5
                        * (-e.range_rate_mm_per_s / self.cfg.closing_ref_mm_per_s).clamp(0.0, 1.0));
            let prev = self
                .smoothed
                .iter()
                .find(|(id, _)| *id == t.track_id)
                .map_or(0.0, |s| s.1);
            e.smoothed_score = prev + self.cfg.score_smoothing * (e.score - prev);
            evidence.push(e);
        }
        self.smoothed = evidence
            .iter()
            .map(|e| (e.track_id, e.smoothed_score))
            .collect();
        let best = evidence
            .iter()
            .filter(|e| e.smoothed_score > 0.0)
            .max_by(|a, b| {
                a.smoothed_score
                    .total_cmp(&b.smoothed_score)
                    .then(b.track_id.cmp(&a.track_id))
            })
            .map(|e| (e.track_id, e.smoothed_score));
        let current = self
            .selected
            .and_then(|id| evidence.iter().find(|e| e.track_id == id))
            .map(|e| e.smoothed_score);
        self.selected = match (current, best) {
            (Some(c), Some((b_id, b))) if b > c * self.cfg.switch_ratio => Some(b_id),
            (Some(_), _) => self.selected,
            (None, b) => b.map(|b| b.0),
        };
        self.evidence = evidence;
    }
}

/// Evidence of track `t` at `now_s` over `window_s` with `frames` frames in the window (the
/// scores are filled in by the caller).
pub fn evidence_of_track(t: &Track, now_s: f64, window_s: f64, frames: usize) -> Evidence {
    let range_mm = t.range_mm();
    let in_window = |s: &&crate::track::TrackSample| now_s - s.time_s <= window_s + 1e-9;
    let seen = t.history().filter(in_window).filter(|s| s.seen).count();
    // Merged or re-segmented samples' centroids are not the object's: no rates from them.
    let clean: Vec<(f64, f64)> = t
        .history()
        .filter(in_window)
        .filter(|s| s.seen && !s.segmented)
        .map(|s| (s.time_s, norm(s.centroid_mm)))
        .collect();
    let range_rate_mm_per_s = slope(&clean);
    let persistence = (seen as f64 / frames as f64).min(1.0);
    let farthest = t
        .history()
        .filter(|s| s.seen && !s.segmented)
        .map(|s| norm(s.centroid_mm))
        .fold(range_mm, f64::max);
    let time_to_contact_s = (range_rate_mm_per_s < -1.0).then(|| range_mm / -range_rate_mm_per_s);
    Evidence {
        track_id: t.track_id,
        cluster_id: t.cluster_id,
        visible: t.visible(),
        segmented: t.segmented,
        centroid_mm: t.centroid_mm,
        range_mm,
        bearing_deg: bearing_deg(t.centroid_mm),
        range_rate_mm_per_s,
        time_to_contact_s,
        persistence,
        approached_mm: farthest - range_mm,
        max_extent_mm: t.max_extent_mm,
        score: 0.0,
        smoothed_score: 0.0,
    }
}

/// Angle between the ray to `c` and the optical axis +z, degrees (0..=180).
pub fn bearing_deg(c: [f64; 3]) -> f64 {
    (c[0] * c[0] + c[1] * c[1]).sqrt().atan2(c[2]).to_degrees()
}

/// Angle between the rays to `a` and `b`, degrees.
pub fn ray_angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (na, nb) = (norm(a), norm(b));
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    let c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb);
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Least-squares slope of (t, y) pairs; 0 with fewer than 3 pairs or no time span.
fn slope(p: &[(f64, f64)]) -> f64 {
    if p.len() < 3 {
        return 0.0;
    }
    let n = p.len() as f64;
    let mt = p.iter().map(|x| x.0).sum::<f64>() / n;
    let my = p.iter().map(|x| x.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|x| (x.0 - mt).powi(2)).sum();
    let sxy: f64 = p.iter().map(|x| (x.0 - mt) * (x.1 - my)).sum();
    if sxx <= 1e-12 {
        0.0
    } else {
        sxy / sxx
    }
}

/// Why the tracked vision mode (target rule `intent`) locked, closed or cancelled, with the
/// numbers behind it (departs from the paper: see [`crate::intent`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "why", rename_all = "snake_case")]
pub enum IntentReason {
    /// Idle → Armed: the selected track was within τ, near the optical axis and approached in at
    /// least k of the last n frames.
    Locked {
        /// The locked track.
        track_id: u64,
        /// Its cluster in the arming frame.
        cluster_id: Option<u32>,
        /// Gated distance (z_o or ‖c‖₂), mm.
        distance_mm: f64,
        /// τ in effect, mm.
        tau_mm: f64,
        /// Bearing, degrees.
        bearing_deg: f64,
        /// Range rate, mm/s (negative = closing).
        range_rate_mm_per_s: f64,
        /// How much nearer than at its farthest in the history, mm.
        approached_mm: f64,
        /// Time to contact, s, if closing.
        time_to_contact_s: Option<f64>,
        /// Smoothed intent score.
        score: f64,
    },
    /// Armed → Closing: the delay elapsed with the locked track.
    DelayElapsed {
        /// The configured delay, s.
        delay_s: f64,
        /// The locked track.
        track_id: u64,
        /// Its cluster in the last frame (`None` when hidden at close range).
        cluster_id: Option<u32>,
        /// Gated distance in the last frame, mm.
        distance_mm: f64,
    },
    /// Armed → Idle: the hand moved away from the locked object (range rate above the
    /// threshold) in k of the last n frames.
    Withdrawn {
        /// The locked track.
        track_id: u64,
        /// Its cluster in the frame that completed the count.
        cluster_id: Option<u32>,
        /// Gated distance, mm.
        distance_mm: f64,
        /// Range rate, mm/s.
        range_rate_mm_per_s: f64,
        /// The threshold, mm/s.
        withdraw_mm_per_s: f64,
    },
    /// Armed → Idle: the locked object swept out of the central field of view (bearing above
    /// the threshold, or its ray turned since the lock) in k of the last n frames.
    PassedBy {
        /// The locked track.
        track_id: u64,
        /// Its cluster in the frame that completed the count.
        cluster_id: Option<u32>,
        /// Gated distance, mm.
        distance_mm: f64,
        /// Bearing, degrees.
        bearing_deg: f64,
        /// Angle between its ray now and at the lock, degrees.
        sweep_deg: f64,
    },
    /// Armed → Idle: the locked track was not seen in k of the last n frames (or the track
    /// ended), its last range being beyond the contact range, in frames with enough valid
    /// points.
    Lost {
        /// The locked track.
        track_id: u64,
        /// Its last estimated ‖c‖₂, mm.
        last_range_mm: f64,
        /// Consecutive frames without it.
        frames_missing: u32,
    },
    /// Armed → Idle: the locked object was at or beyond τ + hysteresis in k of the last n frames.
    MovedAway {
        /// The locked track.
        track_id: u64,
        /// Its cluster.
        cluster_id: Option<u32>,
        /// Gated distance, mm.
        distance_mm: f64,
        /// τ in effect, mm.
        tau_mm: f64,
    },
}

impl fmt::Display for IntentReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cl = |c: &Option<u32>| c.map_or("-".to_string(), |c| c.to_string());
        match self {
            IntentReason::Locked {
                track_id,
                cluster_id,
                distance_mm,
                tau_mm,
                bearing_deg,
                range_rate_mm_per_s,
                ..
            } => write!(
                f,
                "locked track {track_id} (cluster {}) at {distance_mm:.0} mm < τ {tau_mm:.0} mm, \
                 bearing {bearing_deg:.1}°, range rate {range_rate_mm_per_s:.0} mm/s",
                cl(cluster_id)
            ),
            IntentReason::DelayElapsed {
                delay_s,
                track_id,
                distance_mm,
                ..
            } => write!(
                f,
                "delay {delay_s:.1} s elapsed on track {track_id} at {distance_mm:.0} mm"
            ),
            IntentReason::Withdrawn {
                track_id,
                distance_mm,
                range_rate_mm_per_s,
                ..
            } => write!(
                f,
                "withdrawn from track {track_id}: {distance_mm:.0} mm, range rate \
                 +{range_rate_mm_per_s:.0} mm/s"
            ),
            IntentReason::PassedBy {
                track_id,
                bearing_deg,
                sweep_deg,
                ..
            } => write!(
                f,
                "passed by track {track_id}: bearing {bearing_deg:.1}°, swept {sweep_deg:.1}°"
            ),
            IntentReason::Lost {
                track_id,
                last_range_mm,
                frames_missing,
            } => write!(
                f,
                "track {track_id} lost at {last_range_mm:.0} mm ({frames_missing} frames)"
            ),
            IntentReason::MovedAway {
                track_id,
                distance_mm,
                tau_mm,
                ..
            } => write!(
                f,
                "track {track_id} moved away: {distance_mm:.0} mm ≥ τ {tau_mm:.0} mm + hysteresis"
            ),
        }
    }
}
