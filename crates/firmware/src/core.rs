//! The glove firmware core: every safety rule that must hold without the host.
//!
//! Pure state machine: bytes from the host go into [`GloveCore::receive`], sensor samples into
//! [`GloveCore::step`], which returns the servo command to apply. Time is an argument (`now_ms`,
//! monotonic milliseconds), so the core is deterministic and tested with a fake clock.
//!
//! Safety rules:
//! 1. Starts disarmed and released (servo at [`SERVO_STOP`], closure estimate "open").
//! 2. Arms only on an explicit `Arm` inside a session (after the `Hello` handshake) with a live
//!    heartbeat (a `Heartbeat` within `heartbeat_timeout_ms`) and the release button up.
//! 3. Heartbeat watchdog: no fresh valid host frame for `heartbeat_timeout_ms` → the session ends,
//!    the board releases and disarms, and latches [`faults::HEARTBEAT_LOST`] until re-armed.
//! 4. Servo: commands are clamped to `servo_min..=servo_max`; accelerations are slew-limited to
//!    `slew_per_s` (steps back towards stop from the closing side are immediate); closing stops
//!    at the `close_limit_permille` travel limit of the closure estimate, releasing stops at open;
//!    servo commands closer than `min_command_interval_ms` are refused.
//! 5. The FSR is sampled with the dead zone. Sensor faults (see [`crate::fsr`]): open (low rail
//!    for `fsr_fault_ms`), short (high rail for `fsr_short_ms`: **disarms and releases**), stuck
//!    (unchanged while closing), impossible jump (latched until re-armed). While any of them is
//!    active no contact is reported and closing is refused (the servo stops; opening works).
//! 9. Force limit: while closing, the reading predicted `fsr_lead_ms` ahead slows the close
//!    linearly over the last `fsr_slow_band_adc` counts below `fsr_limit_adc` and stops it there
//!    ([`flags::AT_FORCE_LIMIT`]), whatever the host commands.
//! 10. A frozen board that resumes (no step or byte for longer than the watchdog window) ends
//!     the session first: it releases, disarms, latches [`faults::HEARTBEAT_LOST`] and ignores
//!     the commands queued during the freeze (they are answered `NotConnected`); the closure
//!     estimate integrates at most one watchdog window of the old command (a hardware watchdog
//!     stops the PWM on a real board).
//! 6. Buttons are debounced; the release / e-stop button releases (and by default disarms) even
//!    with the host gone, and while held every close (servo command, arm) is refused.
//! 7. Duplicated and reordered host frames (by sequence number) are ignored; corrupt frames are
//!    counted and ignored. None of them can actuate or feed the watchdog.
//! 8. A new session (`Hello`) starts disarmed: a host that reconnects cannot inherit an arm.
//!
//! The closure estimate integrates the command in force over time (dead reckoning: command 180
//! for `full_travel_ms` closes fully); the continuous-rotation servo gives no position feedback.
//! At power-up the glove is assumed open.

use exograsp_protocol::{
    encode_frame, faults, flags, BoardConfig, BoardHello, BoardMessage, DecodeError, Frame,
    FrameDecoder, HostMessage, LinkCounters, NakReason, QueryKind, Status, MAX_WIRE_FRAME,
    PROTOCOL_VERSION, SERVO_MAX, SERVO_STOP,
};

use crate::config::{FirmwareConfig, FIRMWARE_VERSION};
use crate::debounce::Debouncer;
use crate::fsr::{FsrMonitor, Rail};

/// Where the board's encoded frames go (the UART on a board, the pty in `virtual-mcu`).
pub trait FrameSink {
    /// Sends one complete wire frame (delimiters included).
    fn send_frame(&mut self, bytes: &[u8]);
}

/// One sample of the board's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Inputs {
    /// Raw FSR ADC reading.
    pub fsr_adc: u16,
    /// Raw (undebounced) grasp button level, `true` = pressed.
    pub grasp_button: bool,
    /// Raw (undebounced) release / e-stop button level, `true` = pressed.
    pub release_button: bool,
}

/// What the servo is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Motion {
    /// Following the host's command (`target`).
    Hold,
    /// Driving the release command until the estimate is open plus the overrun time.
    Releasing { open_since_ms: Option<u64> },
    /// Released and stopped.
    Open,
}

