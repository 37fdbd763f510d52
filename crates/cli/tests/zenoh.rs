//! The distributed system on loopback (feature `zenoh`): scouting off, explicit TCP endpoints,
//! one process per node, as on separate machines.
//!
//! - a camera node playing the fixture `.bag` and a host `detect` give the local detections;
//! - a camera node playing a simulated whole grasp and a host `run` give the local run's
//!   closed-loop timeline;
//! - with a glove node on `exograsp virtual-mcu`, three processes do the whole grasp;
//! - a killed camera node or glove node ends in the safe state, and the run recovers after a
//!   re-arm;
//! - the ROS 2 client test (`crates/net/tests/ros2_client.py`) is run by `scripts/ci/zenoh.sh`.
#![cfg(feature = "zenoh")]

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_exograsp")
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn bag() -> String {
    format!(
        "bag:{}",
        root()
            .join("fixtures/recordings/uois_lab_tabletop_9frames.bag")
            .display()
    )
}

/// A free loopback port (bound, then released for the node to listen on).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A child that is killed when the test ends, whatever happens.
struct Node(Child);

impl Drop for Node {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(args: &[&str]) -> Node {
    Node(
        Command::new(exe())
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn exograsp"),
    )
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn output(args: &[&str]) -> Output {
    Command::new(exe())
        .args(args)
        .output()
        .expect("run exograsp")
}

/// The detections without what differs between sources by construction (the frame's name,
/// the timings).
fn detections(stdout: &[u8]) -> Vec<Value> {
    String::from_utf8_lossy(stdout)
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("frame");
            o.remove("timing_ms");
            v
        })
        .collect()
}

fn camera(source: &str, port: u16, extra: &[&str]) -> Node {
    let listen = format!("tcp/127.0.0.1:{port}");
    let mut args = vec![
        "node",
        "camera",
        "--source",
        source,
        "--listen",
        &listen,
        "--wait-subscriber",
    ];
    args.extend_from_slice(extra);
    spawn(&args)
}

fn zenoh_source(port: u16) -> String {
    format!("zenoh?connect=tcp/127.0.0.1:{port}&timeout_ms=30000")
}

#[test]
fn detections_over_the_network_equal_the_local_ones() {
    let local = output(&["detect", "--source", &bag()]);
    assert!(local.status.success(), "{}", stderr(&local));
    let want = detections(&local.stdout);
    assert_eq!(want.len(), 9);
    for codec in ["rvl", "png", "raw"] {
        let port = free_port();
        // 2 fps: the host's detector takes every frame (newest-wins would drop the others).
        let _cam = camera(&bag(), port, &["--fps", "2", "--codec", codec, "--no-ros"]);
        let remote = output(&["detect", "--source", &zenoh_source(port)]);
        assert!(remote.status.success(), "{codec}: {}", stderr(&remote));
        assert_eq!(detections(&remote.stdout), want, "{codec}");
    }
}

