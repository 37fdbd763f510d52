//! Cluster tracking across frames — departs from the paper, which chooses the target afresh in
//! every frame (eq. 14) and has no notion of object identity over time.
//!
//! DBSCAN's cluster ids (Section II-C, step 5) are numbered by each cluster's first point in
//! image order, so they are not stable from one frame to the next; the wrist camera moves, so
//! every centroid moves in camera coordinates. The [`Tracker`] gives each object a stable
//! [`Track::track_id`]:
//!
//! 1. **Prediction**: constant velocity, c + v·Δt (camera frame, mm).
//! 2. **Common motion**: the camera is on the wrist, so its motion moves all centroids together.
//!    A first, loose association (gate × 2) gives the residuals (cluster − prediction); with at
//!    least three pairs their per-axis median is the common motion of this frame, added to every
//!    prediction (robust to one or two wrong pairs). With fewer pairs it is zero (one object: the
//!    constant-velocity prediction already follows the camera).
//! 3. **Association**: global nearest neighbour (Hungarian algorithm) on centroid distance, with
//!    a gate `gate_mm + gate_mm_per_s · Δt` that grows with the time since the track was last
//!    seen. A merged track never takes its host's cluster from it (the host does, when it gates
//!    it).
//! 4. **Merges**: a confirmed track left without a cluster whose prediction falls inside the gate
//!    of a cluster taken by another track, that cluster's centroid having moved from the other
//!    track's prediction towards this one's (by ≥ 20 % of their separation and ≥ 10 mm), has
//!    merged with it (two objects → one cluster): the
//!    older track (lower id) keeps the cluster; the other is kept, hidden, at its offset from the
//!    cluster ([`Track::merged_into`]), for as long as the older one lives, so no new object is
//!    created.
//! 5. **Splits**: one cluster becoming two — the association gives the original track the
//!    nearest one; the other re-associates with a hidden merged track if one is there, else
//!    starts a new track.
//! 6. **Velocity**: blended (gain `velocity_gain`) with the displacement since the track was
//!    last seen; updated only between two clean views ([`Track::segmented`] false: not merged,
//!    no merge into it beginning or ending, the cluster's largest extent within 1.4× and its
//!    point count within 1.6× of the previous one's), since a merge, split or partial view moves the centroid
//!    without motion.
//! 7. **Coasting**: an unmatched track coasts on its prediction for up to `coast_frames` frames
//!    before it is dropped (tentative tracks, seen fewer than `confirm_frames` times, for up to
//!    `tentative_coast_frames`).
//!
//! Pure: no clocks — the caller passes each frame's time.

use std::collections::VecDeque;

use exograsp_core::{Cluster, Detection};
use serde::{Deserialize, Serialize};

use crate::error::{check, finite_nonneg, finite_pos, ControlError};

/// Parameters of the [`Tracker`] (a departure from the paper; see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// Clusters with fewer points are not tracked, each point counting the detection's
    /// `point_weight`. Default 30 (the perception core's `target.min_cluster_points`, eq. 14's
    /// eligibility).
    pub min_cluster_points: usize,
    /// Association gate at Δt = 0, mm. Default 60 mm.
    pub gate_mm: f64,
    /// Growth of the gate with the time since the track was last seen, mm/s. Default 400 mm/s
    /// (100 mm at 10 fps; a reaching hand moves well below 1 m/s).
    pub gate_mm_per_s: f64,
    /// Frames a track coasts on its prediction without a cluster before it is dropped (0..=100).
    /// Default 5.
    pub coast_frames: u32,
    /// Frames a tentative track (seen fewer than `confirm_frames` times) coasts before it is
    /// dropped (0..=100). Default 1: an object seen once and missed in the next frame keeps its
    /// track, so that a nearby track that lost its own cluster does not take it.
    pub tentative_coast_frames: u32,
    /// Frames a track must be seen before it is confirmed (1..=32). Default 2.
    pub confirm_frames: u32,
    /// Gain of the velocity update, 0 < g ≤ 1 (1 = the last frame's displacement). Default 0.5.
    pub velocity_gain: f64,
    /// Time span of each track's history of centroids, s (used by the intent rule's window).
    /// Default 2.0 s.
    pub history_s: f64,
    /// Estimate and compensate the common motion of all centroids (camera motion). Default true.
    pub common_motion: bool,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            min_cluster_points: 30,
            gate_mm: 60.0,
            gate_mm_per_s: 400.0,
            coast_frames: 5,
            tentative_coast_frames: 1,
            confirm_frames: 2,
            velocity_gain: 0.5,
            history_s: 2.0,
            common_motion: true,
        }
    }
}

impl TrackerConfig {
    /// Checks every field; `field` is the path of this value in the configuration.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        let f = |n: &str| format!("{field}.{n}");
        check(
            finite_pos(self.gate_mm),
            &f("gate_mm"),
            "a finite value > 0",
            self.gate_mm,
        )?;
        check(
            finite_nonneg(self.gate_mm_per_s),
            &f("gate_mm_per_s"),
            "a finite value >= 0",
            self.gate_mm_per_s,
        )?;
        check(
            self.coast_frames <= 100,
            &f("coast_frames"),
            "an integer in 0..=100",
            self.coast_frames,
        )?;
        check(
            self.tentative_coast_frames <= 100,
            &f("tentative_coast_frames"),
            "an integer in 0..=100",
            self.tentative_coast_frames,
        )?;
        check(
            (1..=32).contains(&self.confirm_frames),
            &f("confirm_frames"),
            "an integer in 1..=32",
            self.confirm_frames,
        )?;
        check(
            self.velocity_gain.is_finite() && self.velocity_gain > 0.0 && self.velocity_gain <= 1.0,
            &f("velocity_gain"),
            "a value in (0, 1]",
            self.velocity_gain,
        )?;
        check(
            self.history_s.is_finite() && (0.1..=10.0).contains(&self.history_s),
            &f("history_s"),
            "a value in 0.1..=10 s",
            self.history_s,
        )
    }
}

