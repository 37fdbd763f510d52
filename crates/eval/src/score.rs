//! Scoring one frame: the detector's label image (`exograsp_core::LABEL_*`) against the truth
//! ([`TruthImage`]), over scored pixels only (depth > 0 and a ground-truth label).
//!
//! Definitions (P_k: pixels of predicted cluster k, `label_image` value 3 + k; T_j: pixels of true
//! object j; |·| counts scored pixels):
//! * **IoU**(k, j) = |P_k ∩ T_j| / |P_k ∪ T_j|.
//! * **Plane IoU**: predicted plane pixels (label 1) against true table pixels; undefined when
//!   both are empty.
//! * An object is **evaluated** when |T_j| ≥ [`ScoreConfig::min_object_px`]; recall and
//!   segmentation counts consider evaluated objects only.
//! * **Recalled** (instance recall at IoU ≥ [`ScoreConfig::iou_threshold`]): some cluster has
//!   IoU ≥ threshold with the object.
//! * Cluster k **covers** object j when |P_k ∩ T_j| ≥ [`ScoreConfig::coverage`] · |T_j|.
//! * **Over-segmented** object: covered by ≥ 2 clusters.
//! * **Under-segmenting** cluster: covers ≥ 2 evaluated objects; an object covered by such a
//!   cluster is **merged**.
//! * **Background cluster**: fewer than half of its scored pixels lie on objects.
//! * **Target correct**: the detector's target cluster has IoU ≥ threshold with the true target
//!   object (see [`TargetOutcome`] for the kinds of failure).

use exograsp_core::{LABEL_CLUSTER0, LABEL_PLANE};
use serde::{Deserialize, Serialize};

use crate::convention::{TruthImage, CODE_BACKGROUND, CODE_OBJECT0, CODE_TABLE, CODE_UNSCORED};
use crate::error::EvalError;

/// Thresholds of the scorers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScoreConfig {
    /// IoU needed for a match (recall, target correct, RSR success). Default 0.5.
    pub iou_threshold: f64,
    /// Fraction of an object's pixels a cluster must hold to "cover" it (over-/under-segmentation).
    /// Default 0.1.
    pub coverage: f64,
    /// Fewest scored pixels of an object for it to be evaluated (instance recall,
    /// over-/under-segmentation). Default 480 px (0.16 % of a 640×480 frame).
    pub min_object_px: usize,
    /// Fewest pixels of a true-target candidate (eq. 14 on the true segmentation,
    /// [`crate::truth_target`]). `None` (default): derived from the detector configuration being
    /// scored, `exograsp_sim::min_target_px` = `target.min_cluster_points × cloud.decimation²`
    /// (1080 px with the defaults), so the truth only offers objects that detector can pick.
    pub min_target_px: Option<usize>,
}

impl Default for ScoreConfig {
    fn default() -> Self {
        Self {
            iou_threshold: 0.5,
            coverage: 0.1,
            min_object_px: 480,
            min_target_px: None,
        }
    }
}

impl ScoreConfig {
    /// The true-target candidate threshold for a detector configured with `detector`:
    /// [`Self::min_target_px`] or, when `None`, `exograsp_sim::min_target_px(detector)`.
    pub fn target_px_for(&self, detector: &exograsp_core::DetectConfig) -> usize {
        self.min_target_px
            .unwrap_or_else(|| exograsp_sim::min_target_px(detector))
    }

    /// Checks the thresholds: IoU in (0, 1], coverage in (0, 1].
    pub fn validate(&self) -> Result<(), EvalError> {
        let unit = |x: f64| x.is_finite() && x > 0.0 && x <= 1.0;
        if !unit(self.iou_threshold) {
            return Err(EvalError::InvalidParameter {
                field: "iou_threshold",
                expected: "a value in (0, 1]",
                value: self.iou_threshold.to_string(),
            });
        }
        if !unit(self.coverage) {
            return Err(EvalError::InvalidParameter {
                field: "coverage",
                expected: "a value in (0, 1]",
                value: self.coverage.to_string(),
            });
        }
        Ok(())
    }
}

/// Intersection over union of two pixel sets given their sizes and the size of their
/// intersection; `None` when both are empty.
pub fn iou(a: usize, b: usize, intersection: usize) -> Option<f64> {
    let union = a + b - intersection.min(a).min(b);
    (union > 0).then(|| intersection as f64 / union as f64)
}

