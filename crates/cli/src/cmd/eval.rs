//! `exograsp eval`: score the detector on labelled frames (target accuracy, plane IoU, instance
//! recall, over-/under-segmentation, timing) and the Reconstruction Success Rate (eq. 16) on
//! approach sequences. Definitions: `exograsp_eval::score` and `exograsp_eval::rsr`.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use exograsp_core::{DetectConfig, Detector};
use exograsp_eval::loader::{list_sequences, load_sequence, load_set};
use exograsp_eval::report::{accuracy_table, rsr_table, sweep_table};
use exograsp_eval::{
    evaluate_accuracy, evaluate_rsr, keyframe_indices, LabelledFrame, LabelsOption, LoadOptions,
    ScoreConfig, SequenceFrames, KEYFRAME_SPAN, KEYFRAME_STEP,
};
use exograsp_io::{read_intrinsics, write_atomic, Overwrite};
use exograsp_runtime::detect::WallClock;
use serde_json::{json, Value};

use super::args::{Format, OutputArgs};
use super::config::{resolve_run, word, ControllerArgs, DetectorArgs};

/// Subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Target accuracy (eq. 14 target IoU >= 0.5), plane IoU, instance recall, over-/under-
    /// segmentation and timing over labelled sets, per object and per seen/unseen group.
    Accuracy(AccuracyArgs),
    /// Reconstruction Success Rate (eq. 16) over approach sequences: keyframes 0, 20, …, 80 of
    /// each sequence; mean ± sd for seen and unseen objects (the form of the paper's Table II).
    Rsr(RsrArgs),
    /// The whole closed loop on approach sets (`sim approach --protocol grasp|withdraw|pass-by|
    /// rest`): each sequence through detector, vision mode, supervisor and simulated glove in
    /// simulated time; grasps of the approached object held to the release, and unwanted
    /// closes, by protocol, object, seen/unseen and distractor count.
    Grasp(GraspArgs),
}

