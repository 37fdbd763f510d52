//! Aggregation of per-frame scores into the accuracy report: totals, per object, per seen/unseen
//! group, outcome counts and timing. Pure: frames in, report out.

use std::collections::BTreeMap;

use exograsp_core::quantiles::percentile;
use exograsp_core::{StageTimes, Status};
use serde::{Deserialize, Serialize};

use crate::score::{FrameScore, TargetOutcome};
use crate::touching::{pair_outcome, touching_report, PairOutcome, TouchingReport, TruthPair};

/// The paper's object groups (Section II-A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// The 7 YCB objects.
    Seen,
    /// The 8 everyday objects.
    Unseen,
}

impl Group {
    /// Name in JSON and tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Seen => "seen",
            Self::Unseen => "unseen",
        }
    }
}

/// Identity of one object of a frame (by its index in the frame's truth).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectMeta {
    /// Name (sim: catalogue name; mOSD: `object N`, N = label / 10).
    pub name: String,
    /// Seen / unseen, where the set says.
    pub group: Option<Group>,
}

/// One scored frame with what the report needs besides the score.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    /// Frame name.
    pub frame: String,
    /// Objects of the frame, by index.
    pub objects: Vec<ObjectMeta>,
    /// The detector's status.
    pub status: Status,
    /// The detector's stage times (a NaN total: not measured).
    pub timing_ms: StageTimes,
    /// The score.
    pub score: FrameScore,
    /// Per object (by index): the quantity the target rule minimises on the true segmentation
    /// (‖c‖₂ for eq. 14, √(x² + y²) for the optical-axis rule), mm; `None` when unknown. Empty
    /// when not computed.
    pub rule_distance_mm: Vec<Option<f64>>,
    /// Per object (by index): points of the detector's cloud (after decimation) on its true
    /// pixels. Empty when not computed.
    pub cloud_points: Vec<usize>,
    /// The scored configuration's `target.min_cluster_points` in this frame's points (each
    /// point counting the detection's `point_weight`): fewer cloud points on an object and the
    /// detector cannot pick it.
    pub min_target_points: usize,
    /// Pairs of objects in contact or stacked (by index), from the ground truth.
    pub pairs: Vec<TruthPair>,
    /// Objects against the wall (by index).
    pub wall_objects: Vec<usize>,
}

/// Mean of `x` (`None` when empty).
pub fn mean(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| x.iter().sum::<f64>() / x.len() as f64)
}

/// Sample standard deviation (n − 1); 0 for a single value, `None` when empty.
pub fn sample_sd(x: &[f64]) -> Option<f64> {
    let m = mean(x)?;
    if x.len() < 2 {
        return Some(0.0);
    }
    Some((x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt())
}

fn ratio(a: usize, b: usize) -> Option<f64> {
    (b > 0).then(|| a as f64 / b as f64)
}

/// Counts of one object, one group or the whole set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Object name, group name or `all`.
    pub name: String,
    /// Group of an object row.
    pub group: Option<Group>,
    /// Evaluated appearances (frames where the object has ≥ `min_object_px` scored pixels).
    pub appearances: usize,
    /// Appearances recalled at IoU ≥ threshold.
    pub recalled: usize,
    /// recalled / appearances.
    pub recall: Option<f64>,
    /// Mean best IoU over appearances.
    pub mean_best_iou: Option<f64>,
    /// Frames where it is the true target.
    pub as_target: usize,
    /// Of those, frames whose target is correct.
    pub target_correct: usize,
    /// target_correct / as_target.
    pub target_accuracy: Option<f64>,
    /// Appearances over-segmented.
    pub over_segmented: usize,
    /// Appearances merged with another object.
    pub merged: usize,
}

#[derive(Default)]
struct RowAcc {
    group: Option<Group>,
    appearances: usize,
    recalled: usize,
    iou: Vec<f64>,
    as_target: usize,
    target_correct: usize,
    over: usize,
    merged: usize,
}

impl RowAcc {
    fn row(&self, name: String) -> Row {
        Row {
            name,
            group: self.group,
            appearances: self.appearances,
            recalled: self.recalled,
            recall: ratio(self.recalled, self.appearances),
            mean_best_iou: mean(&self.iou),
            as_target: self.as_target,
            target_correct: self.target_correct,
            target_accuracy: ratio(self.target_correct, self.as_target),
            over_segmented: self.over,
            merged: self.merged,
        }
    }
}

