//! End-to-end: `exograsp virtual-mcu` on a pseudo-terminal, driven by `exograsp link probe` and by
//! raw frames from this test (garbage, truncated, bit-flipped, duplicated, reordered and dropped
//! frames, a link pulled mid-close).
//!
//! Each test starts its own `virtual-mcu` process (the pty pair is created there), so the tests
//! can run in parallel.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::{has, RawHost};
use exograsp_protocol::{BoardMessage, HostMessage, PROTOCOL_VERSION};

const EXE: &str = env!("CARGO_BIN_EXE_exograsp");

struct Mcu {
    child: Child,
    path: String,
    events: mpsc::Receiver<(Instant, serde_json::Value)>,
}

impl Drop for Mcu {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn spawn_mcu(extra: &[&str]) -> Mcu {
    let mut child = Command::new(EXE)
        .arg("virtual-mcu")
        .arg("--events")
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn virtual-mcu");
    let stdout: ChildStdout = child.stdout.take().unwrap();
    let mut lines = BufReader::new(stdout).lines();
    let path = lines.next().expect("a first line").expect("utf-8");
    assert!(
        path.starts_with("/dev/"),
        "first line is the pty path: {path}"
    );
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in lines.map_while(Result::ok) {
            let v: serde_json::Value = serde_json::from_str(&line).expect("event lines are JSON");
            if tx.send((Instant::now(), v)).is_err() {
                break;
            }
        }
    });
    Mcu {
        child,
        path,
        events: rx,
    }
}