/// One entry of a track's history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackSample {
    /// Frame time, s.
    pub time_s: f64,
    /// Centroid (measured, or predicted when not seen), mm, camera frame.
    pub centroid_mm: [f64; 3],
    /// Whether a cluster was associated in this frame (directly or through a merge).
    pub seen: bool,
    /// Whether that cluster was a merge or a re-segmentation ([`Track::segmented`]): its
    /// centroid is not comparable with the other samples'.
    pub segmented: bool,
}

/// A merge moves the host's centroid by at least this fraction of the two objects' separation …
const MERGE_SHIFT: f64 = 0.2;
/// … and at least this much, mm (above the centroid noise).
const MERGE_MIN_SHIFT_MM: f64 = 10.0;

/// A cluster whose largest extent changes by more than this factor from one association to the
/// next has been segmented differently: its centroid jump does not update the velocity …
const SEGMENT_EXTENT_RATIO: f64 = 1.4;
/// … nor one whose point count changes by more than this factor.
const SEGMENT_POINTS_RATIO: f64 = 1.6;

/// Most samples kept per track whatever the frame rate.
const HISTORY_CAP: usize = 64;

/// A tracked object (departs from the paper: see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Stable id, from 1, never reused.
    pub track_id: u64,
    /// The cluster associated in the last frame (`Cluster::id` of that frame); `None` when
    /// coasting. A merged track reports its host's cluster.
    pub cluster_id: Option<u32>,
    /// Centroid estimate, mm, camera frame (measured, or predicted while coasting).
    pub centroid_mm: [f64; 3],
    /// Velocity estimate in the camera frame, mm/s.
    pub velocity_mm_per_s: [f64; 3],
    /// Largest PCA extent of the last associated cluster, mm.
    pub max_extent_mm: f64,
    /// Points of the last associated cluster.
    pub points: usize,
    /// The [`Detection::point_weight`] of that cluster's frame (its size in points of the
    /// configured decimation is `points × point_weight`).
    pub point_weight: f64,
    /// Frames with an associated cluster.
    pub hits: u32,
    /// Consecutive frames without one.
    pub misses: u32,
    /// Time of the first frame, s.
    pub born_s: f64,
    /// Time the track was last associated, s.
    pub last_seen_s: f64,
    /// Set while the object is merged into another track's cluster: that track's id.
    pub merged_into: Option<u64>,
    /// The last association was not a clean view of this object alone: it is merged into
    /// another track's cluster, another track's merge into its cluster began or ended, or the
    /// cluster's size changed abruptly (see the module documentation). Its centroid then says little about
    /// the object's motion.
    pub segmented: bool,
    hosting: bool,
    merge_offset_mm: [f64; 3],
    history: VecDeque<TrackSample>,
}

impl Track {
    /// Whether the track was seen at least `confirm_frames` times.
    pub fn confirmed(&self, cfg: &TrackerConfig) -> bool {
        self.hits >= cfg.confirm_frames
    }

    /// Whether a cluster was associated in the last frame (directly or through a merge).
    pub fn visible(&self) -> bool {
        self.history.back().is_some_and(|s| s.seen)
    }

    /// The history of centroids, oldest first, spanning `history_s`.
    pub fn history(&self) -> impl DoubleEndedIterator<Item = &TrackSample> + ExactSizeIterator {
        self.history.iter()
    }

    /// Marks the track seen at `now_s` at its current centroid.
    fn seen_at(&mut self, now_s: f64, span_s: f64, segmented: bool) {
        self.misses = 0;
        self.last_seen_s = now_s;
        self.segmented = segmented;
        push_sample(
            &mut self.history,
            now_s,
            self.centroid_mm,
            Some(segmented),
            span_s,
        );
    }

    /// ‖c‖₂, mm (Algorithm 1's `distance_to_camera` of the estimate).
    pub fn range_mm(&self) -> f64 {
        norm(self.centroid_mm)
    }
}

/// The cluster tracker (departs from the paper: see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Tracker {
    cfg: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u64,
    last_time_s: Option<f64>,
    common_motion_mm: [f64; 3],
}

impl Tracker {
    /// A tracker without tracks; `cfg` should be validated.
    pub fn new(cfg: TrackerConfig) -> Self {
        Self {
            cfg,
            tracks: Vec::new(),
            next_id: 1,
            last_time_s: None,
            common_motion_mm: [0.0; 3],
        }
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// Live tracks (visible, coasting or merged), in creation order.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The track with this id, if it is still alive.
    pub fn track(&self, track_id: u64) -> Option<&Track> {
        self.tracks.iter().find(|t| t.track_id == track_id)
    }

    /// The live track associated with cluster `cluster_id` in the last frame (a merged track is
    /// never returned: the host is).
    pub fn track_of_cluster(&self, cluster_id: u32) -> Option<&Track> {
        self.tracks
            .iter()
            .find(|t| t.merged_into.is_none() && t.cluster_id == Some(cluster_id))
    }

    /// Common motion of all centroids estimated in the last frame, mm (zero when fewer than three
    /// tracks could be paired, or when disabled).
    pub fn common_motion_mm(&self) -> [f64; 3] {
        self.common_motion_mm
    }

    /// Drops every track (ids keep counting up).
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.last_time_s = None;
        self.common_motion_mm = [0.0; 3];
    }

