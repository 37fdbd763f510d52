//! `exograsp eval grasp` scores the configuration `exograsp run` runs: the same flags resolve to
//! the same detector and controller configuration (every flag the two commands share), and a
//! sequence scored by `eval grasp --set control.tau_mm=200` is what `run --set
//! control.tau_mm=200` does on it.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod cli;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use cli::{exograsp, ok, ok_json, sim};
use serde_json::Value;

/// The one sequence directory of a set written by `sim approach`.
fn only_sequence(set: &Path) -> PathBuf {
    let mut seqs: Vec<PathBuf> = std::fs::read_dir(set)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(seqs.len(), 1, "{seqs:?}");
    seqs.pop().unwrap()
}

/// `exograsp eval grasp SET ARGS --format json`.
fn eval_grasp(set: &Path, args: &[&str]) -> Value {
    let mut a = vec!["eval", "grasp", set.to_str().unwrap(), "--format", "json"];
    a.extend_from_slice(args);
    ok_json(&exograsp(&a))
}

/// `exograsp run` on a sequence as `eval grasp` plays it (its frame rate, simulated time, armed
/// from the start, no tail); the log's records. A latched safety fault (exit 3) is an outcome
/// of the run, which `eval grasp` scores too.
fn run_log(seq: &Path, log: &Path, args: &[&str]) -> Vec<Value> {
    let source = format!("dir:{}", seq.display());
    let mut a = vec![
        "run",
        "--source",
        &source,
        "--fps",
        "10",
        "--clock",
        "simulated",
        "--arm",
        "--tail-s",
        "0",
        "--quiet",
        "--overwrite",
        "--log",
        log.to_str().unwrap(),
    ];
    a.extend_from_slice(args);
    let o = exograsp(&a);
    if o.status.code() != Some(3) {
        ok(&o);
    }
    // Every line is a record of the current format.
    exograsp_runtime::record::read_log(log).unwrap();
    std::fs::read_to_string(log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The long flags of a subcommand's `--help`.
fn flags(args: &[&str]) -> BTreeSet<String> {
    let mut a = args.to_vec();
    a.push("--help");
    ok(&exograsp(&a))
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("--"))
        .map(|w| {
            w.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
                .next()
                .unwrap_or_default()
                .to_string()
        })
        .filter(|w| !w.is_empty())
        .collect()
}

#[test]
fn every_flag_shared_by_run_and_eval_grasp_resolves_alike() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("tiny");
    sim(
        &set,
        &[
            "approach",
            "--objects",
            "banana",
            "--frames",
            "4",
            "--width",
            "160",
            "--height",
            "120",
            "--seed",
            "3",
        ],
    );
    let seq = only_sequence(&set);
    let detector = dir.path().join("detector.toml");
    std::fs::write(
        &detector,
        "[cloud]\ndecimation = 4\n[control]\ntau_mm = 250.0\ngate = \"norm\"\n",
    )
    .unwrap();
    let controller = dir.path().join("controller.toml");
    std::fs::write(
        &controller,
        "[vision]\ndelay_s = 2.0\ntarget_rule = \"eq14\"\n[cycle]\nhold_time_s = 4.0\n",
    )
    .unwrap();
    let (d, c) = (detector.to_str().unwrap(), controller.to_str().unwrap());
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("preset", vec!["--preset", "paper"]),
        ("config", vec!["--config", d]),
        ("set", vec!["--set", "control.tau_mm=200"]),
        (
            "set",
            vec!["--set", "control.gate=norm", "--set", "cloud.decimation=5"],
        ),
        ("control", vec!["--control", c]),
        ("target-rule", vec!["--target-rule", "eq14"]),
        ("hold-s", vec!["--hold-s", "2"]),
    ];
    // Every configuration flag the two commands share is covered (output and help flags aside).
    let shared: BTreeSet<String> = flags(&["run"])
        .intersection(&flags(&["eval", "grasp"]))
        .filter(|f| !["help", "overwrite"].contains(&f.as_str()))
        .cloned()
        .collect();
    let covered: BTreeSet<String> = cases.iter().map(|(f, _)| f.to_string()).collect();
    assert_eq!(shared, covered, "shared flags without a case");
    let resolved = |args: &[&str]| {
        let report = eval_grasp(&set, args);
        let log = run_log(&seq, &dir.path().join("run.jsonl"), args);
        let start = log.iter().find(|r| r["type"] == "start").unwrap();
        // What eval grasp scored is what run did: its locks, closes and faults.
        let s = &report["sequences"][0];
        assert_eq!(
            s["locks"],
            transitions(&log, "armed").len(),
            "{args:?}: {s}"
        );
        assert_eq!(
            s["closes"],
            transitions(&log, "closing").len(),
            "{args:?}: {s}"
        );
        assert_eq!(
            s["faults"],
            serde_json::json!(faults(&log)),
            "{args:?}: {s}"
        );
        (
            report["config"].clone(),
            serde_json::json!({"detect": start["detect"], "controller": start["control"]}),
        )
    };
    let (eval_default, run_default) = resolved(&[]);
    assert_eq!(eval_default, run_default);
    for (flag, args) in &cases {
        let (e, r) = resolved(args);
        assert_eq!(e, r, "--{flag} {args:?}: eval grasp and run differ");
        assert_ne!(e, eval_default, "--{flag} {args:?} changed nothing");
    }
}

