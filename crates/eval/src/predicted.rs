//! Scoring a segmentation made elsewhere — a peer method such as PCL's supervoxels + LCCP
//! (`scripts/peers/lccp`) — with exactly the metrics the detector is scored with ([`crate::score`]).
//!
//! A predicted label image holds one value per pixel of the depth frame:
//!
//! | value | meaning |
//! |---|---|
//! | 0 | nothing (no point, or discarded) |
//! | 1 | the table plane |
//! | 2 | background: a point that is neither plane nor segment |
//! | 10 + k | segment k |
//!
//! (the values of the simulator's ground truth, so a ground-truth label image is a valid
//! prediction). Its segments play the detector's clusters: segment k with index i among the
//! frame's segments (ascending k) is cluster i; label-1 pixels are the predicted plane. The target
//! is chosen as the detector chooses it (eq. 14, `target.rule` of the scored configuration:
//! argmin ‖c‖₂ or argmin √(x² + y²), ties to the lower index) among the segments with at least
//! [`ScoreConfig::target_px_for`] pixels — the threshold the true target uses too — where c is the
//! centroid of the segment's pixels back-projected from their measured depth (eq. 3:
//! x = (u − c_x) z / f_x, y = (v − c_y) z / f_y).

use exograsp_core::config::TargetRule;
use exograsp_core::{DepthImage, Intrinsics, StageTimes, Status};
use exograsp_core::{LABEL_CLUSTER0, LABEL_NOISE, LABEL_NONE, LABEL_PLANE};

use crate::aggregate::{accuracy_report, AccuracyReport, FrameRecord};
use crate::convention::{
    LabelConvention, TruthImage, CODE_BACKGROUND, CODE_OBJECT0, CODE_TABLE, CODE_UNSCORED,
};
use crate::error::EvalError;
use crate::evaluate::true_target_for;
use crate::loader::LabelledFrame;
use crate::score::{score_frame, ScoreConfig};
use crate::truth_target::{label_candidates, pick_target};

/// Predicted label of the table plane.
pub const PREDICTED_PLANE: u16 = 1;
/// Predicted label of a background point (neither plane nor segment).
pub const PREDICTED_BACKGROUND: u16 = 2;
/// Predicted label of segment 0; segment k is `PREDICTED_SEGMENT0 + k`.
pub const PREDICTED_SEGMENT0: u16 = 10;

/// One frame's prediction as read from disk.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedFrame {
    /// Label file (for error messages).
    pub file: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major predicted labels (see the module documentation).
    pub labels: Vec<u16>,
    /// The method's wall time for the frame, ms, if it reported one.
    pub total_ms: Option<f64>,
}

/// A prediction in the detector's terms: its label image in `exograsp_core::LABEL_*` codes, and
/// per cluster its pixel count and centroid.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// Row-major labels: `LABEL_NONE`, `LABEL_PLANE`, `LABEL_NOISE` (background) or
    /// `LABEL_CLUSTER0 + i` for cluster i; pixels without depth are `LABEL_NONE`.
    pub labels: Vec<u16>,
    /// Per cluster i: its pixels with depth and their centroid (eq. 3, mm, camera frame).
    pub clusters: Vec<crate::truth_target::Candidate>,
    /// Pixels with depth labelled plane.
    pub plane_px: usize,
}

impl Segmentation {
    /// Reads a prediction (see the module documentation) against its depth frame. Values 3–9 are
    /// an error naming the file.
    pub fn new(
        predicted: &PredictedFrame,
        depth: &DepthImage,
        intrinsics: &Intrinsics,
    ) -> Result<Self, EvalError> {
        // The prediction uses the simulator's label values, so its per-pixel classes are a
        // `TruthImage` of the sim convention: segments become object indices in ascending order.
        let classes = TruthImage::from_labels(
            predicted.width,
            predicted.height,
            &predicted.labels,
            &depth.data,
            LabelConvention::Sim,
            &[],
            &predicted.file,
        )?;
        let labels = classes
            .codes
            .iter()
            .map(|&c| match c {
                CODE_UNSCORED => LABEL_NONE,
                CODE_TABLE => LABEL_PLANE,
                CODE_BACKGROUND => LABEL_NOISE,
                // At most u16::MAX − CODE_OBJECT0 segments (checked by `from_labels`).
                c => LABEL_CLUSTER0 + (c - CODE_OBJECT0),
            })
            .collect();
        Ok(Self {
            labels,
            clusters: label_candidates(&classes, depth, intrinsics),
            plane_px: classes.table_px,
        })
    }