/// Full closure in micro-per-mille (the estimate's internal unit).
const FULL_UPM: i64 = 1_000_000;

/// The firmware core. See the module documentation for its rules.
pub struct GloveCore {
    cfg: FirmwareConfig,
    decoder: FrameDecoder<HostMessage>,
    tx_seq: u16,
    connected: bool,
    last_host_seq: u16,
    last_rx_ms: u64,
    last_heartbeat_ms: Option<u64>,
    last_servo_ms: Option<u64>,
    armed: bool,
    motion: Motion,
    target: u8,
    output: u8,
    slew_credit_milli: u64,
    closure_upm: i64,
    at_close_limit: bool,
    at_force_limit: bool,
    last_step_ms: Option<u64>,
    last_status_ms: u64,
    now_ms: u64,
    faults: u16,
    counters: LinkCounters,
    grasp: Debouncer,
    release: Debouncer,
    fsr: FsrMonitor,
}

fn bump(c: &mut u16) {
    *c = c.saturating_add(1);
}

impl GloveCore {
    /// A core at power-up: disarmed, released, no session. An invalid `cfg.board` is replaced by
    /// [`BoardConfig::default`].
    pub fn new(mut cfg: FirmwareConfig) -> Self {
        if cfg.board.validate().is_err() {
            cfg.board = BoardConfig::default();
        }
        Self {
            cfg,
            decoder: FrameDecoder::new(),
            tx_seq: 0,
            connected: false,
            last_host_seq: 0,
            last_rx_ms: 0,
            last_heartbeat_ms: None,
            last_servo_ms: None,
            armed: false,
            motion: Motion::Open,
            target: SERVO_STOP,
            output: SERVO_STOP,
            slew_credit_milli: 0,
            closure_upm: 0,
            at_close_limit: false,
            at_force_limit: false,
            last_step_ms: None,
            last_status_ms: 0,
            now_ms: 0,
            faults: 0,
            counters: LinkCounters::default(),
            grasp: Debouncer::default(),
            release: Debouncer::default(),
            fsr: FsrMonitor::default(),
        }
    }

    /// The configuration in force.
    pub fn config(&self) -> &FirmwareConfig {
        &self.cfg
    }

    /// Whether host servo commands are accepted.
    pub fn is_armed(&self) -> bool {
        self.armed
    }

    /// The servo command in force.
    pub fn servo_output(&self) -> u8 {
        self.output
    }

    /// Closure estimate in per-mille of the mechanical range (0 = open).
    pub fn closure_permille(&self) -> u16 {
        (self.closure_upm / 1000) as u16
    }

    /// Bad-frame counters.
    pub fn counters(&self) -> LinkCounters {
        self.counters
    }

    /// Feeds bytes received from the host at `now_ms`; answers go to `tx`.
    pub fn receive(&mut self, bytes: &[u8], now_ms: u64, tx: &mut impl FrameSink) {
        self.now_ms = self.now_ms.max(now_ms);
        // Bytes queued during a freeze must not revive an expired session.
        self.expire_session_if_stale();
        for &b in bytes {
            match self.decoder.push(b) {
                None => {}
                Some(Ok(frame)) => self.handle_frame(frame, tx),
                Some(Err(e)) => self.count_error(e),
            }
        }
    }

    fn count_error(&mut self, e: DecodeError) {
        match e {
            DecodeError::Crc => bump(&mut self.counters.crc_errors),
            DecodeError::Message(_) => bump(&mut self.counters.malformed),
            _ => bump(&mut self.counters.framing_errors),
        }
    }

    fn send(&mut self, message: &BoardMessage, tx: &mut impl FrameSink) {
        let mut buf = [0u8; MAX_WIRE_FRAME];
        if let Ok(n) = encode_frame(self.tx_seq, message, &mut buf) {
            self.tx_seq = self.tx_seq.wrapping_add(1);
            tx.send_frame(&buf[..n]);
        }
    }

    fn nak(&mut self, seq: u16, reason: NakReason, tx: &mut impl FrameSink) {
        if reason == NakReason::RateLimited {
            bump(&mut self.counters.rate_limited);
        } else {
            bump(&mut self.counters.rejected);
        }
        self.send(&BoardMessage::Nak { seq, reason }, tx);
    }

