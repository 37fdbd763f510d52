//! End-to-end against the Arduino Uno firmware (`crates/firmware/board-uno`) running in simavr
//! (`uno_sim`, `crates/firmware/board-uno/sim/uno_sim.c`): the same host tools as against
//! `exograsp virtual-mcu`, on the emulated Uno's USART0 pty.
//!
//! The glove is outside the chip, on its pins: the servo pulse width on D9 drives the simulated
//! glove ([`GloveSim`], the servo's torque model), whose FSR reading goes back onto A0 as a
//! voltage, in lockstep with the chip (one glove step per 10 ms of emulated time); the buttons are
//! D2 / D3 driven low. Every board time here is the emulator's (the emulator falls behind the
//! wall clock on a loaded machine, and the firmware's watchdog runs on its clock).
//!
//! Needs the firmware ELF and `uno_sim` (`scripts/ci/firmware.sh` builds both; or set
//! `EXOGRASP_UNO_ELF` / `EXOGRASP_UNO_SIM`). Without them each test says so on stderr (also in a
//! plain `cargo test`) and passes without running; with `EXOGRASP_REQUIRE_EMULATOR=1` (set by
//! the CI script) their absence fails.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use common::RawHost;
use exograsp_control::glove_sim::{GloveSim, GloveSimConfig, SimObject};
use exograsp_protocol::{BoardMessage, HostMessage, PROTOCOL_VERSION, SERVO_STOP};

const EXE: &str = env!("CARGO_BIN_EXE_exograsp");
/// An unloaded FSR in the paper's divider reads a few counts (0 is the open-sensor rail).
const FSR_REST_ADC: u16 = 3;
/// The glove model steps every this many ms of board time (the emulator ramps the FSR voltage
/// in between).
const PLANT_PERIOD_MS: u64 = 10;
/// The firmware's heartbeat watchdog (`BoardConfig::default().heartbeat_timeout_ms`).
const WATCHDOG_MS: u64 = 500;

fn board_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../firmware/board-uno")
}

fn artefact(var: &str, default: PathBuf) -> PathBuf {
    std::env::var_os(var).map_or(default, PathBuf::from)
}

/// The ELF and the emulator, or `None` (test skipped, with a message) when they are not built;
/// a panic instead when `EXOGRASP_REQUIRE_EMULATOR=1`.
fn artefacts(test: &str) -> Option<(PathBuf, PathBuf)> {
    let elf = artefact(
        "EXOGRASP_UNO_ELF",
        board_dir().join("target/avr-none/release/exograsp-board-uno.elf"),
    );
    let sim = artefact("EXOGRASP_UNO_SIM", board_dir().join("target/sim/uno_sim"));
    let missing: Vec<String> = [&elf, &sim]
        .iter()
        .filter(|p| !p.is_file())
        .map(|p| p.display().to_string())
        .collect();
    if missing.is_empty() {
        return Some((elf, sim));
    }
    let msg = format!(
        "{test}: SKIPPED — the emulated Uno is not built (missing {}); run scripts/ci/firmware.sh",
        missing.join(", ")
    );
    if std::env::var("EXOGRASP_REQUIRE_EMULATOR").is_ok_and(|v| v == "1") {
        panic!("{msg} (EXOGRASP_REQUIRE_EMULATOR=1)");
    }
    // Straight to stderr, past the test harness's capture: a skip must show in a plain run.
    let _ = writeln!(std::io::stderr(), "{msg}");
    None
}

/// What the emulator reports.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pin {
    /// A new servo pulse width on D9, µs, at board time `t_ms`.
    Servo { pulse_us: u32, t_ms: u64 },
    /// One millisecond of board time passed (the glove model steps).
    Time { t_ms: u64 },
    /// Board time, in answer to `time`.
    Now { t_ms: u64 },
    /// Stack high-water mark at exit, bytes.
    Stack { bytes: u32 },
}

/// The glove on the emulated pins.
#[derive(Debug, Clone, Copy, Default)]
struct Plant {
    command: u8,
    closure: f64,
    force_n: f64,
    max_force_n: f64,
    max_closure: f64,
    max_pulse_us: u32,
    fsr_adc: u16,
}

struct Uno {
    child: Child,
    stdin: Arc<Mutex<ChildStdin>>,
    pty: String,
    pins: mpsc::Receiver<Pin>,
    plant: Arc<Mutex<Plant>>,
}

