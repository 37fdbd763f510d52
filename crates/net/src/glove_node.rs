//! The glove node's loop ([`run_glove_node`]) and the host's [`RemoteGlove`] (feature
//! `zenoh`); the messages and the protocol are in [`crate::glove`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use exograsp_core::quantiles::Quantiles;
use exograsp_link::{GloveLink, LinkConfig, LinkError};
use exograsp_protocol::NakReason;
use zenoh::sample::SampleKind;
use zenoh::Wait;

use crate::glove::{Command, GloveStatus, CMD_ARM, CMD_RELEASE, HOST_TIMEOUT, STATUS_PERIOD};
use crate::now_unix_ns;
use crate::session::NetConfig;

/// The board refuses servo commands closer than its `min_command_interval_ms` (10 ms default).
const MIN_SERVO_GAP: Duration = Duration::from_millis(12);
/// An unchanged servo command is sent again this often.
const SERVO_RESEND: Duration = Duration::from_millis(50);

/// Latency of one frame → command path, measured at the glove node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLatency {
    /// The command's sequence number.
    pub seq: u64,
    /// Camera publication of the newest frame → command received by the glove node, ms.
    pub frame_to_node_ms: f64,
    /// Host sending → command received, ms.
    pub host_to_node_ms: f64,
}

/// What the glove node did, for its summary.
#[derive(Debug, Clone, Default)]
pub struct NodeReport {
    /// Commands received.
    pub commands: u64,
    /// Malformed commands.
    pub malformed: u64,
    /// Times the host went away.
    pub host_losses: u64,
    /// Servo commands the board refused for its rate limit.
    pub rate_limited: u64,
    /// Frame → node latencies, ms, one per new frame seen in the commands (constant memory).
    /// The camera node's clock stamps the frame and this node's clock the arrival, so across
    /// machines the figure is only as good as their clock synchronisation.
    pub frame_to_node_ms: Quantiles,
    /// Latencies that came out negative (the camera node's clock ahead of this node's), left
    /// out of `frame_to_node_ms`.
    pub negative_latencies: u64,
}

#[derive(Default)]
struct NodeState {
    last_command: Option<(Command, Instant)>,
    hosts: std::collections::BTreeSet<String>,
    host_left: bool,
    report: NodeReport,
    last_frame_ns: i64,
    pending: Vec<Command>,
}

