//! Actuators the loop drives: the simulated glove (`sim`), the serial link to the glove's
//! microcontroller (`serial:PORT`) and a glove node over Zenoh (`zenoh[:KEYEXPR][?OPTIONS]`,
//! feature `zenoh`).
//!
//! Per loop step: [`Actuator::sense`] (the state at this step's time) → controller →
//! [`Actuator::actuate`] (the command holds until the next step). [`Actuator::release`] is the
//! shutdown path of every exit (end of stream, stop, error): it opens the glove and stops the
//! servo, outside the controller.

use std::time::{Duration, Instant};

use exograsp_control::glove_sim::{GloveSim, GloveSimConfig, SimObject};
use exograsp_control::servo::SERVO_STOP;
use exograsp_control::ActuatorStatus;
use exograsp_link::{GloveLink, LinkConfig, LinkError};
use exograsp_protocol::{flags, NakReason};

/// Object extents used for contact when no detection gave one, mm (a banana, the paper's
/// example object: 190 × 60 × 36 mm).
pub const DEFAULT_OBJECT_EXTENT_MM: [f64; 3] = [190.0, 60.0, 36.0];

/// What the actuator reports at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// For the controller (heartbeat, closure, enabled); `None` if no status has arrived yet.
    pub status: Option<ActuatorStatus>,
    /// FSR reading, ADC counts.
    pub fsr_adc: Option<u16>,
    /// Contact force, N, if the actuator knows it (simulator).
    pub contact_force_n: Option<f64>,
    /// The board's fault bits (`exograsp_protocol::faults`) from its last status (0: none, or
    /// an actuator without them).
    pub board_faults: u16,
    /// The actuator's own report of a release: `Some(true)` releasing or open, `Some(false)`
    /// holding / following commands, `None` unknown (the simulated glove).
    pub release_confirmed: Option<bool>,
    /// The closure is measured at every step (the simulated glove), not an estimate integrated
    /// from the commands (the board's dead reckoning).
    pub closure_measured: bool,
}

/// Result of the shutdown release.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Released {
    /// The glove reached the open position.
    pub open: bool,
    /// Closure at the end, if measured.
    pub closure: Option<f64>,
    /// Time the release took, s (simulated time for the simulator).
    pub took_s: f64,
}

/// A glove actuator.
pub trait Actuator {
    /// For messages and the log.
    fn describe(&self) -> String;
    /// The state at loop time `now_s`.
    fn sense(&mut self, now_s: f64) -> anyhow::Result<Reading>;
    /// Applies a servo command (0..=180, 90 = stop) from `now_s` on.
    fn actuate(&mut self, command: u8, now_s: f64) -> anyhow::Result<()>;
    /// The object about to be grasped (for simulated contact); `None` = no object in the hand.
    fn set_object(&mut self, extent_mm: Option<[f64; 3]>);
    /// Whether loop time must be real time.
    fn needs_real_time(&self) -> bool;
    /// The frame this step's command answers (a network actuator passes it on, for the frame →
    /// command latency); called before [`Actuator::actuate`] in steps with a new frame.
    fn on_frame(&mut self, _frame_number: u64) {}
    /// Opens the glove and stops the servo (every exit path). `now_s` is the loop time.
    fn release(&mut self, now_s: f64) -> anyhow::Result<Released>;
}

/// Which actuator a run drives (`--actuator`).
#[derive(Debug, Clone, PartialEq)]
pub enum ActuatorSpec {
    /// The simulated glove.
    Sim(GloveSimConfig),
    /// The glove's microcontroller on this serial port (e.g. the pty of `exograsp virtual-mcu`).
    Serial(String),
    /// A glove node (`exograsp node glove`) over Zenoh.
    #[cfg(feature = "zenoh")]
    Zenoh {
        /// The glove node's key expression (`KEYEXPR/command`, `KEYEXPR/status`).
        key: String,
        /// Endpoints, scouting, timeouts.
        config: exograsp_net::NetConfig,
    },
}

/// Default key expression of `--actuator zenoh`.
pub const DEFAULT_ZENOH_GLOVE_KEY: &str = "exograsp/glove";