/// Pixel counts of one frame: per predicted cluster, how many of its scored pixels fall on each
/// true object, on the table and on the background.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Overlap {
    /// Number of predicted clusters (highest cluster label − 2).
    pub clusters: usize,
    /// Number of true objects.
    pub objects: usize,
    /// Row-major `clusters × (objects + 2)`: columns are objects, then table, then background.
    pub counts: Vec<usize>,
    /// Scored pixels of each cluster.
    pub cluster_px: Vec<usize>,
    /// Scored pixels of each object.
    pub object_px: Vec<usize>,
    /// Scored pixels predicted as plane.
    pub plane_px: usize,
    /// Scored pixels predicted as plane that are true table.
    pub plane_on_table_px: usize,
    /// Scored true table pixels.
    pub table_px: usize,
}

impl Overlap {
    /// Counts the overlaps of a predicted label image (`exograsp_core` codes) with the truth.
    pub fn new(predicted: &[u16], truth: &TruthImage) -> Result<Self, EvalError> {
        if predicted.len() != truth.codes.len() {
            return Err(EvalError::BufferSize {
                what: "predicted label image",
                len: predicted.len(),
                expected: truth.codes.len(),
            });
        }
        let clusters = predicted
            .iter()
            .zip(&truth.codes)
            .filter(|(_, &c)| c != CODE_UNSCORED)
            .map(|(&p, _)| p)
            .max()
            .map_or(0, |m| usize::from(m.saturating_sub(LABEL_CLUSTER0 - 1)));
        let objects = truth.objects();
        let cols = objects + 2;
        let mut o = Self {
            clusters,
            objects,
            counts: vec![0; clusters * cols],
            cluster_px: vec![0; clusters],
            object_px: truth.object_px.clone(),
            plane_px: 0,
            plane_on_table_px: 0,
            table_px: truth.table_px,
        };
        for (&p, &c) in predicted.iter().zip(&truth.codes) {
            if c == CODE_UNSCORED {
                continue;
            }
            if p == LABEL_PLANE {
                o.plane_px += 1;
                if c == CODE_TABLE {
                    o.plane_on_table_px += 1;
                }
            } else if p >= LABEL_CLUSTER0 {
                let k = usize::from(p - LABEL_CLUSTER0);
                o.cluster_px[k] += 1;
                let col = match c {
                    CODE_TABLE => objects,
                    CODE_BACKGROUND => objects + 1,
                    _ => usize::from(c - CODE_OBJECT0),
                };
                o.counts[k * cols + col] += 1;
            }
        }
        Ok(o)
    }

    /// |P_k ∩ T_j|.
    pub fn intersection(&self, cluster: usize, object: usize) -> usize {
        self.counts[cluster * (self.objects + 2) + object]
    }

    /// IoU(cluster k, object j); `None` if out of range or both empty.
    pub fn iou(&self, cluster: usize, object: usize) -> Option<f64> {
        if cluster >= self.clusters || object >= self.objects {
            return None;
        }
        iou(
            self.cluster_px[cluster],
            self.object_px[object],
            self.intersection(cluster, object),
        )
    }

    /// Plane IoU: predicted plane against true table (`None` when both are empty).
    pub fn plane_iou(&self) -> Option<f64> {
        iou(self.plane_px, self.table_px, self.plane_on_table_px)
    }

    /// Pixels of cluster k on any object.
    pub fn cluster_on_objects(&self, cluster: usize) -> usize {
        (0..self.objects)
            .map(|j| self.intersection(cluster, j))
            .sum()
    }
}

/// Why the detector's target is (not) the true target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetOutcome {
    /// IoU(target cluster, true target) ≥ threshold.
    Correct,
    /// The frame has a true target but the detector chose none (`no_plane`, `no_objects`, …).
    NoTarget,
    /// The target cluster holds at least half of the true target's pixels but IoU < threshold: it
    /// is merged with other objects or the table (under-segmentation).
    Merged,
    /// At least half of the target cluster lies on the true target, which it covers by less than
    /// half: a fragment (over-segmentation).
    Fragment,
    /// The target cluster matches another object (IoU ≥ threshold): eq. 14 ranked the objects
    /// differently from the truth.
    OtherObject,
    /// The target cluster lies mostly on other things (table, background, several objects).
    Other,
    /// The frame has no true target and the detector chose none.
    CorrectNone,
    /// The frame has no true target but the detector chose one.
    SpuriousTarget,
}