    fn hello(&self, in_reply_to: u16) -> BoardMessage {
        BoardMessage::Hello(BoardHello {
            in_reply_to,
            protocol_version: PROTOCOL_VERSION,
            firmware_version: FIRMWARE_VERSION,
            adc_bits: self.cfg.adc_bits,
            board_id: self.cfg.board_id,
        })
    }

    fn heartbeat_live(&self) -> bool {
        self.last_heartbeat_ms.is_some_and(|t| {
            self.now_ms.saturating_sub(t) < u64::from(self.cfg.board.heartbeat_timeout_ms)
        })
    }

    fn begin_release(&mut self) {
        self.target = SERVO_STOP;
        if self.motion == Motion::Hold || self.closure_upm > 0 {
            self.motion = Motion::Releasing {
                open_since_ms: None,
            };
        }
    }

    fn disarm_and_release(&mut self) {
        self.armed = false;
        self.begin_release();
    }

    /// The heartbeat watchdog: no fresh valid host frame for `heartbeat_timeout_ms` ends the
    /// session (release, disarm, latch `HEARTBEAT_LOST` if it was armed or holding).
    fn expire_session_if_stale(&mut self) {
        let timeout = u64::from(self.cfg.board.heartbeat_timeout_ms);
        if self.connected && self.now_ms.saturating_sub(self.last_rx_ms) >= timeout {
            self.connected = false;
            self.last_heartbeat_ms = None;
            if self.armed || self.motion == Motion::Hold {
                self.faults |= faults::HEARTBEAT_LOST;
            }
            self.disarm_and_release();
        }
    }

    fn fsr_blocks_closing(&self) -> bool {
        self.faults
            & (faults::FSR_OPEN | faults::FSR_SHORT | faults::FSR_STUCK | faults::FSR_IMPLAUSIBLE)
            != 0
    }

    fn handle_frame(&mut self, frame: Frame<HostMessage>, tx: &mut impl FrameSink) {
        let now = self.now_ms;
        let seq = frame.seq;
        if let HostMessage::Hello { protocol_version } = frame.message {
            if protocol_version != PROTOCOL_VERSION {
                self.nak(seq, NakReason::VersionMismatch, tx);
                return;
            }
            // A new session starts disarmed: the new host cannot know what the old one commanded.
            if self.armed {
                self.disarm_and_release();
            }
            self.connected = true;
            self.last_host_seq = seq;
            self.last_rx_ms = now;
            self.last_status_ms = now;
            let hello = self.hello(seq);
            self.send(&hello, tx);
            return;
        }
        if !self.connected {
            self.nak(seq, NakReason::NotConnected, tx);
            return;
        }
        let ahead = seq.wrapping_sub(self.last_host_seq);
        if ahead == 0 {
            bump(&mut self.counters.duplicates);
            return;
        }
        if ahead >= 0x8000 {
            bump(&mut self.counters.stale);
            return;
        }
        if ahead > 1 {
            self.counters.dropped = self.counters.dropped.saturating_add(ahead - 1);
        }
        self.last_host_seq = seq;
        self.last_rx_ms = now;
        let release_held = self.release.is_down();
        match frame.message {
            HostMessage::Hello { .. } => {}
            HostMessage::Heartbeat => {
                self.last_heartbeat_ms = Some(now);
                self.send(&BoardMessage::Ack { seq }, tx);
            }
            HostMessage::Arm => {
                if release_held {
                    self.nak(seq, NakReason::EstopActive, tx);
                } else if !self.heartbeat_live() {
                    self.nak(seq, NakReason::NoHeartbeat, tx);
                } else {
                    self.armed = true;
                    self.faults &=
                        !(faults::HEARTBEAT_LOST | faults::ESTOP | faults::FSR_IMPLAUSIBLE);
                    self.send(&BoardMessage::Ack { seq }, tx);
                }
            }
            HostMessage::Disarm => {
                self.disarm_and_release();
                self.send(&BoardMessage::Ack { seq }, tx);
            }
            HostMessage::Release => {
                self.begin_release();
                self.send(&BoardMessage::Ack { seq }, tx);
            }
            HostMessage::ServoCommand { command } => {
                let min_gap = u64::from(self.cfg.board.min_command_interval_ms);
                if command > SERVO_MAX {
                    self.nak(seq, NakReason::OutOfRange, tx);
                } else if !self.armed {
                    self.nak(seq, NakReason::NotArmed, tx);
                } else if release_held {
                    self.nak(seq, NakReason::EstopActive, tx);
                } else if self
                    .last_servo_ms
                    .is_some_and(|t| now.saturating_sub(t) < min_gap)
                {
                    self.nak(seq, NakReason::RateLimited, tx);
                } else {
                    self.last_servo_ms = Some(now);
                    self.target = command.clamp(self.cfg.board.servo_min, self.cfg.board.servo_max);
                    self.motion = Motion::Hold;
                    self.send(&BoardMessage::Ack { seq }, tx);
                }
            }
            HostMessage::SetConfig(config) => {
                if config.validate().is_err() {
                    self.nak(seq, NakReason::BadConfig, tx);
                } else {
                    self.cfg.board = config;
                    self.target = self.target.clamp(config.servo_min, config.servo_max);
                    self.send(
                        &BoardMessage::Config {
                            in_reply_to: seq,
                            config,
                        },
                        tx,
                    );
                }
            }
            HostMessage::Query(QueryKind::Status) => {
                let status = BoardMessage::Status(self.status());
                self.send(&status, tx);
            }
            HostMessage::Query(QueryKind::Config) => {
                let config = BoardMessage::Config {
                    in_reply_to: seq,
                    config: self.cfg.board,
                };
                self.send(&config, tx);
            }
            HostMessage::Query(QueryKind::Hello) => {
                let hello = self.hello(seq);
                self.send(&hello, tx);
            }
        }
    }