/// Runs the glove node until `stop` is set: the serial link at `port`, the network by
/// `config`, the topics under `key`. Every exit releases the glove and closes the link.
pub fn run_glove_node(
    port: &str,
    key: &str,
    config: &NetConfig,
    stop: &AtomicBool,
    mut log: impl FnMut(&str),
) -> anyhow::Result<NodeReport> {
    crate::session::check_key(key)?;
    let link = GloveLink::open(port, LinkConfig::default())
        .map_err(|e| anyhow::anyhow!("--actuator serial:{port}: {e}"))?;
    let session = config.open()?;
    let zid = session.zid().to_string();
    let state = Arc::new(Mutex::new(NodeState::default()));
    let st = Arc::clone(&state);
    let _commands = session
        .declare_subscriber(format!("{key}/command"))
        .callback(move |sample| {
            let mut s = st.lock().unwrap_or_else(|e| e.into_inner());
            match Command::decode(&sample.payload().to_bytes()) {
                Ok(c) => {
                    s.report.commands += 1;
                    if c.frame_published_ns > s.last_frame_ns {
                        s.last_frame_ns = c.frame_published_ns;
                        let ms = (now_unix_ns() - c.frame_published_ns) as f64 / 1e6;
                        if ms < 0.0 {
                            s.report.negative_latencies += 1;
                        } else {
                            s.report.frame_to_node_ms.push(ms);
                        }
                    }
                    s.last_command = Some((c, Instant::now()));
                    s.pending.push(c);
                }
                Err(_) => s.report.malformed += 1,
            }
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribing to {key}/command: {e}"))?;
    let st = Arc::clone(&state);
    let _hosts = session
        .liveliness()
        .declare_subscriber(format!("{key}/alive/host/*"))
        .history(true)
        .callback(move |sample| {
            let who = sample.key_expr().as_str().to_string();
            let mut s = st.lock().unwrap_or_else(|e| e.into_inner());
            match sample.kind() {
                SampleKind::Put => {
                    s.hosts.insert(who);
                }
                SampleKind::Delete => {
                    s.hosts.remove(&who);
                    if s.hosts.is_empty() {
                        s.host_left = true;
                    }
                }
            }
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("watching the host's liveliness: {e}"))?;
    let status_pub = session
        .declare_publisher(format!("{key}/status"))
        .express(true)
        .wait()
        .map_err(|e| anyhow::anyhow!("declaring {key}/status: {e}"))?;
    let _alive = session
        .liveliness()
        .declare_token(format!("{key}/alive/glove/{zid}"))
        .wait()
        .map_err(|e| anyhow::anyhow!("declaring the glove node's token: {e}"))?;
    let mut ros = if config.ros {
        let mut node = crate::camera::RosNode::declare(&session, config, "exograsp_glove")?;
        Some((node.joint_publisher(&session)?, node))
    } else {
        None
    };
    log(&format!(
        "glove node: serial:{port}, {key}/command → board → {key}/status; {}",
        config.describe()
    ));

    let mut seq = 0u64;
    let mut host_lost = true;
    let mut armed_by_host = false;
    let mut last_sent: Option<(u8, Instant)> = None;
    let mut next_status = Instant::now();
    while !stop.load(Ordering::SeqCst) {
        let (pending, last, left) = {
            let mut s = state.lock().unwrap_or_else(|e| e.into_inner());
            let left = std::mem::take(&mut s.host_left);
            (std::mem::take(&mut s.pending), s.last_command, left)
        };
        let silent = last.is_none_or(|(_, at)| at.elapsed() >= HOST_TIMEOUT);
        if !host_lost && (left || silent) {
            host_lost = true;
            armed_by_host = false;
            state
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .report
                .host_losses += 1;
            log(if left {
                "glove node: the host went away (its token ended): releasing the glove"
            } else {
                "glove node: no host command within 250 ms: releasing the glove"
            });
            if let Err(e) = link.release() {
                log(&format!("glove node: release: {e}"));
            }
        }
        for c in pending {
            if c.flags & CMD_RELEASE != 0 {
                armed_by_host = false;
                if let Err(e) = link.release() {
                    log(&format!("glove node: release: {e}"));
                }
                continue;
            }
            if c.flags & CMD_ARM != 0 && !armed_by_host {
                match link.arm() {
                    Ok(()) => {
                        armed_by_host = true;
                        host_lost = false;
                        log("glove node: armed by the host");
                    }
                    Err(e) => log(&format!("glove node: arming: {e}")),
                }
            }
        }
        if let (false, true, Some((c, _))) = (host_lost, armed_by_host, last) {
            let now = Instant::now();
            let due = last_sent.is_none_or(|(s, t)| {
                let since = now.duration_since(t);
                since >= MIN_SERVO_GAP && (s != c.servo || since >= SERVO_RESEND)
            });
            if due {
                match link.send_servo(c.servo) {
                    Ok(()) => {
                        last_sent = Some((c.servo, now));
                        if let Some((joint, _)) = &mut ros {
                            if let Err(e) = joint.put_servo(c.servo) {
                                log(&format!("glove node: ROS 2 servo command: {e}"));
                            }
                        }
                    }
                    Err(LinkError::Refused {
                        reason: NakReason::RateLimited,
                        ..
                    }) => {
                        state
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .report
                            .rate_limited += 1
                    }
                    Err(e) => log(&format!("glove node: servo command: {e}")),
                }
            }
        }
        if Instant::now() >= next_status {
            next_status += STATUS_PERIOD;
            if let Some((s, age)) = link.status() {
                seq += 1;
                let last_seq = last.map_or(0, |(c, _)| c.seq);
                let g = GloveStatus {
                    seq,
                    last_command_seq: last_seq,
                    host_lost,
                    link_connected: link.is_connected(),
                    board_age_ms: age.as_millis().min(u128::from(u32::MAX)) as u32,
                    board: s,
                };
                if let Err(e) = status_pub.put(g.encode()).wait() {
                    log(&format!("glove node: publishing the status: {e}"));
                }
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let released = link.release();
    link.close();
    released.map_err(|e| anyhow::anyhow!("glove node: release on exit: {e}"))?;
    let report = state
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .report
        .clone();
    Ok(report)
}

/// The host's glove over the network.
pub struct RemoteGlove {
    _session: zenoh::Session,
    key: String,
    commands: zenoh::pubsub::Publisher<'static>,
    status: Arc<Mutex<Option<(GloveStatus, Instant)>>>,
    glove_present: Arc<AtomicBool>,
    _subs: (zenoh::pubsub::Subscriber<()>, zenoh::pubsub::Subscriber<()>),
    _alive: zenoh::liveliness::LivelinessToken,
    seq: u64,
}

impl RemoteGlove {
    /// Opens the session, waits (the peer timeout) for the glove node's first status.
    pub fn open(key: &str, config: &NetConfig) -> anyhow::Result<Self> {
        crate::session::check_key(key)?;
        let session = config.open()?;
        let zid = session.zid().to_string();
        let status = Arc::new(Mutex::new(None));
        let st = Arc::clone(&status);
        let status_sub = session
            .declare_subscriber(format!("{key}/status"))
            .callback(move |sample| {
                if let Ok(g) = GloveStatus::decode(&sample.payload().to_bytes()) {
                    *st.lock().unwrap_or_else(|e| e.into_inner()) = Some((g, Instant::now()));
                }
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("subscribing to {key}/status: {e}"))?;
        let present = Arc::new(AtomicBool::new(false));
        let p = Arc::clone(&present);
        let glove_sub = session
            .liveliness()
            .declare_subscriber(format!("{key}/alive/glove/*"))
            .history(true)
            .callback(move |sample| {
                p.store(sample.kind() == SampleKind::Put, Ordering::SeqCst);
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("watching the glove node's liveliness: {e}"))?;
        let commands = session
            .declare_publisher(format!("{key}/command"))
            .express(true)
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring {key}/command: {e}"))?;
        let alive = session
            .liveliness()
            .declare_token(format!("{key}/alive/host/{zid}"))
            .wait()
            .map_err(|e| anyhow::anyhow!("declaring the host's token: {e}"))?;
        let start = Instant::now();
        while status.lock().unwrap_or_else(|e| e.into_inner()).is_none() {
            if start.elapsed() >= config.peer_timeout() {
                anyhow::bail!(
                    "--actuator zenoh:{key}: no glove node status on `{key}/status` within {} ms \
                     ({}): is `exograsp node glove` running and reachable there?",
                    config.peer_timeout().as_millis(),
                    config.describe()
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(Self {
            _session: session,
            key: key.to_string(),
            commands,
            status,
            glove_present: present,
            _subs: (status_sub, glove_sub),
            _alive: alive,
            seq: 0,
        })
    }

    /// The key.
    pub fn key(&self) -> &str {
        &self.key
    }

    /// The newest status and when it arrived.
    pub fn status(&self) -> Option<(GloveStatus, Instant)> {
        *self.status.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Whether the glove node's token is alive.
    pub fn glove_present(&self) -> bool {
        self.glove_present.load(Ordering::SeqCst)
    }

    /// Sends a command (also the host's heartbeat); `frame_published_ns` is the publication
    /// time of the frame it answers (0: none).
    pub fn send(&mut self, servo: u8, flags: u8, frame_published_ns: i64) -> anyhow::Result<()> {
        self.seq += 1;
        let c = Command {
            seq: self.seq,
            servo,
            flags,
            sent_ns: now_unix_ns(),
            frame_published_ns,
        };
        self.commands
            .put(c.encode())
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh:{}: sending a command: {e}", self.key))
    }
}

/// The JointState publisher of the servo command.
pub struct JointPublisher {
    inner: crate::camera::RosPublisher,
}

impl JointPublisher {
    /// Publishes the servo command as the position of joint `exograsp_glove_servo`.
    pub fn put_servo(&mut self, servo: u8) -> anyhow::Result<()> {
        let m = crate::cdr::JointStateMsg {
            header: crate::cdr::Header {
                stamp: crate::cdr::Time::from_s(now_unix_ns() as f64 / 1e9),
                frame_id: String::new(),
            },
            name: vec!["exograsp_glove_servo".into()],
            position: vec![f64::from(servo)],
            velocity: vec![],
            effort: vec![],
        };
        self.inner.put(m.encode())
    }
}

impl crate::camera::RosNode {
    /// The servo command topic `<namespace>/glove/servo_command`.
    pub fn joint_publisher(&mut self, session: &zenoh::Session) -> anyhow::Result<JointPublisher> {
        Ok(JointPublisher {
            inner: self.publisher(session, "glove/servo_command", &crate::ros2::JOINT_STATE)?,
        })
    }
}