/// `exograsp eval grasp`.
#[derive(clap::Args)]
pub struct GraspArgs {
    /// Approach sets (`exograsp sim approach --out DIR`) or sequence directories.
    #[arg(value_name = "SET", required = true)]
    pub sets: Vec<PathBuf>,
    #[command(flatten)]
    pub detector: DetectorArgs,
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// A close is on the true object nearest the locked centroid within this distance, mm.
    #[arg(long, default_value_t = 100.0, value_name = "MM")]
    pub identity_gate_mm: f64,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Options shared by both subcommands.
#[derive(clap::Args)]
pub struct Common {
    /// Ground-truth label convention: sim (0 none, 1 table, 2 background, 10+k objects), mosd
    /// (0 none, 1-9 table, 20-29 first object, 30-39 second, ...), or auto (sim when every frame
    /// has NAME_gt.json; otherwise the one convention that fits every label value; an error if
    /// both or neither fit).
    #[arg(long, default_value = "auto", value_name = "sim|mosd|auto")]
    pub labels: LabelsOption,
    #[command(flatten)]
    pub detector: DetectorArgs,
    /// Evaluate once per value: `--sweep prosac.tau_mm=6,8,10` (repeatable: every combination).
    #[arg(long = "sweep", value_name = "KEY=V1,V2,...")]
    pub sweep: Vec<String>,
    /// Intrinsics JSON for every frame (default: the file beside each frame).
    #[arg(long, value_name = "FILE")]
    pub intrinsics: Option<PathBuf>,
    /// Metres per depth unit, overriding the intrinsics file and the PNG.
    #[arg(long, value_name = "M")]
    pub depth_unit: Option<f64>,
    /// IoU needed for a match (target correct, recall, RSR success).
    #[arg(long, default_value_t = 0.5, value_name = "IOU")]
    pub iou: f64,
    /// Fraction of an object's pixels a cluster must hold to cover it (over-/under-segmentation).
    #[arg(long, default_value_t = 0.1, value_name = "FRACTION")]
    pub coverage: f64,
    /// Fewest scored pixels of an evaluated object (instance recall, over-/under-segmentation).
    #[arg(long, default_value_t = 480, value_name = "PX")]
    pub min_object_px: usize,
    /// Fewest pixels of a true-target candidate (eq. 14 on the true segmentation). Default: what
    /// the scored detector configuration can pick, target.min_cluster_points × cloud.decimation²
    /// (1080 with the defaults), recomputed per --sweep setting.
    #[arg(long, value_name = "PX")]
    pub min_target_px: Option<usize>,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Most failures listed in the table.
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub max_failures: usize,
}

/// `exograsp eval accuracy`.
#[derive(clap::Args)]
pub struct AccuracyArgs {
    #[command(flatten)]
    pub common: Common,
    /// Directories of labelled frames (NAME_depth.png + NAME_label.png [+ NAME_gt.json]).
    #[arg(value_name = "DIR", required = true)]
    pub dirs: Vec<PathBuf>,
    /// Score the label images of another method instead of running the detector (repeatable:
    /// one folder per DIR, in order). Each frame NAME_depth.png of a DIR needs
    /// PRED_DIR/NAME_label.png in its pixel grid: 0 none, 1 table plane, 2 background,
    /// 10+k segment k. The segments are the clusters; the target is the segment the detector's
    /// rule picks (eq. 14 on the centroids of its back-projected pixels, among segments of at
    /// least --min-target-px pixels; target.rule and the default threshold follow --preset /
    /// --config / --set); the plane is the label-1 pixels. An optional PRED_DIR/timing.csv
    /// (columns `frame`, `total_ms`) gives the times. Written by scripts/peers/lccp (PCL
    /// supervoxels + LCCP).
    #[arg(long = "predicted-labels", value_name = "PRED_DIR")]
    pub predicted_labels: Vec<PathBuf>,
}

/// `exograsp eval rsr`.
#[derive(clap::Args)]
pub struct RsrArgs {
    #[command(flatten)]
    pub common: Common,
    /// Frames between keyframes (paper: 20).
    #[arg(long, default_value_t = KEYFRAME_STEP, value_name = "FRAMES")]
    pub keyframe_step: usize,
    /// Keyframes come from the first this many frames (paper: 100).
    #[arg(long, default_value_t = KEYFRAME_SPAN, value_name = "FRAMES")]
    pub keyframe_span: usize,
    /// Only sequences approaching this object (repeatable).
    #[arg(long, value_name = "NAME")]
    pub object: Vec<String>,
    /// An approach set (`exograsp sim approach --out DIR`: one sub-directory per sequence) or
    /// one sequence directory.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// Runs the subcommand.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Accuracy(a) => accuracy(a),
        Command::Rsr(a) => rsr(a),
        Command::Grasp(a) => grasp(a),
    }
}

fn grasp(a: GraspArgs) -> anyhow::Result<ExitCode> {
    use exograsp_eval::grasp::{evaluate_grasp, sequence_dirs, GraspEvalConfig};
    check_out_target(&a.output)?;
    anyhow::ensure!(
        a.identity_gate_mm.is_finite() && a.identity_gate_mm > 0.0,
        "--identity-gate-mm: expected a distance > 0, got {}",
        a.identity_gate_mm
    );
    // The configuration `run` resolves from the same flags; unattended: armed as soon as the
    // system is healthy, released by the hold time or at the end of the sequence.
    let config = resolve_run(
        &a.detector,
        &a.controller,
        exograsp_control::ModeKind::Vision,
        true,
        "eval grasp",
    )?;
    let dirs = sequence_dirs(&a.sets)?;
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    anyhow::ensure!(threads >= 1, "--threads: expected at least 1");
    let cfg = GraspEvalConfig {
        run: exograsp_runtime::RunOptions::from_config(config),
        identity_gate_mm: a.identity_gate_mm,
    };
    let t0 = Instant::now();
    let report = evaluate_grasp(&dirs, &cfg, threads)?;
    let mut table = report.table();
    table.push_str(&format!(
        "
{} sequences in {:.1} s ({} threads)\n",
        dirs.len(),
        t0.elapsed().as_secs_f64(),
        threads
    ));
    // The report says what it scored: the configuration the runs were made with.
    let mut value = serde_json::to_value(&report)?;
    value["config"] = json!({"detect": cfg.run.detect, "controller": cfg.run.controller});
    emit_to(&a.output, &value, &table)?;
    Ok(ExitCode::SUCCESS)
}