    /// The target cluster by `rule` (eq. 14 or the optical-axis rule) among clusters with at
    /// least `min_px` pixels.
    pub fn target(&self, rule: TargetRule, min_px: usize) -> Option<usize> {
        pick_target(&self.clusters, rule, min_px)
    }
}

/// Scores one predicted frame against its labelled frame, as [`crate::evaluate_accuracy`] scores
/// the detector: same overlaps, same true target (the scored configuration's rule and
/// candidate threshold), the prediction's target by the same rule and threshold.
pub fn score_predicted_frame(
    frame: &LabelledFrame,
    predicted: &PredictedFrame,
    detector: &exograsp_core::DetectConfig,
    cfg: &ScoreConfig,
) -> Result<FrameRecord, EvalError> {
    if (predicted.width, predicted.height) != (frame.depth.width, frame.depth.height) {
        return Err(EvalError::Set {
            path: predicted.file.clone().into(),
            message: format!(
                "predicted labels are {}x{}, but the depth frame {} is {}x{}",
                predicted.width,
                predicted.height,
                frame.name,
                frame.depth.width,
                frame.depth.height
            ),
        });
    }
    let seg = Segmentation::new(predicted, &frame.depth, &frame.intrinsics)?;
    let min_px = cfg.target_px_for(detector);
    let target = seg.target(detector.target.rule, min_px);
    let score = score_frame(
        &seg.labels,
        &frame.truth,
        target.map(|i| i as u32),
        true_target_for(frame, detector, cfg),
        cfg,
    )?;
    let status = if seg.plane_px == 0 {
        Status::NoPlane
    } else if target.is_none() {
        Status::NoObjects
    } else {
        Status::Ok
    };
    Ok(FrameRecord {
        frame: frame.name.clone(),
        objects: frame.objects.clone(),
        status,
        // Unmeasured time is NaN: the report leaves it out of its timing figures.
        timing_ms: StageTimes {
            total: predicted.total_ms.unwrap_or(f64::NAN),
            ..StageTimes::default()
        },
        score,
        rule_distance_mm: frame.rule_distances_mm(detector.target.rule),
        cloud_points: Vec::new(),
        min_target_points: detector.target.min_cluster_points,
        pairs: frame.pairs.clone(),
        wall_objects: frame.wall_objects.clone(),
    })
}

/// Target accuracy, plane IoU, recall and segmentation counts of predictions (`predicted[i]` for
/// `frames[i]`), with the target rule and thresholds of `detector`; timing is the predictions'
/// own (`total_ms`), where given.
pub fn evaluate_predicted(
    frames: &[LabelledFrame],
    predicted: &[PredictedFrame],
    detector: &exograsp_core::DetectConfig,
    cfg: &ScoreConfig,
) -> Result<AccuracyReport, EvalError> {
    cfg.validate()?;
    if frames.len() != predicted.len() {
        return Err(EvalError::BufferSize {
            what: "predicted frames",
            len: predicted.len(),
            expected: frames.len(),
        });
    }
    let records = frames
        .iter()
        .zip(predicted)
        .map(|(f, p)| score_predicted_frame(f, p, detector, cfg))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(accuracy_report(&records))
}

#[cfg(test)]
mod tests {
    use super::*;
    use exograsp_core::DetectConfig;

    use crate::aggregate::ObjectMeta;

    const W: u32 = 40;
    const H: u32 = 30;

    fn intrinsics() -> Intrinsics {
        Intrinsics {
            width: W,
            height: H,
            fx: 50.0,
            fy: 50.0,
            cx: (W as f64 - 1.0) / 2.0,
            cy: (H as f64 - 1.0) / 2.0,
        }
    }

