//! The glove node (`exograsp node glove --actuator serial:PORT`) and the host's remote glove
//! (`exograsp run --actuator zenoh[:KEYEXPR]`).
//!
//! The node owns the board's serial link ([`exograsp_link::GloveLink`]). The host sends a
//! [`Command`] at every control step on `KEYEXPR/command` (the servo command, arm / release
//! requests; each one is also the host's heartbeat) and holds a liveliness token
//! `KEYEXPR/alive/host/<zid>`; the node publishes the board's status as [`GloveStatus`] on
//! `KEYEXPR/status` every [`STATUS_PERIOD`] and holds `KEYEXPR/alive/glove/<zid>`.
//!
//! When the host goes away — its token ends (the process died, the link closed) or no command
//! arrived for [`HOST_TIMEOUT`] — the node releases the glove on the board and ignores servo
//! commands until the host arms it again. The board's own watchdog stays the last line (a node
//! that dies stops the serial heartbeats).
//!
//! The servo command also goes to ROS 2 as `sensor_msgs/msg/JointState`
//! (`<namespace>/glove/servo_command`, joint `exograsp_glove_servo`, position = the command).

use std::time::Duration;

use exograsp_protocol::{decode_frame, encode_frame, BoardMessage, Status, MAX_WIRE_FRAME};

/// A command without a successor for this long means the host is gone.
pub const HOST_TIMEOUT: Duration = Duration::from_millis(250);
/// The node publishes the board's status this often.
pub const STATUS_PERIOD: Duration = Duration::from_millis(20);

/// Command flag: the board should be armed.
pub const CMD_ARM: u8 = 1;
/// Command flag: release the glove now.
pub const CMD_RELEASE: u8 = 2;

/// Host → glove node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Command {
    /// The host's sequence number, from 1.
    pub seq: u64,
    /// Servo command, 0..=180 (90 = stop).
    pub servo: u8,
    /// [`CMD_ARM`], [`CMD_RELEASE`].
    pub flags: u8,
    /// Host time of sending, ns since the Unix epoch.
    pub sent_ns: i64,
    /// Publication time of the newest depth frame the host had, ns since the Unix epoch (0:
    /// none) — for the frame → command latency.
    pub frame_published_ns: i64,
}

const CMD_MAGIC: &[u8; 4] = b"EXGC";
const STATUS_MAGIC: &[u8; 4] = b"EXGS";
const CMD_LEN: usize = 4 + 8 + 1 + 1 + 8 + 8;

fn get<const N: usize>(b: &[u8], at: usize) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&b[at..at + N]);
    a
}

impl Command {
    /// Little endian: magic `EXGC`, seq, servo, flags, sent, frame published.
    pub fn encode(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(CMD_LEN);
        b.extend_from_slice(CMD_MAGIC);
        b.extend_from_slice(&self.seq.to_le_bytes());
        b.push(self.servo);
        b.push(self.flags);
        b.extend_from_slice(&self.sent_ns.to_le_bytes());
        b.extend_from_slice(&self.frame_published_ns.to_le_bytes());
        b
    }

    /// Decodes a command; a wrong length, magic or servo value is an error.
    pub fn decode(b: &[u8]) -> Result<Command, String> {
        if b.len() != CMD_LEN || &b[..4] != CMD_MAGIC {
            return Err(format!(
                "glove command: expected {CMD_LEN} bytes starting `EXGC`, got {} bytes",
                b.len()
            ));
        }
        let c = Command {
            seq: u64::from_le_bytes(get(b, 4)),
            servo: b[12],
            flags: b[13],
            sent_ns: i64::from_le_bytes(get(b, 14)),
            frame_published_ns: i64::from_le_bytes(get(b, 22)),
        };
        if c.servo > 180 {
            return Err(format!("glove command: servo {} outside 0..=180", c.servo));
        }
        if c.flags & !(CMD_ARM | CMD_RELEASE) != 0 {
            return Err(format!("glove command: unknown flags {:#04x}", c.flags));
        }
        Ok(c)
    }
}

/// Glove node → host: the board's last status and the node's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GloveStatus {
    /// The node's sequence number.
    pub seq: u64,
    /// The last host command the node took.
    pub last_command_seq: u64,
    /// The node holds the glove released because the host went away.
    pub host_lost: bool,
    /// The serial link is up.
    pub link_connected: bool,
    /// Age of the board status when published, ms.
    pub board_age_ms: u32,
    /// The board's status, as it came over the serial link.
    pub board: Status,
}

const STATUS_HEAD: usize = 4 + 8 + 8 + 1 + 1 + 4;