impl ActuatorSpec {
    /// Parses `sim`, `serial:PORT` or `zenoh[:KEYEXPR][?OPTIONS]`.
    pub fn parse(spec: &str) -> Result<ActuatorSpec, String> {
        if spec == "zenoh" || spec.starts_with("zenoh:") || spec.starts_with("zenoh?") {
            #[cfg(feature = "zenoh")]
            {
                let (key, config) =
                    exograsp_net::session::parse_spec("--actuator", spec, DEFAULT_ZENOH_GLOVE_KEY)
                        .map_err(|e| e.to_string())?;
                return Ok(ActuatorSpec::Zenoh { key, config });
            }
            #[cfg(not(feature = "zenoh"))]
            return Err(format!(
                "--actuator {spec}: a glove node needs the `zenoh` feature (cargo build -p \
                 exograsp --features zenoh)"
            ));
        }
        match spec.strip_prefix("serial:") {
            Some(port) if !port.is_empty() => Ok(ActuatorSpec::Serial(port.to_string())),
            _ if spec == "sim" => Ok(ActuatorSpec::Sim(GloveSimConfig::default())),
            _ => Err(format!(
                "--actuator: expected `sim` or `serial:PORT` (e.g. serial:/dev/ttyACM0), got `{spec}`"
            )),
        }
    }

    /// Whether the actuator runs in real time only (no simulated time).
    pub fn needs_real_time(&self) -> bool {
        !matches!(self, ActuatorSpec::Sim(_))
    }

    /// As given on the command line.
    pub fn describe(&self) -> String {
        match self {
            ActuatorSpec::Sim(_) => "sim".into(),
            ActuatorSpec::Serial(p) => format!("serial:{p}"),
            #[cfg(feature = "zenoh")]
            ActuatorSpec::Zenoh { key, config } => format!("zenoh:{key} ({})", config.describe()),
        }
    }

    /// Opens the actuator (for the serial link: the handshake, then arming the board).
    pub fn open(&self) -> anyhow::Result<Box<dyn Actuator>> {
        Ok(match self {
            ActuatorSpec::Sim(cfg) => Box::new(SimActuator::new(cfg.clone())),
            ActuatorSpec::Serial(port) => Box::new(SerialActuator::open(port)?),
            #[cfg(feature = "zenoh")]
            ActuatorSpec::Zenoh { key, config } => Box::new(ZenohActuator::open(key, config)?),
        })
    }
}

/// The simulated glove ([`GloveSim`]), advanced to each step's time.
pub struct SimActuator {
    glove: GloveSim,
    command: u8,
    last_s: Option<f64>,
}

impl SimActuator {
    /// An open glove, no object.
    pub fn new(cfg: GloveSimConfig) -> Self {
        Self {
            glove: GloveSim::new(cfg),
            command: SERVO_STOP,
            last_s: None,
        }
    }

    fn reading(&self) -> Reading {
        let s = self.glove.status();
        Reading {
            status: Some(s.actuator()),
            fsr_adc: Some(s.fsr_adc),
            contact_force_n: Some(s.contact_force_n),
            board_faults: 0,
            release_confirmed: None,
            closure_measured: true,
        }
    }
}

/// Servo command the shutdown release drives the simulated glove with (full speed opening).
const SIM_RELEASE_COMMAND: u8 = 0;
/// The shutdown release gives up after this long, s.
const RELEASE_TIMEOUT_S: f64 = 5.0;
/// Closure at or below which the glove counts as open.
const OPEN_CLOSURE: f64 = 0.01;

impl Actuator for SimActuator {
    fn describe(&self) -> String {
        "sim (simulated glove)".into()
    }

    fn sense(&mut self, now_s: f64) -> anyhow::Result<Reading> {
        let dt = self.last_s.map_or(0.0, |t| (now_s - t).max(0.0));
        self.last_s = Some(now_s);
        if dt > 0.0 {
            self.glove.step(dt, self.command);
        }
        Ok(self.reading())
    }

    fn actuate(&mut self, command: u8, _now_s: f64) -> anyhow::Result<()> {
        self.command = command;
        Ok(())
    }

    fn set_object(&mut self, extent_mm: Option<[f64; 3]>) {
        let ap = self.glove.config().open_aperture_mm;
        self.glove
            .set_object(extent_mm.map(|e| SimObject::from_extent_mm(e, ap)));
    }

    fn needs_real_time(&self) -> bool {
        false
    }

