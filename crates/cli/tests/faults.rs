//! The fault-injection harness, end to end: `exograsp run --inject` on a simulated whole grasp
//! with the simulated glove, each fault in each phase it can happen in, checked against the
//! supervisor's reaction table (`exograsp_control::supervisor::reaction`, `docs/safety.md`):
//! the fault is detected, and its reaction (open, stop, keep holding, alert) follows within
//! 100 ms of the detection. The measured times are printed
//! (`cargo test --release -p exograsp --test faults -- --nocapture`).
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::Path;
use std::process::Command;

use exograsp_control::supervisor::{reaction, Reaction};
use exograsp_control::{Fault, Phase};
use serde_json::Value;

/// The simulated whole grasp (small frames keep it fast): lock at ≈ 3.6 s, closing at ≈ 6.6 s
/// (at the object, the camera blind: a frozen image cannot be told from blind frames there, so
/// `freeze` is injected before and after), holding from ≈ 8.5 s to the end (≈ 15 s).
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
    "--quiet",
];

struct Case {
    inject: &'static str,
    /// The faults the injection may raise first (a step to the rail is an impossible jump
    /// before it is a rail reading).
    faults: &'static [Fault],
    phase: Phase,
}

fn case(inject: &'static str, faults: &'static [Fault], phase: Phase) -> Case {
    Case {
        inject,
        faults,
        phase,
    }
}