    /// A mOSD-labelled frame: table everywhere at 900 mm, object 2 (labels 20) a 10×10 block at
    /// 600 mm on the left, object 3 (labels 30) a 10×10 block at 700 mm on the right, touching
    /// object 2 when `touching`.
    fn frame(touching: bool) -> LabelledFrame {
        let mut labels = vec![1u16; (W * H) as usize];
        let mut depth = vec![900u16; (W * H) as usize];
        let right0 = if touching { 15 } else { 25 };
        for v in 10..20 {
            for u in 5..15 {
                labels[(v * W + u) as usize] = 20;
                depth[(v * W + u) as usize] = 600;
            }
            for u in right0..right0 + 10 {
                labels[(v * W + u) as usize] = 30;
                depth[(v * W + u) as usize] = 700;
            }
        }
        // One pixel without depth on the table.
        depth[0] = 0;
        let depth = DepthImage::new(W, H, 0.001, depth).unwrap();
        let truth = TruthImage::from_labels(
            W,
            H,
            &labels,
            &depth.data,
            LabelConvention::Mosd,
            &[],
            "gt.png",
        )
        .unwrap();
        let candidates = label_candidates(&truth, &depth, &intrinsics());
        LabelledFrame {
            color: None,
            name: "f_depth.png".into(),
            objects: truth
                .object_ids
                .iter()
                .map(|id| ObjectMeta {
                    name: format!("object {id}"),
                    group: None,
                })
                .collect(),
            depth,
            intrinsics: intrinsics(),
            truth,
            candidates,
            sequence: None,
            pairs: Vec::new(),
            wall_objects: Vec::new(),
        }
    }

    /// The ground truth written in the predicted convention (table 1, object index j → 10 + j).
    fn truth_as_prediction(f: &LabelledFrame) -> PredictedFrame {
        let labels = f
            .truth
            .codes
            .iter()
            .map(|&c| match c {
                CODE_TABLE => PREDICTED_PLANE,
                CODE_BACKGROUND => PREDICTED_BACKGROUND,
                CODE_UNSCORED => 0,
                c => PREDICTED_SEGMENT0 + (c - CODE_OBJECT0),
            })
            .collect();
        PredictedFrame {
            file: "pred.png".into(),
            width: W,
            height: H,
            labels,
            total_ms: Some(12.5),
        }
    }

    fn score() -> ScoreConfig {
        ScoreConfig {
            min_object_px: 50,
            min_target_px: Some(50),
            ..ScoreConfig::default()
        }
    }

    #[test]
    fn the_truth_as_prediction_scores_one() {
        let frames = vec![frame(false), frame(true)];
        let preds: Vec<_> = frames.iter().map(truth_as_prediction).collect();
        let r = evaluate_predicted(&frames, &preds, &DetectConfig::default(), &score()).unwrap();
        assert_eq!(r.summary.frames, 2);
        assert_eq!(r.summary.frames_with_true_target, 2);
        assert_eq!(r.summary.target_accuracy, Some(1.0));
        assert_eq!(r.summary.instance_recall, Some(1.0));
        assert_eq!(r.summary.plane_iou_mean, Some(1.0));
        assert_eq!(r.summary.objects_evaluated, 4);
        assert_eq!(r.timing.median_ms, Some(12.5));
        assert!(r.frames.iter().all(|f| f.status == Status::Ok));
    }

