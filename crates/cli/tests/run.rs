//! End-to-end runs of `exograsp run` and `exograsp demo`: the vision mode on a simulated
//! approach with the simulated glove (closes once, after the delay, within τ by the ground
//! truth, released at the end), a frame stall (stale-depth fault → released), the button and
//! force modes from scripts, the serial actuator against `exograsp virtual-mcu`, a stop request,
//! bad arguments, and the log's no-overwrite rule.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use serde_json::Value;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_exograsp")
}

fn run(args: &[&str]) -> Output {
    Command::new(exe())
        .args(args)
        .output()
        .expect("run exograsp")
}

fn read_log(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .expect("log")
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad log line {l}: {e}")))
        .collect()
}

fn of_type<'a>(log: &'a [Value], t: &str) -> Vec<&'a Value> {
    log.iter().filter(|v| v["type"] == t).collect()
}

/// Mode transitions `(time_s, to, reason code)`.
fn mode_events(log: &[Value]) -> Vec<(f64, String, String)> {
    log.iter()
        .filter(|v| v["type"] == "event" && v["event"]["event"] == "mode")
        .map(|v| {
            (
                v["time_s"].as_f64().unwrap(),
                v["event"]["to"].as_str().unwrap().to_string(),
                // The intent rule's reasons carry their own code in `why`.
                match v["event"]["reason"]["code"].as_str().unwrap() {
                    "intent" => v["event"]["reason"]["why"].as_str().unwrap().to_string(),
                    code => code.to_string(),
                },
            )
        })
        .collect()
}

