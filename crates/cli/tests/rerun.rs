//! End-to-end runs of `--rerun-save` (binaries built with `--features rerun`; CI does not build
//! the feature: run with `cargo test --release -p exograsp --features rerun --test rerun`).
//! The `.rrd` files are read back with Rerun's own decoder
//! (`exograsp_viz::rerun_log::recorded_entities`).
#![cfg(feature = "rerun")]
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use exograsp_viz::rerun_log::recorded_entities;
use serde_json::Value;

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_exograsp"))
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn detect_lines(o: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect()
}

fn read_log(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .expect("log")
        .lines()
        .map(|l| serde_json::from_str(l).expect("log line"))
        .collect()
}

fn rows(e: &BTreeMap<String, u64>, path: &str) -> u64 {
    e.get(path).copied().unwrap_or(0)
}

#[test]
fn detect_saves_every_stage_of_every_real_frame() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("uois.rrd");
    let frames = fixtures().join("uois_lab_tabletop");
    let out = exe()
        .arg("detect")
        .arg("--rerun-save")
        .arg(&rrd)
        .arg(&frames)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let lines = detect_lines(&out);
    assert_eq!(lines.len(), 9, "the fixture has 9 frames");
    let size = std::fs::metadata(&rrd).unwrap().len();
    assert!(size > 10_000, "{size} bytes");

    let e = recorded_entities(&rrd).unwrap();
    // One row per frame on every per-frame entity.
    for p in [
        "world/camera",
        "world/camera/depth",
        "world/points",
        "world/plane",
        "world/noise",
        "world/graph",
        "world/target",
        "plots/tau_mm",
        "plots/control_state",
        "plots/timing_ms/total",
        "log/detect",
    ] {
        assert_eq!(rows(&e, p), 9, "{p}: {e:?}");
    }
    // The segmentation images plus the static annotation context.
    assert_eq!(rows(&e, "world/camera/labels"), 10);
    assert_eq!(rows(&e, "world"), 1, "static view coordinates");
    // Every cluster of every frame, with its centroid and axes; targets as in the JSON.
    let mut cluster_rows: BTreeMap<String, u64> = BTreeMap::new();
    let mut targets = 0;
    for l in &lines {
        for c in l["clusters"].as_array().unwrap() {
            let id = c["id"].as_u64().unwrap();
            for suffix in ["", "/centroid", "/axes"] {
                *cluster_rows
                    .entry(format!("world/clusters/{id}{suffix}"))
                    .or_default() += 1;
            }
        }
        targets += u64::from(!l["target"].is_null());
    }
    assert!(!cluster_rows.is_empty());
    for (p, n) in &cluster_rows {
        assert_eq!(rows(&e, p), *n, "{p}");
    }
    assert!(targets > 0);
    assert_eq!(rows(&e, "plots/target_distance_mm"), targets);
}

#[test]
fn an_existing_rrd_is_refused_unless_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("keep.rrd");
    std::fs::write(&rrd, b"precious").unwrap();
    let frame = fixtures().join("uois_lab_tabletop/image_0000_depth.png");
    let out = exe()
        .arg("detect")
        .arg("--rerun-save")
        .arg(&rrd)
        .arg(&frame)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--overwrite"), "{}", stderr(&out));
    assert_eq!(std::fs::read(&rrd).unwrap(), b"precious");

    let out = exe()
        .arg("detect")
        .arg("--overwrite")
        .arg("--rerun-save")
        .arg(&rrd)
        .arg(&frame)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(rows(&recorded_entities(&rrd).unwrap(), "world/points"), 1);

    // run: refused before the loop starts, and the log is not created either.
    let log = dir.path().join("run.jsonl");
    let out = exe()
        .args([
            "run",
            "--source",
            "sim:approach",
            "--sim-size",
            "160x120",
            "--clock",
            "simulated",
        ])
        .arg("--log")
        .arg(&log)
        .arg("--rerun-save")
        .arg(&rrd)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--overwrite"), "{}", stderr(&out));
    assert!(!log.exists());
}

#[test]
fn run_in_simulated_time_logs_every_frame_and_tick() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("run.rrd");
    let log = dir.path().join("run.jsonl");
    let out = exe()
        .args([
            "run",
            "--source",
            "sim:approach:banana",
            "--seed",
            "6",
            "--sim-size",
            "160x120",
            "--set",
            "cloud.decimation=2",
            "--sim-frames",
            "30",
            "--clock",
            "simulated",
            "--quiet",
        ])
        .arg("--log")
        .arg(&log)
        .arg("--rerun-save")
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let log = read_log(&log);
    let frames = log.iter().filter(|v| v["type"] == "frame").count() as u64;
    assert_eq!(frames, 30);
    let e = recorded_entities(&rrd).unwrap();
    assert_eq!(rows(&e, "world/points"), frames, "{e:?}");
    assert_eq!(rows(&e, "plots/tau_mm"), frames);
    // One controller sample per tick (100 Hz over the run), logged on change in words.
    let end_s = log
        .iter()
        .find(|v| v["type"] == "shutdown")
        .and_then(|v| v["time_s"].as_f64())
        .unwrap();
    let ticks = rows(&e, "plots/servo_command");
    assert!(
        (ticks as f64 - end_s * 100.0).abs() <= 2.0,
        "{ticks} ticks over {end_s} s"
    );
    assert_eq!(rows(&e, "plots/phase"), ticks);
    assert!(rows(&e, "log/controller") >= 1);
    let err = stderr(&out);
    assert!(
        err.contains(&format!("{frames} frames logged, 0 skipped")),
        "{err}"
    );
}

#[test]
fn run_in_real_time_on_the_recording_saves_a_readable_rrd() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("bag.rrd");
    let log = dir.path().join("bag.jsonl");
    let bag = fixtures().join("recordings/uois_lab_tabletop_9frames.bag");
    let out = exe()
        .args(["run", "--fps", "10", "--quiet", "--source"])
        .arg(format!("bag:{}", bag.display()))
        .arg("--log")
        .arg(&log)
        .arg("--rerun-save")
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let log = read_log(&log);
    let frames = log.iter().filter(|v| v["type"] == "frame").count() as u64;
    assert!(frames >= 1);
    let e = recorded_entities(&rrd).unwrap();
    // Real time: frames arriving while the logger is busy are skipped, never waited for.
    let logged = rows(&e, "world/points");
    assert!(logged >= 1 && logged <= frames, "{logged} of {frames}");
    assert!(rows(&e, "plots/servo_command") > 0);
    let end = log.iter().find(|v| v["type"] == "end").unwrap();
    assert!(
        end["summary"]["viz_handoff_p50_ms"].as_f64().is_some(),
        "{end}"
    );
    assert!(stderr(&out).contains("frames logged"), "{}", stderr(&out));
}