    #[test]
    fn merged_segments_lower_recall_and_the_target() {
        // The touching pair predicted as one segment that also takes the table row below them:
        // 200 object pixels + 20 table pixels, so each object has IoU 100 / 220 < 0.5.
        let f = frame(true);
        let mut p = truth_as_prediction(&f);
        for (i, l) in p.labels.iter_mut().enumerate() {
            let (u, v) = (i as u32 % W, i as u32 / W);
            if *l == PREDICTED_SEGMENT0 + 1 || (v == 20 && (5..25).contains(&u)) {
                *l = PREDICTED_SEGMENT0;
            }
        }
        let r = evaluate_predicted(
            std::slice::from_ref(&f),
            &[p],
            &DetectConfig::default(),
            &score(),
        )
        .unwrap();
        assert_eq!(r.summary.objects_evaluated, 2);
        assert_eq!(r.summary.instance_recall, Some(0.0));
        assert_eq!(r.summary.merged, 2);
        assert_eq!(r.summary.under_segmenting_clusters, 1);
        assert_eq!(r.summary.target_accuracy, Some(0.0));
        assert_eq!(r.outcomes.get("merged"), Some(&1));
        let table_px = f.truth.table_px as f64;
        assert_eq!(r.summary.plane_iou_mean, Some((table_px - 20.0) / table_px));
    }

    #[test]
    fn target_is_eq14_on_segment_centroids() {
        // Object 2 (600 mm) is the true target; a prediction whose segments are listed in the
        // other order still picks the 600 mm one, and with the far object alone the target is
        // wrong.
        let f = frame(false);
        let mut p = truth_as_prediction(&f);
        for l in &mut p.labels {
            *l = match *l {
                10 => 17,
                11 => 12,
                x => x,
            };
        }
        let seg = Segmentation::new(&p, &f.depth, &f.intrinsics).unwrap();
        // Segment 12 (the 700 mm object) is cluster 0, segment 17 (600 mm) cluster 1.
        assert_eq!(seg.target(TargetRule::Norm, 1), Some(1));
        assert!((seg.clusters[1].centroid_mm.unwrap()[2] - 600.0).abs() < 1e-9);
        let r = evaluate_predicted(
            std::slice::from_ref(&f),
            std::slice::from_ref(&p),
            &DetectConfig::default(),
            &score(),
        )
        .unwrap();
        assert_eq!(r.summary.target_accuracy, Some(1.0));
        // Drop the near object from the prediction: the target is the far one, wrong.
        for l in &mut p.labels {
            if *l == 17 {
                *l = PREDICTED_PLANE;
            }
        }
        let r = evaluate_predicted(&[f], &[p], &DetectConfig::default(), &score()).unwrap();
        assert_eq!(r.summary.target_accuracy, Some(0.0));
        assert_eq!(r.outcomes.get("other_object"), Some(&1));
        // The near object now counts as plane: plane IoU below 1.
        assert!(r.summary.plane_iou_mean.unwrap() < 1.0);
    }

    #[test]
    fn too_small_segments_are_no_target() {
        let f = frame(false);
        let p = truth_as_prediction(&f);
        let big = ScoreConfig {
            min_target_px: Some(101),
            ..score()
        };
        let r = evaluate_predicted(&[f], &[p], &DetectConfig::default(), &big).unwrap();
        // Neither the truth nor the prediction offers a candidate: correct "none".
        assert_eq!(r.summary.frames_with_true_target, 0);
        assert_eq!(r.outcomes.get("correct_none"), Some(&1));
        assert_eq!(r.frames[0].status, Status::NoObjects);
    }

    #[test]
    fn bad_predictions_are_errors_naming_the_file() {
        let f = frame(false);
        let mut p = truth_as_prediction(&f);
        p.labels[3] = 5;
        let e = evaluate_predicted(
            std::slice::from_ref(&f),
            &[p],
            &DetectConfig::default(),
            &score(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("pred.png: label 5"), "{e}");
        let mut p = truth_as_prediction(&f);
        p.width = W / 2;
        p.labels.truncate((W / 2 * H) as usize);
        let e = evaluate_predicted(&[f], &[p], &DetectConfig::default(), &score())
            .unwrap_err()
            .to_string();
        assert!(e.contains("pred.png: predicted labels are 20x30"), "{e}");
    }

    #[test]
    fn unmeasured_time_is_left_out() {
        let f = frame(false);
        let mut p = truth_as_prediction(&f);
        p.total_ms = None;
        let r = evaluate_predicted(&[f], &[p], &DetectConfig::default(), &score()).unwrap();
        assert_eq!(r.timing.median_ms, None);
        assert_eq!(r.timing.mean_ms, None);
    }
}