/// One configuration of a sweep: its label and its `--set`-style overrides.
struct Setting {
    label: String,
    overrides: Vec<String>,
}

/// The configurations to run: the product of every `--sweep`, each after `--set`.
fn settings(c: &Common) -> anyhow::Result<Vec<Setting>> {
    let mut out = vec![Setting {
        label: if c.detector.set.is_empty() {
            "defaults".into()
        } else {
            c.detector.set.join(" ")
        },
        overrides: c.detector.set.clone(),
    }];
    let mut swept = false;
    for s in &c.sweep {
        let (key, values) = s
            .split_once('=')
            .with_context(|| format!("--sweep `{s}`: expected KEY=V1,V2,..."))?;
        let values: Vec<&str> = values.split(',').map(str::trim).collect();
        anyhow::ensure!(
            values.iter().all(|v| !v.is_empty()),
            "--sweep `{s}`: empty value"
        );
        let mut next = Vec::new();
        for base in &out {
            for v in &values {
                let assign = format!("{}={v}", key.trim());
                let mut overrides = base.overrides.clone();
                overrides.push(assign.clone());
                let label = if swept || !c.detector.set.is_empty() {
                    format!("{} {assign}", base.label)
                } else {
                    assign
                };
                next.push(Setting { label, overrides });
            }
        }
        out = next;
        swept = true;
    }
    Ok(out)
}

fn detector(c: &Common, overrides: &[String]) -> anyhow::Result<(DetectConfig, Detector)> {
    // A setting's overrides are the `--set` ones, then one per `--sweep`.
    let n_set = c.detector.set.len();
    let flag_of = move |i: usize| if i < n_set { "--set" } else { "--sweep" };
    let cfg = c
        .detector
        .sources_with(overrides)
        .resolve()
        .map_err(|e| word(e, &flag_of))?
        .config;
    let det = Detector::new(cfg.clone())?;
    Ok((cfg, det))
}

fn load_options(c: &Common) -> anyhow::Result<LoadOptions> {
    if let Some(u) = c.depth_unit {
        anyhow::ensure!(
            u.is_finite() && u > 0.0,
            "--depth-unit: expected metres per depth unit (> 0), got {u}"
        );
    }
    Ok(LoadOptions {
        labels: c.labels,
        intrinsics: match &c.intrinsics {
            Some(p) => Some(read_intrinsics(p)?),
            None => None,
        },
        depth_unit_m: c.depth_unit,
    })
}

fn score_config(c: &Common) -> anyhow::Result<ScoreConfig> {
    let s = ScoreConfig {
        iou_threshold: c.iou,
        coverage: c.coverage,
        min_object_px: c.min_object_px,
        min_target_px: c.min_target_px,
    };
    s.validate()
        .map_err(|e| anyhow::anyhow!("--iou/--coverage: {e}"))?;
    Ok(s)
}

/// Refuses an existing --out file before any work is done.
fn check_json_target(c: &Common) -> anyhow::Result<()> {
    check_out_target(&c.output)
}

/// Refuses an existing --out file (without --overwrite).
fn check_out_target(o: &OutputArgs) -> anyhow::Result<()> {
    if let Some(p) = o.out() {
        anyhow::ensure!(
            o.overwrite || !p.exists(),
            "--out {}: the file exists; pass --overwrite to replace it",
            p.display()
        );
    }
    Ok(())
}

fn emit(c: &Common, report: &Value, table: &str) -> anyhow::Result<()> {
    emit_to(&c.output, report, table)
}

