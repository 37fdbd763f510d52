//! Readable tables of the reports (the JSON form is the reports' serde serialisation).

use std::fmt::Write;

use crate::aggregate::{AccuracyReport, Row};
use crate::rsr::{RsrReport, RsrRow};

fn f3(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.3}"))
}

fn f1(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.1}"))
}

fn outcome_list(outcomes: &std::collections::BTreeMap<String, usize>) -> String {
    outcomes
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn rows_table(out: &mut String, title: &str, rows: &[Row]) {
    if rows.is_empty() {
        return;
    }
    let w = rows
        .iter()
        .map(|r| r.name.len())
        .max()
        .unwrap_or(0)
        .max(title.len());
    // The group table's rows are the groups: no group column.
    let group_col = |g: &str| {
        if title == "group" {
            String::new()
        } else {
            format!("  {g:>6}")
        }
    };
    let _ = writeln!(
        out,
        "{title:<w$}{}  {:>6}  {:>6}  {:>7}  {:>8}  {:>6}  {:>7}  {:>4}",
        group_col("group"),
        "appear",
        "recall",
        "mean IoU",
        "target",
        "tgt acc",
        "over",
        "merged"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:<w$}{}  {:>6}  {:>6}  {:>7}  {:>8}  {:>6}  {:>7}  {:>4}",
            r.name,
            group_col(r.group.map_or("-", |g| g.name())),
            r.appearances,
            f3(r.recall),
            f3(r.mean_best_iou),
            r.as_target,
            f3(r.target_accuracy),
            r.over_segmented,
            r.merged
        );
    }
}

/// The accuracy report as text: summary, per group, per object, and the frames whose target is
/// wrong (at most `max_failures`).
pub fn accuracy_table(r: &AccuracyReport, max_failures: usize) -> String {
    let s = &r.summary;
    let mut out = String::new();
    let _ = writeln!(out, "frames                      {}", s.frames);
    let _ = writeln!(
        out,
        "target accuracy             {} ({}/{} frames with a true target)",
        f3(s.target_accuracy),
        s.target_correct,
        s.frames_with_true_target
    );
    if s.spurious_targets > 0 {
        let _ = writeln!(out, "spurious targets            {}", s.spurious_targets);
    }
    let _ = writeln!(
        out,
        "plane IoU                   mean {}, min {}",
        f3(s.plane_iou_mean),
        f3(s.plane_iou_min)
    );
    let _ = writeln!(
        out,
        "instance recall             {} ({}/{} objects)",
        f3(s.instance_recall),
        s.objects_recalled,
        s.objects_evaluated
    );
    let _ = writeln!(out, "over-segmented objects      {}", s.over_segmented);
    let _ = writeln!(
        out,
        "under-segmenting clusters   {} ({} objects merged)",
        s.under_segmenting_clusters, s.merged
    );
    let _ = writeln!(
        out,
        "background clusters         {} (mean clusters per frame {})",
        s.background_clusters,
        f1(s.mean_clusters)
    );
    let t = &r.timing;
    let _ = writeln!(
        out,
        "detector time (ms)          mean {}, median {}, p95 {}, max {}",
        f1(t.mean_ms),
        f1(t.median_ms),
        f1(t.p95_ms),
        f1(t.max_ms)
    );
    let _ = writeln!(
        out,
        "target outcomes             {}",
        outcome_list(&r.outcomes)
    );
    if let Some(t) = &r.touching {
        touching_table(&mut out, t);
    }
    if !r.groups.is_empty() {
        out.push('\n');
        rows_table(&mut out, "group", &r.groups);
    }
    if !r.objects.is_empty() {
        out.push('\n');
        rows_table(&mut out, "object", &r.objects);
    }
    let failures: Vec<_> = r
        .frames
        .iter()
        .filter(|f| !f.outcome.is_correct())
        .collect();
    if !failures.is_empty() {
        let _ = writeln!(
            out,
            "\nwrong targets ({}{}):",
            failures.len(),
            if failures.len() > max_failures {
                format!(", first {max_failures}")
            } else {
                String::new()
            }
        );
        for f in failures.iter().take(max_failures) {
            let _ = writeln!(
                out,
                "  {:<24} true {:<16} {:<15} on {:<16} IoU {}  margin {}  status {}",
                f.frame,
                f.true_target.as_deref().unwrap_or("-"),
                f.outcome.name(),
                f.target_on.as_deref().unwrap_or("-"),
                f3(f.target_iou),
                f.margin_mm.map_or_else(
                    || "-".to_string(),
                    // Nearer than the true target: an object the truth leaves out as too small.
                    |m| if m < 0.0 {
                        format!("{m:.1} mm (nearer, below the truth's size limit)")
                    } else {
                        format!("{m:.1} mm")
                    }
                ),
                status_name(f.status)
            );
            if let (Some(false), Some(n)) = (f.true_target_pickable, f.true_target_cloud_points) {
                let _ = writeln!(
                    out,
                    "  {:<24} (the true target has {n} points in the decimated cloud, fewer than \
                     target.min_cluster_points at this frame's decimation: the detector cannot \
                     pick it)",
                    ""
                );
            }
        }
    }
    out
}