#[test]
fn probe_reports_versions_status_and_latency() {
    let mcu = spawn_mcu(&["--adc-bits", "12"]);
    let out = Command::new(EXE)
        .args([
            "link", "probe", &mcu.path, "--count", "10", "--format", "json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["protocol_version"], PROTOCOL_VERSION);
    assert_eq!(v["adc_bits"], 12);
    assert_eq!(v["board_id"], 0);
    assert_eq!(v["round_trips"], 10);
    let (min, med, max) = (
        v["rtt_ms"]["min"].as_f64().unwrap(),
        v["rtt_ms"]["median"].as_f64().unwrap(),
        v["rtt_ms"]["max"].as_f64().unwrap(),
    );
    assert!(0.0 < min && min <= med && med <= max, "{min} {med} {max}");
    assert!(has(&v["status"], "flags", "connected"));
    assert!(has(&v["status"], "flags", "open"));
    assert!(!has(&v["status"], "flags", "armed"));
    assert_eq!(v["status"]["servo_command"], 90);

    // human-readable readout
    let out = Command::new(EXE)
        .args(["link", "probe", &mcu.path, "--count", "3"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("board      virtual"), "{text}");
    assert!(text.contains("latency    3 round trips"), "{text}");
}

#[test]
fn probe_of_a_missing_port_is_a_clear_error() {
    let out = Command::new(EXE)
        .args(["link", "probe", "/dev/exograsp-no-such-port"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/dev/exograsp-no-such-port"), "{err}");
}

#[test]
fn commands_reach_the_board_and_status_comes_back() {
    let mcu = spawn_mcu(&[]);
    let mut host = RawHost::open(&mcu.path);
    host.arm();
    host.request_ack(HostMessage::ServoCommand { command: 150 });
    std::thread::sleep(Duration::from_millis(100));
    host.request_ack(HostMessage::Heartbeat);
    let s = host.status();
    assert_eq!(s.servo_target, 150);
    assert!(s.servo_command > 90 && s.closure_permille > 0, "{s:?}");
    let t0 = Instant::now();
    let armed = mcu
        .events
        .recv_timeout(Duration::from_secs(1))
        .into_iter()
        .chain(std::iter::from_fn(|| mcu.events.try_recv().ok()))
        .any(|(_, e)| has(&e, "flags", "armed"));
    assert!(armed && t0.elapsed() < Duration::from_secs(1));
}

#[test]
fn corrupt_duplicated_reordered_and_dropped_frames_never_actuate_and_are_counted() {
    let mcu = spawn_mcu(&[]);
    let mut host = RawHost::open(&mcu.path);
    host.arm();
    let before = host.status().counters;
    let close = HostMessage::ServoCommand { command: 180 };

    // garbage (no delimiter inside, then one)
    host.write(&[0x13, 0x37, 0xFF, 0x42, 0x99, 0x00]);
    // truncated: a close command cut short
    let seq = host.next_seq();
    let f = RawHost::frame(seq, &close);
    host.write(&f[..f.len() - 3]);
    host.write(&[0x00]);
    // bit-flipped: every single-bit flip of a close command's body, one frame each
    let seq = host.next_seq();
    let f = RawHost::frame(seq, &close);
    let mut flipped = 0;
    for i in 1..f.len() - 1 {
        for bit in 0..8 {
            let mut g = f.clone();
            g[i] ^= 1 << bit;
            host.write(&g);
            flipped += 1;
        }
    }
    // reordered: a valid close command with an old sequence number
    let old = host.seq.wrapping_sub(10);
    host.write(&RawHost::frame(old, &close));
    // dropped: the next two frames never arrive; the third is a stop command
    host.seq = host.seq.wrapping_add(2);
    host.request_ack(HostMessage::ServoCommand { command: 90 });
    // duplicated: the same stop frame again, then a duplicate of a close command
    let dup = host.seq;
    host.write(&RawHost::frame(dup, &close));

    std::thread::sleep(Duration::from_millis(100));
    let s = host.status();
    assert_eq!(s.servo_target, 90, "no close reached the servo: {s:?}");
    assert_eq!(s.servo_command, 90);
    assert_eq!(s.closure_permille, 0);
    let c = s.counters;
    assert!(c.framing_errors + c.crc_errors - before.framing_errors - before.crc_errors >= 2);
    assert!(
        u32::from(c.crc_errors + c.framing_errors) >= flipped / 2,
        "bit flips are counted: {c:?} ({flipped} flipped frames)"
    );
    assert_eq!(c.stale - before.stale, 1, "the reordered frame");
    assert_eq!(c.duplicates - before.duplicates, 1, "the duplicated frame");
    // 2 skipped on purpose, plus the sequence numbers used by the corrupt frames
    assert!(c.dropped - before.dropped >= 2);
    // and the board's event log never shows a close
    let closing = mcu
        .events
        .try_iter()
        .any(|(_, e)| e["servo_command"].as_u64().unwrap_or(0) > 90);
    assert!(!closing);
}

#[test]
fn a_link_pulled_mid_close_releases_within_the_timeout() {
    let mcu = spawn_mcu(&["--heartbeat-timeout-ms", "300"]);
    let mut host = RawHost::open(&mcu.path);
    host.arm();
    host.request_ack(HostMessage::ServoCommand { command: 170 });
    std::thread::sleep(Duration::from_millis(150));
    host.request_ack(HostMessage::Heartbeat);
    let closing = host.status();
    assert!(closing.servo_command > 90 && closing.closure_permille > 0);
    // pull the cable: the host vanishes without a word
    let pulled = Instant::now();
    drop(host);
    let released = loop {
        let (t, e) = mcu
            .events
            .recv_timeout(Duration::from_secs(2))
            .expect("a release event");
        if has(&e, "faults", "heartbeat-lost") {
            assert!(!has(&e, "flags", "armed"));
            assert!(e["servo_command"].as_u64().unwrap() <= 90);
            break t;
        }
    };
    let after = released.duration_since(pulled);
    assert!(
        after >= Duration::from_millis(250) && after <= Duration::from_millis(600),
        "released {after:?} after the pull (timeout 300 ms)"
    );
    // plug back in: the board is open and disarmed, the fault latched
    let mut host = RawHost::open(&mcu.path);
    host.hello();
    let t0 = Instant::now();
    loop {
        let s = host.status();
        if s.has_flag(exograsp_protocol::flags::OPEN) {
            assert_eq!(s.closure_permille, 0);
            assert!(s.has_fault(exograsp_protocol::faults::HEARTBEAT_LOST));
            assert!(!s.has_flag(exograsp_protocol::flags::ARMED));
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "never reopened: {s:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn release_button_on_stdin_overrides_a_close() {
    let mut mcu = spawn_mcu(&[]);
    let mut host = RawHost::open(&mcu.path);
    host.arm();
    host.request_ack(HostMessage::ServoCommand { command: 160 });
    std::thread::sleep(Duration::from_millis(100));
    let stdin = mcu.child.stdin.as_mut().unwrap();
    writeln!(stdin, "release down").unwrap();
    stdin.flush().unwrap();
    let e = loop {
        let (_, e) = mcu
            .events
            .recv_timeout(Duration::from_secs(2))
            .expect("the press");
        if has(&e, "flags", "release-button") {
            break e;
        }
    };
    assert!(e["servo_command"].as_u64().unwrap() <= 90);
    assert!(has(&e, "faults", "estop") && !has(&e, "flags", "armed"));
    let seq = host.send(HostMessage::ServoCommand { command: 160 });
    host.wait("the refusal", |r| match r {
        BoardMessage::Nak { seq: s, .. } if *s == seq => Some(()),
        BoardMessage::Ack { seq: s } if *s == seq => panic!("close accepted during e-stop"),
        _ => None,
    });
}

/// The board dies mid-close: the host cannot confirm the release, so the run escalates — an
/// ALARM on stderr, an `alarm` record, `end.faulted`, and its own exit status (4), not the
/// usage-error status.
#[test]
fn a_board_that_dies_mid_close_escalates_with_exit_4() {
    let mut mcu = spawn_mcu(&[]);
    let dir = tempfile::tempdir().unwrap();
    let (mut run, log) = common::button_grasp_run(EXE, &mcu.path, 0.2, 20, dir.path());
    let run = run
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the board is closing, then kill it.
    let t0 = Instant::now();
    loop {
        let (_, e) = mcu
            .events
            .recv_timeout(Duration::from_secs(5))
            .expect("board events");
        if e["servo_command"].as_u64().is_some_and(|c| c > 90) {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(10), "never closed");
    }
    let _ = mcu.child.kill();
    let _ = mcu.child.wait();
    let out = run.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("ALARM"), "{err}");
    let records: Vec<serde_json::Value> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let of = |t: &str| records.iter().filter(|r| r["type"] == t).count();
    assert_eq!(of("alarm"), 1, "{records:?}");
    let end = records
        .iter()
        .find(|r| r["type"] == "end")
        .expect("an end record");
    assert_eq!(end["faulted"], true);
}