fn emit_to(o: &OutputArgs, report: &Value, table: &str) -> anyhow::Result<()> {
    let overwrite = o.overwrite;
    if let Some(p) = o.out() {
        let mut bytes = serde_json::to_vec_pretty(report)?;
        bytes.push(b'\n');
        let mode = if overwrite {
            Overwrite::Allow
        } else {
            Overwrite::Refuse
        };
        write_atomic(p, &bytes, mode)?;
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if o.format == Format::Json {
        serde_json::to_writer_pretty(&mut out, report)?;
        out.write_all(b"\n")?;
    } else {
        out.write_all(table.as_bytes())?;
    }
    out.flush()?;
    Ok(())
}

fn accuracy(a: AccuracyArgs) -> anyhow::Result<ExitCode> {
    if !a.predicted_labels.is_empty() {
        return accuracy_predicted(a);
    }
    let c = &a.common;
    check_json_target(c)?;
    let settings = settings(c)?;
    // Validate every configuration before loading anything.
    for s in &settings {
        detector(c, &s.overrides).with_context(|| format!("settings `{}`", s.label))?;
    }
    let score = score_config(c)?;
    let opts = load_options(c)?;
    let mut sets: Vec<(PathBuf, &'static str, Vec<LabelledFrame>)> = Vec::new();
    for d in &a.dirs {
        let (conv, frames) = load_set(d, &opts)?;
        sets.push((d.clone(), conv.name(), frames));
    }
    let mut runs = Vec::new();
    let mut table = String::new();
    for s in &settings {
        let (cfg, mut det) = detector(c, &s.overrides)?;
        let mut clock = WallClock::start();
        let mut per_set = Vec::new();
        for (dir, conv, frames) in &sets {
            let r = evaluate_accuracy(frames, &mut det, &mut clock, &score)?;
            per_set.push((dir.clone(), *conv, r));
        }
        runs.push((s, cfg, per_set));
    }
    let single = runs.len() == 1;
    for (s, _, per_set) in &runs {
        for (dir, conv, r) in per_set {
            if single {
                table.push_str(&format!(
                    "== {} ({} frames, labels {conv}, {})\n",
                    dir.display(),
                    r.summary.frames,
                    s.label
                ));
                table.push_str(&accuracy_table(r, c.max_failures));
                table.push('\n');
            }
        }
    }
    if !single {
        for (i, (dir, _, _)) in sets.iter().enumerate() {
            table.push_str(&format!("== {} (sweep)\n", dir.display()));
            let rows: Vec<(String, &exograsp_eval::AccuracyReport)> = runs
                .iter()
                .map(|(s, _, per_set)| (s.label.clone(), &per_set[i].2))
                .collect();
            table.push_str(&sweep_table(&rows));
            table.push('\n');
        }
    }
    let report = exograsp_eval::report::accuracy_json(
        &score,
        &runs
            .iter()
            .map(|(s, cfg, per_set)| exograsp_eval::report::AccuracyRun {
                settings: &s.label,
                overrides: &s.overrides,
                config: cfg,
                sets: per_set
                    .iter()
                    .map(|(dir, conv, r)| (dir.display().to_string(), *conv, r))
                    .collect(),
            })
            .collect::<Vec<_>>(),
    );
    emit(c, &report, &table)?;
    Ok(ExitCode::SUCCESS)
}

/// `eval accuracy --predicted-labels`: another method's label folders scored like the detector.
fn accuracy_predicted(a: AccuracyArgs) -> anyhow::Result<ExitCode> {
    let c = &a.common;
    check_json_target(c)?;
    anyhow::ensure!(
        a.predicted_labels.len() == a.dirs.len(),
        "--predicted-labels: {} folder(s) for {} set(s); give one per DIR, in the same order",
        a.predicted_labels.len(),
        a.dirs.len()
    );
    anyhow::ensure!(
        c.sweep.is_empty(),
        "--sweep: not with --predicted-labels (the labels do not depend on detector parameters)"
    );
    // The detector configuration sets the target rule and the candidate threshold only.
    let (cfg, _) = detector(c, &c.detector.set)?;
    let score = score_config(c)?;
    let opts = load_options(c)?;
    let label = if c.detector.set.is_empty() {
        "defaults".to_string()
    } else {
        c.detector.set.join(" ")
    };
    let mut table = String::new();
    let mut reports = Vec::new();
    for (dir, pred) in a.dirs.iter().zip(&a.predicted_labels) {
        let (conv, frames) = load_set(dir, &opts)?;
        let predictions = exograsp_eval::loader::load_predictions(pred, &frames)?;
        let r = exograsp_eval::evaluate_predicted(&frames, &predictions, &cfg, &score)?;
        let timing = exograsp_eval::loader::PREDICTED_TIMING_FILE;
        table.push_str(&format!(
            "== {} ({} frames, labels {}, predicted labels {}; {})\n",
            dir.display(),
            r.summary.frames,
            conv.name(),
            pred.display(),
            if pred.join(timing).is_file() {
                format!("times from its {timing}")
            } else {
                format!("no {timing}: times not measured")
            }
        ));
        table.push_str(&accuracy_table(&r, c.max_failures));
        table.push('\n');
        reports.push((dir.display().to_string(), conv.name(), r));
    }
    let overrides = c.detector.set.clone();
    let mut report = exograsp_eval::report::accuracy_json(
        &score,
        &[exograsp_eval::report::AccuracyRun {
            settings: &label,
            overrides: &overrides,
            config: &cfg,
            sets: reports
                .iter()
                .map(|(dir, conv, r)| (dir.clone(), *conv, r))
                .collect(),
        }],
    );
    report["predicted_labels"] = json!(a
        .predicted_labels
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>());
    emit(c, &report, &table)?;
    Ok(ExitCode::SUCCESS)
}

fn rsr(a: RsrArgs) -> anyhow::Result<ExitCode> {
    let c = &a.common;
    check_json_target(c)?;
    let settings = settings(c)?;
    for s in &settings {
        detector(c, &s.overrides).with_context(|| format!("settings `{}`", s.label))?;
    }
    let score = score_config(c)?;
    let opts = load_options(c)?;
    let indices = keyframe_indices(a.keyframe_step, a.keyframe_span)?;
    let mut sequences: Vec<SequenceFrames> = Vec::new();
    for d in list_sequences(&a.dir)? {
        sequences.push(load_sequence(&d, &indices, &opts)?);
    }
    if !a.object.is_empty() {
        let mut known: Vec<&str> = sequences.iter().map(|s| s.object.as_str()).collect();
        known.sort_unstable();
        known.dedup();
        for o in &a.object {
            if !known.contains(&o.as_str()) {
                return Err(exograsp_eval::EvalError::UnknownObject {
                    name: o.clone(),
                    known: format!(
                        "no sequence of {} approaches it; the approached objects are {}",
                        a.dir.display(),
                        known.join(", ")
                    ),
                }
                .into());
            }
        }
        sequences.retain(|s| a.object.contains(&s.object));
    }
    let mut table = String::new();
    let mut runs = Vec::new();
    for s in &settings {
        let (cfg, mut det) = detector(c, &s.overrides)?;
        let mut clock = WallClock::start();
        let r = evaluate_rsr(&sequences, &indices, &mut det, &mut clock, &score)?;
        table.push_str(&format!(
            "== {} ({} sequence{}, {})\n",
            a.dir.display(),
            sequences.len(),
            if sequences.len() == 1 { "" } else { "s" },
            s.label
        ));
        table.push_str(&rsr_table(&r, c.max_failures));
        table.push('\n');
        runs.push(json!({
            "settings": s.label,
            "overrides": s.overrides,
            "config": cfg,
            "report": r,
        }));
    }
    let report = json!({
        "command": "rsr",
        "dir": a.dir.display().to_string(),
        "score": score,
        "runs": runs,
    });
    emit(c, &report, &table)?;
    Ok(ExitCode::SUCCESS)
}