impl Drop for Uno {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The servo command of a pulse width (1000–2000 µs = 0–180); no or a glitched pulse is a stop.
fn command_of_pulse(pulse_us: u32) -> u8 {
    if !(900..=2100).contains(&pulse_us) {
        return SERVO_STOP;
    }
    let c = (i64::from(pulse_us) - 1000) * 180;
    (c.div_euclid(1000) + i64::from(c.rem_euclid(1000) >= 500)).clamp(0, 180) as u8
}

impl Uno {
    /// Starts the firmware in the emulator with the glove on its pins (object touched at
    /// `contact_closure`; `None` = nothing in the hand).
    fn start(elf: &Path, sim: &Path, contact_closure: Option<f64>) -> Self {
        let mut child = Command::new(sim)
            .args(["--lockstep", &PLANT_PERIOD_MS.to_string()])
            .arg(elf)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn uno_sim");
        let stdin = Arc::new(Mutex::new(child.stdin.take().unwrap()));
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let first = lines.next().expect("a first line").expect("utf-8");
        let pty = first
            .strip_prefix("pty ")
            .unwrap_or_else(|| panic!("first line is `pty <path>`: {first}"))
            .to_string();
        let plant = Arc::new(Mutex::new(Plant {
            command: SERVO_STOP,
            ..Plant::default()
        }));
        let (tx, pins) = mpsc::channel();
        let (plant_t, stdin_t) = (Arc::clone(&plant), Arc::clone(&stdin));
        std::thread::spawn(move || {
            let mut glove = GloveSim::new(GloveSimConfig {
                // The firmware's own force limit is the actuator's backstop here.
                force_limit_n: None,
                ..GloveSimConfig::default()
            });
            glove.set_object(contact_closure.map(|c| SimObject { contact_closure: c }));
            let mut last_ms: Option<u64> = None;
            let mut fed: Option<u16> = None;
            for line in lines.map_while(Result::ok) {
                let w: Vec<&str> = line.split_whitespace().collect();
                let pin = match w.as_slice() {
                    ["servo", us, t] => Pin::Servo {
                        pulse_us: us.parse().unwrap(),
                        t_ms: t.parse().unwrap(),
                    },
                    ["t", t] => Pin::Time {
                        t_ms: t.parse().unwrap(),
                    },
                    ["now", t] => Pin::Now {
                        t_ms: t.parse().unwrap(),
                    },
                    ["stack", b] => Pin::Stack {
                        bytes: b.parse().unwrap(),
                    },
                    _ => continue,
                };
                let mut p = plant_t.lock().unwrap();
                match pin {
                    Pin::Servo { pulse_us, .. } => {
                        p.command = command_of_pulse(pulse_us);
                        p.max_pulse_us = p.max_pulse_us.max(pulse_us);
                    }
                    Pin::Time { t_ms } => {
                        let dt_s = last_ms.map_or(0.0, |l| t_ms.saturating_sub(l) as f64 / 1e3);
                        last_ms = Some(t_ms);
                        let s = glove.step(dt_s, p.command);
                        p.closure = s.closure;
                        p.force_n = s.contact_force_n;
                        p.max_force_n = p.max_force_n.max(s.contact_force_n);
                        p.max_closure = p.max_closure.max(s.closure);
                        p.fsr_adc = s.fsr_adc.max(FSR_REST_ADC);
                        // The new reading, then let the chip run its next millisecond.
                        let mut w = stdin_t.lock().unwrap();
                        if fed != Some(p.fsr_adc) {
                            fed = Some(p.fsr_adc);
                            let _ = writeln!(w, "fsr {}", p.fsr_adc);
                        }
                        let _ = writeln!(w, "step");
                        let _ = w.flush();
                    }
                    Pin::Now { .. } | Pin::Stack { .. } => {}
                }
                drop(p);
                if tx.send(pin).is_err() {
                    break;
                }
            }
        });
        let uno = Self {
            child,
            stdin,
            pty,
            pins,
            plant,
        };
        // The firmware sets up USART0 in its first instructions; bytes before that are lost.
        uno.wait("the boot", Duration::from_secs(10), |p| match p {
            Pin::Time { t_ms } if t_ms >= 20 => Some(()),
            _ => None,
        });
        uno
    }

    fn control(&self, line: &str) {
        let mut s = self.stdin.lock().unwrap();
        writeln!(s, "{line}").unwrap();
        s.flush().unwrap();
    }

