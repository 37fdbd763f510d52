//! Shared by the end-to-end link tests: a raw host that frames every message by hand.
#![allow(dead_code)] // each test binary uses a part of it

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use exograsp_link::serialport::{self, SerialPort};
use exograsp_protocol::{
    encode_frame, BoardMessage, FrameDecoder, HostMessage, QueryKind, Status, MAX_WIRE_FRAME,
    PROTOCOL_VERSION,
};

/// Whether the JSON list `v[key]` holds `name`.
pub fn has(v: &serde_json::Value, key: &str, name: &str) -> bool {
    v[key]
        .as_array()
        .is_some_and(|a| a.iter().any(|x| x == name))
}

/// A raw host: frames by hand, so the test controls every byte and sequence number.
pub struct RawHost {
    pub port: Box<dyn SerialPort>,
    pub decoder: FrameDecoder<BoardMessage>,
    pub seq: u16,
}

impl RawHost {
    pub fn open(path: &str) -> Self {
        let port = serialport::new(path, 115_200)
            .timeout(Duration::from_millis(5))
            .open()
            .expect("open the pty");
        Self {
            port,
            decoder: FrameDecoder::new(),
            seq: 1000,
        }
    }

    pub fn frame(seq: u16, m: &HostMessage) -> Vec<u8> {
        let mut buf = [0u8; MAX_WIRE_FRAME];
        let n = encode_frame(seq, m, &mut buf).unwrap();
        buf[..n].to_vec()
    }

    pub fn write(&mut self, bytes: &[u8]) {
        self.port.write_all(bytes).unwrap();
        self.port.flush().unwrap();
    }

    pub fn next_seq(&mut self) -> u16 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    pub fn send(&mut self, m: HostMessage) -> u16 {
        let seq = self.next_seq();
        self.write(&Self::frame(seq, &m));
        seq
    }

    /// Reads board frames until `pick` returns something, or panics after 2 s.
    pub fn wait<T>(&mut self, what: &str, mut pick: impl FnMut(&BoardMessage) -> Option<T>) -> T {
        let t0 = Instant::now();
        let mut buf = [0u8; 256];
        while t0.elapsed() < Duration::from_secs(2) {
            let n = match self.port.read(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
                Err(e) => panic!("read: {e}"),
            };
            for &b in &buf[..n] {
                if let Some(Ok(f)) = self.decoder.push(b) {
                    if let Some(t) = pick(&f.message) {
                        return t;
                    }
                }
            }
        }
        panic!("timed out waiting for {what}");
    }

    pub fn request_ack(&mut self, m: HostMessage) {
        let seq = self.send(m);
        self.wait("an ack", |r| match r {
            BoardMessage::Ack { seq: s } if *s == seq => Some(()),
            BoardMessage::Nak { seq: s, reason } if *s == seq => panic!("{m:?} refused: {reason}"),
            _ => None,
        });
    }

    pub fn hello(&mut self) {
        let seq = self.send(HostMessage::Hello {
            protocol_version: PROTOCOL_VERSION,
        });
        self.wait("the hello", |r| match r {
            BoardMessage::Hello(h) if h.in_reply_to == seq => Some(()),
            _ => None,
        });
    }

    pub fn status(&mut self) -> Status {
        let seq = self.send(HostMessage::Query(QueryKind::Status));
        self.wait("a status", |r| match r {
            BoardMessage::Status(s) if s.last_host_seq == seq => Some(*s),
            _ => None,
        })
    }

    pub fn arm(&mut self) {
        self.hello();
        self.request_ack(HostMessage::Heartbeat);
        self.request_ack(HostMessage::Arm);
    }
}

/// `exograsp run --mode button --arm --actuator serial:PORT` with a scripted grasp press at
/// `press_s` (let go 0.2 s later), for `duration_s`, logging to `dir/run.jsonl`; returns the
/// command (stdin closed) and the log's path.
pub fn button_grasp_run(
    exe: &str,
    port: &str,
    press_s: f64,
    duration_s: u32,
    dir: &Path,
) -> (Command, PathBuf) {
    let script = dir.join("grasp.csv");
    std::fs::write(
        &script,
        format!(
            "{press_s},grasp_button,1\n{},grasp_button,0\n",
            press_s + 0.2
        ),
    )
    .unwrap();
    let log = dir.join("run.jsonl");
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--mode", "button", "--arm", "--actuator"])
        .arg(format!("serial:{port}"))
        .args([
            "--duration-s",
            &duration_s.to_string(),
            "--quiet",
            "--script",
        ])
        .arg(&script)
        .arg("--log")
        .arg(&log)
        .stdin(Stdio::null());
    (cmd, log)
}