    /// Advances the core to `now_ms` with a fresh sample of the inputs; returns the servo command
    /// to apply now (0–180, 90 = stop). Periodic status frames go to `tx`.
    pub fn step(&mut self, now_ms: u64, inputs: &Inputs, tx: &mut impl FrameSink) -> u8 {
        let now = now_ms.max(self.now_ms);
        self.now_ms = now;
        let b = self.cfg.board;
        // A gap longer than the watchdog window is a freeze: integrate at most that window.
        let dt_ms = self
            .last_step_ms
            .map_or(0, |t| now.saturating_sub(t))
            .min(u64::from(b.heartbeat_timeout_ms));
        self.last_step_ms = Some(now);

        // Closure estimate: integrate the command that was in force over the last interval.
        let speed = i64::from(self.output) - i64::from(SERVO_STOP);
        let delta = speed * FULL_UPM * dt_ms as i64 / (90 * i64::from(b.full_travel_ms.max(1)));
        self.closure_upm = (self.closure_upm + delta).clamp(0, FULL_UPM);

        // Buttons.
        self.grasp.update(inputs.grasp_button, now, b.debounce_ms);
        if self
            .release
            .update(inputs.release_button, now, b.debounce_ms)
            == Some(true)
        {
            self.faults |= faults::ESTOP;
            if b.release_button_disarms {
                self.armed = false;
            }
            self.begin_release();
        }
        if self.release.is_down() && self.motion == Motion::Hold {
            self.begin_release();
        }

        // FSR.
        let closing = self.output > SERVO_STOP;
        self.fsr.update(
            inputs.fsr_adc,
            now,
            &self.cfg,
            closing,
            self.closure_permille(),
        );
        let was_short = self.faults & faults::FSR_SHORT != 0;
        self.faults &= !(faults::FSR_OPEN | faults::FSR_SHORT | faults::FSR_STUCK);
        match self.fsr.fault() {
            Some(Rail::Low) => self.faults |= faults::FSR_OPEN,
            Some(Rail::High) => self.faults |= faults::FSR_SHORT,
            None => {}
        }
        if self.fsr.stuck() {
            self.faults |= faults::FSR_STUCK;
        }
        if self.fsr.jumped() {
            self.faults |= faults::FSR_IMPLAUSIBLE;
        }
        if !was_short && self.faults & faults::FSR_SHORT != 0 {
            // A shorted sensor reads as maximum force: nothing it says can be trusted.
            self.disarm_and_release();
        }

        // Heartbeat watchdog.
        self.expire_session_if_stale();

        // Desired command.
        let close_limit_upm = i64::from(b.close_limit_permille) * 1000;
        self.at_close_limit = false;
        self.at_force_limit = false;
        let fsr_blocks = self.fsr_blocks_closing();
        let desired = match self.motion {
            Motion::Open => SERVO_STOP,
            Motion::Releasing { open_since_ms } => {
                if self.closure_upm == 0 {
                    let since = open_since_ms.unwrap_or(now);
                    if now.saturating_sub(since) >= u64::from(b.release_overrun_ms) {
                        self.motion = Motion::Open;
                        SERVO_STOP
                    } else {
                        self.motion = Motion::Releasing {
                            open_since_ms: Some(since),
                        };
                        b.release_command
                    }
                } else {
                    b.release_command
                }
            }
            Motion::Hold => {
                let t = self.target.clamp(b.servo_min, b.servo_max);
                if t > SERVO_STOP && self.closure_upm >= close_limit_upm {
                    self.at_close_limit = true;
                    SERVO_STOP
                } else if t > SERVO_STOP && fsr_blocks {
                    SERVO_STOP
                } else if t > SERVO_STOP && self.cfg.fsr_limit_adc > 0 {
                    self.force_limited(t)
                } else if t < SERVO_STOP && self.closure_upm == 0 {
                    SERVO_STOP
                } else {
                    t
                }
            }
        };
        let desired = desired.clamp(b.servo_min, b.servo_max);

        // Slew: stopping a close is immediate, every acceleration is rate limited.
        if self.output > SERVO_STOP && desired < self.output {
            self.output = desired.max(SERVO_STOP);
        }
        if self.output == desired {
            self.slew_credit_milli = 0;
        } else {
            self.slew_credit_milli += u64::from(b.slew_per_s) * dt_ms;
            let steps = (self.slew_credit_milli / 1000).min(180) as u8;
            self.slew_credit_milli %= 1000;
            self.output = if desired > self.output {
                self.output.saturating_add(steps).min(desired)
            } else {
                self.output.saturating_sub(steps).max(desired)
            };
        }

        if self.connected
            && b.status_period_ms != 0
            && now.saturating_sub(self.last_status_ms) >= u64::from(b.status_period_ms)
        {
            self.last_status_ms = now;
            let status = BoardMessage::Status(self.status());
            self.send(&status, tx);
        }
        self.output
    }