fn faults(log: &[Value]) -> Vec<(f64, String)> {
    log.iter()
        .filter(|v| v["type"] == "event" && v["event"]["event"] == "fault")
        .map(|v| {
            (
                v["time_s"].as_f64().unwrap(),
                v["event"]["fault"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The simulated approach used by the vision tests (small frames keep the test fast).
const SIM: &[&str] = &[
    "run",
    "--source",
    "sim:approach:banana?protocol=grasp",
    "--seed",
    "6",
    "--sim-size",
    "160x120",
    "--set",
    "cloud.decimation=2",
    "--arm",
    "--clock",
    "simulated",
];

/// The paper's approach protocol (the RSR approach, stopping 25–35 cm from the banana, then a
/// 3 s dwell) with the paper's target rule, eq. 14.
const SIM_EQ14_APPROACH: &[&str] = &[
    "run",
    "--source",
    "sim:approach:banana",
    "--seed",
    "6",
    "--sim-size",
    "160x120",
    "--set",
    "cloud.decimation=2",
    "--sim-dwell-s",
    "3",
    "--target-rule",
    "eq14",
    "--arm",
    "--clock",
    "simulated",
];

fn sim_run(dir: &Path, name: &str, extra: &[&str]) -> (Output, Vec<Value>) {
    sim_run_with(SIM, dir, name, extra)
}

fn sim_run_with(sim: &[&str], dir: &Path, name: &str, extra: &[&str]) -> (Output, Vec<Value>) {
    let log = dir.join(name);
    let mut args: Vec<&str> = sim.to_vec();
    let log_s = log.to_str().unwrap().to_string();
    args.extend_from_slice(&["--log", &log_s]);
    args.extend_from_slice(extra);
    let out = run(&args);
    assert!(log.exists(), "no log; stderr: {}", stderr(&out));
    let v = read_log(&log);
    (out, v)
}

fn assert_released(log: &[Value]) {
    let rel = of_type(log, "released");
    assert_eq!(rel.len(), 1, "one released line");
    assert_eq!(rel[0]["open"], true, "{}", rel[0]);
    assert!(rel[0]["closure"].as_f64().unwrap() <= 0.01, "{}", rel[0]);
    assert_eq!(
        log.last().unwrap()["type"],
        "end",
        "the log ends with the summary"
    );
}

#[test]
fn vision_closes_once_after_the_delay_within_tau_and_releases_at_the_end() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = sim_run_with(SIM_EQ14_APPROACH, dir.path(), "vision.jsonl", &[]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let modes = mode_events(&log);
    let closing: Vec<_> = modes.iter().filter(|m| m.1 == "closing").collect();
    assert_eq!(closing.len(), 1, "exactly one close: {modes:?}");
    let (t_close, _, why) = closing[0];
    assert_eq!(why, "delay_elapsed");
    // The arming that led to it, and the paper's 3 s delay (ticks are 10 ms).
    let t_arm = modes
        .iter()
        .filter(|m| m.1 == "armed" && m.0 < *t_close)
        .map(|m| m.0)
        .next_back()
        .expect("armed before closing");
    let delay = t_close - t_arm;
    assert!(
        (3.0 - 1e-9..3.0 + 0.011).contains(&delay),
        "delay {delay} s"
    );
    // At the arming frame and at the closing step, the true target (the simulator's eq. 14
    // target, here the approached banana) is within τ.
    let frames = of_type(&log, "frame");
    let at = |t: f64| {
        frames
            .iter()
            .rfind(|f| f["time_s"].as_f64().unwrap() <= t + 1e-9)
            .copied()
            .expect("a frame before t")
    };
    for t in [t_arm, *t_close] {
        let f = at(t);
        let z = f["truth"]["target_z_mm"].as_f64().expect("truth z");
        let tau = f["tau_mm"].as_f64().expect("tau");
        assert!(
            z < tau,
            "true target z {z} mm not within τ {tau} mm at {t} s: {f}"
        );
        assert_eq!(f["truth"]["target_name"], "banana", "{f}");
    }
    // Never a closing command before the close.
    for f in &frames {
        if f["time_s"].as_f64().unwrap() < *t_close {
            assert!(f["command"].as_u64().unwrap() <= 90, "{f}");
        }
    }
    // The glove actually closed on the object, and is open at the end.
    let max_closure = frames
        .iter()
        .filter_map(|f| f["closure"].as_f64())
        .fold(0.0, f64::max);
    assert!(max_closure > 0.5, "closure reached {max_closure}");
    assert!(faults(&log).is_empty(), "no faults: {:?}", faults(&log));
    assert_eq!(of_type(&log, "shutdown")[0]["reason"], "end_of_stream");
    assert_released(&log);
    let end = &log.last().unwrap()["summary"];
    assert_eq!(end["delivery"]["dropped"], 0);
    assert_eq!(end["frames_processed"], 130);
    // The report.
    let err = stderr(&out);
    assert!(err.contains("latency frame -> servo command: p50"), "{err}");
    assert!(err.contains("130 processed, 0 dropped"), "{err}");
}

/// The default target rule (intent) on the paper's whole protocol: one lock on the approached
/// banana's track, one close after the delay at the object, the hold kept while the camera is
/// blind through the lift and palm-down, no re-lock, released at the end; every frame record
/// names the target's track and centroid.
#[test]
fn the_whole_protocol_is_grasped_once_and_held_blind() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = sim_run(dir.path(), "grasp.jsonl", &[]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let modes = mode_events(&log);
    let count = |to: &str| modes.iter().filter(|m| m.1 == to).count();
    assert_eq!((count("armed"), count("closing")), (1, 1), "{modes:?}");
    assert_eq!(
        count("releasing"),
        0,
        "released by the hand's own end only: {modes:?}"
    );
    let frames = of_type(&log, "frame");
    let locked: Vec<_> = frames
        .iter()
        .filter(|f| f["target_locked"] == true)
        .map(|f| f["target_track_id"].as_u64().expect("a track id"))
        .collect();
    assert!(
        !locked.is_empty() && locked.iter().all(|&t| t == locked[0]),
        "{locked:?}"
    );
    let armed_frame = frames.iter().find(|f| f["phase"] == "armed").unwrap();
    assert_eq!(armed_frame["truth"]["approached_name"], "banana");
    assert!(armed_frame["target_centroid_mm"]
        .as_array()
        .is_some_and(|c| c.len() == 3));
    // Holding from the close to the end of the sequence, through the blind palm-down frames.
    let palm_down: Vec<_> = frames
        .iter()
        .filter(|f| f["truth"]["phase"] == "palm_down")
        .collect();
    assert!(!palm_down.is_empty());
    assert!(
        palm_down.iter().all(|f| f["phase"] == "holding"),
        "{palm_down:?}"
    );
    assert_eq!(of_type(&log, "shutdown")[0]["reason"], "end_of_stream");
    assert_released(&log);
}

#[test]
fn the_detectors_control_tau_fixes_the_loops_tau() {
    let dir = tempfile::tempdir().unwrap();
    // Default: the adaptive τ (hand reach + half the target's extent) varies from frame to frame.
    let (out, log) = sim_run(dir.path(), "adaptive.jsonl", &[]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let taus = |log: &[Value]| -> Vec<f64> {
        of_type(log, "frame")
            .iter()
            .filter_map(|f| f["tau_mm"].as_f64())
            .collect()
    };
    let adaptive = taus(&log);
    assert!(adaptive.iter().any(|&t| t != adaptive[0]), "{adaptive:?}");
    // `--set control.tau_mm` (eq. 15's τ in the detector configuration) fixes it for the loop.
    let (out, log) = sim_run(dir.path(), "fixed.jsonl", &["--set", "control.tau_mm=330"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let fixed = taus(&log);
    assert!(
        !fixed.is_empty() && fixed.iter().all(|&t| t == 330.0),
        "{fixed:?}"
    );
    // The same in TOML's inline-table form.
    let (out, log) = sim_run(
        dir.path(),
        "inline.jsonl",
        &["--set", "control={tau_mm=320}"],
    );
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    assert!(taus(&log).iter().all(|&t| t == 320.0));
    // Given twice is an error naming both places.
    let ctl = dir.path().join("ctl.toml");
    std::fs::write(&ctl, "[vision.tau]\nmodel = \"fixed\"\ntau_mm = 300\n").unwrap();
    let mut args = SIM.to_vec();
    args.extend_from_slice(&[
        "--set",
        "control.tau_mm=330",
        "--control",
        ctl.to_str().unwrap(),
    ]);
    let out = run(&args);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = stderr(&out);
    assert!(
        err.contains("control.tau_mm") && err.contains("vision.tau"),
        "{err}"
    );
    // `control.v` (detect's servo command) has no effect on the loop, and a note says so.
    let (out, _) = sim_run(dir.path(), "v.jsonl", &["--set", "control.v=120"]);
    assert_eq!(out.status.code(), Some(0), "stderr: {}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("note: control.v") && err.contains("cycle.close_velocity_per_s"),
        "{err}"
    );
}

#[test]
fn frame_stall_faults_stale_depth_and_releases() {
    let dir = tempfile::tempdir().unwrap();
    // First the healthy run, to stall a few frames after its close.
    let (_, healthy) = sim_run(dir.path(), "healthy.jsonl", &[]);
    let close_frame = healthy
        .iter()
        .find(|v| v["type"] == "event" && v["event"]["to"] == "closing")
        .and_then(|v| {
            let t = v["time_s"].as_f64().unwrap();
            of_type(&healthy, "frame")
                .into_iter()
                .rfind(|f| f["time_s"].as_f64().unwrap() <= t + 1e-9)
                .and_then(|f| f["frame"].as_u64())
        })
        .expect("healthy run closes");
    let stall_after = (close_frame + 3).to_string();
    let (out, log) = sim_run(
        dir.path(),
        "stall.jsonl",
        &["--stall-after-frames", &stall_after],
    );
    assert_eq!(out.status.code(), Some(3), "faulted run: {}", stderr(&out));
    // Blind frames at contact are expected (an alert only); the stall is the stale camera.
    let f: Vec<_> = faults(&log)
        .into_iter()
        .filter(|f| f.1 != "invalid_frame")
        .collect();
    assert!(!f.is_empty() && f[0].1 == "stale_depth", "{f:?}");
    let last_frame_t = of_type(&log, "frame").last().unwrap()["time_s"]
        .as_f64()
        .unwrap();
    let fault_t = f[0].0;
    assert!(
        fault_t > last_frame_t + 0.5 - 1e-9 && fault_t <= last_frame_t + 0.52,
        "fault at {fault_t} s, last frame at {last_frame_t} s"
    );
    // A stale camera while closing stops the close where it is and keeps the hold (servo 90):
    // a blind camera never drops the object (docs/safety.md); no closing command after the
    // fault; the end of the run releases.
    let modes = mode_events(&log);
    assert!(
        modes
            .iter()
            .any(|m| m.0 >= fault_t && m.0 <= fault_t + 0.1 && m.1 == "holding" && m.2 == "fault"),
        "{modes:?}"
    );
    for e in of_type(&log, "event") {
        if e["time_s"].as_f64().unwrap() >= fault_t {
            assert!(e["command"].as_u64().unwrap() <= 90, "{e}");
        }
    }
    assert_eq!(modes.iter().filter(|m| m.1 == "closing").count(), 1);
    let end = &log.last().unwrap()["summary"];
    assert!(end["delivery"]["stalled"].as_u64().unwrap() > 0, "{end}");
    assert_released(&log);
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn button_mode_from_a_script() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(
        dir.path(),
        "buttons.csv",
        "time_s,event,value\n0.50,grasp_button,1\n0.52,grasp_button,0\n\
         1.00,grasp_button,1\n1.20,grasp_button,0\n4.00,release_button,1\n4.20,release_button,0\n",
    );
    let log = dir.path().join("b.jsonl");
    let out = run(&[
        "run",
        "--arm",
        "--mode",
        "button",
        "--script",
        script.to_str().unwrap(),
        "--clock",
        "simulated",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let log = read_log(&log);
    let modes = mode_events(&log);
    let closing: Vec<_> = modes.iter().filter(|m| m.1 == "closing").collect();
    // The 20 ms press at 0.5 s is a bounce (debounce 30 ms); the press at 1.0 s counts.
    assert_eq!(closing.len(), 1, "{modes:?}");
    assert_eq!(closing[0].2, "grasp_button");
    assert!((1.03..1.05).contains(&closing[0].0), "{modes:?}");
    let rel = modes.iter().find(|m| m.1 == "releasing").expect("released");
    assert_eq!(rel.2, "release_button");
    assert!(rel.0 > 4.0, "{modes:?}");
    assert!(
        modes.iter().any(|m| m.1 == "idle" && m.0 > rel.0),
        "opened: {modes:?}"
    );
    assert_eq!(of_type(&log, "shutdown")[0]["reason"], "script_end");
    assert_released(&log);
}

#[test]
fn force_mode_from_a_script() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(
        dir.path(),
        "force.csv",
        // The fingertip presses harder as the glove closes: a reading that stays constant while
        // the glove closes is a stuck FSR (a fault, docs/safety.md).
        "0.0,force_n,0.0\n0.5,force_n,0.5\n1.0,force_n,2.5\n1.1,force_n,2.6\n1.2,force_n,2.7\n1.3,force_n,2.8\n1.4,force_n,2.9\n1.5,force_n,3.0\n1.6,force_n,3.1\n1.7,force_n,3.2\n1.8,force_n,3.3\n1.9,force_n,3.4\n2.0,force_n,3.5\n2.1,force_n,3.6\n2.2,force_n,3.7\n2.3,force_n,3.8\n2.4,force_n,3.9\n2.5,force_n,4.0\n2.6,force_n,4.1\n2.7,force_n,4.2\n2.8,force_n,4.3\n2.9,force_n,4.4\n3.0,release\n3.0,force_n,0\n",
    );
    let log = dir.path().join("f.jsonl");
    let out = run(&[
        "run",
        "--arm",
        "--mode",
        "force",
        "--script",
        script.to_str().unwrap(),
        "--clock",
        "simulated",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let log = read_log(&log);
    let modes = mode_events(&log);
    let closing: Vec<_> = modes.iter().filter(|m| m.1 == "closing").collect();
    assert_eq!(closing.len(), 1, "{modes:?}");
    assert_eq!(closing[0].2, "force_above_threshold");
    assert!(
        closing[0].0 >= 1.0,
        "0.5 N is below the 1 N threshold: {modes:?}"
    );
    let rel = modes.iter().find(|m| m.1 == "releasing").expect("released");
    assert_eq!(rel.2, "release_command");
    assert_released(&log);
}

#[test]
fn recorded_approach_folder_runs_to_the_end_released() {
    let dir = tempfile::tempdir().unwrap();
    let frames =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/sim/approach/seq_000_banana");
    let log = dir.path().join("dir.jsonl");
    let src = format!("dir:{}", frames.display());
    let out = run(&[
        "run",
        "--arm",
        "--source",
        &src,
        "--clock",
        "simulated",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert!(
        matches!(out.status.code(), Some(0) | Some(3)),
        "{}",
        stderr(&out)
    );
    let log = read_log(&log);
    assert_eq!(of_type(&log, "frame").len(), 100);
    // 10 fps playback by default: frame n at n/10 s.
    let f = of_type(&log, "frame");
    assert!(
        (f[50]["time_s"].as_f64().unwrap() - 5.0).abs() < 1e-6,
        "{}",
        f[50]
    );
    assert!(
        mode_events(&log)
            .iter()
            .filter(|m| m.1 == "closing")
            .count()
            <= 1
    );
    assert_released(&log);
}

#[test]
fn serial_actuator_against_the_virtual_mcu() {
    let mut mcu = Command::new(exe())
        .args(["virtual-mcu", "--duration-s", "30"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn virtual-mcu");
    let mut first = String::new();
    BufReader::new(mcu.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let pty = first.trim().to_string();
    assert!(pty.starts_with('/'), "pty path: {pty:?}");
    let dir = tempfile::tempdir().unwrap();
    let script = write(
        dir.path(),
        "b.csv",
        "0.3,grasp_button,1\n0.5,grasp_button,0\n1.5,release_button,1\n1.7,release_button,0\n",
    );
    let log = dir.path().join("serial.jsonl");
    let act = format!("serial:{pty}");
    let out = run(&[
        "run",
        "--arm",
        "--mode",
        "button",
        "--actuator",
        &act,
        "--script",
        script.to_str().unwrap(),
        "--tail-s",
        "1",
        "--log",
        log.to_str().unwrap(),
    ]);
    let _ = mcu.kill();
    let _ = mcu.wait();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let log = read_log(&log);
    assert_eq!(of_type(&log, "start")[0]["actuator"], act);
    let modes = mode_events(&log);
    assert!(
        modes
            .iter()
            .any(|m| m.1 == "closing" && m.2 == "grasp_button"),
        "{modes:?}"
    );
    assert!(
        modes
            .iter()
            .any(|m| m.1 == "releasing" && m.2 == "release_button"),
        "{modes:?}"
    );
    assert!(faults(&log).is_empty(), "{:?}", faults(&log));
    let rel = of_type(&log, "released");
    assert_eq!(rel[0]["open"], true, "{}", rel[0]);
}

#[test]
fn stop_request_on_stdin_releases_and_flushes() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(
        dir.path(),
        "b.csv",
        "0.1,grasp_button,1\n0.3,grasp_button,0\n",
    );
    let log = dir.path().join("stop.jsonl");
    let mut child = Command::new(exe())
        .args([
            "run",
            "--arm",
            "--mode",
            "button",
            "--script",
            script.to_str().unwrap(),
            "--duration-s",
            "60",
            "--stdin",
            "--log",
            log.to_str().unwrap(),
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    child.stdin.as_mut().unwrap().write_all(b"q\n").unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let log = read_log(&log);
    assert_eq!(of_type(&log, "shutdown")[0]["reason"], "stopped");
    let t = of_type(&log, "shutdown")[0]["time_s"].as_f64().unwrap();
    assert!(t < 30.0, "stopped at {t} s");
    assert!(mode_events(&log).iter().any(|m| m.1 == "closing"));
    assert_released(&log);
}

/// SIGINT, SIGTERM and SIGHUP mid-grasp: the glove is released, the log gets its `shutdown`,
/// `released` and `end` records, the supervisor logs the `signal` fault, and the exit status
/// says a signal ended the run (5).
#[test]
fn signals_release_flush_and_exit_5() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(
        dir.path(),
        "b.csv",
        "0.1,grasp_button,1\n0.3,grasp_button,0\n",
    );
    for signal in ["INT", "TERM", "HUP"] {
        let log = dir.path().join(format!("sig{signal}.jsonl"));
        let child = Command::new(exe())
            .args([
                "run",
                "--arm",
                "--mode",
                "button",
                "--script",
                script.to_str().unwrap(),
                "--duration-s",
                "60",
                "--log",
                log.to_str().unwrap(),
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        let kill = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(5), "SIG{signal}: {}", stderr(&out));
        assert!(
            stderr(&out).contains("stopped by a signal"),
            "{}",
            stderr(&out)
        );
        let log = read_log(&log);
        assert_eq!(of_type(&log, "shutdown")[0]["reason"], "signal");
        assert!(mode_events(&log).iter().any(|m| m.1 == "closing"));
        assert_released(&log);
        assert_eq!(of_type(&log, "end").len(), 1, "SIG{signal}");
    }
}

#[test]
fn bad_arguments_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let bad_script = write(dir.path(), "bad.csv", "0.1,arm\n0.2,jump\n");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["run".into()], "--mode vision needs --source"),
        (
            vec!["demo".into(), "--object".into(), "mug".into()],
            "--object mug: unknown object",
        ),
        (
            vec!["run".into(), "--source".into(), "sim:scenes".into()],
            "unknown simulator source",
        ),
        (
            vec![
                "run".into(),
                "--source".into(),
                "sim:approach:unicorn".into(),
            ],
            "unicorn",
        ),
        (
            vec!["run".into(), "--source".into(), "/no/such/dir".into()],
            "not a directory",
        ),
        (
            vec![
                "run".into(),
                "--source".into(),
                "sim:approach".into(),
                "--actuator".into(),
                "usb".into(),
            ],
            "expected `sim` or `serial:PORT`",
        ),
        (
            vec![
                "run".into(),
                "--mode".into(),
                "button".into(),
                "--duration-s".into(),
                "1".into(),
                "--actuator".into(),
                "serial:/dev/null".into(),
                "--clock".into(),
                "simulated".into(),
            ],
            "use --clock real",
        ),
        (
            vec![
                "run".into(),
                "--mode".into(),
                "button".into(),
                "--script".into(),
                bad_script.to_str().unwrap().into(),
            ],
            "line 2",
        ),
        (
            vec![
                "run".into(),
                "--source".into(),
                "sim:approach".into(),
                "--sim-size".into(),
                "big".into(),
            ],
            "--sim-size",
        ),
        (
            vec![
                "run".into(),
                "--source".into(),
                "sim:approach".into(),
                "--fps".into(),
                "0".into(),
            ],
            "--fps",
        ),
        (
            vec!["run".into(), "--mode".into(), "force".into()],
            "--script",
        ),
    ];
    for (args, needle) in cases {
        let out = Command::new(exe()).args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(needle), "{args:?}: {}", stderr(&out));
    }
}

#[test]
fn log_is_never_overwritten_unless_asked() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(
        dir.path(),
        "b.csv",
        "0.1,grasp_button,1\n0.3,grasp_button,0\n",
    );
    let log = write(dir.path(), "old.jsonl", "precious\n");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "run".to_string(),
            "--mode".into(),
            "button".into(),
            "--script".into(),
            script.to_str().unwrap().into(),
            "--tail-s".into(),
            "0.5".into(),
            "--clock".into(),
            "simulated".into(),
            "--log".into(),
            log.to_str().unwrap().into(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let out = Command::new(exe()).args(args(&[])).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--overwrite"), "{}", stderr(&out));
    assert_eq!(std::fs::read_to_string(&log).unwrap(), "precious\n");
    let out = Command::new(exe())
        .args(args(&["--overwrite"]))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v = read_log(&log);
    assert_eq!(v[0]["type"], "start");
    assert_released(&v);
}

#[test]
fn demo_prints_the_same_timeline_every_run_with_one_grasp() {
    let a = run(&["demo"]);
    assert_eq!(a.status.code(), Some(0), "{}", stderr(&a));
    let text = String::from_utf8(a.stdout.clone()).unwrap();
    let pos = |needle: &str| {
        text.find(needle)
            .unwrap_or_else(|| panic!("`{needle}` missing from:\n{text}"))
    };
    let order = [
        pos("approach: target"),
        pos("target locked"),
        pos("closing: delay 3.0 s elapsed"),
        pos("holding"),
        pos("release: hold time"),
        pos("summary: 1 grasp started, glove open at the end"),
    ];
    assert!(order.windows(2).all(|w| w[0] < w[1]), "{text}");
    assert_eq!(text.matches("closing:").count(), 1, "{text}");
    let b = run(&["demo"]);
    assert_eq!(a.stdout, b.stdout, "deterministic timeline");
}

/// Without the `rerun` feature `--rerun-save` is refused before the loop starts (no log made).
#[cfg(not(feature = "rerun"))]
#[test]
fn rerun_save_without_the_feature_is_refused_before_anything_moves() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("log.jsonl");
    let rrd = dir.path().join("out.rrd");
    let mut args: Vec<String> = SIM.iter().map(|s| s.to_string()).collect();
    args.extend([
        "--log".into(),
        log.display().to_string(),
        "--rerun-save".into(),
        rrd.display().to_string(),
    ]);
    let out = Command::new(exe()).args(&args).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("--rerun-save") && err.contains("--features rerun"),
        "{err}"
    );
    assert!(!log.exists() && !rrd.exists());
}

/// `--inject`: the fault starts where asked (a phase plus an offset), is logged, and the
/// supervisor's reaction follows within its timeout; a bad spec is refused before anything moves.
#[test]
fn injected_faults_are_logged_and_reacted_to() {
    let dir = tempfile::tempdir().unwrap();
    let (out, log) = sim_run(
        dir.path(),
        "stall.jsonl",
        &["--inject", "stall@armed+0.3+2"],
    );
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let inject = of_type(&log, "inject");
    assert_eq!(inject.len(), 1);
    assert_eq!(inject[0]["kind"], "stall");
    let armed_t = mode_events(&log)
        .into_iter()
        .find(|m| m.1 == "armed")
        .expect("armed")
        .0;
    let t0 = inject[0]["time_s"].as_f64().unwrap();
    assert!((t0 - (armed_t + 0.3)).abs() < 1e-6, "{t0} vs {armed_t}");
    let f = faults(&log);
    assert_eq!(f[0].1, "stale_depth", "{f:?}");
    // The last frame before the stall came at most 0.1 s before it; the timeout is 0.5 s.
    assert!(f[0].0 - t0 <= 0.5 + 0.01, "{f:?} after {t0}");
    let o = run(&[
        "run",
        "--mode",
        "button",
        "--duration-s",
        "1",
        "--inject",
        "melt@1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--inject melt@1: unknown kind `melt`"),
        "{}",
        stderr(&o)
    );
}

/// A run starts disarmed: no lock and no close until an explicit arm (here a script line), and
/// the arm is taken only once the system is healthy (a valid frame).
#[test]
fn runs_start_disarmed_and_arm_only_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let args: Vec<&str> = SIM.iter().copied().filter(|a| *a != "--arm").collect();
    let (_, log) = sim_run_with(&args, dir.path(), "disarmed.jsonl", &[]);
    assert!(mode_events(&log).is_empty(), "{:?}", mode_events(&log));
    let frames = of_type(&log, "frame");
    // Never armed, never a closing command (the blind frames at the object may still raise a
    // fault: it stops nothing that moves).
    assert!(frames.iter().all(|f| f["supervisor"] != "armed"));
    assert!(frames.iter().all(|f| f["command"].as_u64().unwrap() <= 90));
    let script = write(dir.path(), "arm.csv", "2.0,arm\n");
    let script = script.to_str().unwrap().to_string();
    let (out, log) = sim_run_with(&args, dir.path(), "armed.jsonl", &["--script", &script]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let frames = of_type(&log, "frame");
    let first_armed = frames
        .iter()
        .find(|f| f["supervisor"] == "armed")
        .expect("armed after the script's arm");
    assert!(first_armed["time_s"].as_f64().unwrap() >= 2.0 - 1e-9);
    assert_eq!(
        mode_events(&log)
            .iter()
            .filter(|m| m.1 == "closing")
            .count(),
        1
    );
}