    fn release(&mut self, now_s: f64) -> anyhow::Result<Released> {
        let _ = self.sense(now_s)?;
        let dt = 0.01;
        let mut took = 0.0;
        while self.glove.status().closure > OPEN_CLOSURE && took < RELEASE_TIMEOUT_S {
            self.glove.step(dt, SIM_RELEASE_COMMAND);
            took += dt;
        }
        // Let the servo lag settle at stop.
        self.command = SERVO_STOP;
        self.glove.step(0.2, SERVO_STOP);
        self.last_s = Some(now_s + took + 0.2);
        let c = self.glove.status().closure;
        Ok(Released {
            open: c <= OPEN_CLOSURE,
            closure: Some(c),
            took_s: took + 0.2,
        })
    }
}

/// What a board's status (`None`: none has arrived yet) tells the controller; `reachable`: the
/// path to the board is up (always for a direct serial link; a glove node says whether its link
/// is up and whether it follows the host).
fn board_reading(status: Option<&exograsp_protocol::Status>, reachable: bool) -> Reading {
    let Some(s) = status else {
        return Reading {
            status: None,
            fsr_adc: None,
            contact_force_n: None,
            board_faults: 0,
            release_confirmed: None,
            closure_measured: false,
        };
    };
    Reading {
        // The board's uptime changes with every status it sends: a live heartbeat.
        status: Some(ActuatorStatus {
            heartbeat: s.uptime_ms,
            closure: Some(f64::from(s.closure_permille) / 1000.0),
            enabled: s.has_flag(flags::ARMED) && s.has_flag(flags::CONNECTED) && reachable,
        }),
        fsr_adc: Some(s.fsr_adc),
        contact_force_n: None,
        board_faults: s.faults,
        release_confirmed: Some(
            s.has_flag(flags::RELEASING) || s.has_flag(flags::OPEN) || s.servo_command < SERVO_STOP,
        ),
        // The board's closure is dead reckoning from its commands.
        closure_measured: false,
    }
}

/// Servo commands are sent when they change, and otherwise at least this often (the board also
/// needs them as a sign of life; the link's heartbeat covers the rest).
const SERIAL_RESEND: Duration = Duration::from_millis(50);
/// The board refuses servo commands closer than its `min_command_interval_ms` (10 ms default).
const SERIAL_MIN_GAP: Duration = Duration::from_millis(12);

/// The glove's microcontroller over the serial link ([`GloveLink`]): armed after the
/// handshake, released and disarmed on exit.
pub struct SerialActuator {
    link: Option<GloveLink>,
    path: String,
    last_sent: Option<(u8, Instant)>,
    rate_limited: u64,
}

impl SerialActuator {
    /// Opens the port, does the handshake and arms the board.
    pub fn open(path: &str) -> anyhow::Result<Self> {
        let link = GloveLink::open(path, LinkConfig::default())
            .map_err(|e| anyhow::anyhow!("--actuator serial:{path}: {e}"))?;
        link.arm()
            .map_err(|e| anyhow::anyhow!("--actuator serial:{path}: arming the board: {e}"))?;
        Ok(Self {
            link: Some(link),
            path: path.to_string(),
            last_sent: None,
            rate_limited: 0,
        })
    }

    fn link(&self) -> anyhow::Result<&GloveLink> {
        self.link
            .as_ref()
            .ok_or_else(|| anyhow::anyhow!("serial:{}: the link is closed", self.path))
    }
}

impl Actuator for SerialActuator {
    fn describe(&self) -> String {
        format!("serial:{}", self.path)
    }

    fn sense(&mut self, _now_s: f64) -> anyhow::Result<Reading> {
        let link = self.link()?;
        Ok(board_reading(
            link.status().map(|(s, _age)| s).as_ref(),
            true,
        ))
    }

    fn actuate(&mut self, command: u8, _now_s: f64) -> anyhow::Result<()> {
        let now = Instant::now();
        let due = match self.last_sent {
            None => true,
            Some((c, t)) => {
                let since = now.duration_since(t);
                since >= SERIAL_MIN_GAP && (c != command || since >= SERIAL_RESEND)
            }
        };
        if !due {
            return Ok(());
        }
        match self.link()?.send_servo(command) {
            Ok(()) => {
                self.last_sent = Some((command, now));
                Ok(())
            }
            Err(LinkError::Refused {
                reason: NakReason::RateLimited,
                ..
            }) => {
                self.rate_limited += 1;
                Ok(())
            }
            Err(e) => Err(anyhow::anyhow!("serial:{}: {e}", self.path)),
        }
    }