/// Totals of a set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Frames scored.
    pub frames: usize,
    /// Frames with a true target.
    pub frames_with_true_target: usize,
    /// Of those, frames whose target is correct.
    pub target_correct: usize,
    /// target_correct / frames_with_true_target.
    pub target_accuracy: Option<f64>,
    /// Frames without a true target where the detector nevertheless chose one.
    pub spurious_targets: usize,
    /// Mean plane IoU over frames where it is defined.
    pub plane_iou_mean: Option<f64>,
    /// Lowest plane IoU.
    pub plane_iou_min: Option<f64>,
    /// Evaluated object appearances.
    pub objects_evaluated: usize,
    /// Recalled ones.
    pub objects_recalled: usize,
    /// Instance recall at IoU ≥ threshold.
    pub instance_recall: Option<f64>,
    /// Over-segmented object appearances.
    pub over_segmented: usize,
    /// Under-segmenting clusters (each covers ≥ 2 evaluated objects).
    pub under_segmenting_clusters: usize,
    /// Object appearances merged by such a cluster.
    pub merged: usize,
    /// Clusters mostly off objects.
    pub background_clusters: usize,
    /// Mean clusters per frame.
    pub mean_clusters: Option<f64>,
}

/// Detector wall time over the frames, ms (frames whose time was not measured — a NaN total —
/// left out).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Mean of the total.
    pub mean_ms: Option<f64>,
    /// Median of the total.
    pub median_ms: Option<f64>,
    /// 95th percentile of the total (nearest rank, as every percentile:
    /// [`exograsp_core::quantiles`]).
    pub p95_ms: Option<f64>,
    /// Largest total.
    pub max_ms: Option<f64>,
    /// Mean of each stage.
    pub mean_stage_ms: StageTimes,
}

/// One frame in the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameRow {
    /// Frame name.
    pub frame: String,
    /// Detector status.
    pub status: Status,
    /// Name of the true target.
    pub true_target: Option<String>,
    /// Detector's target cluster.
    pub target_cluster: Option<u32>,
    /// Name of the object the target cluster overlaps best (IoU), if any.
    pub target_on: Option<String>,
    /// IoU of the target cluster with the true target.
    pub target_iou: Option<f64>,
    /// When the target cluster lies on another object than the true target: how much farther
    /// that object is than the true target by the rule's distance on the true segmentation, mm
    /// (near 0: a near-tie the detector's own centroid estimates can flip; negative when that
    /// object is no target candidate, having too few pixels).
    pub margin_mm: Option<f64>,
    /// Outcome.
    pub outcome: TargetOutcome,
    /// Points of the detector's cloud on the true target's pixels (after decimation); below
    /// the frame's minimum (`FrameRecord::min_target_points`) the detector cannot pick it,
    /// whatever its segmentation.
    pub true_target_cloud_points: Option<usize>,
    /// Whether the true target has at least the frame's minimum of cloud points
    /// (`target.min_cluster_points` in this frame's points).
    pub true_target_pickable: Option<bool>,
    /// Plane IoU.
    pub plane_iou: Option<f64>,
    /// Evaluated objects.
    pub objects_evaluated: usize,
    /// Recalled objects.
    pub objects_recalled: usize,
    /// Predicted clusters.
    pub clusters: usize,
    /// Detector time, ms.
    pub total_ms: f64,
    /// Per object: name, pixels, best IoU.
    pub objects: Vec<FrameObject>,
    /// Pairs in contact and what the detector made of them ([`crate::touching`]); absent when
    /// the frame has none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pairs: Vec<FramePair>,
}

/// One pair of objects in contact in one frame of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FramePair {
    /// `contact` or `stack`.
    pub kind: exograsp_sim::ContactKind,
    /// The objects' names (a stack: lower, upper).
    pub names: [String; 2],
    /// Split, merged, unmatched or not scored.
    pub outcome: PairOutcome,
}

/// One object of one frame in the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameObject {
    /// Name.
    pub name: String,
    /// Scored pixels.
    pub pixels: usize,
    /// Best IoU with a cluster.
    pub best_iou: f64,
    /// Recalled.
    pub recalled: bool,
}

/// The accuracy report of a set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccuracyReport {
    /// Totals.
    pub summary: Summary,
    /// Outcome counts of the target (see [`TargetOutcome`]).
    pub outcomes: BTreeMap<String, usize>,
    /// Per seen/unseen group (only groups present).
    pub groups: Vec<Row>,
    /// Per object name, sorted by name.
    pub objects: Vec<Row>,
    /// Detector timing.
    pub timing: Timing,
    /// Per frame.
    pub frames: Vec<FrameRow>,
    /// Pairs in contact split or merged, objects against the wall recalled
    /// ([`crate::touching`]); absent when the ground truth has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub touching: Option<TouchingReport>,
}