/// The camera–object distance of the ground truth of the last frame record at or before `t`.
fn true_distance_at(seq: &Path, records: &[Value], t: f64) -> f64 {
    let frame = records
        .iter()
        .rfind(|r| r["type"] == "frame" && r["time_s"].as_f64().unwrap() <= t + 1e-9)
        .unwrap()["frame"]
        .as_u64()
        .unwrap();
    let gt: Value = serde_json::from_str(
        &std::fs::read_to_string(seq.join(format!("frame_{frame:04}_gt.json"))).unwrap(),
    )
    .unwrap();
    gt["sequence"]["camera_to_object_mm"].as_f64().unwrap()
}

/// The faults the run's log records, in order.
fn faults(records: &[Value]) -> Vec<&Value> {
    records
        .iter()
        .filter(|r| r["type"] == "event" && r["event"]["event"] == "fault")
        .map(|r| &r["event"]["fault"])
        .collect()
}

/// The times of the mode transitions into `to`.
fn transitions(records: &[Value], to: &str) -> Vec<f64> {
    records
        .iter()
        .filter(|r| r["type"] == "event" && r["event"]["event"] == "mode" && r["event"]["to"] == to)
        .map(|r| r["time_s"].as_f64().unwrap())
        .collect()
}

/// `eval grasp SET ARGS` and `run` on its one sequence with the same ARGS: the scored outcome,
/// the run's log.
fn both(set: &Path, log: &Path, args: &[&str]) -> (Value, Vec<Value>) {
    let scored = eval_grasp(set, args);
    let tau = &scored["config"]["controller"]["vision"]["tau"];
    let records = run_log(&only_sequence(set), log, args);
    for r in records.iter().filter(|r| r["type"] == "frame") {
        assert_eq!(
            &serde_json::json!({"model": "fixed", "tau_mm": r["tau_mm"]}),
            tau,
            "{r}"
        );
    }
    let s = scored["sequences"][0].clone();
    assert_eq!(serde_json::json!(faults(&records)), s["faults"]);
    (s, records)
}

#[test]
fn eval_grasp_scores_the_tau_run_runs() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("one");
    sim(
        &set,
        &[
            "approach",
            "--protocol",
            "grasp",
            "--objects",
            "banana",
            "--width",
            "320",
            "--height",
            "240",
            "--seed",
            "7",
        ],
    );
    let seq = only_sequence(&set);
    let log = dir.path().join("run.jsonl");
    let default = eval_grasp(&set, &["--set", "cloud.decimation=3"])["sequences"][0].clone();
    assert_eq!(default["grasped"], true, "{default}");
    let lock_mm = |o: &Value| o["lock_distance_mm"].as_f64();
    // τ = 200 mm, the D415's minimum range: the target is never seen nearer than τ, so the
    // vision mode never locks — in `run`, and so in `eval grasp`.
    let tau = ["--set", "cloud.decimation=3", "--set", "control.tau_mm=200"];
    let (s, records) = both(&set, &log, &tau);
    assert_eq!(transitions(&records, "armed").len(), 0);
    assert_eq!(s["locks"], 0, "{s}");
    assert_eq!(s["closes"], 0, "{s}");
    assert_eq!(s["grasped"], false, "{s}");
    // τ = 300 mm locks later than the default hand-reach τ (≈ 400 mm), at the frame `run` locks.
    let tau = ["--set", "cloud.decimation=3", "--set", "control.tau_mm=300"];
    let (s, records) = both(&set, &log, &tau);
    let (locks, closes) = (
        transitions(&records, "armed"),
        transitions(&records, "closing"),
    );
    assert_eq!(s["locks"], locks.len(), "{s}");
    assert_eq!(s["closes"], closes.len(), "{s}");
    assert!(
        lock_mm(&s).unwrap() < lock_mm(&default).unwrap() - 50.0,
        "τ = 300 mm locked at {s}, the default at {default}"
    );
    assert_eq!(
        lock_mm(&s),
        Some(true_distance_at(&seq, &records, locks[0]))
    );
    assert_eq!(
        s["close_distance_mm"].as_f64(),
        Some(true_distance_at(&seq, &records, closes[0]))
    );
}
