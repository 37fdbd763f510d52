//! The messages exchanged between the host and the glove's microcontroller.
//!
//! Servo commands follow the paper's convention (Eq. 9, $S_{t+1}$): a continuous-rotation command
//! in 0–180 where [`SERVO_STOP`] = 90 keeps the motor stationary, values above 90 turn it forward
//! (closing the glove) and values below 90 turn it backwards (releasing).

use core::fmt;

use crate::wire::{PayloadError, Reader, Writer};

/// Protocol version carried in the [`HostMessage::Hello`] / [`BoardMessage::Hello`] handshake.
/// Peers with different versions refuse to talk.
pub const PROTOCOL_VERSION: u8 = 1;

/// Servo command that keeps the motor stationary (the paper's $S_{t+1} = 90$).
pub const SERVO_STOP: u8 = 90;
/// Largest servo command (full speed forward, closing).
pub const SERVO_MAX: u8 = 180;

/// Board identifiers reported in [`BoardHello::board_id`].
pub mod board_id {
    /// The firmware core running on a pseudo-terminal (`exograsp virtual-mcu`).
    pub const VIRTUAL: u8 = 0;
    /// An ESP32-C3 board (`esp-hal`).
    pub const ESP32C3: u8 = 1;
    /// An Arduino Uno class board.
    pub const ARDUINO_UNO: u8 = 2;
}

/// Run-time configuration of the board, sent with [`HostMessage::SetConfig`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardConfig {
    /// Smallest servo command the board will output (travel limit on the release side, ≤ 90).
    pub servo_min: u8,
    /// Largest servo command the board will output (speed limit on the closing side, ≥ 90).
    pub servo_max: u8,
    /// Slew-rate limit on the servo command, in command units per second (accelerations only;
    /// steps towards 90 from the closing side are immediate).
    pub slew_per_s: u16,
    /// Heartbeat watchdog: with no valid host frame for this long the board releases and disarms.
    pub heartbeat_timeout_ms: u16,
    /// Servo commands closer together than this are refused ([`NakReason::RateLimited`]).
    pub min_command_interval_ms: u16,
    /// Servo command driven while releasing (< 90: backwards).
    pub release_command: u8,
    /// Closure travel limit in per-mille of the mechanical range (estimate); closing stops there.
    pub close_limit_permille: u16,
    /// Time the glove takes from open to fully closed at full speed (command 180); calibrates the
    /// closure estimate.
    pub full_travel_ms: u16,
    /// Extra time the release command keeps running after the estimate reaches "open", to absorb
    /// estimate drift.
    pub release_overrun_ms: u16,
    /// FSR dead zone in ADC counts (the paper's Δ5): readings within this of the rest reading are
    /// not contact.
    pub fsr_dead_zone: u16,
    /// FSR reading with no pressure (ADC counts).
    pub fsr_rest_adc: u16,
    /// Period of the unsolicited [`BoardMessage::Status`] stream (0 = only on query).
    pub status_period_ms: u16,
    /// Button debounce time: a level must be stable this long to count.
    pub debounce_ms: u8,
    /// Whether the release button also disarms (e-stop semantics: the host must re-arm).
    pub release_button_disarms: bool,
}

impl Default for BoardConfig {
    fn default() -> Self {
        Self {
            servo_min: 0,
            servo_max: 180,
            slew_per_s: 1800,
            heartbeat_timeout_ms: 500,
            min_command_interval_ms: 10,
            release_command: 30,
            close_limit_permille: 950,
            full_travel_ms: 2000,
            release_overrun_ms: 300,
            fsr_dead_zone: 5,
            fsr_rest_adc: 0,
            status_period_ms: 50,
            debounce_ms: 20,
            release_button_disarms: true,
        }
    }
}

/// A [`BoardConfig`] field out of its allowed range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigError {
    /// The field's name.
    pub field: &'static str,
    /// What the field must satisfy.
    pub expected: &'static str,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "board config field `{}` must be {}",
            self.field, self.expected
        )
    }
}