    /// Association gate of `t` at time `now_s`, mm.
    fn gate(&self, t: &Track, now_s: f64) -> f64 {
        self.cfg.gate_mm + self.cfg.gate_mm_per_s * (now_s - t.last_seen_s).max(0.0)
    }

    /// Processes one frame's clusters at time `now_s` (s, non-decreasing; an earlier time is
    /// treated as no time elapsed). Clusters of any status are used (a frame without a plane
    /// has none). The steps are those of the module documentation.
    pub fn update(&mut self, det: &Detection, now_s: f64) {
        let dt = self.last_time_s.map_or(0.0, |t| (now_s - t).max(0.0));
        let now_s = self.last_time_s.map_or(now_s, |t| t + dt);
        self.last_time_s = Some(now_s);
        let clusters: Vec<&Cluster> = det
            .clusters
            .iter()
            .filter(|c| det.has_size(c, self.cfg.min_cluster_points) && finite3(c.centroid_mm))
            .collect();
        let frame = Frame {
            clusters,
            point_weight: det.point_weight,
            now_s,
            dt,
        };
        // 1. Prediction.
        let predicted = self.predict(dt);
        // 2. Common motion.
        self.common_motion_mm = self.common_motion(&frame, &predicted);
        // 3. Association.
        let mut a = self.associate_tracks(&frame, &predicted);
        // 4. Merges.
        let merged = self.find_merges(&frame, &predicted, &mut a);
        // 5–7. Velocity and state of every track, coasting, dropping.
        self.apply(&frame, &predicted, &a, &merged);
        self.drop_stale();
        // New tracks for the clusters nobody took.
        self.start_tracks(&frame, &a, &merged);
    }

    /// Step 1: the constant-velocity prediction c + v·Δt of every track.
    fn predict(&self, dt: f64) -> Vec<[f64; 3]> {
        self.tracks
            .iter()
            .map(|t| add(t.centroid_mm, scale(t.velocity_mm_per_s, dt)))
            .collect()
    }

    /// Step 2: the per-axis median residual of a loose association (gate × 2) of the tracks that
    /// are not merged, with at least three pairs; else zero.
    fn common_motion(&self, frame: &Frame<'_>, predicted: &[[f64; 3]]) -> [f64; 3] {
        let clusters = &frame.clusters;
        let free: Vec<usize> = (0..self.tracks.len())
            .filter(|&i| self.tracks[i].merged_into.is_none())
            .collect();
        if !(self.cfg.common_motion && free.len() >= 3 && clusters.len() >= 3) {
            return [0.0; 3];
        }
        let gates: Vec<f64> = free
            .iter()
            .map(|&i| 2.0 * self.gate(&self.tracks[i], frame.now_s))
            .collect();
        let pairs = associate(&free, predicted, clusters, [0.0; 3], &gates);
        if pairs.len() < 3 {
            return [0.0; 3];
        }
        let mut axis = [0.0; 3];
        for (k, a) in axis.iter_mut().enumerate() {
            let mut r: Vec<f64> = pairs
                .iter()
                .map(|&(ti, ci)| clusters[ci].centroid_mm[k] - predicted[ti][k])
                .collect();
            *a = median(&mut r);
        }
        axis
    }

    /// Step 3: association of every track (merged ones included, so that a split can give their
    /// cluster back) — except that a merged track never takes its host's cluster from it: when a
    /// merged track won the cluster its host, left without one, also gates, the host takes it
    /// (the merged track stays merged at its offset, step 4).
    fn associate_tracks(&self, frame: &Frame<'_>, predicted: &[[f64; 3]]) -> Assignment {
        let clusters = &frame.clusters;
        let common = self.common_motion_mm;
        let all: Vec<usize> = (0..self.tracks.len()).collect();
        let gates: Vec<f64> = all
            .iter()
            .map(|&i| self.gate(&self.tracks[i], frame.now_s))
            .collect();
        let pairs = associate(&all, predicted, clusters, common, &gates);
        let mut a = Assignment {
            cluster_of: vec![None; self.tracks.len()],
            owner: vec![None; clusters.len()],
            gates,
        };
        for &(ti, ci) in &pairs {
            a.cluster_of[ti] = Some(ci);
            a.owner[ci] = Some(ti);
        }
        for ti in 0..self.tracks.len() {
            let (Some(host_id), Some(ci)) = (self.tracks[ti].merged_into, a.cluster_of[ti]) else {
                continue;
            };
            let Some(hi) = self.tracks.iter().position(|t| t.track_id == host_id) else {
                continue;
            };
            let host_gates =
                dist(add(predicted[hi], common), clusters[ci].centroid_mm) <= a.gates[hi];
            if a.cluster_of[hi].is_none() && host_gates {
                a.cluster_of[hi] = Some(ci);
                a.cluster_of[ti] = None;
                a.owner[ci] = Some(hi);
            }
        }
        a
    }

