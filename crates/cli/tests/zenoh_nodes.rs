//! The distributed system as separate processes on loopback (feature `zenoh`; scouting off,
//! explicit endpoints on free ports): `exograsp node camera`, the host's `exograsp detect` /
//! `exograsp run` with `--source zenoh…` / `--actuator zenoh…`, and `exograsp node glove` on
//! `exograsp virtual-mcu`.
//!
//! - the frames of a camera node playing the fixture `.bag` give the same detections and the
//!   same per-frame run records as the local run on `--source bag:…`;
//! - a simulated grasp published by a camera node gives the same closed-loop timeline as the
//!   local run on the simulator;
//! - camera node, host and glove node do the whole grasp on the virtual board;
//! - faults: the camera node killed mid-approach, the network endpoint closed mid-close (a TCP
//!   relay between the processes shut down), the glove node killed mid-close — each ends in the
//!   documented safe state (`docs/safety.md`) and the run goes on after an explicit re-arm.
//!
//! The tests run one at a time (a lock): each starts several processes, and the newest-frame
//! rule of a live source would drop frames on a machine busy with parallel tests. Every wait
//! has a generous deadline; the timing checks use the run log's own times.
//!
//! `cargo test -p exograsp --features zenoh --test zenoh_nodes`
#![cfg(feature = "zenoh")]
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serde_json::Value;

const EXE: &str = env!("CARGO_BIN_EXE_exograsp");
const BAG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../fixtures/recordings/uois_lab_tabletop_9frames.bag"
);
/// The simulated whole grasp of `tests/run.rs` and `tests/faults.rs`, as a source spec.
const SIM_GRASP: &str = "sim:approach:banana?protocol=grasp&seed=6&size=160x120";
/// Host flags of the simulated grasp (the detector setting of `tests/run.rs`).
const SIM_HOST: &[&str] = &["--set", "cloud.decimation=2", "--arm"];
/// A deadline for anything a loaded machine may be slow at.
const LONG: Duration = Duration::from_secs(90);

static SERIAL: Mutex<()> = Mutex::new(());

