//! # exograsp-eval
//!
//! Scores the detector (Algorithm 1, `exograsp-core`) on labelled depth frames: whether it picks
//! the true target (eq. 14), how well it finds the table plane and the objects, and the paper's
//! Reconstruction Success Rate (eq. 16) on approach sequences, and the whole closed loop on the
//! paper's protocol ([`grasp`]: the object grasped, held and released; no unwanted closes).
//!
//! | module | what | I/O |
//! |---|---|---|
//! | [`convention`] | label conventions (sim, mOSD) → per-pixel truth | no |
//! | [`score`] | IoU, plane IoU, recall, over-/under-segmentation, target outcome of one frame | no |
//! | [`touching`] | objects in contact or stacked: split or merged (pair separation rate); objects against a wall | no |
//! | [`truth_target`] | eq. 14 on the true segmentation (sets without a ground-truth JSON) | no |
//! | [`aggregate`] | totals, per object, per seen/unseen group, timing | no |
//! | [`rsr`] | keyframes and eq. 16 | no |
//! | [`grasp`] | closed-loop grasp scoring: sequences through the run loop | reads sets |
//! | [`evaluate`] | runs the detector over loaded frames and scores them | no |
//! | [`predicted`] | scores a label folder made by another method (e.g. PCL LCCP) with the same metrics | no |
//! | [`report`] | readable tables | no |
//! | [`loader`] | depth, label and ground-truth files of a set; predicted label folders | yes |
//!
//! The definitions of every figure are in the documentation of [`score`] and [`rsr`].
#![deny(missing_docs)]

pub mod aggregate;
pub mod convention;
pub mod error;
pub mod evaluate;
pub mod grasp;
pub mod loader;
pub mod predicted;
pub mod report;
pub mod rsr;
pub mod score;
pub mod touching;
pub mod truth_target;

pub use aggregate::{accuracy_report, AccuracyReport, Group, ObjectMeta};
pub use convention::{LabelConvention, TruthImage};
pub use error::EvalError;
pub use evaluate::{evaluate_accuracy, evaluate_rsr};
pub use loader::{LabelledFrame, LabelsOption, LoadOptions, SequenceFrames};
pub use predicted::{evaluate_predicted, PredictedFrame};
pub use rsr::{keyframe_indices, RsrReport, KEYFRAME_SPAN, KEYFRAME_STEP};
pub use score::{score_frame, FrameScore, ScoreConfig, TargetOutcome};