fn read_log(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Mode transitions `(time_s, to, reason)`.
fn modes(log: &[Value]) -> Vec<(f64, String, String)> {
    log.iter()
        .filter(|v| v["type"] == "event" && v["event"]["event"] == "mode")
        .map(|v| {
            let r = &v["event"]["reason"];
            let why = match r["code"].as_str().unwrap() {
                "intent" => r["why"].as_str().unwrap().to_string(),
                c => c.to_string(),
            };
            (
                v["time_s"].as_f64().unwrap(),
                v["event"]["to"].as_str().unwrap().to_string(),
                why,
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

/// The simulated whole grasp (small frames), as a camera node's source and locally.
const GRASP: &str = "sim:approach:banana?protocol=grasp&seed=6&size=160x120";

fn run_args<'a>(source: &'a str, log: &'a str, actuator: &'a str) -> Vec<&'a str> {
    vec![
        "run",
        "--source",
        source,
        "--set",
        "cloud.decimation=2",
        "--arm",
        "--actuator",
        actuator,
        "--log",
        log,
        "--quiet",
    ]
}

/// The same sequence of mode changes, each within 0.3 s (real-time runs: frame arrival and
/// tick phase jitter by a frame period at most).
fn assert_same_timeline(local: &[(f64, String, String)], remote: &[(f64, String, String)]) {
    let kinds = |m: &[(f64, String, String)]| -> Vec<(String, String)> {
        m.iter().map(|(_, a, b)| (a.clone(), b.clone())).collect()
    };
    assert_eq!(
        kinds(remote),
        kinds(local),
        "local {local:?}\nremote {remote:?}"
    );
    // Times on each run's own clock, from its first mode change.
    let t0l = local.first().map_or(0.0, |m| m.0);
    let t0r = remote.first().map_or(0.0, |m| m.0);
    for (l, r) in local.iter().zip(remote) {
        assert!(
            ((l.0 - t0l) - (r.0 - t0r)).abs() <= 0.3,
            "{l:?} vs {r:?}\nlocal {local:?}\nremote {remote:?}"
        );
    }
}

#[test]
fn a_host_on_a_camera_node_runs_the_local_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let local_log = dir.path().join("local.jsonl");
    let l = local_log.to_str().unwrap();
    let out = output(&run_args(GRASP, l, "sim"));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let local = read_log(&local_log);

    let port = free_port();
    let _cam = camera(GRASP, port, &["--start-delay-s", "1"]);
    let remote_log = dir.path().join("remote.jsonl");
    let r = remote_log.to_str().unwrap();
    let src = zenoh_source(port);
    let out = output(&run_args(&src, r, "sim"));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let remote = read_log(&remote_log);
    assert!(
        modes(&local).iter().any(|m| m.1 == "closing"),
        "{:?}",
        modes(&local)
    );
    assert_same_timeline(&modes(&local), &modes(&remote));
    assert_eq!(faults(&remote), faults(&local));
    let end =
        |log: &[Value]| log.iter().find(|v| v["type"] == "shutdown").unwrap()["reason"].clone();
    assert_eq!(end(&remote), end(&local));
}

/// `exograsp virtual-mcu` and a glove node on it: the node, the board and its `serial:PTY`.
fn glove(port: u16) -> (Node, Node, String) {
    let mut mcu = spawn(&["virtual-mcu", "--duration-s", "120"]);
    let mut first = String::new();
    BufReader::new(mcu.0.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let pty = format!("serial:{}", first.trim());
    let listen = format!("tcp/127.0.0.1:{port}");
    let node = spawn(&["node", "glove", "--actuator", &pty, "--listen", &listen]);
    (node, mcu, pty)
}

fn glove_actuator(port: u16) -> String {
    format!("zenoh?connect=tcp/127.0.0.1:{port}&timeout_ms=30000")
}

#[test]
fn three_processes_do_the_whole_grasp() {
    let dir = tempfile::tempdir().unwrap();
    let (cam_port, glove_port) = (free_port(), free_port());
    let (_glove, _mcu, _) = glove(glove_port);
    let _cam = camera(GRASP, cam_port, &["--start-delay-s", "1"]);
    let log = dir.path().join("three.jsonl");
    let src = zenoh_source(cam_port);
    let act = glove_actuator(glove_port);
    let out = output(&run_args(&src, log.to_str().unwrap(), &act));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let log = read_log(&log);
    let m = modes(&log);
    assert!(m.iter().any(|m| m.1 == "closing"), "{m:?}");
    assert!(m.iter().any(|m| m.1 == "holding"), "{m:?}");
    assert!(faults(&log).is_empty(), "{:?}", faults(&log));
    let rel: Vec<&Value> = log.iter().filter(|v| v["type"] == "released").collect();
    assert_eq!(rel[0]["open"], true, "{}", rel[0]);
}

/// A run with `--stdin` (re-arm with `a`), reading its log as it goes.
struct Host {
    child: Node,
    log: PathBuf,
}

impl Host {
    fn start(source: &str, actuator: &str, log: PathBuf, duration_s: &str) -> Host {
        let mut args = run_args(source, log.to_str().unwrap(), actuator);
        args.extend_from_slice(&["--stdin", "--duration-s", duration_s]);
        let child = Command::new(exe())
            .args(&args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        Host {
            child: Node(child),
            log,
        }
    }

    fn log(&self) -> Vec<Value> {
        std::fs::read_to_string(&self.log)
            .unwrap_or_default()
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect()
    }

    fn wait_for(&self, what: &str, timeout_s: f64, f: impl Fn(&[Value]) -> bool) -> Vec<Value> {
        let start = Instant::now();
        loop {
            let log = self.log();
            if f(&log) {
                return log;
            }
            assert!(
                start.elapsed().as_secs_f64() < timeout_s,
                "{what}: not within {timeout_s} s; modes {:?}, faults {:?}",
                modes(&log),
                faults(&log)
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn send(&mut self, line: &str) {
        let stdin = self.child.0.stdin.as_mut().unwrap();
        writeln!(stdin, "{line}").unwrap();
        stdin.flush().unwrap();
    }

    fn finish(mut self) -> (Option<i32>, Vec<Value>) {
        let status = self.child.0.wait().unwrap();
        (status.code(), self.log())
    }
}

/// The supervisor's state in each frame record, in order.
fn supervisor_states(log: &[Value]) -> Vec<String> {
    log.iter()
        .filter(|v| v["type"] == "frame")
        .filter_map(|v| v["supervisor"].as_str().map(str::to_string))
        .collect()
}

/// Re-arms (`a` on stdin, again every 2 s) until a frame record after the fault says `armed`.
fn rearm(host: &mut Host, timeout_s: f64) -> f64 {
    let start = Instant::now();
    loop {
        host.send("a");
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(2) {
            let states = supervisor_states(&host.log());
            let faulted = states.iter().position(|s| s == "faulted");
            if faulted.is_some_and(|i| states[i..].iter().any(|s| s == "armed")) {
                return start.elapsed().as_secs_f64();
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let log = host.log();
        assert!(
            start.elapsed().as_secs_f64() < timeout_s,
            "no re-arm within {timeout_s} s; faults {:?}; last states {:?}",
            faults(&log),
            supervisor_states(&log)
                .iter()
                .rev()
                .take(5)
                .collect::<Vec<_>>()
        );
    }
}

#[test]
fn a_killed_camera_node_is_a_stale_camera_then_a_rearm_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let mut cam = camera(
        &format!("{GRASP}&dwell_s=30"),
        port,
        &["--start-delay-s", "1"],
    );
    let src = zenoh_source(port);
    let mut host = Host::start(&src, "sim", dir.path().join("cam.jsonl"), "60");
    // Mid-approach: the target is locked.
    host.wait_for("a lock", 30.0, |l| modes(l).iter().any(|m| m.1 == "locked"));
    let _ = cam.0.kill();
    let _ = cam.0.wait();
    let killed = Instant::now();
    let log = host.wait_for("a camera fault", 10.0, |l| !faults(l).is_empty());
    let reacted_s = killed.elapsed().as_secs_f64();
    let f = faults(&log);
    assert!(f.iter().any(|f| f.1 == "stale_depth"), "{f:?}");
    assert_eq!(
        supervisor_states(&log).last().map(String::as_str),
        Some("faulted")
    );
    // The supervisor's stale-depth timeout plus the time to notice the node is gone.
    assert!(reacted_s < 3.0, "{reacted_s} s");
    // Another camera node (another scene) on the same endpoint; the run follows it once
    // re-armed.
    let _cam = camera(
        "sim:approach:cup?protocol=grasp&seed=7&size=160x120&dwell_s=30",
        port,
        &["--start-delay-s", "0"],
    );
    let rearm_s = rearm(&mut host, 30.0);
    host.send("q");
    let (code, log) = host.finish();
    let rel: Vec<&Value> = log.iter().filter(|v| v["type"] == "released").collect();
    assert_eq!(rel.len(), 1);
    assert_eq!(rel[0]["open"], true);
    eprintln!(
        "camera node killed → stale_depth after {reacted_s:.2} s; re-armed {rearm_s:.2} s after \
         the new node started (exit {code:?})"
    );
}

#[test]
fn a_killed_glove_node_mid_close_releases_and_a_rearm_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let (cam_port, glove_port) = (free_port(), free_port());
    let (mut glove_node, _mcu, pty) = glove(glove_port);
    let _cam = camera(
        &format!("{GRASP}&dwell_s=30"),
        cam_port,
        &["--start-delay-s", "1"],
    );
    let src = zenoh_source(cam_port);
    let act = glove_actuator(glove_port);
    let mut host = Host::start(&src, &act, dir.path().join("glove.jsonl"), "60");
    host.wait_for("closing", 40.0, |l| {
        modes(l).iter().any(|m| m.1 == "closing")
    });
    let _ = glove_node.0.kill();
    let _ = glove_node.0.wait();
    let killed = Instant::now();
    let log = host.wait_for("an actuator fault", 10.0, |l| !faults(l).is_empty());
    let reacted_s = killed.elapsed().as_secs_f64();
    let f = faults(&log);
    assert!(f.iter().any(|f| f.1 == "actuator_heartbeat_lost"), "{f:?}");
    assert!(reacted_s < 3.0, "{reacted_s} s");
    // The board itself released on its own watchdog (no more serial heartbeats).
    // A new glove node on the same board; re-armed, the run goes on.
    let listen = format!("tcp/127.0.0.1:{glove_port}");
    let _glove2 = spawn(&["node", "glove", "--actuator", &pty, "--listen", &listen]);
    let rearm_s = rearm(&mut host, 30.0);
    host.send("q");
    let (_, log) = host.finish();
    let rel: Vec<&Value> = log.iter().filter(|v| v["type"] == "released").collect();
    assert_eq!(rel.len(), 1);
    assert_eq!(rel[0]["open"], true, "{}", rel[0]);
    eprintln!("glove node killed mid-close → actuator_heartbeat_lost after {reacted_s:.2} s; re-armed after {rearm_s:.2} s");
}