impl BoardConfig {
    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |field, expected| Err(ConfigError { field, expected });
        if self.servo_min > SERVO_STOP {
            return err("servo_min", "<= 90");
        }
        if self.servo_max < SERVO_STOP || self.servo_max > SERVO_MAX {
            return err("servo_max", "in 90..=180");
        }
        if self.release_command >= SERVO_STOP || self.release_command < self.servo_min {
            return err("release_command", "< 90 and >= servo_min");
        }
        if self.slew_per_s == 0 {
            return err("slew_per_s", "> 0");
        }
        if !(20..=10_000).contains(&self.heartbeat_timeout_ms) {
            return err("heartbeat_timeout_ms", "in 20..=10000");
        }
        if self.min_command_interval_ms > 1000 {
            return err("min_command_interval_ms", "<= 1000");
        }
        if self.close_limit_permille == 0 || self.close_limit_permille > 1000 {
            return err("close_limit_permille", "in 1..=1000");
        }
        if self.full_travel_ms < 100 {
            return err("full_travel_ms", ">= 100");
        }
        if self.status_period_ms != 0 && self.status_period_ms < 5 {
            return err("status_period_ms", "0 or >= 5");
        }
        Ok(())
    }

    fn write(&self, w: &mut Writer<'_>) -> Result<(), PayloadError> {
        w.u8(self.servo_min)?;
        w.u8(self.servo_max)?;
        w.u16(self.slew_per_s)?;
        w.u16(self.heartbeat_timeout_ms)?;
        w.u16(self.min_command_interval_ms)?;
        w.u8(self.release_command)?;
        w.u16(self.close_limit_permille)?;
        w.u16(self.full_travel_ms)?;
        w.u16(self.release_overrun_ms)?;
        w.u16(self.fsr_dead_zone)?;
        w.u16(self.fsr_rest_adc)?;
        w.u16(self.status_period_ms)?;
        w.u8(self.debounce_ms)?;
        w.u8(u8::from(self.release_button_disarms))
    }

    fn read(r: &mut Reader<'_>) -> Result<Self, PayloadError> {
        Ok(Self {
            servo_min: r.u8()?,
            servo_max: r.u8()?,
            slew_per_s: r.u16()?,
            heartbeat_timeout_ms: r.u16()?,
            min_command_interval_ms: r.u16()?,
            release_command: r.u8()?,
            close_limit_permille: r.u16()?,
            full_travel_ms: r.u16()?,
            release_overrun_ms: r.u16()?,
            fsr_dead_zone: r.u16()?,
            fsr_rest_adc: r.u16()?,
            status_period_ms: r.u16()?,
            debounce_ms: r.u8()?,
            release_button_disarms: read_bool(r)?,
        })
    }
}

fn read_bool(r: &mut Reader<'_>) -> Result<bool, PayloadError> {
    match r.u8()? {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(PayloadError),
    }
}

/// What a [`HostMessage::Query`] asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QueryKind {
    /// A [`BoardMessage::Status`] now.
    Status,
    /// The [`BoardMessage::Config`] in force.
    Config,
    /// The [`BoardMessage::Hello`] (versions) again.
    Hello,
}

/// Host → board messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HostMessage {
    /// Version handshake; starts a session (resets the board's sequence window). Answered with
    /// [`BoardMessage::Hello`], or [`NakReason::VersionMismatch`].
    Hello {
        /// The host's [`PROTOCOL_VERSION`].
        protocol_version: u8,
    },
    /// Servo command 0–180 (90 = stop); only while armed.
    ServoCommand {
        /// The command (the paper's $S_{t+1}$).
        command: u8,
    },
    /// Arm: accept servo commands. Needs a live heartbeat and no e-stop.
    Arm,
    /// Disarm and release.
    Disarm,
    /// Release (open the glove); stays armed.
    Release,
    /// Keeps the board's watchdog fed.
    Heartbeat,
    /// Replace the board configuration (validated by the board).
    SetConfig(BoardConfig),
    /// Ask for a status, the configuration or the versions.
    Query(QueryKind),
}

/// Why the board refused a host frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NakReason {
    /// No handshake yet (or the watchdog ended the session): send [`HostMessage::Hello`].
    NotConnected,
    /// The host's protocol version differs from the board's.
    VersionMismatch,
    /// Servo command while disarmed.
    NotArmed,
    /// Arm without a live heartbeat.
    NoHeartbeat,
    /// The release / e-stop button is held.
    EstopActive,
    /// Servo commands arrive faster than `min_command_interval_ms`.
    RateLimited,
    /// A value outside 0–180.
    OutOfRange,
    /// A [`BoardConfig`] failed validation.
    BadConfig,
}

impl NakReason {
    fn code(self) -> u8 {
        match self {
            Self::NotConnected => 1,
            Self::VersionMismatch => 2,
            Self::NotArmed => 3,
            Self::NoHeartbeat => 4,
            Self::EstopActive => 5,
            Self::RateLimited => 6,
            Self::OutOfRange => 7,
            Self::BadConfig => 8,
        }
    }