/// The touching-objects counts ([`crate::touching`]).
fn touching_table(out: &mut String, t: &crate::touching::TouchingReport) {
    if !t.pairs.is_empty() {
        let _ = writeln!(
            out,
            "touching pairs              {:<8} {:>6} {:>7} {:>6} {:>7} {:>10} {:>11} {:>15}",
            "kind",
            "pairs",
            "scored",
            "split",
            "merged",
            "unmatched",
            "separation",
            "split+recalled"
        );
        for p in &t.pairs {
            let _ = writeln!(
                out,
                "                            {:<8} {:>6} {:>7} {:>6} {:>7} {:>10} {:>11} {:>15}",
                p.kind,
                p.pairs,
                p.scored,
                p.split,
                p.merged,
                p.unmatched,
                f3(p.separation_rate),
                p.split_recalled
            );
        }
    }
    if let Some(w) = &t.wall {
        let _ = writeln!(
            out,
            "objects against the wall    recall {} ({}/{} evaluated, {} in the ground truth)",
            f3(w.recall),
            w.recalled,
            w.evaluated,
            w.objects
        );
    }
}

/// The pair separation rate of a touching report: its `all` row, else its one kind's.
fn separation_rate(t: &crate::touching::TouchingReport) -> Option<f64> {
    t.pairs
        .iter()
        .find(|p| p.kind == "all")
        .or(t.pairs.first())
        .and_then(|p| p.separation_rate)
}

/// One line per configuration of a sweep: `(label, report)`. When the sets have touching or
/// stacked pairs (`sim scenes --layout …`) the lines add the pair separation rate (`pairs
/// split`) and, with objects against a wall, their recall (`wall rec`).
pub fn sweep_table(runs: &[(String, &AccuracyReport)]) -> String {
    let w = runs.iter().map(|r| r.0.len()).max().unwrap_or(0).max(8);
    let pairs = runs
        .iter()
        .any(|r| r.1.touching.as_ref().is_some_and(|t| !t.pairs.is_empty()));
    let wall = runs
        .iter()
        .any(|r| r.1.touching.as_ref().is_some_and(|t| t.wall.is_some()));
    let mut out = String::new();
    let _ = write!(
        out,
        "{:<w$}  {:>7}  {:>8}  {:>8}  {:>6}  {:>4}  {:>5}  {:>8}",
        "settings", "frames", "tgt acc", "plane", "recall", "over", "under", "mean ms"
    );
    if pairs {
        let _ = write!(out, "  {:>11}", "pairs split");
    }
    if wall {
        let _ = write!(out, "  {:>8}", "wall rec");
    }
    out.push('\n');
    for (label, r) in runs {
        let s = &r.summary;
        let _ = write!(
            out,
            "{:<w$}  {:>7}  {:>8}  {:>8}  {:>6}  {:>4}  {:>5}  {:>8}",
            label,
            s.frames,
            f3(s.target_accuracy),
            f3(s.plane_iou_mean),
            f3(s.instance_recall),
            s.over_segmented,
            s.under_segmenting_clusters,
            f1(r.timing.mean_ms)
        );
        if pairs {
            let rate = r.touching.as_ref().and_then(separation_rate);
            let _ = write!(out, "  {:>11}", f3(rate));
        }
        if wall {
            let rec = r
                .touching
                .as_ref()
                .and_then(|t| t.wall.as_ref())
                .and_then(|w| w.recall);
            let _ = write!(out, "  {:>8}", f3(rec));
        }
        out.push('\n');
    }
    out
}