impl TargetOutcome {
    /// Whether the outcome counts as correct.
    pub fn is_correct(self) -> bool {
        matches!(self, Self::Correct | Self::CorrectNone)
    }

    /// Name as written in JSON and tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Correct => "correct",
            Self::NoTarget => "no_target",
            Self::Merged => "merged",
            Self::Fragment => "fragment",
            Self::OtherObject => "other_object",
            Self::Other => "other",
            Self::CorrectNone => "correct_none",
            Self::SpuriousTarget => "spurious_target",
        }
    }
}

/// The target of one frame, scored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetScore {
    /// Index of the true target object, if the frame has one.
    pub true_object: Option<usize>,
    /// The detector's target cluster id, if any.
    pub cluster: Option<u32>,
    /// IoU(target cluster, true target) when both exist.
    pub iou: Option<f64>,
    /// Outcome.
    pub outcome: TargetOutcome,
}

/// One object of one frame, scored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectScore {
    /// Object index in the frame's [`TruthImage`].
    pub object: usize,
    /// Its scored pixels.
    pub pixels: usize,
    /// Whether it is evaluated (pixels ≥ `min_object_px`).
    pub evaluated: bool,
    /// Best IoU of any cluster with it (0 when no cluster touches it).
    pub best_iou: f64,
    /// The cluster achieving it.
    pub best_cluster: Option<u32>,
    /// Best IoU ≥ threshold.
    pub recalled: bool,
    /// Number of clusters covering it.
    pub covering_clusters: usize,
    /// Covered by ≥ 2 clusters.
    pub over_segmented: bool,
    /// Covered by a cluster that covers another evaluated object too.
    pub merged: bool,
}

/// Everything the scorers say about one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameScore {
    /// Plane IoU (`None` when neither plane nor table has a scored pixel).
    pub plane_iou: Option<f64>,
    /// Per object.
    pub objects: Vec<ObjectScore>,
    /// Predicted clusters.
    pub clusters: usize,
    /// Clusters covering ≥ 2 evaluated objects.
    pub under_segmenting_clusters: usize,
    /// Clusters with fewer than half of their scored pixels on objects.
    pub background_clusters: usize,
    /// The target.
    pub target: TargetScore,
}

/// Scores the target choice alone (see [`TargetOutcome`]).
pub fn score_target(
    overlap: &Overlap,
    target_cluster: Option<u32>,
    true_object: Option<usize>,
    cfg: &ScoreConfig,
) -> TargetScore {
    let k = target_cluster
        .map(|c| c as usize)
        .filter(|&k| k < overlap.clusters);
    let (iou_t, outcome) = match (true_object.filter(|&j| j < overlap.objects), target_cluster) {
        (None, None) => (None, TargetOutcome::CorrectNone),
        (None, Some(_)) => (None, TargetOutcome::SpuriousTarget),
        (Some(_), None) => (None, TargetOutcome::NoTarget),
        (Some(j), Some(_)) => match k {
            // A target cluster without any scored pixel overlaps nothing.
            None => (Some(0.0), TargetOutcome::Other),
            Some(k) => {
                let i = overlap.intersection(k, j);
                let v = overlap.iou(k, j).unwrap_or(0.0);
                let outcome = if v >= cfg.iou_threshold {
                    TargetOutcome::Correct
                } else if 2 * i >= overlap.object_px[j] && i > 0 {
                    TargetOutcome::Merged
                } else if 2 * i >= overlap.cluster_px[k] && i > 0 {
                    TargetOutcome::Fragment
                } else if (0..overlap.objects)
                    .any(|o| o != j && overlap.iou(k, o).is_some_and(|x| x >= cfg.iou_threshold))
                {
                    TargetOutcome::OtherObject
                } else {
                    TargetOutcome::Other
                };
                (Some(v), outcome)
            }
        },
    };
    TargetScore {
        true_object,
        cluster: target_cluster,
        iou: iou_t,
        outcome,
    }
}