fn one_at_a_time() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn ep(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// A child process, killed when dropped (a failing test leaves nothing running); its stderr in
/// `dir/<name>.err`, its stdout lines on a channel and kept.
struct Proc {
    name: String,
    child: Child,
    stdin: Option<ChildStdin>,
    lines: mpsc::Receiver<String>,
    seen: Arc<Mutex<Vec<String>>>,
    err: PathBuf,
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Proc {
    fn spawn(dir: &Path, name: &str, args: &[&str]) -> Proc {
        let err = dir.join(format!("{name}.err"));
        let mut child = Command::new(EXE)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(File::create(&err).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {name}: {e}"));
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = mpsc::channel();
        let seen = Arc::new(Mutex::new(Vec::new()));
        let s = Arc::clone(&seen);
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                s.lock().unwrap().push(line.clone());
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Proc {
            name: name.into(),
            stdin: child.stdin.take(),
            child,
            lines: rx,
            seen,
            err,
        }
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// Waits for a stdout line containing `what`.
    fn wait_line(&self, what: &str, within: Duration, others: &[&Proc]) -> String {
        let deadline = Instant::now() + within;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(l) if l.contains(what) => return l,
                Ok(_) => {}
                Err(mpsc::RecvTimeoutError::Timeout) => break,
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        panic!(
            "{}: no line with `{what}` within {within:?}; stdout so far:\n{}\n{}",
            self.name,
            self.seen.lock().unwrap().join("\n"),
            report(self, others)
        );
    }

    fn send(&mut self, line: &str) {
        let i = self.stdin.as_mut().unwrap();
        let _ = writeln!(i, "{line}");
        let _ = i.flush();
    }

    /// SIGKILL: no clean-up of any kind.
    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Waits for the exit (killing it after `within`); its status code.
    fn wait_exit(&mut self, within: Duration) -> Option<i32> {
        let deadline = Instant::now() + within;
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s.code();
            }
            if Instant::now() > deadline {
                self.kill();
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Every stdout line so far (waits a moment for the reader to drain after an exit).
    fn stdout_lines(&self) -> Vec<String> {
        std::thread::sleep(Duration::from_millis(100));
        self.seen.lock().unwrap().clone()
    }
}

/// Every process's stderr, for a failure message.
fn report(p: &Proc, others: &[&Proc]) -> String {
    std::iter::once(p)
        .chain(others.iter().copied())
        .map(|p| format!("--- {} stderr:\n{}", p.name, p.stderr()))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `exograsp virtual-mcu --events`: the board on a pty; its path and the process.
fn virtual_mcu(dir: &Path, extra: &[&str]) -> (Proc, String) {
    let mut args = vec!["virtual-mcu", "--events"];
    args.extend_from_slice(extra);
    let p = Proc::spawn(dir, "virtual-mcu", &args);
    let path = p
        .lines
        .recv_timeout(LONG)
        .expect("virtual-mcu prints its pty path first");
    assert!(path.starts_with("/dev/"), "pty path: {path}");
    (p, path)
}

fn camera_node(dir: &Path, name: &str, source: &str, fps: &str, net: &[&str]) -> Proc {
    let mut args = vec![
        "node",
        "camera",
        "--source",
        source,
        "--fps",
        fps,
        "--wait-subscriber",
    ];
    args.extend_from_slice(net);
    Proc::spawn(dir, name, &args)
}

fn glove_node(dir: &Path, name: &str, pty: &str, net: &[&str]) -> Proc {
    let act = format!("serial:{pty}");
    let mut args = vec!["node", "glove", "--actuator", &act];
    args.extend_from_slice(net);
    Proc::spawn(dir, name, &args)
}

/// `--source zenoh?connect=…` with a long first-frame timeout (a loaded machine).
fn zenoh_spec(port: u16) -> String {
    format!("zenoh?connect={}&timeout_ms=60000", ep(port))
}

fn read_log(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad log line {l}: {e}")))
        .collect()
}

fn time(v: &Value) -> f64 {
    v["time_s"].as_f64().unwrap_or(f64::NAN)
}

/// Mode transitions `(time_s, frame, to, reason code)`.
fn modes(log: &[Value]) -> Vec<(f64, Option<u64>, String, String)> {
    log.iter()
        .filter(|v| v["type"] == "event" && v["event"]["event"] == "mode")
        .map(|v| {
            (
                time(v),
                v["frame"].as_u64(),
                v["event"]["to"].as_str().unwrap().to_string(),
                v["event"]["reason"]["code"]
                    .as_str()
                    .unwrap_or("")
                    .to_string(),
            )
        })
        .collect()
}

fn faults(log: &[Value]) -> Vec<(f64, String)> {
    log.iter()
        .filter(|v| v["type"] == "event" && v["event"]["event"] == "fault")
        .map(|v| (time(v), v["event"]["fault"].as_str().unwrap().to_string()))
        .collect()
}

/// Supervisor transitions `(time_s, to)`.
fn supervisor(log: &[Value]) -> Vec<(f64, String)> {
    log.iter()
        .filter(|v| v["type"] == "event" && v["event"]["event"] == "supervisor")
        .map(|v| (time(v), v["event"]["to"].as_str().unwrap_or("").to_string()))
        .collect()
}

fn frames(log: &[Value]) -> Vec<&Value> {
    log.iter().filter(|v| v["type"] == "frame").collect()
}

/// The frame records' fields that depend only on the frames (not on when they arrived):
/// everything but `time_s`, `latency_ms` and `processing_ms` (wall-clock), and `truth` (the
/// simulator's side channel, not sent over the network).
fn frame_content(v: &Value) -> Value {
    let mut v = v.clone();
    let o = v.as_object_mut().unwrap();
    for k in ["time_s", "latency_ms", "processing_ms", "truth"] {
        o.remove(k);
    }
    v
}

/// Polls the (per-frame flushed) run log until `pick` finds something.
fn poll_log<T>(
    path: &Path,
    what: &str,
    within: Duration,
    procs: &[&Proc],
    mut pick: impl FnMut(&[Value]) -> Option<T>,
) -> T {
    let deadline = Instant::now() + within;
    loop {
        if let Ok(text) = std::fs::read_to_string(path) {
            // The last line may be half written.
            let log: Vec<Value> = text
                .lines()
                .filter_map(|l| serde_json::from_str(l).ok())
                .collect();
            if let Some(t) = pick(&log) {
                return t;
            }
        }
        if Instant::now() > deadline {
            panic!(
                "{}: not seen within {within:?}: {what}\n{}",
                path.display(),
                report(procs[0], &procs[1..])
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The virtual board's event lines (JSON) so far.
fn board_events(mcu: &Proc) -> Vec<Value> {
    mcu.seen
        .lock()
        .unwrap()
        .iter()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Waits (up to `LONG`) until the board's newest event says open, closure 0.
fn wait_board_open(mcu: &Proc) {
    let deadline = Instant::now() + LONG;
    loop {
        let ev = board_events(mcu);
        let last = ev.last().cloned().unwrap_or_default();
        if has_flag(&last, "open") && last["closure_permille"].as_u64() == Some(0) {
            return;
        }
        assert!(Instant::now() < deadline, "the board is not open: {last}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn has_flag(e: &Value, flag: &str) -> bool {
    e["flags"]
        .as_array()
        .is_some_and(|a| a.iter().any(|x| x == flag))
}

/// Strips what legitimately differs between a detection of a local frame and of the same frame
/// over the network: the frame's origin (`bag:FILE#N` vs `zenoh:KEY#N`; the frame number `N`
/// must match) and the stage timings (wall clock).
fn detection_content(line: &str) -> (String, Value) {
    let mut v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{line}: {e}"));
    let o = v.as_object_mut().unwrap();
    let origin = o.remove("frame").unwrap();
    o.remove("timing_ms");
    let number = origin
        .as_str()
        .and_then(|s| s.rsplit_once('#'))
        .map(|(_, n)| n.to_string())
        .unwrap_or_else(|| panic!("origin without #N: {origin}"));
    (number, v)
}

#[test]
fn detections_of_a_camera_node_playing_the_bag_equal_the_local_ones() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let local = Command::new(EXE)
        .args(["detect", "--source", &format!("bag:{BAG}")])
        .output()
        .unwrap();
    assert!(
        local.status.success(),
        "{}",
        String::from_utf8_lossy(&local.stderr)
    );
    let local: Vec<_> = String::from_utf8(local.stdout)
        .unwrap()
        .lines()
        .map(detection_content)
        .collect();
    assert_eq!(local.len(), 9, "the fixture has 9 frames");

    let port = free_port();
    let listen = ep(port);
    // 2 fps: time for the host's detector between frames (the newest frame wins on a live
    // source; a frame overwritten before it was taken would be missing below).
    let camera = camera_node(
        dir.path(),
        "camera",
        &format!("bag:{BAG}"),
        "2",
        &["--listen", &listen],
    );
    let mut host = Proc::spawn(
        dir.path(),
        "detect",
        &["detect", "--source", &zenoh_spec(port)],
    );
    let code = host.wait_exit(LONG);
    assert_eq!(code, Some(0), "{}", report(&host, &[&camera]));
    let remote: Vec<_> = host
        .stdout_lines()
        .iter()
        .map(|l| detection_content(l))
        .collect();
    assert_eq!(
        remote.len(),
        local.len(),
        "every frame over the network\n{}",
        report(&host, &[&camera])
    );
    for ((ln, lv), (rn, rv)) in local.iter().zip(&remote) {
        assert_eq!(ln, rn, "frame numbers");
        assert_eq!(lv, rv, "frame {ln}: the detections differ");
    }
    assert!(
        host.stderr()
            .contains("9 frame messages received, 0 overwritten"),
        "{}",
        host.stderr()
    );
}

#[test]
fn a_run_on_the_camera_node_playing_the_bag_equals_the_local_run() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, source: &str, extra: &[&str]| -> (Proc, PathBuf) {
        let log = dir.path().join(format!("{name}.jsonl"));
        let mut args = vec!["run", "--source", source, "--arm", "--quiet", "--log"];
        let l = log.to_str().unwrap().to_string();
        args.push(&l);
        args.extend_from_slice(extra);
        (Proc::spawn(dir.path(), name, &args), log)
    };
    // The local run in real time at the node's rate: 5 fps (a live camera slower than the
    // supervisor's stale-depth timeout, 0.5 s, is a fault; a replayed file is not).
    // The paper's target rule, eq. 14: the target of each frame is decided by that frame alone
    // (the intent rule's tracker and the adaptive τ also weigh the time between frames, which
    // differs by the scheduling of two real-time runs).
    let (mut local, local_log) = run(
        "local",
        &format!("bag:{BAG}"),
        &["--fps", "5", "--target-rule", "eq14"],
    );
    assert_eq!(local.wait_exit(LONG), Some(0), "{}", local.stderr());
    let port = free_port();
    let camera = camera_node(
        dir.path(),
        "camera",
        &format!("bag:{BAG}"),
        "5",
        &["--listen", &ep(port)],
    );
    let (mut host, host_log) = run("host", &zenoh_spec(port), &["--target-rule", "eq14"]);
    assert_eq!(
        host.wait_exit(LONG),
        Some(0),
        "{}",
        report(&host, &[&camera])
    );
    let (a, b) = (read_log(&local_log), read_log(&host_log));
    let (fa, fb) = (frames(&a), frames(&b));
    // τ adapts to the range rate over loop time: equal to within a millimetre, not bit for bit.
    // The cluster tracker runs beside eq. 14 and gates its association on the time between
    // frames: its track numbers may differ (the target itself, cluster and centroid, may not).
    let content = |v: &Value| {
        let mut c = frame_content(v);
        let o = c.as_object_mut().unwrap();
        o.remove("target_track_id");
        let tau = o.remove("tau_mm");
        (c, tau.and_then(|t| t.as_f64()))
    };
    assert_eq!(fa.len(), 9, "{}", local.stderr());
    assert_eq!(fb.len(), fa.len(), "{}", report(&host, &[&camera]));
    for (x, y) in fa.iter().zip(&fb) {
        let ((cx, tx), (cy, ty)) = (content(x), content(y));
        assert_eq!(cx, cy, "frame records differ");
        if let (Some(tx), Some(ty)) = (tx, ty) {
            assert!((tx - ty).abs() < 1.0, "τ {tx} mm vs {ty} mm");
        }
    }
    let modes_of = |log: &[Value]| -> Vec<(String, String)> {
        modes(log).into_iter().map(|m| (m.2, m.3)).collect()
    };
    assert_eq!(modes_of(&a), modes_of(&b));
    assert!(faults(&b).is_empty(), "{:?}", faults(&b));
    let shutdown =
        |log: &[Value]| log.iter().find(|r| r["type"] == "shutdown").unwrap()["reason"].clone();
    assert_eq!(shutdown(&a), "end_of_stream");
    assert_eq!(shutdown(&b), "end_of_stream", "the node's end of stream");
}

#[test]
fn a_simulated_grasp_over_the_network_has_the_local_runs_timeline() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, source: &str, extra: &[&str]| -> (Proc, PathBuf) {
        let log = dir.path().join(format!("{name}.jsonl"));
        let l = log.to_str().unwrap().to_string();
        let mut args = vec!["run", "--source", source, "--quiet", "--log", &l];
        args.extend_from_slice(SIM_HOST);
        args.extend_from_slice(extra);
        (Proc::spawn(dir.path(), name, &args), log)
    };
    let (mut local, local_log) = run("local", SIM_GRASP, &["--fps", "10"]);
    assert_eq!(local.wait_exit(LONG), Some(0), "{}", local.stderr());
    let port = free_port();
    let camera = camera_node(
        dir.path(),
        "camera",
        SIM_GRASP,
        "10",
        &["--listen", &ep(port)],
    );
    let (mut host, host_log) = run("host", &zenoh_spec(port), &[]);
    assert_eq!(
        host.wait_exit(LONG),
        Some(0),
        "{}",
        report(&host, &[&camera])
    );
    let (a, b) = (read_log(&local_log), read_log(&host_log));
    let (ma, mb) = (modes(&a), modes(&b));
    let seq = |m: &[(f64, Option<u64>, String, String)]| -> Vec<(String, String)> {
        m.iter().map(|x| (x.2.clone(), x.3.clone())).collect()
    };
    assert_eq!(
        seq(&ma),
        seq(&mb),
        "the same transitions for the same reasons\n{}",
        report(&host, &[&camera])
    );
    let to: Vec<&str> = ma.iter().map(|m| m.2.as_str()).collect();
    for phase in ["armed", "closing", "holding"] {
        assert!(to.contains(&phase), "the grasp reaches {phase}: {to:?}");
    }
    // The target is locked on the same frame or the next (the intent rule locks on the
    // frames' distances against τ, which adapts to the range rate over loop time); the later
    // transitions follow in loop time (the 3 s delay, the glove's motion), so their frames may
    // differ by the scheduling of the two real-time runs: a few frames at most.
    let lock = |m: &[(f64, Option<u64>, String, String)]| {
        m.iter().find(|x| x.2 == "armed").and_then(|x| x.1).unwrap()
    };
    assert!(lock(&ma).abs_diff(lock(&mb)) <= 1, "{ma:?}\n{mb:?}");
    for (x, y) in ma.iter().zip(&mb) {
        if let (Some(fx), Some(fy)) = (x.1, y.1) {
            assert!(
                fx.abs_diff(fy) <= 5,
                "{} at frame {fx} locally, {fy} over the network",
                x.2
            );
        }
    }
    // Every frame both runs processed has the same detection status. (The records' target is
    // the controller's: the intent rule's tracked lock, which depends on loop time too; the
    // detections themselves are compared on the bag by the detect test above.)
    let key = |v: &Value| v["status"].clone();
    let by_frame: std::collections::BTreeMap<u64, Value> = frames(&a)
        .iter()
        .map(|v| (v["frame"].as_u64().unwrap(), key(v)))
        .collect();
    let mut common = 0;
    for v in frames(&b) {
        if let Some(x) = by_frame.get(&v["frame"].as_u64().unwrap()) {
            common += 1;
            assert_eq!(x, &key(v));
        }
    }
    assert!(
        common * 10 >= by_frame.len() * 9,
        "{common} of {} frames in both runs",
        by_frame.len()
    );
    // The same faults (the camera blind at the object while closing: an alert, not latched).
    let names = |l: &[Value]| faults(l).into_iter().map(|f| f.1).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b));
}

/// Camera node, host and glove node on the virtual board: `(mcu, camera, glove, host, log)`.
struct Grasp {
    mcu: Proc,
    camera: Proc,
    glove: Proc,
    host: Proc,
    log: PathBuf,
    pty: String,
}

impl Grasp {
    fn all(&self) -> [&Proc; 4] {
        [&self.host, &self.camera, &self.glove, &self.mcu]
    }
}

/// Starts the three processes; the host connects to the camera at `camera_port` and to the
/// glove node at `glove_port` (the nodes listen on `*_listen`, which is the same port unless a
/// relay sits between).
fn start_grasp(
    dir: &Path,
    ports: (u16, u16),
    host_connect: (u16, u16),
    host_extra: &[&str],
) -> Grasp {
    let (mcu, pty) = virtual_mcu(dir, &[]);
    let glove = glove_node(dir, "glove", &pty, &["--listen", &ep(ports.1)]);
    let camera = camera_node(dir, "camera", SIM_GRASP, "10", &["--listen", &ep(ports.0)]);
    let log = dir.join("host.jsonl");
    let source = zenoh_spec(host_connect.0);
    let actuator = format!("zenoh?connect={}&timeout_ms=60000", ep(host_connect.1));
    let l = log.to_str().unwrap().to_string();
    let mut args = vec![
        "run",
        "--source",
        &source,
        "--actuator",
        &actuator,
        "--stdin",
        "--log",
        &l,
    ];
    args.extend_from_slice(SIM_HOST);
    args.extend_from_slice(host_extra);
    let host = Proc::spawn(dir, "host", &args);
    Grasp {
        mcu,
        camera,
        glove,
        host,
        log,
        pty,
    }
}

#[test]
fn camera_node_host_and_glove_node_do_the_whole_grasp_on_the_board() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let p = (free_port(), free_port());
    let mut g = start_grasp(dir.path(), p, p, &["--hold-s", "1.5"]);
    let [h, c, gl, m] = g.all();
    h.wait_line("target locked", LONG, &[c, gl, m]);
    h.wait_line("closing:", LONG, &[c, gl, m]);
    h.wait_line("holding:", LONG, &[c, gl, m]);
    h.wait_line("release: hold time", LONG, &[c, gl, m]);
    h.wait_line("open", LONG, &[c, gl, m]);
    g.host.send("q");
    let code = g.host.wait_exit(LONG);
    let log = read_log(&g.log);
    let [h, c, gl, m] = g.all();
    assert_eq!(code, Some(0), "{}", report(h, &[c, gl, m]));
    let to: Vec<String> = modes(&log).into_iter().map(|m| m.2).collect();
    let order = ["armed", "closing", "holding", "releasing", "idle"];
    let mut i = 0;
    for t in &to {
        if i < order.len() && t == order[i] {
            i += 1;
        }
    }
    assert_eq!(i, order.len(), "closing → holding → release → open: {to:?}");
    // At the object the camera is blind (the approach's last frames): an alert while closing,
    // nothing latched.
    assert!(
        faults(&log).iter().all(|f| f.1 == "invalid_frame"),
        "{:?}",
        faults(&log)
    );
    assert!(supervisor(&log).iter().all(|s| s.1 != "faulted"));
    let start = log.iter().find(|r| r["type"] == "start").unwrap();
    assert!(start["actuator"].as_str().unwrap().starts_with("zenoh"));
    // The board closed (servo above 90, closure measured by the board) and is open again.
    let ev = board_events(&g.mcu);
    assert!(
        ev.iter()
            .any(|e| e["servo_command"].as_u64().unwrap_or(0) > 90),
        "the board never closed: {ev:?}"
    );
    assert!(
        ev.iter()
            .any(|e| e["closure_permille"].as_u64().unwrap_or(0) > 300),
        "no closure on the board"
    );
    let last = ev.last().unwrap();
    assert!(
        has_flag(last, "open"),
        "the board is open at the end: {last}"
    );
    let released = log.iter().find(|r| r["type"] == "released").unwrap();
    assert_eq!(released["open"], true, "{released}");
    // The glove node took the commands and stops cleanly.
    std::thread::sleep(Duration::from_millis(300));
    let _ = std::process::Command::new("kill")
        .args(["-INT", &g.glove.child.id().to_string()])
        .status();
    assert_eq!(g.glove.wait_exit(LONG), Some(0), "{}", g.glove.stderr());
    let summary: Value = serde_json::from_str(
        g.glove
            .stdout_lines()
            .iter()
            .find(|l| l.contains("\"node\":\"glove\""))
            .unwrap(),
    )
    .unwrap();
    assert!(summary["commands"].as_u64().unwrap() > 100, "{summary}");
    assert_eq!(summary["malformed"], 0);
}

/// Faults the run latched from `t` on.
fn faults_after(log: &[Value], t: f64) -> Vec<String> {
    faults(log)
        .into_iter()
        .filter(|f| f.0 >= t)
        .map(|f| f.1)
        .collect()
}

/// The last frame record before `t`.
fn last_frame_before(log: &[Value], t: f64) -> f64 {
    frames(log)
        .iter()
        .map(|v| time(v))
        .filter(|&x| x <= t)
        .fold(f64::NAN, f64::max)
}

/// Re-arms (`a` on stdin) until the supervisor is armed again after `t` (a re-arm may be
/// refused while a condition is still active).
fn rearm(host: &mut Proc, log: &Path, t: f64, procs: &[&Proc]) -> f64 {
    let deadline = Instant::now() + LONG;
    loop {
        host.send("a");
        let armed = poll_log(
            log,
            "a re-arm",
            Duration::from_secs(2).min(LONG),
            &[],
            |l| {
                Some(
                    supervisor(l)
                        .into_iter()
                        .find(|s| s.0 > t && s.1 == "armed")
                        .map(|s| s.0),
                )
            },
        );
        if let Some(at) = armed {
            return at;
        }
        if Instant::now() > deadline {
            panic!("no re-arm accepted\n{}", report(host, procs));
        }
    }
}

#[test]
fn camera_node_killed_mid_approach_stops_and_the_run_recovers_after_a_rearm() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let mut camera = camera_node(
        dir.path(),
        "camera",
        SIM_GRASP,
        "10",
        &["--listen", &ep(port)],
    );
    let log = dir.path().join("host.jsonl");
    let l = log.to_str().unwrap().to_string();
    let source = zenoh_spec(port);
    let mut args = vec!["run", "--source", &source, "--stdin", "--log", &l];
    args.extend_from_slice(SIM_HOST);
    let mut host = Proc::spawn(dir.path(), "host", &args);
    // Mid-approach: the target seen, not yet locked.
    host.wait_line("approach: target", LONG, &[&camera]);
    camera.kill();
    let fault = host.wait_line("FAULT stale_depth", LONG, &[&camera]);
    assert!(fault.contains("servo stopped"), "{fault}");
    let snapshot = poll_log(&log, "the fault", LONG, &[&host], |l| {
        faults(l).first().map(|f| (f.0, l.to_vec()))
    });
    let (t_fault, before) = snapshot;
    let last = last_frame_before(&before, t_fault);
    // The supervisor's stale-depth timeout (0.5 s), plus scheduling on a loaded machine.
    assert!(
        t_fault - last >= 0.5 - 1e-6 && t_fault - last < 2.0,
        "stale_depth {:.3} s after the last frame",
        t_fault - last
    );
    // Safe state: no close, the servo stopped, the supervisor latched.
    std::thread::sleep(Duration::from_secs(1));
    let l1 = read_log(&log);
    assert!(
        modes(&l1).iter().all(|m| m.2 != "closing"),
        "{:?}",
        modes(&l1)
    );
    for r in l1.iter().filter(|r| time(r) > t_fault + 0.02) {
        if let Some(c) = r["command"].as_u64() {
            assert!(c <= 90, "servo {c} after the fault: {r}");
        }
    }
    assert!(supervisor(&l1).iter().any(|s| s.1 == "faulted"));
    // The camera node comes back on the same endpoint; frames flow again, nothing re-arms by
    // itself.
    let camera = camera_node(
        dir.path(),
        "camera2",
        SIM_GRASP,
        "10",
        &["--listen", &ep(port)],
    );
    poll_log(
        &log,
        "frames after the restart",
        LONG,
        &[&host, &camera],
        |l| (frames(l).iter().filter(|v| time(v) > t_fault).count() >= 10).then_some(()),
    );
    let l2 = read_log(&log);
    assert!(
        supervisor(&l2)
            .iter()
            .all(|s| s.0 <= t_fault || s.1 != "armed"),
        "re-armed by itself"
    );
    let t_rearm = rearm(&mut host, &log, t_fault, &[&camera]);
    // And the grasp goes on: the restarted approach locks and closes.
    host.wait_line("closing:", LONG, &[&camera]);
    host.send("q");
    host.wait_exit(LONG);
    let l3 = read_log(&log);
    assert!(
        modes(&l3).iter().any(|m| m.2 == "closing" && m.0 > t_rearm),
        "{:?}",
        modes(&l3)
    );
    // After the loss: the stale camera (the new node's frames may also count as going back:
    // it numbers them from the start again), and the alert of the blind camera at the object
    // while closing.
    let after = faults_after(&l3, t_fault);
    assert!(
        after
            .iter()
            .all(|f| ["stale_depth", "frame_out_of_order", "invalid_frame"].contains(&f.as_str())),
        "{after:?}"
    );
    let released = l3.iter().find(|r| r["type"] == "released").unwrap();
    assert_eq!(released["open"], true);
}

/// A TCP relay on `listen` to `target`: the network between two processes, which the test can
/// cut (every connection shut, the port closed) and restore.
struct Relay {
    stop: Arc<AtomicBool>,
    conns: Arc<Mutex<Vec<TcpStream>>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Relay {
    fn start(listen: u16, target: u16) -> Relay {
        let listener = TcpListener::bind(("127.0.0.1", listen)).expect("relay port");
        listener.set_nonblocking(true).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let conns: Arc<Mutex<Vec<TcpStream>>> = Arc::new(Mutex::new(Vec::new()));
        let (s, c) = (Arc::clone(&stop), Arc::clone(&conns));
        let thread = std::thread::spawn(move || {
            while !s.load(Ordering::SeqCst) {
                match listener.accept() {
                    Ok((a, _)) => {
                        let Ok(b) = TcpStream::connect(("127.0.0.1", target)) else {
                            continue;
                        };
                        a.set_nonblocking(false).unwrap();
                        let _ = a.set_nodelay(true);
                        let _ = b.set_nodelay(true);
                        let mut list = c.lock().unwrap();
                        list.push(a.try_clone().unwrap());
                        list.push(b.try_clone().unwrap());
                        drop(list);
                        for (mut from, mut to) in
                            [(a.try_clone().unwrap(), b.try_clone().unwrap()), (b, a)]
                        {
                            std::thread::spawn(move || {
                                let mut buf = vec![0u8; 64 * 1024];
                                loop {
                                    match from.read(&mut buf) {
                                        Ok(0) | Err(_) => break,
                                        Ok(n) => {
                                            if to.write_all(&buf[..n]).is_err() {
                                                break;
                                            }
                                        }
                                    }
                                }
                                let _ = to.shutdown(Shutdown::Both);
                            });
                        }
                    }
                    Err(_) => std::thread::sleep(Duration::from_millis(10)),
                }
            }
        });
        Relay {
            stop,
            conns,
            thread: Some(thread),
        }
    }

    /// Closes the port and every connection through it.
    fn cut(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        for c in self.conns.lock().unwrap().drain(..) {
            let _ = c.shutdown(Shutdown::Both);
        }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.cut();
    }
}

#[test]
fn the_network_endpoint_closed_mid_close_opens_the_glove_and_recovers_after_a_rearm() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    // The nodes listen on their ports; the host reaches them through relays, which are cut.
    let nodes = (free_port(), free_port());
    let relays = (free_port(), free_port());
    let mut r_cam = Relay::start(relays.0, nodes.0);
    let mut r_glove = Relay::start(relays.1, nodes.1);
    let mut g = start_grasp(dir.path(), nodes, relays, &[]);
    {
        let [h, c, gl, m] = g.all();
        h.wait_line("closing:", LONG, &[c, gl, m]);
    }
    r_cam.cut();
    r_glove.cut();
    let t_cut = poll_log(&g.log, "a frame record", LONG, &[], |l| {
        frames(l).last().map(|v| time(v))
    });
    {
        let [h, c, gl, m] = g.all();
        // The host: the glove's heartbeat no longer changes → open (in every phase). (The
        // camera's loss may latch the supervisor first: then the heartbeat loss shows as the
        // release's reason.)
        h.wait_line("release: fault actuator_heartbeat_lost", LONG, &[c, gl, m]);
    }
    // The glove node: the host is gone → it releases the glove on the board.
    let deadline = Instant::now() + LONG;
    while !g.glove.stderr().contains("releasing the glove") {
        assert!(Instant::now() < deadline, "{}", g.glove.stderr());
        std::thread::sleep(Duration::from_millis(50));
    }
    wait_board_open(&g.mcu);
    let log = poll_log(&g.log, "the heartbeat fault", LONG, &[], |l| {
        faults_after(l, t_cut)
            .iter()
            .any(|f| f == "actuator_heartbeat_lost")
            .then(|| l.to_vec())
    });
    let after = faults_after(&log, t_cut);
    assert!(
        after.iter().any(|f| f == "actuator_heartbeat_lost"),
        "{after:?}"
    );
    // The network comes back (the same ports); the peers reconnect by themselves, nothing
    // re-arms by itself.
    let _r_cam = Relay::start(relays.0, nodes.0);
    let _r_glove = Relay::start(relays.1, nodes.1);
    let t_fault = faults(&log)[0].0;
    let all: Vec<&Proc> = g.all().into_iter().collect();
    poll_log(
        &g.log,
        "frames after the network came back",
        LONG,
        &all,
        |l| {
            let f = frames(l);
            let last_gap = f
                .windows(2)
                .any(|w| time(w[1]) - time(w[0]) > 0.45 && time(w[0]) > t_cut - 1.0);
            (last_gap && f.last().is_some_and(|v| time(v) > t_fault + 1.0)).then_some(())
        },
    );
    let t_rearm = {
        let Grasp {
            host,
            camera,
            glove,
            mcu,
            log,
            ..
        } = &mut g;
        rearm(host, log, t_fault, &[camera, glove, mcu])
    };
    let deadline = Instant::now() + LONG;
    while g.glove.stderr().matches("armed by the host").count() < 2 {
        assert!(Instant::now() < deadline, "{}", g.glove.stderr());
        std::thread::sleep(Duration::from_millis(50));
    }
    g.host.send("q");
    assert!(g.host.wait_exit(LONG).is_some());
    let log = read_log(&g.log);
    let rel = log.iter().find(|r| r["type"] == "released").unwrap();
    assert_eq!(rel["open"], true, "{rel}");
    assert!(supervisor(&log)
        .iter()
        .any(|s| s.0 >= t_rearm && s.1 == "armed"));
    let _ = g.pty;
}

#[test]
fn glove_node_killed_mid_close_opens_the_glove_and_recovers_after_a_rearm() {
    let _serial = one_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let p = (free_port(), free_port());
    let mut g = start_grasp(dir.path(), p, p, &[]);
    {
        let [h, c, gl, m] = g.all();
        h.wait_line("closing:", LONG, &[c, gl, m]);
    }
    g.glove.kill();
    let t_kill = poll_log(&g.log, "a frame record", LONG, &[], |l| {
        l.iter().rev().find_map(|v| v["time_s"].as_f64())
    });
    {
        let [h, c, gl, m] = g.all();
        let l = h.wait_line("FAULT actuator_heartbeat_lost", LONG, &[c, gl, m]);
        assert!(l.contains("glove released"), "{l}");
        h.wait_line("release:", LONG, &[c, gl, m]);
    }
    // The log is flushed with the frames: wait until it has the fault and the release.
    let log = poll_log(&g.log, "the heartbeat fault", LONG, &[], |l| {
        (faults(l).iter().any(|f| f.1 == "actuator_heartbeat_lost")
            && modes(l).iter().any(|m| m.2 == "releasing"))
        .then(|| l.to_vec())
    });
    // (Before it, at the object, the blind camera's alert: not latched.)
    let t_fault = faults(&log)
        .into_iter()
        .find(|f| f.1 == "actuator_heartbeat_lost")
        .map(|f| f.0)
        .unwrap();
    assert!(
        faults(&log)
            .iter()
            .all(|f| f.1 == "actuator_heartbeat_lost" || f.1 == "invalid_frame"),
        "{:?}",
        faults(&log)
    );
    // The supervisor's heartbeat timeout (0.5 s) after the last status, plus scheduling.
    assert!(
        t_fault - t_kill < 2.5,
        "heartbeat loss {:.3} s after the kill",
        t_fault - t_kill
    );
    assert!(modes(&log)
        .iter()
        .any(|m| m.2 == "releasing" && m.0 >= t_fault && m.0 < t_fault + 0.2));
    // The board's own watchdog opens the glove (no serial heartbeats from a dead node).
    wait_board_open(&g.mcu);
    // A new glove node on the same board and endpoint; the host re-arms it explicitly.
    let glove2 = glove_node(dir.path(), "glove2", &g.pty, &["--listen", &ep(p.1)]);
    let t_rearm = {
        let Grasp {
            host,
            camera,
            mcu,
            log,
            ..
        } = &mut g;
        rearm(host, log, t_fault, &[camera, &glove2, mcu])
    };
    let deadline = Instant::now() + LONG;
    while !glove2.stderr().contains("armed by the host") {
        assert!(Instant::now() < deadline, "{}", glove2.stderr());
        std::thread::sleep(Duration::from_millis(50));
    }
    let deadline = Instant::now() + LONG;
    while !board_events(&g.mcu)
        .iter()
        .rev()
        .take(3)
        .any(|e| has_flag(e, "armed"))
    {
        assert!(Instant::now() < deadline, "the board is not armed again");
        std::thread::sleep(Duration::from_millis(50));
    }
    g.host.send("q");
    assert!(g.host.wait_exit(LONG).is_some());
    let log = read_log(&g.log);
    assert!(supervisor(&log)
        .iter()
        .any(|s| s.0 >= t_rearm && s.1 == "armed"));
    assert!(
        supervisor(&log)
            .iter()
            .all(|s| s.0 <= t_rearm || s.1 != "faulted"),
        "no latched fault after the re-arm: {:?}",
        faults_after(&log, t_rearm)
    );
    let rel = log.iter().find(|r| r["type"] == "released").unwrap();
    assert_eq!(rel["open"], true, "{rel}");
}

/// The independent client: `scripts/zenoh/ros2_client_check.py` (ROS 2's own code — rclpy,
/// rosidl's generator — eclipse-zenoh, pypng and xxhash; no exograsp code) runs a camera node
/// looping the PNG frame folder, a glove node on `exograsp virtual-mcu` and a host arming it,
/// reads the three ROS 2 topics with rclpy (the images bit-exact against the PNGs, the camera
/// info against the folder's intrinsics, the servo command), and checks keys, attachments,
/// GIDs, liveliness tokens and QoS by rmw_zenoh_cpp's rules. Needs `EXOGRASP_ROS2_PYTHON` (a
/// Python made by `scripts/ros2/venv.sh`; `scripts/ci/zenoh.sh` sets it); without it the test
/// says it skipped, unless `EXOGRASP_ROS2_REQUIRED` is set, when that is a failure.
#[test]
fn an_independent_python_client_reads_the_ros2_topics_as_ros2_does() {
    let Some(python) = std::env::var_os("EXOGRASP_ROS2_PYTHON") else {
        assert!(
            std::env::var_os("EXOGRASP_ROS2_REQUIRED").is_none(),
            "EXOGRASP_ROS2_REQUIRED is set but EXOGRASP_ROS2_PYTHON is not: the client cannot \
             run (scripts/ros2/venv.sh makes the Python)"
        );
        eprintln!(
            "skipped: EXOGRASP_ROS2_PYTHON is not set (a Python made by scripts/ros2/venv.sh; \
             scripts/ci/zenoh.sh sets it)"
        );
        return;
    };
    let _serial = one_at_a_time();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let out = Command::new(python)
        .arg(format!("{root}/scripts/zenoh/ros2_client_check.py"))
        .args(["--exograsp", EXE, "--frames"])
        .arg(format!("{root}/fixtures/uois_lab_tabletop"))
        .output()
        .expect("run the Python client");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("ok: "), "{stdout}");
    assert!(stdout.contains("(9 PNGs) bit-exact"), "{stdout}");
}