/// A detector status as the JSON writes it (`ok`, `no_plane`, …).
fn status_name(s: exograsp_core::Status) -> String {
    serde_json::to_value(s)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_else(|| format!("{s:?}"))
}

fn rsr_line(out: &mut String, w: usize, r: &RsrRow, group_col: bool) {
    let group = if group_col {
        format!("  {:>6}", r.group.map_or("-", |g| g.name()))
    } else {
        String::new()
    };
    let _ = writeln!(
        out,
        "{:<w$}{group}  {:>9}  {:>9}  {:>17}  {:>11}  {:>9}",
        r.name,
        r.sequences,
        format!("{}/{}", r.successes, r.keyframes),
        match (r.rsr_mean_pct, r.rsr_sd_pct) {
            (Some(m), Some(s)) => format!("{m:.2} ± {s:.2}"),
            _ => "-".into(),
        },
        r.approached_not_nearest,
        r.approached_recalled
    );
}

/// The RSR report as text, in the form of the paper's Table II, then per object, then the failed
/// keyframes (at most `max_failures`).
pub fn rsr_table(r: &RsrReport, max_failures: usize) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "RSR (eq. 16), keyframes {:?}; success = target cluster IoU >= threshold with the approached object\n\
         (not target: keyframes where the approached object is not the true target by the detector's rule;\n\
         segmented: keyframes where some cluster matches the approached object)",
        r.keyframe_indices
    );
    let w = r
        .objects
        .iter()
        .map(|o| o.name.len())
        .max()
        .unwrap_or(0)
        .max(7);
    let header = |out: &mut String, first: &str, group_col: bool| {
        let group = if group_col {
            format!("  {:>6}", "group")
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "{first:<w$}{group}  {:>9}  {:>9}  {:>17}  {:>11}  {:>9}",
            "sequences", "successes", "RSR mean ± sd (%)", "not target", "segmented"
        );
    };
    out.push('\n');
    header(&mut out, "group", false);
    for g in &r.groups {
        rsr_line(&mut out, w, g, false);
    }
    rsr_line(&mut out, w, &r.all, false);
    out.push('\n');
    header(&mut out, "object", true);
    for o in &r.objects {
        rsr_line(&mut out, w, o, true);
    }
    let failures: Vec<_> = r
        .sequences
        .iter()
        .flat_map(|s| s.keyframes.iter().map(move |k| (s, k)))
        .filter(|(_, k)| !k.success)
        .collect();
    let _ = writeln!(out, "\nkeyframe outcomes: {}", outcome_list(&r.outcomes));
    if !failures.is_empty() {
        let _ = writeln!(out, "failed keyframes ({}):", failures.len());
        for (s, k) in failures.iter().take(max_failures) {
            let _ = writeln!(
                out,
                "  {:<28} frame {:>4}  {:<13} IoU {}  approached is the true target: {}  distance {} mm",
                s.name,
                k.frame_index,
                k.target.outcome.name(),
                f3(k.target.iou),
                k.approached_is_true_target
                    .map_or("?", |b| if b { "yes" } else { "no" }),
                f1(k.camera_to_object_mm)
            );
        }
    }
    out
}

/// One configuration's accuracy over several sets, for [`accuracy_json`].
pub struct AccuracyRun<'a> {
    /// The setting's label (`defaults`, or its overrides).
    pub settings: &'a str,
    /// Its `--set` / `--sweep` overrides, in order.
    pub overrides: &'a [String],
    /// The detector configuration they gave.
    pub config: &'a exograsp_core::DetectConfig,
    /// Per set: its directory, label convention and report.
    pub sets: Vec<(String, &'a str, &'a AccuracyReport)>,
}

/// The JSON report of `exograsp eval accuracy` (`--out FILE` / `--format json`): the scorer's
/// thresholds and, per configuration run, every set's report.
pub fn accuracy_json(score: &crate::ScoreConfig, runs: &[AccuracyRun<'_>]) -> serde_json::Value {
    serde_json::json!({
        "command": "accuracy",
        "score": score,
        "runs": runs.iter().map(|r| serde_json::json!({
            "settings": r.settings,
            "overrides": r.overrides,
            "config": r.config,
            "sets": r.sets.iter().map(|(dir, conv, report)| serde_json::json!({
                "dir": dir,
                "labels": conv,
                "report": report,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}