    fn from_code(code: u8) -> Result<Self, PayloadError> {
        Ok(match code {
            1 => Self::NotConnected,
            2 => Self::VersionMismatch,
            3 => Self::NotArmed,
            4 => Self::NoHeartbeat,
            5 => Self::EstopActive,
            6 => Self::RateLimited,
            7 => Self::OutOfRange,
            8 => Self::BadConfig,
            _ => return Err(PayloadError),
        })
    }
}

impl fmt::Display for NakReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NotConnected => "no session: handshake first",
            Self::VersionMismatch => "protocol version mismatch",
            Self::NotArmed => "board is disarmed",
            Self::NoHeartbeat => "no live heartbeat",
            Self::EstopActive => "release/e-stop button held",
            Self::RateLimited => "servo commands too frequent",
            Self::OutOfRange => "value out of range",
            Self::BadConfig => "invalid configuration",
        })
    }
}

/// The board's answer to the handshake.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardHello {
    /// Sequence number of the host frame this answers.
    pub in_reply_to: u16,
    /// The board's [`PROTOCOL_VERSION`].
    pub protocol_version: u8,
    /// Firmware version (major, minor, patch).
    pub firmware_version: [u8; 3],
    /// ADC resolution of the FSR input (10 on an Arduino Uno, 12 on an ESP32).
    pub adc_bits: u8,
    /// Which board ([`board_id`]).
    pub board_id: u8,
}

/// Status bits of [`Status::flags`].
pub mod flags {
    /// Session established (handshake done, watchdog not expired).
    pub const CONNECTED: u16 = 1 << 0;
    /// Armed: host servo commands are accepted.
    pub const ARMED: u16 = 1 << 1;
    /// The release motion is running.
    pub const RELEASING: u16 = 1 << 2;
    /// Released: the closure estimate is at "open" and the servo is stopped.
    pub const OPEN: u16 = 1 << 3;
    /// Debounced grasp button is down.
    pub const GRASP_BUTTON: u16 = 1 << 4;
    /// Debounced release / e-stop button is down.
    pub const RELEASE_BUTTON: u16 = 1 << 5;
    /// FSR reading above rest + dead zone (and the sensor is healthy).
    pub const FSR_CONTACT: u16 = 1 << 6;
    /// Closing is stopped at the travel limit.
    pub const AT_CLOSE_LIMIT: u16 = 1 << 7;
    /// Closing is stopped at the board's force limit (its FSR reading).
    pub const AT_FORCE_LIMIT: u16 = 1 << 8;
}

/// Fault bits of [`Status::faults`].
pub mod faults {
    /// The heartbeat watchdog expired; latched until the next successful arm.
    pub const HEARTBEAT_LOST: u16 = 1 << 0;
    /// FSR reading stuck at the low rail (sensor open / disconnected).
    pub const FSR_OPEN: u16 = 1 << 1;
    /// FSR reading stuck at the high rail (sensor shorted).
    pub const FSR_SHORT: u16 = 1 << 2;
    /// The release / e-stop button was pressed; latched until the next successful arm.
    pub const ESTOP: u16 = 1 << 3;
    /// FSR reading unchanged while the closure estimate moved (sensor stuck); closing refused.
    pub const FSR_STUCK: u16 = 1 << 4;
    /// FSR reading jumped impossibly between two samples; latched until the next successful arm.
    pub const FSR_IMPLAUSIBLE: u16 = 1 << 5;
}

/// The board's counters of bad and refused host frames (saturating).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkCounters {
    /// Frames whose CRC did not match.
    pub crc_errors: u16,
    /// Frames with bad COBS, too short, too long or with a wrong length byte.
    pub framing_errors: u16,
    /// Frames with a valid CRC but an unknown type or malformed payload.
    pub malformed: u16,
    /// Frames with the sequence number of the last accepted frame.
    pub duplicates: u16,
    /// Frames older than the last accepted one (reordered).
    pub stale: u16,
    /// Frames missing from the sequence (gaps).
    pub dropped: u16,
    /// Servo commands refused by the rate limit.
    pub rate_limited: u16,
    /// Valid frames refused with a [`BoardMessage::Nak`] for another reason.
    pub rejected: u16,
}

impl LinkCounters {
    /// All bad-frame counters added up (not rate-limited or rejected commands).
    pub fn bad_frames(&self) -> u32 {
        [
            self.crc_errors,
            self.framing_errors,
            self.malformed,
            self.duplicates,
            self.stale,
        ]
        .iter()
        .map(|&c| u32::from(c))
        .sum()
    }
}