fn read_log(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn time(v: &Value) -> f64 {
    v["time_s"].as_f64().unwrap_or(f64::NAN)
}

/// Runs one case; returns the fault raised, and (injection → detection, detection → reaction)
/// in ms.
fn run_case(dir: &Path, c: &Case) -> (Fault, f64, f64) {
    let log = dir.join(format!("{}.jsonl", c.inject.replace(['@', '+', '='], "_")));
    let out = Command::new(env!("CARGO_BIN_EXE_exograsp"))
        .args(SIM)
        .args(["--inject", c.inject, "--log", log.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    let log = read_log(&log);
    let inject = log
        .iter()
        .find(|r| r["type"] == "inject")
        .unwrap_or_else(|| panic!("{}: not injected; {err}", c.inject));
    let t_inject = time(inject);
    let (fault, raised) = log
        .iter()
        .filter(|r| {
            r["type"] == "event" && r["event"]["event"] == "fault" && time(r) >= t_inject - 1e-9
        })
        .find_map(|r| {
            c.faults
                .iter()
                .find(|f| r["event"]["fault"] == f.name())
                .map(|&f| (r, f))
        })
        .unwrap_or_else(|| panic!("{}: none of {:?} raised; {err}", c.inject, c.faults));
    let t_fault = time(fault);
    // The records from the detection on.
    let after: Vec<&Value> = log
        .iter()
        .filter(|r| time(r) >= t_fault - 1e-9 && r["type"] != "start")
        .collect();
    let mode_to = |to: &str, within_s: f64| {
        after.iter().find(|r| {
            r["type"] == "event"
                && r["event"]["event"] == "mode"
                && r["event"]["to"] == to
                && time(r) <= t_fault + within_s + 1e-9
        })
    };
    let expected = reaction(raised, c.phase);
    let reacted_at = match expected {
        // Open: the glove is released; before a close there is nothing to open, the pending
        // grasp is cancelled.
        Reaction::Open => match c.phase {
            Phase::Idle => t_fault,
            Phase::Armed => time(mode_to("idle", 0.1).unwrap_or_else(|| {
                panic!(
                    "{}: open expected, the pending grasp not cancelled",
                    c.inject
                )
            })),
            _ => time(mode_to("releasing", 0.1).unwrap_or_else(|| {
                panic!("{}: open expected, no release within 100 ms", c.inject)
            })),
        },
        Reaction::Stop => {
            let to = match c.phase {
                Phase::Closing => Some("holding"),
                Phase::Armed => Some("idle"),
                _ => None,
            };
            let t = match to {
                Some(to) => time(mode_to(to, 0.1).unwrap_or_else(|| {
                    panic!("{}: stop expected, no {to} within 100 ms", c.inject)
                })),
                None => t_fault,
            };
            // Nothing closes after a stop in idle or armed.
            if c.phase != Phase::Closing {
                assert!(
                    mode_to("closing", 1e9).is_none(),
                    "{}: closed after a stop",
                    c.inject
                );
            }
            t
        }
        Reaction::KeepHoldingAndAlert => {
            assert!(
                mode_to("releasing", 1.0).is_none(),
                "{}: keep holding expected, but the glove was released",
                c.inject
            );
            t_fault
        }
        Reaction::AlertOnly => t_fault,
    };
    // From the reaction on, the servo is stopped (or opening) whatever the mode asks, unless
    // the fault only alerts.
    if expected != Reaction::AlertOnly {
        for r in after.iter().filter(|r| time(r) > reacted_at + 0.02) {
            if let Some(cmd) = r["command"].as_u64() {
                assert!(cmd <= 90, "{}: servo {cmd} after the reaction", c.inject);
            }
        }
        let faulted = log.iter().rev().find(|r| r["type"] == "end").unwrap();
        assert_eq!(faulted["faulted"], true, "{}", c.inject);
    }
    let released = log.iter().find(|r| r["type"] == "released").unwrap();
    assert_eq!(
        released["open"], true,
        "{}: the glove was not open at the end",
        c.inject
    );
    (
        raised,
        (t_fault - t_inject) * 1000.0,
        (reacted_at - t_fault) * 1000.0,
    )
}

#[test]
fn every_injected_fault_gets_its_documented_reaction_within_100_ms() {
    use Fault::*;
    use Phase::*;
    let cases = [
        case("stall@0.5+1", &[StaleDepth], Idle),
        case("stall@armed+0.3+1", &[StaleDepth], Armed),
        case("stall@closing+0.1+1", &[StaleDepth], Closing),
        case("stall@holding+0.1+1", &[StaleDepth], Holding),
        case("freeze@0.5+1", &[FrameFrozen], Idle),
        case("freeze@armed+0.3+1", &[FrameFrozen], Armed),
        case("repeat@armed+0.3+0.3", &[FrameRepeated], Armed),
        case("repeat@holding+0.1+0.3", &[FrameRepeated], Holding),
        case("back@armed+0.3=10", &[FrameOutOfOrder], Armed),
        case("back@closing+0.1=10", &[FrameOutOfOrder], Closing),
        case("back@holding+0.1=10", &[FrameOutOfOrder], Holding),
        case("blank@0.5+0.6", &[InvalidFrame], Idle),
        case("blank@armed+0.3+0.6", &[InvalidFrame], Armed),
        case("constant@armed+0.3+0.6=1000", &[DepthImplausible], Armed),
        case(
            "constant@holding+0.1+0.6=1000",
            &[DepthImplausible],
            Holding,
        ),
        case("fsr@closing+0.1+0.3=1023", &[FsrJump, FsrAtRail], Closing),
        case("fsr@holding+0.1+0.3=1023", &[FsrJump, FsrAtRail], Holding),
        case("heartbeat@armed+0.3+1", &[ActuatorHeartbeatLost], Armed),
        case("heartbeat@closing+0.1+1", &[ActuatorHeartbeatLost], Closing),
        case("heartbeat@holding+0.1+1", &[ActuatorHeartbeatLost], Holding),
    ];
    let dir = tempfile::tempdir().unwrap();
    let mut table = String::from(
        "| injection | fault | phase | reaction | injection → detection | detection → reaction |\n\
         |---|---|---|---|---|---|\n",
    );
    for c in &cases {
        let (fault, detect_ms, react_ms) = run_case(dir.path(), c);
        assert!(
            react_ms <= 100.0 + 1e-6,
            "{}: reaction {react_ms:.0} ms after the detection",
            c.inject
        );
        table.push_str(&format!(
            "| `{}` | `{}` | {:?} | {} | {detect_ms:.0} ms | {react_ms:.0} ms |\n",
            c.inject,
            fault.name(),
            c.phase,
            reaction(fault, c.phase).name()
        ));
    }
    println!("{table}");
}

/// The actuator dies mid-close: nothing can confirm the release, so the run escalates to an
/// actuator failure (exit 4) with an alarm record.
#[test]
fn a_dead_actuator_mid_close_escalates() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("dead.jsonl");
    let out = Command::new(env!("CARGO_BIN_EXE_exograsp"))
        .args(SIM)
        .args([
            "--inject",
            "actuator@closing+0.2+100",
            "--log",
            log.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("ALARM"), "{err}");
    let log = read_log(&log);
    assert!(log.iter().any(|r| r["type"] == "alarm"));
}