    /// A closing command `t` under the force limit: stop at the limit (on the predicted
    /// reading), slowed linearly over the band below it (at least 1/10 of the speed).
    fn force_limited(&mut self, t: u8) -> u8 {
        let limit = u32::from(self.cfg.fsr_limit_adc);
        let pred = self.fsr.predicted_adc(self.cfg.fsr_lead_ms);
        if pred >= limit {
            self.at_force_limit = true;
            return SERVO_STOP;
        }
        let band = u32::from(self.cfg.fsr_slow_band_adc);
        let speed = u32::from(t - SERVO_STOP);
        if band == 0 || pred + band <= limit {
            return t;
        }
        let scaled = (speed * (limit - pred) / band)
            .max(speed.div_ceil(10))
            .max(1);
        SERVO_STOP + scaled.min(speed) as u8
    }

    /// The current status.
    pub fn status(&self) -> Status {
        let mut f = 0u16;
        let mut set = |bit: u16, on: bool| {
            if on {
                f |= bit;
            }
        };
        set(flags::CONNECTED, self.connected);
        set(flags::ARMED, self.armed);
        set(
            flags::RELEASING,
            matches!(self.motion, Motion::Releasing { .. }),
        );
        set(flags::OPEN, self.motion == Motion::Open);
        set(flags::GRASP_BUTTON, self.grasp.is_down());
        set(flags::RELEASE_BUTTON, self.release.is_down());
        set(flags::FSR_CONTACT, self.fsr.contact());
        set(flags::AT_CLOSE_LIMIT, self.at_close_limit);
        set(flags::AT_FORCE_LIMIT, self.at_force_limit);
        let servo_target = match self.motion {
            Motion::Hold => self.target,
            Motion::Releasing { .. } if self.output != SERVO_STOP || self.closure_upm > 0 => {
                self.cfg.board.release_command
            }
            _ => SERVO_STOP,
        };
        Status {
            last_host_seq: self.last_host_seq,
            uptime_ms: self.now_ms as u32,
            flags: f,
            faults: self.faults,
            servo_command: self.output,
            servo_target,
            closure_permille: self.closure_permille(),
            fsr_adc: self.fsr.adc(),
            counters: self.counters,
        }
    }
}