/// The board's periodic (or queried) status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Status {
    /// Sequence number of the last host frame accepted (a query's answer has the query's).
    pub last_host_seq: u16,
    /// Board uptime in milliseconds (wraps after 49 days).
    pub uptime_ms: u32,
    /// [`flags`] bits.
    pub flags: u16,
    /// [`faults`] bits.
    pub faults: u16,
    /// Servo command in force (after limits and slew).
    pub servo_command: u8,
    /// Servo command requested (by the host, or by the release logic).
    pub servo_target: u8,
    /// Closure estimate, per-mille of the mechanical range (0 = open).
    pub closure_permille: u16,
    /// Raw FSR ADC reading.
    pub fsr_adc: u16,
    /// Bad-frame counters.
    pub counters: LinkCounters,
}

impl Status {
    /// Whether a [`flags`] bit is set.
    pub fn has_flag(&self, flag: u16) -> bool {
        self.flags & flag != 0
    }

    /// Whether a [`faults`] bit is set.
    pub fn has_fault(&self, fault: u16) -> bool {
        self.faults & fault != 0
    }
}

/// Board → host messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoardMessage {
    /// Versions (answer to [`HostMessage::Hello`] or a hello query).
    Hello(BoardHello),
    /// Status (periodic, or the answer to a status query).
    Status(Status),
    /// The host frame with this sequence number was accepted.
    Ack {
        /// The accepted frame's sequence number.
        seq: u16,
    },
    /// The host frame with this sequence number was refused.
    Nak {
        /// The refused frame's sequence number.
        seq: u16,
        /// Why.
        reason: NakReason,
    },
    /// The configuration in force (answer to a config query or a set-config).
    Config {
        /// Sequence number of the host frame this answers.
        in_reply_to: u16,
        /// The configuration.
        config: BoardConfig,
    },
}

/// Why a frame's content is not a message of the expected direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MessageError {
    /// No message has this type code (in this direction).
    UnknownType(u8),
    /// The payload does not fit the type's layout.
    BadPayload(u8),
}

