//! Runs the detector over loaded frames and scores them. No file I/O: frames come from
//! [`crate::loader`], time from the caller's [`Clock`].

use exograsp_core::config::TargetRule;
use exograsp_core::{Clock, ColorImage, DetectConfig, Detector};

use crate::aggregate::{accuracy_report, AccuracyReport, FrameRecord};
use crate::error::EvalError;
use crate::loader::{LabelledFrame, SequenceFrames};
use crate::rsr::{keyframe, rsr_report, RsrReport, Sequence};
use crate::score::{score_frame, score_target, Overlap, ScoreConfig};

/// The frame's true target for a detector configured with `detector`: its rule (`target.rule`)
/// on the true segmentation, among the objects it can pick ([`ScoreConfig::target_px_for`]). The
/// accuracy scores whether the detector picks the object its own rule picks on the true
/// segmentation.
pub fn true_target_for(
    frame: &LabelledFrame,
    detector: &DetectConfig,
    cfg: &ScoreConfig,
) -> Option<usize> {
    let rule: TargetRule = detector.target.rule;
    frame.true_target(rule, cfg.target_px_for(detector))
}

/// Detects and scores one frame against its true target.
fn detect_and_score(
    det: &mut Detector,
    clock: &mut dyn Clock,
    frame: &LabelledFrame,
    cfg: &ScoreConfig,
    labels: &mut Vec<u16>,
) -> Result<FrameRecord, EvalError> {
    let d = det
        .detect_with_color(
            &frame.depth,
            frame.color.as_ref().map(ColorImage::view),
            &frame.intrinsics,
            clock,
        )
        .map_err(|source| EvalError::Detect {
            frame: frame.name.clone(),
            source,
        })?;
    det.label_image(&frame.depth, labels);
    let score = score_frame(
        labels,
        &frame.truth,
        d.target.map(|t| t.id),
        true_target_for(frame, det.config(), cfg),
        cfg,
    )?;
    Ok(FrameRecord {
        frame: frame.name.clone(),
        objects: frame.objects.clone(),
        status: d.status,
        timing_ms: d.timing_ms,
        score,
        rule_distance_mm: frame.rule_distances_mm(det.config().target.rule),
        cloud_points: crate::truth_target::cloud_points_per_object(
            &frame.truth,
            &det.cloud().pixel,
        ),
        // In this frame's points: each counts `point_weight` against the minimum.
        min_target_points: exograsp_core::target::min_points_at(
            det.config().target.min_cluster_points,
            d.point_weight,
        ),
        pairs: frame.pairs.clone(),
        wall_objects: frame.wall_objects.clone(),
    })
}

/// Target accuracy, plane IoU, recall, segmentation counts and timing of `det` on `frames`.
pub fn evaluate_accuracy(
    frames: &[LabelledFrame],
    det: &mut Detector,
    clock: &mut dyn Clock,
    cfg: &ScoreConfig,
) -> Result<AccuracyReport, EvalError> {
    cfg.validate()?;
    let mut labels = Vec::new();
    let records = frames
        .iter()
        .map(|f| detect_and_score(det, clock, f, cfg, &mut labels))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(accuracy_report(&records))
}

/// The RSR (eq. 16) of `det` on the keyframes of `sequences` (see [`crate::rsr`]).
pub fn evaluate_rsr(
    sequences: &[SequenceFrames],
    keyframe_indices: &[usize],
    det: &mut Detector,
    clock: &mut dyn Clock,
    cfg: &ScoreConfig,
) -> Result<RsrReport, EvalError> {
    cfg.validate()?;
    let mut labels = Vec::new();
    let mut out = Vec::with_capacity(sequences.len());
    for s in sequences {
        let mut keyframes = Vec::with_capacity(s.frames.len());
        for f in &s.frames {
            let seq = f.sequence.as_ref().ok_or_else(|| EvalError::Set {
                path: s.name.clone().into(),
                message: format!("{}: no approach-sequence ground truth", f.name),
            })?;
            let d = det
                .detect_with_color(
                    &f.depth,
                    f.color.as_ref().map(ColorImage::view),
                    &f.intrinsics,
                    clock,
                )
                .map_err(|source| EvalError::Detect {
                    frame: format!("{}/{}", s.name, f.name),
                    source,
                })?;
            det.label_image(&f.depth, &mut labels);
            let ov = Overlap::new(&labels, &f.truth)?;
            let target = score_target(&ov, d.target.map(|t| t.id), Some(seq.approached), cfg);
            let recalled = (0..ov.clusters).any(|k| {
                ov.iou(k, seq.approached)
                    .is_some_and(|v| v >= cfg.iou_threshold)
            });
            keyframes.push(keyframe(
                seq.frame_index,
                f.name.clone(),
                target,
                true_target_for(f, det.config(), cfg).map(|t| t == seq.approached),
                seq.camera_to_object_mm,
                recalled,
            ));
        }
        out.push(Sequence {
            name: s.name.clone(),
            object: s.object.clone(),
            group: s.group,
            keyframes,
        });
    }
    Ok(rsr_report(keyframe_indices, &out))
}