impl GloveStatus {
    /// Little endian: magic `EXGS`, seq, last command seq, host lost, link connected, board age,
    /// then the board's status as one frame of the serial protocol (`exograsp_protocol`, COBS
    /// with its CRC-16), its sequence number the low 16 bits of `seq`.
    pub fn encode(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(STATUS_HEAD + MAX_WIRE_FRAME);
        b.extend_from_slice(STATUS_MAGIC);
        b.extend_from_slice(&self.seq.to_le_bytes());
        b.extend_from_slice(&self.last_command_seq.to_le_bytes());
        b.push(u8::from(self.host_lost));
        b.push(u8::from(self.link_connected));
        b.extend_from_slice(&self.board_age_ms.to_le_bytes());
        let mut wire = [0u8; MAX_WIRE_FRAME];
        // A status always fits a frame (the protocol's own messages).
        let n = encode_frame(
            self.seq as u16,
            &BoardMessage::Status(self.board),
            &mut wire,
        )
        .unwrap_or(0);
        b.extend_from_slice(&wire[..n]);
        b
    }

    /// Decodes a status; a broken board frame (CRC, framing) is an error.
    pub fn decode(b: &[u8]) -> Result<GloveStatus, String> {
        if b.len() < STATUS_HEAD + 2 || &b[..4] != STATUS_MAGIC {
            return Err(format!(
                "glove status: expected at least {} bytes starting `EXGS`, got {} bytes",
                STATUS_HEAD + 2,
                b.len()
            ));
        }
        let flag = |at: usize| match b[at] {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(format!("glove status: byte {at}: expected 0 or 1, got {v}")),
        };
        let wire = &b[STATUS_HEAD..];
        if wire[0] != 0 || wire[wire.len() - 1] != 0 {
            return Err("glove status: the board frame is not delimited by zero bytes".into());
        }
        let frame = decode_frame::<BoardMessage>(&wire[1..wire.len() - 1])
            .map_err(|e| format!("glove status: the board frame: {e:?}"))?;
        let BoardMessage::Status(board) = frame.message else {
            return Err(format!(
                "glove status: expected the board's status, got {:?}",
                frame.message
            ));
        };
        Ok(GloveStatus {
            seq: u64::from_le_bytes(get(b, 4)),
            last_command_seq: u64::from_le_bytes(get(b, 12)),
            host_lost: flag(20)?,
            link_connected: flag(21)?,
            board_age_ms: u32::from_le_bytes(get(b, 22)),
            board,
        })
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    proptest! {
        #[test]
        fn commands_round_trip(seq in any::<u64>(), servo in 0u8..=180, flags in 0u8..4, a in any::<i64>(), b in any::<i64>()) {
            let c = Command { seq, servo, flags, sent_ns: a, frame_published_ns: b };
            prop_assert_eq!(Command::decode(&c.encode()).unwrap(), c);
        }

        #[test]
        fn statuses_round_trip(seq in any::<u64>(), up in any::<u32>(), fl in any::<u16>(), fa in any::<u16>(),
                               sc in 0u8..=180, lost in any::<bool>(), cl in 0u16..=1000) {
            let board = Status { last_host_seq: 3, uptime_ms: up, flags: fl, faults: fa, servo_command: sc,
                servo_target: sc, closure_permille: cl, fsr_adc: cl / 2, counters: Default::default() };
            let g = GloveStatus { seq, last_command_seq: seq / 2, host_lost: lost, link_connected: !lost,
                board_age_ms: 12, board };
            match GloveStatus::decode(&g.encode()) {
                Ok(d) => prop_assert_eq!(d, g),
                // The protocol refuses what a board never sends; then so does the status.
                Err(e) => prop_assert!(e.contains("board frame"), "{}", e),
            }
        }
    }

    #[test]
    fn bad_messages_are_refused() {
        let c = Command {
            seq: 1,
            servo: 90,
            flags: 0,
            sent_ns: 0,
            frame_published_ns: 0,
        };
        let mut b = c.encode();
        b[12] = 200;
        assert!(Command::decode(&b).unwrap_err().contains("outside 0..=180"));
        b[12] = 90;
        b[13] = 8;
        assert!(Command::decode(&b).unwrap_err().contains("unknown flags"));
        assert!(Command::decode(&b[..10]).is_err());
        assert!(GloveStatus::decode(b"EXGS").is_err());
        let board = Status {
            last_host_seq: 1,
            uptime_ms: 1000,
            flags: 0,
            faults: 0,
            servo_command: 90,
            servo_target: 90,
            closure_permille: 0,
            fsr_adc: 0,
            counters: Default::default(),
        };
        let g = GloveStatus {
            seq: 5,
            last_command_seq: 4,
            host_lost: false,
            link_connected: true,
            board_age_ms: 3,
            board,
        };
        let mut b = g.encode();
        assert_eq!(GloveStatus::decode(&b).unwrap(), g);
        let n = b.len();
        b[n - 3] ^= 0x55;
        assert!(GloveStatus::decode(&b).unwrap_err().contains("board frame"));
    }
}