    /// The next pin report matching `pick`, within `wall` of wall time.
    fn wait<T>(&self, what: &str, wall: Duration, mut pick: impl FnMut(Pin) -> Option<T>) -> T {
        let t0 = Instant::now();
        while let Some(left) = wall.checked_sub(t0.elapsed()) {
            match self.pins.recv_timeout(left) {
                Ok(p) => {
                    if let Some(t) = pick(p) {
                        return t;
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => break,
                Err(mpsc::RecvTimeoutError::Disconnected) => panic!("the emulator stopped"),
            }
        }
        panic!("timed out waiting for {what}");
    }

    /// The board's clock now.
    fn now_ms(&self) -> u64 {
        while self.pins.try_recv().is_ok() {}
        self.control("time");
        self.wait("the time", Duration::from_secs(5), |p| match p {
            Pin::Now { t_ms } => Some(t_ms),
            _ => None,
        })
    }

    /// Stops the emulator; returns the firmware's stack high-water mark, bytes.
    fn stop(mut self) -> u32 {
        self.control("quit");
        let bytes = self.wait("the stack report", Duration::from_secs(10), |p| match p {
            Pin::Stack { bytes } => Some(bytes),
            _ => None,
        });
        let _ = self.child.wait();
        bytes
    }
}

macro_rules! uno {
    ($test:expr, $contact:expr) => {
        match artefacts($test) {
            Some((elf, sim)) => Uno::start(&elf, &sim, $contact),
            None => return,
        }
    };
}

#[test]
fn pulses() {
    assert_eq!(command_of_pulse(1500), 90);
    assert_eq!(command_of_pulse(2000), 180);
    assert_eq!(command_of_pulse(1000), 0);
    assert_eq!(command_of_pulse(1167), 30);
    assert_eq!(command_of_pulse(0), 90);
    assert_eq!(command_of_pulse(20_000), 90);
}

/// `exograsp link probe` on the emulated Uno: versions, board, status, round-trip latency.
#[test]
fn probe_reports_an_arduino_uno() {
    let uno = uno!("probe_reports_an_arduino_uno", None);
    let out = Command::new(EXE)
        .args([
            "link", "probe", &uno.pty, "--count", "20", "--format", "json",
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
    assert_eq!(v["board_id"], exograsp_protocol::board_id::ARDUINO_UNO);
    assert_eq!(v["adc_bits"], 10);
    assert_eq!(v["round_trips"], 20);
    assert!(common::has(&v["status"], "flags", "connected"));
    assert!(!common::has(&v["status"], "flags", "armed"));
    assert_eq!(v["status"]["servo_command"], 90);
    assert_eq!(
        v["status"]["fsr_adc"], FSR_REST_ADC,
        "A0 reads the emulator's voltage"
    );
    eprintln!(
        "emulated Uno round trip: median {} ms (min {}, max {})",
        v["rtt_ms"]["median"], v["rtt_ms"]["min"], v["rtt_ms"]["max"]
    );
    let out = Command::new(EXE)
        .args(["link", "probe", &uno.pty, "--count", "3"])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Arduino Uno"), "{text}");
    let stack = uno.stop();
    assert!(
        stack > 0 && stack < 2048 - 400,
        "stack high-water {stack} bytes"
    );
    eprintln!("emulated Uno stack high-water mark: {stack} bytes");
}

/// `exograsp run --mode button --actuator serial:PTY` closes the emulated glove: the host's
/// constant closing command reaches D9 as a pulse, the glove closes on the object, the FSR on
/// A0 rises, the firmware's force limit stops the servo, and the host holds.
#[test]
fn closed_loop_grasp_through_the_emulated_uno() {
    let uno = uno!("closed_loop_grasp_through_the_emulated_uno", Some(0.3));
    let dir = tempfile::tempdir().unwrap();
    let (mut run, log) = common::button_grasp_run(EXE, &uno.pty, 0.5, 8, dir.path());
    let out = run.output().unwrap();
    let records: Vec<serde_json::Value> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let events: Vec<&serde_json::Value> = records.iter().filter(|r| r["type"] == "event").collect();
    assert!(
        out.status.success(),
        "{}\n{events:#?}",
        String::from_utf8_lossy(&out.stderr)
    );
    let phases: Vec<String> = records
        .iter()
        .filter(|v| v["type"] == "event" && v["event"]["event"] == "mode")
        .map(|v| v["event"]["to"].as_str().unwrap().to_string())
        .collect();
    let closing = phases.iter().position(|p| p == "closing");
    let holding = phases.iter().position(|p| p == "holding");
    assert!(
        closing.is_some() && holding > closing,
        "closing then holding: {phases:?}"
    );
    let p = *uno.plant.lock().unwrap();
    // The host's constant-torque command (180) arrived as a 2000 µs pulse.
    assert!(p.max_pulse_us >= 1990, "{p:?}");
    // The glove touched the object and the firmware's 10 N limit on A0 stopped it.
    assert!(p.max_force_n > 5.0 && p.max_force_n < 12.0, "{p:?}");
    assert!(p.max_closure > 0.3, "{p:?}");
    // The run ends released: the glove is open again.
    assert!(p.closure < 0.05 && p.command <= SERVO_STOP, "{p:?}");
    let stack = uno.stop();
    assert!(
        stack > 0 && stack < 2048 - 400,
        "stack high-water {stack} bytes"
    );
    eprintln!(
        "closed loop on the emulated Uno: phases {phases:?}, peak force {:.1} N, stack high-water mark {stack} bytes",
        p.max_force_n
    );
}

/// The host vanishes mid-close: the firmware's heartbeat watchdog releases (pulse below 1500
/// µs on D9) within the watchdog time of the last host frame, on the board's clock.
#[test]
fn host_loss_releases_within_the_watchdog_time() {
    let uno = uno!("host_loss_releases_within_the_watchdog_time", None);
    let mut host = RawHost::open(&uno.pty);
    host.arm();
    host.request_ack(HostMessage::ServoCommand { command: 170 });
    uno.wait("a closing pulse", Duration::from_secs(5), |p| match p {
        Pin::Servo { pulse_us, .. } if pulse_us > 1500 => Some(()),
        _ => None,
    });
    host.request_ack(HostMessage::Heartbeat);
    let last_frame_ms = uno.now_ms();
    drop(host);
    let released_ms = uno.wait("the release pulse", Duration::from_secs(20), |p| match p {
        Pin::Servo { pulse_us, t_ms } if pulse_us < 1500 && pulse_us > 900 => Some(t_ms),
        _ => None,
    });
    let after = released_ms - last_frame_ms;
    eprintln!("last host frame acknowledged by board time {last_frame_ms} ms, release pulse at {released_ms} ms");
    assert!(
        (WATCHDOG_MS - 20..=WATCHDOG_MS + 30).contains(&after),
        "released {after} ms (board time) after the last host frame, watchdog {WATCHDOG_MS} ms"
    );
    // Then it stops at open.
    uno.wait("the stop at open", Duration::from_secs(20), |p| match p {
        Pin::Servo { pulse_us: 1500, .. } => Some(()),
        _ => None,
    });
    eprintln!("emulated Uno released {after} ms after the last host frame");
}

/// Garbage, truncated and bit-flipped servo frames on the line never move the servo (D9 stays
/// at the 1500 µs stop), and are counted; the release button on D3 overrides a valid close.
#[test]
fn garbage_never_actuates_and_the_release_pin_overrides() {
    let uno = uno!("garbage_never_actuates_and_the_release_pin_overrides", None);
    let mut host = RawHost::open(&uno.pty);
    host.arm();
    let mut x: u32 = 0x1234_5678;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        x
    };
    for round in 0..20u16 {
        let mut junk: Vec<u8> = (0..64).map(|_| rnd() as u8).collect();
        let mut frame = RawHost::frame(5000 + round, &HostMessage::ServoCommand { command: 170 });
        let bit = rnd() as usize % ((frame.len() - 2) * 8);
        frame[1 + bit / 8] ^= 1 << (bit % 8);
        junk.extend_from_slice(&frame);
        let whole = RawHost::frame(6000 + round, &HostMessage::ServoCommand { command: 170 });
        junk.extend_from_slice(&whole[..whole.len() / 2]);
        junk.push(0);
        host.write(&junk);
        host.request_ack(HostMessage::Heartbeat);
    }
    let s = host.status();
    assert_eq!(s.servo_command, 90, "{s:?}");
    let c = s.counters;
    assert!(c.crc_errors + c.framing_errors + c.malformed >= 20, "{c:?}");
    while let Ok(p) = uno.pins.try_recv() {
        if let Pin::Servo { pulse_us, .. } = p {
            assert!(pulse_us <= 1500, "garbage moved the servo: {pulse_us} µs");
        }
    }
    assert!(uno.plant.lock().unwrap().max_pulse_us <= 1500);

    // A valid close moves it; the release button (D3 to ground) stops it and refuses closes.
    host.request_ack(HostMessage::ServoCommand { command: 170 });
    uno.wait("a closing pulse", Duration::from_secs(5), |p| match p {
        Pin::Servo { pulse_us, .. } if pulse_us > 1500 => Some(()),
        _ => None,
    });
    uno.control("release 1");
    uno.wait("the stop", Duration::from_secs(5), |p| match p {
        Pin::Servo { pulse_us, .. } if pulse_us <= 1500 => Some(()),
        _ => None,
    });
    let s = host.status();
    assert!(
        s.has_flag(exograsp_protocol::flags::RELEASE_BUTTON),
        "{s:?}"
    );
    assert!(!s.has_flag(exograsp_protocol::flags::ARMED), "{s:?}");
    let seq = host.send(HostMessage::ServoCommand { command: 170 });
    host.wait("the refusal", |r| match r {
        BoardMessage::Nak { seq: q, .. } if *q == seq => Some(()),
        BoardMessage::Ack { seq: q } if *q == seq => panic!("close accepted with release held"),
        _ => None,
    });
}