/// Builds the report of a set from its scored frames.
pub fn accuracy_report(records: &[FrameRecord]) -> AccuracyReport {
    let mut per_object: BTreeMap<String, RowAcc> = BTreeMap::new();
    let mut per_group: BTreeMap<Group, RowAcc> = BTreeMap::new();
    let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
    let mut plane = Vec::new();
    let mut totals = Vec::new();
    let mut stage_sum = StageTimes::default();
    let mut timed = 0usize;
    let (mut with_target, mut correct, mut spurious) = (0, 0, 0);
    let (mut evaluated, mut recalled, mut over, mut merged, mut under, mut bg, mut clusters) =
        (0, 0, 0, 0, 0, 0, 0);
    let mut frames = Vec::with_capacity(records.len());
    let unnamed = ObjectMeta {
        name: "?".into(),
        group: None,
    };
    for r in records {
        let s = &r.score;
        let meta = |j: usize| r.objects.get(j).unwrap_or(&unnamed);
        *outcomes.entry(s.target.outcome.name().into()).or_default() += 1;
        if let Some(j) = s.target.true_object {
            with_target += 1;
            let ok = s.target.outcome.is_correct();
            correct += usize::from(ok);
            let m = meta(j);
            let e = per_object.entry(m.name.clone()).or_default();
            e.group = m.group;
            e.as_target += 1;
            e.target_correct += usize::from(ok);
            if let Some(g) = m.group {
                let e = per_group.entry(g).or_default();
                e.group = Some(g);
                e.as_target += 1;
                e.target_correct += usize::from(ok);
            }
        } else if s.target.outcome == TargetOutcome::SpuriousTarget {
            spurious += 1;
        }
        if let Some(p) = s.plane_iou {
            plane.push(p);
        }
        let mut f_eval = 0;
        let mut f_rec = 0;
        for o in s.objects.iter().filter(|o| o.evaluated) {
            f_eval += 1;
            f_rec += usize::from(o.recalled);
            over += usize::from(o.over_segmented);
            merged += usize::from(o.merged);
            let m = meta(o.object);
            let add = |e: &mut RowAcc| {
                e.group = m.group;
                e.appearances += 1;
                e.recalled += usize::from(o.recalled);
                e.iou.push(o.best_iou);
                e.over += usize::from(o.over_segmented);
                e.merged += usize::from(o.merged);
            };
            add(per_object.entry(m.name.clone()).or_default());
            if let Some(g) = m.group {
                add(per_group.entry(g).or_default());
            }
        }
        evaluated += f_eval;
        recalled += f_rec;
        under += s.under_segmenting_clusters;
        bg += s.background_clusters;
        clusters += s.clusters;
        let t = &r.timing_ms;
        // A NaN total is a frame whose time was not measured (predicted labels without times).
        if !t.total.is_nan() {
            timed += 1;
            totals.push(t.total);
            stage_sum.cloud += t.cloud;
            stage_sum.density += t.density;
            stage_sum.prosac += t.prosac;
            stage_sum.residual += t.residual;
            stage_sum.dbscan += t.dbscan;
            stage_sum.scene += t.scene;
            stage_sum.total += t.total;
        }
        let target_on_index = s.target.cluster.and_then(|k| {
            s.objects
                .iter()
                .filter(|o| o.best_cluster == Some(k) && o.best_iou > 0.0)
                .max_by(|a, b| a.best_iou.total_cmp(&b.best_iou))
                .map(|o| o.object)
        });
        let target_on = target_on_index.map(|j| meta(j).name.clone());
        let dist = |j: usize| r.rule_distance_mm.get(j).copied().flatten();
        let margin_mm = match (target_on_index, s.target.true_object) {
            (Some(on), Some(t)) if on != t => dist(on).zip(dist(t)).map(|(a, b)| a - b),
            _ => None,
        };
        let true_target_cloud_points = s
            .target
            .true_object
            .and_then(|t| r.cloud_points.get(t).copied());
        frames.push(FrameRow {
            frame: r.frame.clone(),
            status: r.status,
            true_target: s.target.true_object.map(|j| meta(j).name.clone()),
            target_cluster: s.target.cluster,
            target_on,
            target_iou: s.target.iou,
            margin_mm,
            outcome: s.target.outcome,
            true_target_cloud_points,
            true_target_pickable: true_target_cloud_points.map(|n| n >= r.min_target_points),
            plane_iou: s.plane_iou,
            objects_evaluated: f_eval,
            objects_recalled: f_rec,
            clusters: s.clusters,
            total_ms: t.total,
            objects: s
                .objects
                .iter()
                .map(|o| FrameObject {
                    name: meta(o.object).name.clone(),
                    pixels: o.pixels,
                    best_iou: o.best_iou,
                    recalled: o.recalled,
                })
                .collect(),
            pairs: r
                .pairs
                .iter()
                .map(|p| FramePair {
                    kind: p.kind,
                    names: p.objects.map(|j| meta(j).name.clone()),
                    outcome: pair_outcome(s, p),
                })
                .collect(),
        });
    }
    let n = records.len();
    let div = |x: f64| if timed == 0 { 0.0 } else { x / timed as f64 };
    AccuracyReport {
        summary: Summary {
            frames: n,
            frames_with_true_target: with_target,
            target_correct: correct,
            target_accuracy: ratio(correct, with_target),
            spurious_targets: spurious,
            plane_iou_mean: mean(&plane),
            plane_iou_min: plane.iter().copied().min_by(f64::total_cmp),
            objects_evaluated: evaluated,
            objects_recalled: recalled,
            instance_recall: ratio(recalled, evaluated),
            over_segmented: over,
            under_segmenting_clusters: under,
            merged,
            background_clusters: bg,
            mean_clusters: ratio(clusters, n),
        },
        outcomes,
        groups: per_group
            .iter()
            .map(|(g, a)| Row {
                group: None,
                ..a.row(g.name().to_string())
            })
            .collect(),
        objects: per_object
            .iter()
            .map(|(name, a)| a.row(name.clone()))
            .collect(),
        timing: Timing {
            mean_ms: mean(&totals),
            median_ms: percentile(&totals, 0.5),
            p95_ms: percentile(&totals, 0.95),
            max_ms: totals.iter().copied().max_by(f64::total_cmp),
            mean_stage_ms: StageTimes {
                cloud: div(stage_sum.cloud),
                density: div(stage_sum.density),
                prosac: div(stage_sum.prosac),
                residual: div(stage_sum.residual),
                dbscan: div(stage_sum.dbscan),
                scene: div(stage_sum.scene),
                total: div(stage_sum.total),
            },
        },
        frames,
        touching: touching_report(
            records
                .iter()
                .map(|r| (&r.score, &r.pairs[..], &r.wall_objects[..])),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convention::{LabelConvention, TruthImage};
    use crate::score::{score_frame, ScoreConfig};

    fn record(
        name: &str,
        labels: &[u16],
        pred: &[u16],
        target: Option<u32>,
        true_obj: Option<usize>,
        names: &[(&str, Group)],
        total_ms: f64,
    ) -> FrameRecord {
        let depth = vec![600u16; labels.len()];
        let t = TruthImage::from_labels(
            labels.len() as u32,
            1,
            labels,
            &depth,
            LabelConvention::Sim,
            &[],
            name,
        )
        .unwrap();
        let cfg = ScoreConfig {
            min_object_px: 1,
            ..ScoreConfig::default()
        };
        FrameRecord {
            frame: name.into(),
            objects: names
                .iter()
                .map(|(n, g)| ObjectMeta {
                    name: n.to_string(),
                    group: Some(*g),
                })
                .collect(),
            status: Status::Ok,
            timing_ms: StageTimes {
                total: total_ms,
                ..StageTimes::default()
            },
            score: score_frame(pred, &t, target, true_obj, &cfg).unwrap(),
            // Object j at 500 + 7.5·j mm.
            rule_distance_mm: (0..names.len())
                .map(|j| Some(500.0 + 7.5 * j as f64))
                .collect(),
            // Object j has 20 + 10·j cloud points; 30 are needed.
            cloud_points: (0..names.len()).map(|j| 20 + 10 * j).collect(),
            min_target_points: 30,
            pairs: Vec::new(),
            wall_objects: Vec::new(),
        }
    }

    #[test]
    fn a_wrong_object_reports_its_margin_over_the_true_target() {
        use Group::*;
        // True target banana (obj 0, 500 mm); the target cluster 1 lies on cup (obj 1, 507.5 mm).
        let f = record(
            "f",
            &[10, 10, 1, 11, 11],
            &[3, 3, 1, 4, 4],
            Some(1),
            Some(0),
            &[("banana", Seen), ("cup", Unseen)],
            1.0,
        );
        let r = accuracy_report(&[f]);
        assert_eq!(r.frames[0].outcome, TargetOutcome::OtherObject);
        assert_eq!(r.frames[0].target_on.as_deref(), Some("cup"));
        assert_eq!(r.frames[0].margin_mm, Some(7.5));
        // The true target (banana, 20 cloud points) is one the detector cannot pick.
        assert_eq!(r.frames[0].true_target_cloud_points, Some(20));
        assert_eq!(r.frames[0].true_target_pickable, Some(false));
        // Correct targets have no margin.
        let g = record(
            "g",
            &[10, 10, 1, 11, 11],
            &[3, 3, 1, 4, 4],
            Some(1),
            Some(1),
            &[("banana", Seen), ("cup", Unseen)],
            1.0,
        );
        let r = accuracy_report(&[g]);
        assert_eq!(r.frames[0].margin_mm, None);
        assert_eq!(r.frames[0].true_target_pickable, Some(true));
    }

    #[test]
    fn aggregates_per_object_and_group() {
        use Group::*;
        // Frame 1: banana (obj 0) and cup (obj 1) both found; target banana correct.
        let f1 = record(
            "f1",
            &[10, 10, 1, 11, 11],
            &[3, 3, 1, 4, 4],
            Some(0),
            Some(0),
            &[("banana", Seen), ("cup", Unseen)],
            2.0,
        );
        // Frame 2: cup merged with banana into one cluster (IoU 0.5 each); the target (cup)
        // gets cluster 0 = IoU 2/4 = 0.5 → correct; plane missed entirely.
        let f2 = record(
            "f2",
            &[10, 10, 1, 11, 11],
            &[3, 3, 2, 3, 3],
            Some(0),
            Some(1),
            &[("banana", Seen), ("cup", Unseen)],
            4.0,
        );
        // Frame 3: only the cup; detector found nothing.
        let f3 = record(
            "f3",
            &[1, 10, 10, 1],
            &[1, 2, 2, 1],
            None,
            Some(0),
            &[("cup", Unseen)],
            6.0,
        );
        let r = accuracy_report(&[f1, f2, f3]);
        let s = &r.summary;
        assert_eq!(s.frames, 3);
        assert_eq!((s.frames_with_true_target, s.target_correct), (3, 2));
        assert_eq!(s.target_accuracy, Some(2.0 / 3.0));
        assert_eq!(s.plane_iou_mean, Some((1.0 + 0.0 + 1.0) / 3.0));
        assert_eq!(s.plane_iou_min, Some(0.0));
        assert_eq!((s.objects_evaluated, s.objects_recalled), (5, 4));
        assert_eq!(s.under_segmenting_clusters, 1);
        assert_eq!(s.merged, 2);
        assert_eq!(r.outcomes.get("correct"), Some(&2));
        assert_eq!(r.outcomes.get("no_target"), Some(&1));
        let cup = r.objects.iter().find(|o| o.name == "cup").unwrap();
        assert_eq!(
            (
                cup.appearances,
                cup.recalled,
                cup.as_target,
                cup.target_correct
            ),
            (3, 2, 2, 1)
        );
        assert_eq!(cup.recall, Some(2.0 / 3.0));
        assert_eq!(cup.mean_best_iou, Some((1.0 + 0.5 + 0.0) / 3.0));
        let seen = r.groups.iter().find(|g| g.name == "seen").unwrap();
        assert_eq!((seen.appearances, seen.recalled, seen.as_target), (2, 2, 1));
        let unseen = r.groups.iter().find(|g| g.name == "unseen").unwrap();
        assert_eq!(unseen.target_accuracy, Some(0.5));
        assert_eq!(r.timing.mean_ms, Some(4.0));
        assert_eq!(r.timing.median_ms, Some(4.0));
        assert_eq!(r.timing.max_ms, Some(6.0));
        assert_eq!(r.frames[2].outcome, TargetOutcome::NoTarget);
        assert_eq!(r.frames[0].target_on.as_deref(), Some("banana"));
    }

    #[test]
    fn statistics_helpers() {
        assert_eq!(mean(&[]), None);
        assert_eq!(sample_sd(&[3.0]), Some(0.0));
        assert!((sample_sd(&[1.0, 2.0, 3.0, 4.0]).unwrap() - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
    }
}