    fn set_object(&mut self, _extent_mm: Option<[f64; 3]>) {}

    fn needs_real_time(&self) -> bool {
        true
    }

    fn release(&mut self, _now_s: f64) -> anyhow::Result<Released> {
        let start = Instant::now();
        let Some(link) = self.link.take() else {
            anyhow::bail!("serial:{}: the link is closed", self.path);
        };
        let released = link.release();
        let mut open = false;
        let mut closure = None;
        while start.elapsed() < Duration::from_secs_f64(RELEASE_TIMEOUT_S) {
            if let Some((s, _)) = link.status() {
                closure = Some(f64::from(s.closure_permille) / 1000.0);
                if s.has_flag(flags::OPEN) {
                    open = true;
                    break;
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        // Disarming also releases on the board; close() disarms and stops the I/O thread.
        link.close();
        released.map_err(|e| anyhow::anyhow!("serial:{}: release: {e}", self.path))?;
        Ok(Released {
            open,
            closure,
            took_s: start.elapsed().as_secs_f64(),
        })
    }
}

impl Drop for SerialActuator {
    fn drop(&mut self) {
        // Best effort on paths that did not release (a panic): disarm = release on the board.
        if let Some(link) = self.link.take() {
            let _ = link.release();
            link.close();
        }
    }
}

/// A glove node over Zenoh ([`exograsp_net::glove_node::RemoteGlove`]): every step sends the servo
/// command with the arm request (the host's heartbeat too); the board's status comes back from
/// the node. A node that stops answering leaves the last status in place — its heartbeat stops
/// changing, which the supervisor's actuator watchdog sees.
#[cfg(feature = "zenoh")]
pub struct ZenohActuator {
    glove: exograsp_net::glove_node::RemoteGlove,
    /// Publication time of the newest frame this loop answered, ns since the Unix epoch.
    frame_published_ns: i64,
}

#[cfg(feature = "zenoh")]
impl ZenohActuator {
    /// Opens the session and waits for the glove node's first status.
    pub fn open(key: &str, config: &exograsp_net::NetConfig) -> anyhow::Result<Self> {
        Ok(Self {
            glove: exograsp_net::glove_node::RemoteGlove::open(key, config)?,
            frame_published_ns: 0,
        })
    }
}

#[cfg(feature = "zenoh")]
impl Actuator for ZenohActuator {
    fn describe(&self) -> String {
        format!("zenoh:{} (glove node)", self.glove.key())
    }

    fn sense(&mut self, _now_s: f64) -> anyhow::Result<Reading> {
        // The node's own state counts too: a node that released for a lost host is not enabled.
        Ok(match self.glove.status() {
            Some((s, _at)) => board_reading(Some(&s.board), s.link_connected && !s.host_lost),
            None => board_reading(None, false),
        })
    }

    fn actuate(&mut self, command: u8, _now_s: f64) -> anyhow::Result<()> {
        self.glove.send(
            command,
            exograsp_net::glove::CMD_ARM,
            self.frame_published_ns,
        )
    }

    fn on_frame(&mut self, frame_number: u64) {
        if let Some(ns) = exograsp_net::camera::published_ns_of(frame_number) {
            self.frame_published_ns = ns;
        }
    }

    fn set_object(&mut self, _extent_mm: Option<[f64; 3]>) {}

    fn needs_real_time(&self) -> bool {
        true
    }

    fn release(&mut self, _now_s: f64) -> anyhow::Result<Released> {
        let start = Instant::now();
        let mut open = false;
        let mut closure = None;
        while start.elapsed() < Duration::from_secs_f64(RELEASE_TIMEOUT_S) {
            self.glove.send(
                SERVO_STOP,
                exograsp_net::glove::CMD_RELEASE,
                self.frame_published_ns,
            )?;
            if let Some((s, _)) = self.glove.status() {
                closure = Some(f64::from(s.board.closure_permille) / 1000.0);
                if s.board.has_flag(flags::OPEN) {
                    open = true;
                    break;
                }
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(Released {
            open,
            closure,
            took_s: start.elapsed().as_secs_f64(),
        })
    }
}