/// A message type of one direction: its type code and payload layout.
pub trait Message: Sized {
    /// The type code byte.
    fn type_code(&self) -> u8;
    /// Writes the payload.
    fn write_payload(&self, w: &mut Writer<'_>) -> Result<(), PayloadError>;
    /// Parses a message from its type code and payload.
    fn read(type_code: u8, payload: &[u8]) -> Result<Self, MessageError>;
}

mod code {
    pub const H_HELLO: u8 = 0x01;
    pub const H_SERVO: u8 = 0x02;
    pub const H_ARM: u8 = 0x03;
    pub const H_DISARM: u8 = 0x04;
    pub const H_RELEASE: u8 = 0x05;
    pub const H_HEARTBEAT: u8 = 0x06;
    pub const H_SET_CONFIG: u8 = 0x07;
    pub const H_QUERY: u8 = 0x08;
    pub const B_HELLO: u8 = 0x81;
    pub const B_STATUS: u8 = 0x82;
    pub const B_ACK: u8 = 0x83;
    pub const B_NAK: u8 = 0x84;
    pub const B_CONFIG: u8 = 0x85;
}

fn parse<T>(
    type_code: u8,
    payload: &[u8],
    f: impl FnOnce(&mut Reader<'_>) -> Result<T, PayloadError>,
) -> Result<T, MessageError> {
    let mut r = Reader::new(payload);
    let v = f(&mut r).map_err(|_| MessageError::BadPayload(type_code))?;
    r.finish()
        .map_err(|_| MessageError::BadPayload(type_code))?;
    Ok(v)
}

impl Message for HostMessage {
    fn type_code(&self) -> u8 {
        match self {
            Self::Hello { .. } => code::H_HELLO,
            Self::ServoCommand { .. } => code::H_SERVO,
            Self::Arm => code::H_ARM,
            Self::Disarm => code::H_DISARM,
            Self::Release => code::H_RELEASE,
            Self::Heartbeat => code::H_HEARTBEAT,
            Self::SetConfig(_) => code::H_SET_CONFIG,
            Self::Query(_) => code::H_QUERY,
        }
    }

    fn write_payload(&self, w: &mut Writer<'_>) -> Result<(), PayloadError> {
        match self {
            Self::Hello { protocol_version } => w.u8(*protocol_version),
            Self::ServoCommand { command } => w.u8(*command),
            Self::Arm | Self::Disarm | Self::Release | Self::Heartbeat => Ok(()),
            Self::SetConfig(c) => c.write(w),
            Self::Query(k) => w.u8(match k {
                QueryKind::Status => 0,
                QueryKind::Config => 1,
                QueryKind::Hello => 2,
            }),
        }
    }

    fn read(t: u8, p: &[u8]) -> Result<Self, MessageError> {
        match t {
            code::H_HELLO => parse(t, p, |r| {
                Ok(Self::Hello {
                    protocol_version: r.u8()?,
                })
            }),
            code::H_SERVO => parse(t, p, |r| Ok(Self::ServoCommand { command: r.u8()? })),
            code::H_ARM => parse(t, p, |_| Ok(Self::Arm)),
            code::H_DISARM => parse(t, p, |_| Ok(Self::Disarm)),
            code::H_RELEASE => parse(t, p, |_| Ok(Self::Release)),
            code::H_HEARTBEAT => parse(t, p, |_| Ok(Self::Heartbeat)),
            code::H_SET_CONFIG => parse(t, p, |r| Ok(Self::SetConfig(BoardConfig::read(r)?))),
            code::H_QUERY => parse(t, p, |r| {
                Ok(Self::Query(match r.u8()? {
                    0 => QueryKind::Status,
                    1 => QueryKind::Config,
                    2 => QueryKind::Hello,
                    _ => return Err(PayloadError),
                }))
            }),
            other => Err(MessageError::UnknownType(other)),
        }
    }
}

impl Message for BoardMessage {
    fn type_code(&self) -> u8 {
        match self {
            Self::Hello(_) => code::B_HELLO,
            Self::Status(_) => code::B_STATUS,
            Self::Ack { .. } => code::B_ACK,
            Self::Nak { .. } => code::B_NAK,
            Self::Config { .. } => code::B_CONFIG,
        }
    }

    fn write_payload(&self, w: &mut Writer<'_>) -> Result<(), PayloadError> {
        match self {
            Self::Hello(h) => {
                w.u16(h.in_reply_to)?;
                w.u8(h.protocol_version)?;
                h.firmware_version.iter().try_for_each(|&b| w.u8(b))?;
                w.u8(h.adc_bits)?;
                w.u8(h.board_id)
            }
            Self::Status(s) => {
                w.u16(s.last_host_seq)?;
                w.u32(s.uptime_ms)?;
                w.u16(s.flags)?;
                w.u16(s.faults)?;
                w.u8(s.servo_command)?;
                w.u8(s.servo_target)?;
                w.u16(s.closure_permille)?;
                w.u16(s.fsr_adc)?;
                let c = &s.counters;
                [
                    c.crc_errors,
                    c.framing_errors,
                    c.malformed,
                    c.duplicates,
                    c.stale,
                    c.dropped,
                    c.rate_limited,
                    c.rejected,
                ]
                .iter()
                .try_for_each(|&v| w.u16(v))
            }
            Self::Ack { seq } => w.u16(*seq),
            Self::Nak { seq, reason } => {
                w.u16(*seq)?;
                w.u8(reason.code())
            }
            Self::Config {
                in_reply_to,
                config,
            } => {
                w.u16(*in_reply_to)?;
                config.write(w)
            }
        }
    }

    fn read(t: u8, p: &[u8]) -> Result<Self, MessageError> {
        match t {
            code::B_HELLO => parse(t, p, |r| {
                Ok(Self::Hello(BoardHello {
                    in_reply_to: r.u16()?,
                    protocol_version: r.u8()?,
                    firmware_version: [r.u8()?, r.u8()?, r.u8()?],
                    adc_bits: r.u8()?,
                    board_id: r.u8()?,
                }))
            }),
            code::B_STATUS => parse(t, p, |r| {
                Ok(Self::Status(Status {
                    last_host_seq: r.u16()?,
                    uptime_ms: r.u32()?,
                    flags: r.u16()?,
                    faults: r.u16()?,
                    servo_command: r.u8()?,
                    servo_target: r.u8()?,
                    closure_permille: r.u16()?,
                    fsr_adc: r.u16()?,
                    counters: LinkCounters {
                        crc_errors: r.u16()?,
                        framing_errors: r.u16()?,
                        malformed: r.u16()?,
                        duplicates: r.u16()?,
                        stale: r.u16()?,
                        dropped: r.u16()?,
                        rate_limited: r.u16()?,
                        rejected: r.u16()?,
                    },
                }))
            }),
            code::B_ACK => parse(t, p, |r| Ok(Self::Ack { seq: r.u16()? })),
            code::B_NAK => parse(t, p, |r| {
                Ok(Self::Nak {
                    seq: r.u16()?,
                    reason: NakReason::from_code(r.u8()?)?,
                })
            }),
            code::B_CONFIG => parse(t, p, |r| {
                Ok(Self::Config {
                    in_reply_to: r.u16()?,
                    config: BoardConfig::read(r)?,
                })
            }),
            other => Err(MessageError::UnknownType(other)),
        }
    }
}