    /// Step 4: a confirmed track without a cluster inside the gate of a taken cluster whose
    /// centroid moved towards it has merged with that cluster's track; the older track keeps
    /// the cluster. Returns, per track, the cluster it is merged into.
    fn find_merges(
        &self,
        frame: &Frame<'_>,
        predicted: &[[f64; 3]],
        a: &mut Assignment,
    ) -> Vec<Option<usize>> {
        let clusters = &frame.clusters;
        let common = self.common_motion_mm;
        let mut merged: Vec<Option<usize>> = vec![None; self.tracks.len()];
        for ti in 0..self.tracks.len() {
            let t = &self.tracks[ti];
            if a.cluster_of[ti].is_some() || !t.confirmed(&self.cfg) {
                continue;
            }
            let p = add(predicted[ti], common);
            let g = a.gates[ti];
            // A merged centroid lies between the two objects: it has moved away from the host's
            // prediction towards this track's. (A cluster simply missed next to another one
            // leaves the other's centroid where it was predicted.)
            // A track already merged stays merged while its host's cluster is within its gate.
            let host = (0..clusters.len())
                .filter_map(|ci| a.owner[ci].map(|hi| (ci, hi)))
                .filter(|&(ci, hi)| {
                    let c = clusters[ci].centroid_mm;
                    if t.merged_into.is_some() {
                        return t.merged_into == Some(self.tracks[hi].track_id) && dist(p, c) <= g;
                    }
                    let hp = add(predicted[hi], common);
                    let sep = dist(hp, p);
                    dist(p, c) <= g
                        && dist(p, c) < sep
                        && dist(hp, c) >= (MERGE_SHIFT * sep).max(MERGE_MIN_SHIFT_MM)
                })
                .map(|(ci, _)| (ci, dist(p, clusters[ci].centroid_mm)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((ci, _)) = host {
                let Some(hi) = a.owner[ci] else { continue };
                // The older track (lower id) keeps the cluster.
                if t.track_id < self.tracks[hi].track_id && self.tracks[hi].merged_into.is_none() {
                    a.cluster_of[ti] = Some(ci);
                    a.cluster_of[hi] = None;
                    a.owner[ci] = Some(ti);
                    merged[hi] = Some(ci);
                } else {
                    merged[ti] = Some(ci);
                }
            }
        }
        merged
    }

    /// Steps 5–7 for every track: an associated one takes its cluster (velocity from two clean
    /// views), a merged one follows its host's cluster at its offset, the others coast.
    fn apply(
        &mut self,
        frame: &Frame<'_>,
        predicted: &[[f64; 3]],
        a: &Assignment,
        merged: &[Option<usize>],
    ) {
        // Clusters that also hold a merged track.
        let mut hosted = vec![false; frame.clusters.len()];
        for ci in merged.iter().flatten() {
            hosted[*ci] = true;
        }
        for ti in 0..self.tracks.len() {
            let pred = add(predicted[ti], self.common_motion_mm);
            if let Some(ci) = a.cluster_of[ti] {
                self.take_cluster(ti, frame, frame.clusters[ci], hosted[ci]);
            } else if let Some(ci) = merged[ti] {
                let c = frame.clusters[ci];
                let host_id = a.owner[ci].map(|hi| self.tracks[hi].track_id);
                let span_s = self.cfg.history_s;
                let t = &mut self.tracks[ti];
                if t.merged_into.is_none() {
                    t.merge_offset_mm = sub(pred, c.centroid_mm);
                }
                t.merged_into = host_id;
                t.centroid_mm = add(c.centroid_mm, t.merge_offset_mm);
                t.cluster_id = Some(c.id);
                t.seen_at(frame.now_s, span_s, true);
            } else {
                let span_s = self.cfg.history_s;
                let t = &mut self.tracks[ti];
                t.centroid_mm = pred;
                t.cluster_id = None;
                t.misses = t.misses.saturating_add(1);
                push_sample(&mut t.history, frame.now_s, t.centroid_mm, None, span_s);
            }
        }
    }

    /// Step 5–6 for track `ti` associated with cluster `c` (`hosted`: the cluster also holds a
    /// merged track).
    fn take_cluster(&mut self, ti: usize, frame: &Frame<'_>, c: &Cluster, hosted: bool) {
        let (dt, now_s) = (frame.dt, frame.now_s);
        let g = self.cfg.velocity_gain;
        let span_s = self.cfg.history_s;
        let t = &mut self.tracks[ti];
        let extent = c.extent_mm.iter().copied().fold(0.0, f64::max);
        // A cluster much larger or smaller than the track's last one is a segmentation
        // change (a merge, a split, a partial view): its centroid jump is not motion.
        // So is the first and the last frame in which the cluster holds a merged track.
        let resegmented = hosted != t.hosting
            || !similar(extent, t.max_extent_mm, SEGMENT_EXTENT_RATIO)
            || !similar(
                c.points as f64 * frame.point_weight,
                t.points as f64 * t.point_weight,
                SEGMENT_POINTS_RATIO,
            );
        // The velocity is measured only between two clean views of the object.
        let last_seen = t.history.iter().rev().find(|s| s.seen && !s.segmented);
        let last_was_clean = t
            .history
            .iter()
            .rev()
            .find(|s| s.seen)
            .is_some_and(|s| !s.segmented);
        if let (true, false, true, Some(last)) = (dt > 0.0, resegmented, last_was_clean, last_seen)
        {
            // Displacement since the track was last seen, over that time.
            let gap = (now_s - last.time_s).max(dt);
            let measured = scale(sub(c.centroid_mm, last.centroid_mm), 1.0 / gap);
            t.velocity_mm_per_s = add(scale(t.velocity_mm_per_s, 1.0 - g), scale(measured, g));
        }
        t.hosting = hosted;
        t.centroid_mm = c.centroid_mm;
        t.cluster_id = Some(c.id);
        t.max_extent_mm = extent;
        t.points = c.points;
        t.point_weight = frame.point_weight;
        t.hits = t.hits.saturating_add(1);
        t.merged_into = None;
        t.seen_at(now_s, span_s, resegmented);
    }

    /// Step 7: tracks that coasted too long are dropped; a merged track lives only as long as
    /// its host does.
    fn drop_stale(&mut self) {
        let cfg = &self.cfg;
        self.tracks.retain(|t| {
            let coast = if t.confirmed(cfg) {
                cfg.coast_frames
            } else {
                cfg.tentative_coast_frames
            };
            t.misses <= coast
        });
        let alive: Vec<u64> = self.tracks.iter().map(|t| t.track_id).collect();
        for t in &mut self.tracks {
            if t.merged_into.is_some_and(|h| !alive.contains(&h)) {
                t.merged_into = None;
            }
        }
    }

    /// New tracks for the clusters nobody took (step 5: a split's other part).
    fn start_tracks(&mut self, frame: &Frame<'_>, a: &Assignment, merged: &[Option<usize>]) {
        for (ci, c) in frame.clusters.iter().enumerate() {
            let taken = a.owner[ci].is_some() || merged.contains(&Some(ci));
            if taken {
                continue;
            }
            let mut history = VecDeque::with_capacity(8);
            push_sample(
                &mut history,
                frame.now_s,
                c.centroid_mm,
                Some(false),
                self.cfg.history_s,
            );
            self.tracks.push(Track {
                track_id: self.next_id,
                cluster_id: Some(c.id),
                centroid_mm: c.centroid_mm,
                velocity_mm_per_s: [0.0; 3],
                max_extent_mm: c.extent_mm.iter().copied().fold(0.0, f64::max),
                points: c.points,
                point_weight: frame.point_weight,
                hits: 1,
                misses: 0,
                born_s: frame.now_s,
                last_seen_s: frame.now_s,
                merged_into: None,
                segmented: false,
                hosting: false,
                merge_offset_mm: [0.0; 3],
                history,
            });
            self.next_id += 1;
        }
    }
}

/// One frame's input to the [`Tracker`]'s steps.
struct Frame<'a> {
    /// The clusters that are tracked (large enough, finite centroid).
    clusters: Vec<&'a Cluster>,
    /// The detection's [`Detection::point_weight`].
    point_weight: f64,
    /// Frame time, s.
    now_s: f64,
    /// Time since the previous frame, s (≥ 0).
    dt: f64,
}

/// The association of step 3 (amended by step 4).
struct Assignment {
    /// Per track, the cluster it took.
    cluster_of: Vec<Option<usize>>,
    /// Per cluster, the track that took it.
    owner: Vec<Option<usize>>,
    /// Per track, its gate, mm.
    gates: Vec<f64>,
}

/// Appends a sample: `seen` = `Some(segmented)` when a cluster was associated, `None` if not.
fn push_sample(
    h: &mut VecDeque<TrackSample>,
    time_s: f64,
    centroid_mm: [f64; 3],
    seen: Option<bool>,
    span_s: f64,
) {
    h.push_back(TrackSample {
        time_s,
        centroid_mm,
        seen: seen.is_some(),
        segmented: seen.unwrap_or(false),
    });
    while h.len() > HISTORY_CAP || h.front().is_some_and(|s| time_s - s.time_s > span_s) {
        h.pop_front();
    }
}

/// Gated global-nearest-neighbour pairs (track index, cluster index) for the tracks `rows`.
fn associate(
    rows: &[usize],
    predicted: &[[f64; 3]],
    clusters: &[&Cluster],
    common: [f64; 3],
    gates: &[f64],
) -> Vec<(usize, usize)> {
    if rows.is_empty() || clusters.is_empty() {
        return Vec::new();
    }
    // Pairs beyond the gate cost a constant larger than any gated sum, so the assignment
    // maximises the number of gated pairs first, then minimises their total distance.
    let big = 1e6 + gates.iter().copied().fold(0.0, f64::max) * (rows.len() + 1) as f64;
    let cost: Vec<Vec<f64>> = rows
        .iter()
        .zip(gates)
        .map(|(&ti, &g)| {
            let p = add(predicted[ti], common);
            clusters
                .iter()
                .map(|c| {
                    let d = dist(p, c.centroid_mm);
                    if d <= g {
                        d
                    } else {
                        big
                    }
                })
                .collect()
        })
        .collect();
    hungarian(&cost)
        .into_iter()
        .filter(|&(r, c)| cost[r][c] < big)
        .map(|(r, c)| (rows[r], c))
        .collect()
}

/// Minimum-cost assignment of a rectangular matrix (Kuhn–Munkres with potentials, O(n²m)):
/// (row, column) pairs, one per row if rows ≤ columns, else one per column.
fn hungarian(cost: &[Vec<f64>]) -> Vec<(usize, usize)> {
    let n = cost.len();
    let m = cost.first().map_or(0, Vec::len);
    if n == 0 || m == 0 {
        return Vec::new();
    }
    if n > m {
        let t: Vec<Vec<f64>> = (0..m)
            .map(|j| (0..n).map(|i| cost[i][j]).collect())
            .collect();
        return hungarian(&t).into_iter().map(|(r, c)| (c, r)).collect();
    }
    // 1-based potentials u (rows), v (columns); p[j] = row matched to column j (0 = none).
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut p = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0usize;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0usize;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            if j1 == 0 {
                break; // only non-finite costs left (not produced by `associate`)
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    (1..=m)
        .filter(|&j| p[j] != 0)
        .map(|j| (p[j] - 1, j - 1))
        .collect()
}

/// Whether `a` and `b` (> 0) are within a factor `ratio` of each other.
fn similar(a: f64, b: f64, ratio: f64) -> bool {
    a > 0.0 && b > 0.0 && a <= b * ratio && b <= a * ratio
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

pub(crate) fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(sub(a, b))
}

fn finite3(a: [f64; 3]) -> bool {
    a.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use exograsp_core::{StageTimes, Status};
    use proptest::prelude::*;

    fn cluster(id: u32, c: [f64; 3]) -> Cluster {
        Cluster {
            id,
            points: 500,
            centroid_mm: c,
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            eigenvalues_mm2: [100.0; 3],
            extent_mm: [80.0, 60.0, 40.0],
            bbox_px: [0; 4],
            near_mm: 0.0,
        }
    }

    /// A detection of `centroids`, cluster ids assigned by `order` (a permutation).
    fn det(centroids: &[[f64; 3]], order: &[usize]) -> Detection {
        Detection {
            status: Status::Ok,
            reason: None,
            points: 10_000,
            plane: None,
            clusters: order
                .iter()
                .enumerate()
                .map(|(k, &i)| cluster(k as u32, centroids[i]))
                .collect(),
            edges: vec![],
            target: None,
            control_state: 90,
            timing_ms: StageTimes::default(),
            point_weight: 1.0,
        }
    }

    /// The track nearest `c`, if within 1 mm.
    fn track_at(tr: &Tracker, c: [f64; 3]) -> Option<u64> {
        tr.tracks()
            .iter()
            .filter(|t| t.merged_into.is_none() && t.cluster_id.is_some())
            .find(|t| dist(t.centroid_mm, c) < 1.0)
            .map(|t| t.track_id)
    }

    fn scene(k: usize, cam: [f64; 3]) -> Vec<[f64; 3]> {
        let base = [
            [0.0, 0.0, 500.0],
            [150.0, 20.0, 450.0],
            [-140.0, 40.0, 420.0],
            [60.0, -120.0, 560.0],
        ];
        base.iter()
            .map(|b| {
                let tremor = 2.0 * (k as f64 * 2.3).sin();
                [b[0] - cam[0] + tremor, b[1] - cam[1], b[2] - cam[2]]
            })
            .collect()
    }

    #[test]
    fn cluster_size_counts_the_frames_point_weight() {
        // Sampled at decimation 5 for a configured 6 each point counts 25/36: 30 points need 44.
        let mut d = det(&[[0.0, 0.0, 500.0], [100.0, 0.0, 500.0]], &[0, 1]);
        d.clusters[0].points = 43;
        d.clusters[1].points = 44;
        d.point_weight = 25.0 / 36.0;
        let mut tr = Tracker::new(TrackerConfig::default());
        tr.update(&d, 0.0);
        assert_eq!(tr.tracks().len(), 1);
        assert!(track_at(&tr, [100.0, 0.0, 500.0]).is_some());
        // Each point counting once, both are tracked.
        d.point_weight = 1.0;
        let mut tr = Tracker::new(TrackerConfig::default());
        tr.update(&d, 0.0);
        assert_eq!(tr.tracks().len(), 2);
    }

    #[test]
    fn a_new_decimation_is_not_a_resegmentation() {
        // The same object sampled at decimation 6 (300 points) and then 4 (675 points, each
        // counting 4/9): the same size, a clean view; 675 points at the same weight are not.
        let mut d = det(&[[0.0, 0.0, 500.0]], &[0]);
        d.clusters[0].points = 300;
        let mut tr = Tracker::new(TrackerConfig::default());
        tr.update(&d, 0.0);
        d.clusters[0].points = 675;
        d.clusters[0].centroid_mm = [5.0, 0.0, 495.0];
        let mut same = d.clone();
        same.point_weight = 4.0 / 9.0;
        let mut a = tr.clone();
        a.update(&same, 0.1);
        assert!(!a.tracks()[0].segmented);
        tr.update(&d, 0.1);
        assert!(tr.tracks()[0].segmented);
    }

    #[test]
    fn relabelled_clusters_keep_their_tracks() {
        let mut tr = Tracker::new(TrackerConfig::default());
        let mut ids: Option<Vec<u64>> = None;
        for k in 0..40 {
            // The camera moves 12 mm per frame towards the scene and 5 mm sideways.
            let cam = [5.0 * k as f64, 0.0, 8.0 * k as f64];
            let cs = scene(k, cam);
            let order: Vec<usize> = (0..4).map(|i| (i + k * 3) % 4).rev().collect();
            tr.update(&det(&cs, &order), k as f64 * 0.1);
            let now: Vec<u64> = cs.iter().map(|&c| track_at(&tr, c).unwrap()).collect();
            match &ids {
                None => ids = Some(now),
                Some(first) => assert_eq!(first, &now, "frame {k}"),
            }
        }
        assert_eq!(tr.tracks().len(), 4);
    }

    #[test]
    fn a_dropped_frame_and_a_missed_cluster_keep_the_ids() {
        let mut tr = Tracker::new(TrackerConfig::default());
        let mut ids = Vec::new();
        for k in [0usize, 1, 2, 3, 5, 6, 7, 8] {
            let cam = [0.0, 0.0, 15.0 * k as f64];
            let mut cs = scene(k, cam);
            let order: Vec<usize> = if k == 6 {
                vec![2, 0, 3]
            } else {
                vec![3, 1, 0, 2]
            };
            tr.update(&det(&cs, &order), k as f64 * 0.1);
            if k == 6 {
                cs.remove(1);
            }
            let now: Vec<u64> = cs.iter().map(|&c| track_at(&tr, c).unwrap()).collect();
            if k == 6 {
                assert_eq!(now, [ids[0], ids[2], ids[3]]);
                let coasting = tr.track(ids[1]).unwrap();
                assert_eq!(coasting.cluster_id, None);
                assert_eq!(coasting.misses, 1);
            } else if ids.is_empty() {
                ids = now;
            } else {
                assert_eq!(ids, now, "frame {k}");
            }
        }
    }

    #[test]
    fn a_merge_keeps_the_older_id_and_a_split_gives_both_back() {
        let mut tr = Tracker::new(TrackerConfig::default());
        let a = [-45.0, 0.0, 400.0];
        let b = [45.0, 0.0, 400.0];
        let mid = [0.0, 0.0, 400.0];
        let mut t = 0.0;
        for _ in 0..5 {
            tr.update(&det(&[a, b], &[0, 1]), t);
            t += 0.1;
        }
        let (ia, ib) = (track_at(&tr, a).unwrap(), track_at(&tr, b).unwrap());
        assert!(ia < ib);
        // Merged for 10 frames (longer than coasting): one cluster between them.
        for _ in 0..10 {
            tr.update(&det(&[mid], &[0]), t);
            t += 0.1;
            assert_eq!(
                track_at(&tr, mid),
                Some(ia),
                "the older track keeps the cluster"
            );
            assert_eq!(tr.track(ib).and_then(|x| x.merged_into), Some(ia));
            assert_eq!(tr.tracks().len(), 2, "no new object");
        }
        // Split again: each gets its own back.
        for _ in 0..3 {
            tr.update(&det(&[a, b], &[0, 1]), t);
            t += 0.1;
            assert_eq!(track_at(&tr, a), Some(ia));
            assert_eq!(track_at(&tr, b), Some(ib));
        }
        // A split into two where only one object was known: the nearest keeps the id.
        let mut tr = Tracker::new(TrackerConfig::default());
        for k in 0..5 {
            tr.update(&det(&[mid], &[0]), k as f64 * 0.1);
        }
        let id = track_at(&tr, mid).unwrap();
        let near = [10.0, 0.0, 400.0];
        let far = [-70.0, 0.0, 400.0];
        tr.update(&det(&[far, near], &[0, 1]), 0.5);
        assert_eq!(track_at(&tr, near), Some(id));
        assert!(track_at(&tr, far).is_some_and(|f| f != id));
    }

    #[test]
    fn a_new_object_missed_once_keeps_its_cluster_from_a_track_that_lost_its_own() {
        // A is followed for a while; B appears 120 mm away, is missed in the next frame, and is
        // seen again when A is missed: A's grown gate (60 + 400·0.2 = 140 mm) reaches B, but B's
        // own tentative track is nearer.
        let mut tr = Tracker::new(TrackerConfig::default());
        let a = [0.0, 0.0, 300.0];
        let b = [40.0, 105.0, 250.0];
        for k in 0..10 {
            tr.update(&det(&[a], &[0]), k as f64 * 0.1);
        }
        let ia = track_at(&tr, a).unwrap();
        tr.update(&det(&[a, b], &[0, 1]), 1.0);
        let ib = track_at(&tr, b).unwrap();
        tr.update(&det(&[a], &[0]), 1.1);
        assert_eq!(
            tr.track(ib).map(|t| t.misses),
            Some(1),
            "B coasts one frame"
        );
        tr.update(&det(&[b], &[0]), 1.3);
        assert_eq!(track_at(&tr, b), Some(ib));
        assert_eq!(tr.track(ia).map(|t| t.cluster_id), Some(None), "A coasts");
        // With the old rule (tentative tracks dropped at their first miss) A takes B's cluster.
        let mut tr = Tracker::new(TrackerConfig {
            tentative_coast_frames: 0,
            ..TrackerConfig::default()
        });
        for k in 0..10 {
            tr.update(&det(&[a], &[0]), k as f64 * 0.1);
        }
        let ia = track_at(&tr, a).unwrap();
        tr.update(&det(&[a, b], &[0, 1]), 1.0);
        tr.update(&det(&[a], &[0]), 1.1);
        tr.update(&det(&[b], &[0]), 1.3);
        assert_eq!(track_at(&tr, b), Some(ia));
    }

    #[test]
    fn a_merged_track_never_takes_its_hosts_cluster() {
        // A and B merge; then B's object is missed for a frame while A's cluster is alone, and
        // the merged cluster comes back nearer to B's coasting prediction than to A's: A keeps
        // it, B stays merged at its offset, and the split gives each its own again.
        let mut tr = Tracker::new(TrackerConfig::default());
        let a = [-60.0, 0.0, 400.0];
        let b = [20.0, 0.0, 400.0];
        let mid = [-20.0, 0.0, 400.0];
        let mut t = 0.0;
        for _ in 0..5 {
            tr.update(&det(&[a, b], &[0, 1]), t);
            t += 0.1;
        }
        let (ia, ib) = (track_at(&tr, a).unwrap(), track_at(&tr, b).unwrap());
        for _ in 0..3 {
            tr.update(&det(&[mid], &[0]), t);
            t += 0.1;
        }
        assert_eq!(tr.track(ib).and_then(|x| x.merged_into), Some(ia));
        // Only A is seen (B's part of the merge is missed): A's track moves to A.
        tr.update(&det(&[a], &[0]), t);
        t += 0.1;
        // The merged cluster again, 40 mm from A's prediction and 40 mm from B's.
        tr.update(&det(&[mid], &[0]), t);
        t += 0.1;
        assert_eq!(
            track_at(&tr, mid),
            Some(ia),
            "the host keeps the merged cluster"
        );
        assert_eq!(tr.track(ib).and_then(|x| x.merged_into), Some(ia));
        tr.update(&det(&[a, b], &[1, 0]), t);
        assert_eq!(track_at(&tr, a), Some(ia));
        assert_eq!(track_at(&tr, b), Some(ib));
    }

    #[test]
    fn common_motion_follows_a_camera_jerk() {
        let mut tr = Tracker::new(TrackerConfig::default());
        let base = scene(0, [0.0; 3]);
        for k in 0..5 {
            tr.update(&det(&base, &[0, 1, 2, 3]), k as f64 * 0.1);
        }
        let ids: Vec<u64> = base.iter().map(|&c| track_at(&tr, c).unwrap()).collect();
        // The wrist jerks 90 mm sideways in one frame: more than half the spacing of objects.
        let moved: Vec<[f64; 3]> = base.iter().map(|c| add(*c, [90.0, 10.0, 0.0])).collect();
        tr.update(&det(&moved, &[3, 2, 1, 0]), 0.5);
        let now: Vec<u64> = moved.iter().map(|&c| track_at(&tr, c).unwrap()).collect();
        assert_eq!(ids, now);
        let m = tr.common_motion_mm();
        assert!(
            (m[0] - 90.0).abs() < 1e-6 && (m[1] - 10.0).abs() < 1e-6,
            "{m:?}"
        );
    }

    #[test]
    fn hungarian_is_optimal_on_small_matrices() {
        let c = vec![
            vec![4.0, 1.0, 3.0],
            vec![2.0, 0.0, 5.0],
            vec![3.0, 2.0, 2.0],
        ];
        let mut p = hungarian(&c);
        p.sort();
        assert_eq!(p, vec![(0, 1), (1, 0), (2, 2)]);
        let wide = vec![vec![5.0, 1.0, 9.0, 0.5]];
        assert_eq!(hungarian(&wide), vec![(0, 3)]);
        let tall = vec![vec![3.0], vec![1.0], vec![2.0]];
        assert_eq!(hungarian(&tall), vec![(1, 0)]);
    }

    #[test]
    fn config_is_validated() {
        assert!(TrackerConfig::default().validate("vision.tracker").is_ok());
        let bad = [
            TrackerConfig {
                gate_mm: 0.0,
                ..TrackerConfig::default()
            },
            TrackerConfig {
                velocity_gain: 1.5,
                ..TrackerConfig::default()
            },
            TrackerConfig {
                confirm_frames: 0,
                ..TrackerConfig::default()
            },
        ];
        for (cfg, key) in bad
            .iter()
            .zip(["gate_mm", "velocity_gain", "confirm_frames"])
        {
            let e = cfg.validate("vision.tracker").unwrap_err();
            assert!(
                e.to_string().contains(&format!("vision.tracker.{key}")),
                "{e}"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]
        /// 3–5 objects ≥ 125 mm apart, a camera moving with a common velocity plus tremor, cluster
        /// ids permuted every frame, dropped frames and missed clusters: every object keeps
        /// its track id whenever it is seen.
        #[test]
        fn ids_are_stable_under_relabelling_drops_and_misses(
            cells in proptest::sample::subsequence((0..24usize).collect::<Vec<_>>(), 3..=5),
            jitter in proptest::collection::vec((-25.0f64..25.0, -25.0f64..25.0, -25.0f64..25.0), 5),
            vel in (-150.0f64..150.0, -80.0f64..80.0, -250.0f64..0.0),
            frames in proptest::collection::vec((any::<u64>(), 0u8..10, 0u8..20), 30),
        ) {
            // Distinct cells of a 4 × 2 × 3 lattice 175 mm apart, each jittered by up to 25 mm
            // per axis: at least 125 mm apart, drawn directly rather than rejected.
            let objects: Vec<(f64, f64, f64)> = cells
                .iter()
                .zip(&jitter)
                .map(|(&c, j)| {
                    let (ix, iy, iz) = (c % 4, (c / 4) % 2, c / 8);
                    (
                        -262.5 + 175.0 * ix as f64 + j.0,
                        -87.5 + 175.0 * iy as f64 + j.1,
                        400.0 + 175.0 * iz as f64 + j.2,
                    )
                })
                .collect();
            let mut tr = Tracker::new(TrackerConfig::default());
            let mut ids: Vec<Option<u64>> = vec![None; objects.len()];
            for (k, (perm, drop, miss)) in frames.iter().enumerate() {
                if *drop == 0 && k > 3 {
                    continue; // frame dropped upstream
                }
                let t = k as f64 * 0.1;
                let tremor = 2.0 * (k as f64 * 2.7).sin();
                let cs: Vec<[f64; 3]> = objects
                    .iter()
                    .map(|o| [o.0 + vel.0 * t + tremor, o.1 + vel.1 * t, o.2 + vel.2 * t])
                    .collect();
                let missed = if *miss == 0 && k > 3 { Some(k % cs.len()) } else { None };
                let mut order: Vec<usize> = (0..cs.len()).filter(|&i| Some(i) != missed).collect();
                let mut p = *perm;
                for i in (1..order.len()).rev() {
                    let j = (p % (i as u64 + 1)) as usize;
                    p /= i as u64 + 1;
                    order.swap(i, j);
                }
                tr.update(&det(&cs, &order), t);
                for (i, c) in cs.iter().enumerate() {
                    if Some(i) == missed {
                        continue;
                    }
                    let now = track_at(&tr, *c);
                    prop_assert!(now.is_some(), "frame {k} object {i} untracked");
                    match ids[i] {
                        None => ids[i] = now,
                        Some(id) => prop_assert_eq!(Some(id), now, "frame {} object {}", k, i),
                    }
                }
            }
        }
    }
}