/// Scores one frame: `predicted` is the detector's `label_image`, `target_cluster` its target's
/// cluster id, `true_object` the index of the true target in `truth`.
pub fn score_frame(
    predicted: &[u16],
    truth: &TruthImage,
    target_cluster: Option<u32>,
    true_object: Option<usize>,
    cfg: &ScoreConfig,
) -> Result<FrameScore, EvalError> {
    let ov = Overlap::new(predicted, truth)?;
    let covers = |k: usize, j: usize| {
        let i = ov.intersection(k, j);
        i > 0 && i as f64 >= cfg.coverage * ov.object_px[j] as f64
    };
    let evaluated: Vec<bool> = ov
        .object_px
        .iter()
        .map(|&p| p >= cfg.min_object_px.max(1))
        .collect();
    let under: Vec<bool> = (0..ov.clusters)
        .map(|k| {
            (0..ov.objects)
                .filter(|&j| evaluated[j] && covers(k, j))
                .count()
                >= 2
        })
        .collect();
    let objects = (0..ov.objects)
        .map(|j| {
            let mut best = (0.0, None);
            let mut covering = 0;
            let mut merged = false;
            for (k, &under_k) in under.iter().enumerate() {
                let v = ov.iou(k, j).unwrap_or(0.0);
                if v > best.0 {
                    best = (v, Some(k as u32));
                }
                if covers(k, j) {
                    covering += 1;
                    merged |= under_k && evaluated[j];
                }
            }
            ObjectScore {
                object: j,
                pixels: ov.object_px[j],
                evaluated: evaluated[j],
                best_iou: best.0,
                best_cluster: best.1,
                recalled: best.0 >= cfg.iou_threshold && best.1.is_some(),
                covering_clusters: covering,
                over_segmented: evaluated[j] && covering >= 2,
                merged,
            }
        })
        .collect();
    let background_clusters = (0..ov.clusters)
        .filter(|&k| ov.cluster_px[k] > 0 && 2 * ov.cluster_on_objects(k) < ov.cluster_px[k])
        .count();
    Ok(FrameScore {
        plane_iou: ov.plane_iou(),
        objects,
        clusters: ov.clusters,
        under_segmenting_clusters: under.iter().filter(|&&u| u).count(),
        background_clusters,
        target: score_target(&ov, target_cluster, true_object, cfg),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convention::LabelConvention;
    use proptest::prelude::*;

    /// Builds a truth image from a picture: `.` none, `t` table, `b` background, `0`–`9` object
    /// k (sim label 10 + k).
    fn truth(rows: &[&str]) -> TruthImage {
        let (labels, w, h) = picture(rows, |c| match c {
            '.' => 0,
            't' => 1,
            'b' => 2,
            d => 10 + d.to_digit(10).unwrap() as u16,
        });
        let depth = vec![700; labels.len()];
        TruthImage::from_labels(w, h, &labels, &depth, LabelConvention::Sim, &[], "test").unwrap()
    }

    /// Predicted labels from a picture: `.` none, `p` plane, `n` noise, `a`, `b`, … cluster 0, 1, …
    fn pred(rows: &[&str]) -> Vec<u16> {
        picture(rows, |c| match c {
            '.' => 0,
            'p' => 1,
            'n' => 2,
            c => 3 + (c as u16 - 'a' as u16),
        })
        .0
    }

    fn picture(rows: &[&str], f: impl Fn(char) -> u16) -> (Vec<u16>, u32, u32) {
        let w = rows[0].len() as u32;
        let v: Vec<u16> = rows.iter().flat_map(|r| r.chars().map(&f)).collect();
        (v, w, rows.len() as u32)
    }

    fn cfg(min_px: usize) -> ScoreConfig {
        ScoreConfig {
            min_object_px: min_px,
            ..ScoreConfig::default()
        }
    }

    #[test]
    fn iou_of_counts() {
        assert_eq!(iou(0, 0, 0), None);
        assert_eq!(iou(4, 4, 4), Some(1.0));
        assert_eq!(iou(4, 4, 2), Some(2.0 / 6.0));
        assert_eq!(iou(3, 0, 0), Some(0.0));
    }

    #[test]
    fn perfect_prediction_scores_one() {
        let t = truth(&["tttt", "t00t", "t11t", "tttt"]);
        let p = pred(&["pppp", "paap", "pbbp", "pppp"]);
        let s = score_frame(&p, &t, Some(0), Some(0), &cfg(1)).unwrap();
        assert_eq!(s.plane_iou, Some(1.0));
        assert!(s.objects.iter().all(|o| o.recalled && o.best_iou == 1.0));
        assert_eq!(s.target.outcome, TargetOutcome::Correct);
        assert_eq!(s.target.iou, Some(1.0));
        assert_eq!(s.under_segmenting_clusters, 0);
        assert_eq!(s.background_clusters, 0);
    }

    #[test]
    fn known_ious_and_plane() {
        // Table: 12 px (row 0: 6, rows 1–2: cols 0, 4, 5). Plane predicted on 9 px, 8 of them
        // table (row 2 col 2 is object) → plane IoU 8 / (9 + 12 − 8) = 8 / 13.
        // Object 0: 6 px. Cluster a: 6 px, 4 on the object → IoU 4 / 8 = 0.5.
        let t = truth(&["tttttt", "t000tt", "t000tt"]);
        let p = pred(&["pppnpp", "paaapa", "papn.a"]);
        let s = score_frame(&p, &t, Some(0), Some(0), &cfg(1)).unwrap();
        assert_eq!(s.plane_iou, Some(8.0 / 13.0));
        let o = s.objects[0];
        assert_eq!(o.pixels, 6);
        assert_eq!(o.best_iou, 0.5);
        assert_eq!(o.best_cluster, Some(0));
        assert!(o.recalled);
        assert_eq!(s.target.outcome, TargetOutcome::Correct);
        assert_eq!(s.target.iou, Some(0.5));
        // Cluster a has 4 of 6 px on objects: not a background cluster.
        assert_eq!(s.background_clusters, 0);
    }

    #[test]
    fn exactly_half_iou_is_recalled() {
        let t = truth(&["00tt"]);
        let p = pred(&["aapp"]);
        let t2 = truth(&["000t"]);
        let p2 = pred(&["aaap"]);
        assert!(score_frame(&p, &t, None, None, &cfg(1)).unwrap().objects[0].recalled);
        assert!(score_frame(&p2, &t2, None, None, &cfg(1)).unwrap().objects[0].recalled);
        // 2 of 4 object pixels, cluster of 2 → IoU 0.5.
        let t3 = truth(&["0000"]);
        let p3 = pred(&["aann"]);
        let s = score_frame(&p3, &t3, Some(0), Some(0), &cfg(1)).unwrap();
        assert_eq!(s.objects[0].best_iou, 0.5);
        assert_eq!(s.target.outcome, TargetOutcome::Correct);
        // 1 of 4 → IoU 0.25: a fragment.
        let p4 = pred(&["annn"]);
        let s = score_frame(&p4, &t3, Some(0), Some(0), &cfg(1)).unwrap();
        assert_eq!(s.objects[0].best_iou, 0.25);
        assert_eq!(s.target.outcome, TargetOutcome::Fragment);
    }

    #[test]
    fn over_and_under_segmentation() {
        // Object 0 split into clusters a and b (over-segmented); cluster c spans objects 1 and 2
        // (under-segmenting, both merged).
        let t = truth(&["0000tt11tt22"]);
        let p = pred(&["aabbppccppcc"]);
        let s = score_frame(&p, &t, Some(2), Some(1), &cfg(1)).unwrap();
        assert!(s.objects[0].over_segmented);
        assert_eq!(s.objects[0].covering_clusters, 2);
        assert_eq!(s.objects[0].best_iou, 0.5);
        assert!(!s.objects[0].merged);
        assert!(s.objects[1].merged && s.objects[2].merged);
        assert_eq!(s.under_segmenting_clusters, 1);
        assert_eq!(s.objects[1].best_iou, 0.5);
        // Target cluster c holds all of object 1 but IoU is 0.5 — still correct at ≥ 0.5.
        assert_eq!(s.target.outcome, TargetOutcome::Correct);
        let strict = ScoreConfig {
            iou_threshold: 0.6,
            ..cfg(1)
        };
        let s = score_frame(&p, &t, Some(2), Some(1), &strict).unwrap();
        assert_eq!(s.target.outcome, TargetOutcome::Merged);
        assert!(!s.objects[0].recalled);
    }

    #[test]
    fn small_objects_are_not_evaluated() {
        let t = truth(&["0000tt1t"]);
        let p = pred(&["aaaapppb"]);
        let s = score_frame(&p, &t, None, None, &cfg(2)).unwrap();
        assert!(s.objects[0].evaluated && !s.objects[1].evaluated);
        assert!(!s.objects[1].over_segmented);
    }

    #[test]
    fn target_outcomes() {
        let t = truth(&["000ttt111ttbbb"]);
        // Cluster a = object 0 exactly, b = object 1, c = background.
        let p = pred(&["aaapppbbbppccc"]);
        let c = cfg(1);
        let o = |k: Option<u32>, j: Option<usize>| {
            score_frame(&p, &t, k, j, &c).unwrap().target.outcome
        };
        assert_eq!(o(Some(0), Some(0)), TargetOutcome::Correct);
        assert_eq!(o(Some(1), Some(0)), TargetOutcome::OtherObject);
        assert_eq!(o(Some(2), Some(0)), TargetOutcome::Other);
        assert_eq!(o(None, Some(0)), TargetOutcome::NoTarget);
        assert_eq!(o(None, None), TargetOutcome::CorrectNone);
        assert_eq!(o(Some(0), None), TargetOutcome::SpuriousTarget);
        let s = score_frame(&p, &t, None, None, &c).unwrap();
        assert_eq!(s.background_clusters, 1);
    }

    #[test]
    fn unscored_pixels_do_not_count() {
        let labels = [10, 10, 10, 10, 1, 1];
        let depth = [700, 700, 0, 0, 700, 0];
        let t =
            TruthImage::from_labels(6, 1, &labels, &depth, LabelConvention::Sim, &[], "x").unwrap();
        // The cluster also covers the two object pixels without depth: ignored → IoU 1.
        let p = pred(&["aaaapp"]);
        let s = score_frame(&p, &t, Some(0), Some(0), &cfg(1)).unwrap();
        assert_eq!(s.objects[0].best_iou, 1.0);
        assert_eq!(s.plane_iou, Some(1.0));
    }

    #[test]
    fn size_mismatch_is_an_error() {
        let t = truth(&["00tt"]);
        let e = score_frame(&[1, 1, 1], &t, None, None, &cfg(1)).unwrap_err();
        assert!(
            e.to_string()
                .contains("predicted label image: 3 values, expected 4"),
            "{e}"
        );
    }

    #[test]
    fn config_validation() {
        assert!(ScoreConfig::default().validate().is_ok());
        let bad = ScoreConfig {
            iou_threshold: 1.5,
            ..ScoreConfig::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("iou_threshold"));
    }

    proptest! {
        /// IoU lies in [0, 1], a prediction equal to the truth recalls every object with IoU 1,
        /// and each cluster recalls at most one object above IoU 0.5 (two at exactly 0.5).
        #[test]
        fn invariants(truth_px in proptest::collection::vec(0u16..5, 1..64),
                      pred_px in proptest::collection::vec(0u16..7, 64)) {
            let n = truth_px.len();
            let labels: Vec<u16> = truth_px.iter().map(|&v| if v >= 2 { 10 + v - 2 } else { v }).collect();
            let depth = vec![1u16; n];
            let t = TruthImage::from_labels(n as u32, 1, &labels, &depth, LabelConvention::Sim, &[], "p").unwrap();
            let p = &pred_px[..n];
            let s = score_frame(p, &t, None, None, &cfg(1)).unwrap();
            for o in &s.objects {
                prop_assert!((0.0..=1.0).contains(&o.best_iou));
            }
            if let Some(v) = s.plane_iou { prop_assert!((0.0..=1.0).contains(&v)); }
            // A cluster with IoU > 0.5 with an object overlaps it in more than half of its own
            // pixels, so it can match at most one object; at exactly 0.5 it can match two
            // (cluster {a, b}, objects {a} and {b}).
            let strict = s.objects.iter().filter(|o| o.recalled && o.best_iou > 0.5).count();
            prop_assert!(strict <= s.clusters);
            let recalled = s.objects.iter().filter(|o| o.recalled).count();
            prop_assert!(recalled <= 2 * s.clusters);
            // Perfect prediction: plane = table, cluster j = object j.
            let perfect: Vec<u16> = t.codes.iter().map(|&c| match c {
                CODE_TABLE => 1, CODE_BACKGROUND => 2, c if c >= CODE_OBJECT0 => c, _ => 0,
            }).collect();
            let s = score_frame(&perfect, &t, None, None, &cfg(1)).unwrap();
            prop_assert!(s.objects.iter().filter(|o| o.pixels > 0).all(|o| o.recalled && o.best_iou == 1.0));
            if t.table_px > 0 { prop_assert_eq!(s.plane_iou, Some(1.0)); }
        }
    }
}
