//! The firmware core's safety rules, each driven with a fake clock.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use exograsp_firmware::{FirmwareConfig, FrameSink, GloveCore, Inputs};
use exograsp_protocol::{
    encode_frame, faults, flags, BoardConfig, BoardMessage, FrameDecoder, HostMessage, NakReason,
    QueryKind, Status, MAX_WIRE_FRAME, PROTOCOL_VERSION, SERVO_STOP,
};
use proptest::prelude::*;

#[derive(Default)]
struct Wire(Vec<u8>);
impl FrameSink for Wire {
    fn send_frame(&mut self, bytes: &[u8]) {
        self.0.extend_from_slice(bytes);
    }
}

struct Rig {
    core: GloveCore,
    wire: Wire,
    decoder: FrameDecoder<BoardMessage>,
    seq: u16,
    now: u64,
    inputs: Inputs,
    output: u8,
    max_output: u8,
}

impl Rig {
    fn new(board: BoardConfig) -> Self {
        let core = GloveCore::new(FirmwareConfig {
            board,
            ..FirmwareConfig::default()
        });
        Self {
            core,
            wire: Wire::default(),
            decoder: FrameDecoder::new(),
            seq: 100,
            now: 0,
            // An unloaded FSR: within the dead zone of the rest reading (a reading claiming
            // contact that never changes while the glove closes would be a stuck sensor).
            inputs: Inputs {
                fsr_adc: 3,
                ..Inputs::default()
            },
            output: SERVO_STOP,
            max_output: SERVO_STOP,
        }
    }

    fn frame(seq: u16, m: &HostMessage) -> Vec<u8> {
        let mut buf = [0u8; MAX_WIRE_FRAME];
        let n = encode_frame(seq, m, &mut buf).unwrap();
        buf[..n].to_vec()
    }

    fn replies(&mut self) -> Vec<BoardMessage> {
        let bytes = std::mem::take(&mut self.wire.0);
        bytes
            .iter()
            .filter_map(|&b| self.decoder.push(b))
            .map(|r| r.expect("board frames decode").message)
            .collect()
    }

    fn raw(&mut self, bytes: &[u8]) -> Vec<BoardMessage> {
        self.core.receive(bytes, self.now, &mut self.wire);
        self.replies()
    }

    fn send_seq(&mut self, seq: u16, m: HostMessage) -> Vec<BoardMessage> {
        self.raw(&Self::frame(seq, &m))
    }

    fn send(&mut self, m: HostMessage) -> Vec<BoardMessage> {
        self.seq = self.seq.wrapping_add(1);
        self.send_seq(self.seq, m)
    }

    fn advance(&mut self, ms: u64) -> u8 {
        for _ in 0..ms {
            self.now += 1;
            self.output = self.core.step(self.now, &self.inputs, &mut self.wire);
            self.max_output = self.max_output.max(self.output);
        }
        self.wire.0.clear();
        self.output
    }

    fn status(&mut self) -> Status {
        match self.send(HostMessage::Query(QueryKind::Status)).as_slice() {
            [BoardMessage::Status(s)] => *s,
            other => panic!("expected a status, got {other:?}"),
        }
    }

    fn arm(&mut self) {
        let r = self.send(HostMessage::Hello {
            protocol_version: PROTOCOL_VERSION,
        });
        assert!(matches!(r.as_slice(), [BoardMessage::Hello(_)]), "{r:?}");
        self.send(HostMessage::Heartbeat);
        let r = self.send(HostMessage::Arm);
        assert_eq!(r, vec![BoardMessage::Ack { seq: self.seq }]);
    }
}

fn nak(r: &[BoardMessage]) -> Option<NakReason> {
    match r {
        [BoardMessage::Nak { reason, .. }] => Some(*reason),
        _ => None,
    }
}

#[test]
fn starts_disarmed_and_released() {
    let mut rig = Rig::new(BoardConfig::default());
    assert_eq!(rig.advance(100), SERVO_STOP);
    let r = rig.send(HostMessage::ServoCommand { command: 180 });
    assert_eq!(nak(&r), Some(NakReason::NotConnected));
    rig.send(HostMessage::Hello {
        protocol_version: PROTOCOL_VERSION,
    });
    let s = rig.status();
    assert!(s.has_flag(flags::OPEN) && !s.has_flag(flags::ARMED));
    assert_eq!((s.servo_command, s.closure_permille), (SERVO_STOP, 0));
    let r = rig.send(HostMessage::ServoCommand { command: 180 });
    assert_eq!(nak(&r), Some(NakReason::NotArmed));
    assert_eq!(rig.advance(100), SERVO_STOP);
    assert_eq!(rig.max_output, SERVO_STOP);
}

#[test]
fn arming_needs_a_session_and_a_live_heartbeat() {
    let mut rig = Rig::new(BoardConfig::default());
    assert_eq!(
        nak(&rig.send(HostMessage::Arm)),
        Some(NakReason::NotConnected)
    );
    rig.send(HostMessage::Hello {
        protocol_version: PROTOCOL_VERSION,
    });
    assert_eq!(
        nak(&rig.send(HostMessage::Arm)),
        Some(NakReason::NoHeartbeat)
    );
    rig.send(HostMessage::Heartbeat);
    rig.advance(400);
    rig.send(HostMessage::Query(QueryKind::Status)); // a frame, but not a heartbeat
    rig.advance(150);
    assert_eq!(
        nak(&rig.send(HostMessage::Arm)),
        Some(NakReason::NoHeartbeat)
    );
    rig.send(HostMessage::Heartbeat);
    assert_eq!(
        rig.send(HostMessage::Arm),
        vec![BoardMessage::Ack { seq: rig.seq }]
    );
    assert!(rig.core.is_armed());
}

#[test]
fn version_mismatch_is_refused() {
    let mut rig = Rig::new(BoardConfig::default());
    let r = rig.send(HostMessage::Hello {
        protocol_version: PROTOCOL_VERSION + 1,
    });
    assert_eq!(nak(&r), Some(NakReason::VersionMismatch));
    assert_eq!(
        nak(&rig.send(HostMessage::Heartbeat)),
        Some(NakReason::NotConnected)
    );
}

#[test]
fn heartbeat_loss_releases_and_disarms_within_the_timeout() {
    let cfg = BoardConfig::default();
    let mut rig = Rig::new(cfg);
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 150 });
    let last_rx = rig.now;
    rig.advance(u64::from(cfg.heartbeat_timeout_ms) - 1);
    assert!(rig.core.is_armed(), "still within the timeout");
    assert!(rig.output > SERVO_STOP, "closing");
    rig.advance(1);
    assert_eq!(rig.now - last_rx, u64::from(cfg.heartbeat_timeout_ms));
    assert!(!rig.core.is_armed(), "disarmed at the timeout");
    assert!(rig.output <= SERVO_STOP, "no longer closing");
    let closed = rig.core.closure_permille();
    assert!(closed > 0);
    rig.advance(10);
    assert!(rig.output < SERVO_STOP, "releasing");
    // The release runs until the estimate is open plus the overrun, then stops.
    rig.advance(u64::from(cfg.full_travel_ms) * 3);
    assert_eq!(rig.output, SERVO_STOP);
    assert_eq!(rig.core.closure_permille(), 0);
    // ... and stays so until re-armed: the old session is gone.
    let r = rig.send(HostMessage::ServoCommand { command: 150 });
    assert_eq!(nak(&r), Some(NakReason::NotConnected));
    rig.send(HostMessage::Hello {
        protocol_version: PROTOCOL_VERSION,
    });
    let s = rig.status();
    assert!(s.has_fault(faults::HEARTBEAT_LOST) && s.has_flag(flags::OPEN));
    assert!(!s.has_flag(flags::ARMED));
    rig.send(HostMessage::Heartbeat);
    let r = rig.send(HostMessage::ServoCommand { command: 150 });
    assert_eq!(nak(&r), Some(NakReason::NotArmed));
    rig.send(HostMessage::Arm);
    assert!(
        !rig.status().has_fault(faults::HEARTBEAT_LOST),
        "cleared by re-arming"
    );
}

#[test]
fn heartbeats_keep_the_board_armed() {
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    for _ in 0..50 {
        rig.advance(100);
        rig.send(HostMessage::Heartbeat);
    }
    assert!(rig.core.is_armed());
}

#[test]
fn slew_rate_limits_accelerations_but_stopping_a_close_is_immediate() {
    let cfg = BoardConfig {
        slew_per_s: 1000,
        ..BoardConfig::default()
    };
    let mut rig = Rig::new(cfg);
    rig.arm();
    rig.advance(1);
    rig.send(HostMessage::ServoCommand { command: 180 });
    let mut prev = rig.output;
    for _ in 0..200 {
        let out = rig.advance(1);
        assert!(out - prev <= 1, "1000 units/s is at most 1 unit per ms");
        prev = out;
    }
    assert_eq!(rig.output, 180);
    rig.send(HostMessage::Heartbeat);
    rig.send(HostMessage::ServoCommand { command: 90 });
    assert_eq!(rig.advance(1), SERVO_STOP, "stop at once");
    rig.advance(20);
    rig.send(HostMessage::ServoCommand { command: 0 });
    rig.advance(10);
    assert!(
        rig.output < SERVO_STOP && rig.output >= SERVO_STOP - 10,
        "{}",
        rig.output
    );
}

#[test]
fn travel_and_command_limits() {
    let cfg = BoardConfig {
        servo_max: 120,
        close_limit_permille: 600,
        ..BoardConfig::default()
    };
    let mut rig = Rig::new(cfg);
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 180 });
    for _ in 0..40 {
        rig.advance(100);
        rig.send(HostMessage::Heartbeat);
    }
    assert!(rig.max_output <= 120, "servo_max clamps commands");
    assert_eq!(rig.output, SERVO_STOP, "closing stops at the travel limit");
    let c = rig.core.closure_permille();
    assert!((600..=610).contains(&c), "closure {c}");
    let s = rig.status();
    assert!(s.has_flag(flags::AT_CLOSE_LIMIT));
    assert_eq!(s.servo_target, 120);
}

#[test]
fn servo_commands_are_rate_limited() {
    let cfg = BoardConfig {
        min_command_interval_ms: 20,
        ..BoardConfig::default()
    };
    let mut rig = Rig::new(cfg);
    rig.arm();
    assert_eq!(
        rig.send(HostMessage::ServoCommand { command: 100 }),
        vec![BoardMessage::Ack { seq: rig.seq }]
    );
    rig.advance(5);
    let r = rig.send(HostMessage::ServoCommand { command: 180 });
    assert_eq!(nak(&r), Some(NakReason::RateLimited));
    rig.advance(100);
    assert!(rig.max_output <= 100);
    assert_eq!(rig.status().counters.rate_limited, 1);
    let r = rig.send(HostMessage::ServoCommand { command: 180 });
    assert_eq!(r, vec![BoardMessage::Ack { seq: rig.seq }]);
}

#[test]
fn release_button_overrides_a_close_with_the_host_gone() {
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 180 });
    rig.advance(300);
    assert_eq!(rig.output, 180);
    // The host says nothing from here on.
    rig.inputs.release_button = true;
    rig.advance(20);
    assert_eq!(rig.output, 180, "still debouncing (first sample + 20 ms)");
    rig.advance(1);
    assert!(
        rig.output <= SERVO_STOP,
        "debounced press stops the close at once"
    );
    assert!(!rig.core.is_armed(), "e-stop disarms by default");
    rig.advance(50);
    assert!(rig.output < SERVO_STOP, "and releases");
    rig.send(HostMessage::Heartbeat);
    assert_eq!(
        nak(&rig.send(HostMessage::Arm)),
        Some(NakReason::EstopActive)
    );
    rig.inputs.release_button = false;
    rig.advance(30);
    rig.send(HostMessage::Heartbeat);
    assert!(rig.status().has_fault(faults::ESTOP));
    rig.send(HostMessage::Arm);
    assert!(rig.core.is_armed());
    assert!(!rig.status().has_fault(faults::ESTOP));
}

#[test]
fn release_button_without_disarm_still_refuses_closing_while_held() {
    let cfg = BoardConfig {
        release_button_disarms: false,
        ..BoardConfig::default()
    };
    let mut rig = Rig::new(cfg);
    rig.arm();
    rig.inputs.release_button = true;
    rig.advance(25);
    assert!(rig.core.is_armed());
    let r = rig.send(HostMessage::ServoCommand { command: 180 });
    assert_eq!(nak(&r), Some(NakReason::EstopActive));
    rig.advance(100);
    assert!(rig.max_output <= SERVO_STOP);
}

#[test]
fn bouncing_release_button_does_not_trigger() {
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 120 });
    for i in 0..40 {
        rig.inputs.release_button = i % 2 == 0;
        rig.advance(5);
    }
    rig.inputs.release_button = false;
    assert!(rig.core.is_armed());
    assert_eq!(rig.status().faults & faults::ESTOP, 0);
}

#[test]
fn fsr_dead_zone_and_rail_faults_in_status() {
    let cfg = BoardConfig {
        fsr_rest_adc: 100,
        fsr_dead_zone: 5,
        ..BoardConfig::default()
    };
    let mut rig = Rig::new(cfg);
    rig.arm();
    rig.inputs.fsr_adc = 105;
    rig.advance(1);
    assert!(!rig.status().has_flag(flags::FSR_CONTACT));
    rig.inputs.fsr_adc = 106;
    rig.advance(1);
    let s = rig.status();
    assert!(s.has_flag(flags::FSR_CONTACT));
    assert_eq!(s.fsr_adc, 106);
    rig.inputs.fsr_adc = 1023;
    rig.advance(300);
    let s = rig.status();
    assert!(s.has_fault(faults::FSR_SHORT) && !s.has_flag(flags::FSR_CONTACT));
    rig.inputs.fsr_adc = 0;
    rig.advance(300);
    rig.send(HostMessage::Heartbeat);
    assert!(rig.status().has_fault(faults::FSR_OPEN));
}

#[test]
fn duplicated_reordered_and_dropped_frames() {
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    let base = rig.seq;
    rig.advance(20);
    // seq base+1 and base+2 are lost, base+3 arrives
    let r = rig.send_seq(base + 3, HostMessage::ServoCommand { command: 100 });
    assert_eq!(r, vec![BoardMessage::Ack { seq: base + 3 }]);
    rig.advance(20);
    // the late base+2 (reordered) must not actuate
    assert!(rig
        .send_seq(base + 2, HostMessage::ServoCommand { command: 180 })
        .is_empty());
    // a duplicate of base+3 is ignored
    assert!(rig
        .send_seq(base + 3, HostMessage::ServoCommand { command: 180 })
        .is_empty());
    rig.advance(200);
    assert!(rig.max_output <= 100);
    rig.seq = base + 3;
    let c = rig.status().counters;
    assert_eq!((c.dropped, c.stale, c.duplicates), (2, 1, 1));
}

#[test]
fn config_is_validated() {
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    let bad = BoardConfig {
        servo_max: 200,
        ..BoardConfig::default()
    };
    assert_eq!(
        nak(&rig.send(HostMessage::SetConfig(bad))),
        Some(NakReason::BadConfig)
    );
    let good = BoardConfig {
        heartbeat_timeout_ms: 200,
        ..BoardConfig::default()
    };
    let r = rig.send(HostMessage::SetConfig(good));
    assert_eq!(
        r,
        vec![BoardMessage::Config {
            in_reply_to: rig.seq,
            config: good
        }]
    );
    rig.advance(200);
    assert!(!rig.core.is_armed(), "the new 200 ms timeout is in force");
}

#[test]
fn status_is_streamed_while_connected() {
    let mut rig = Rig::new(BoardConfig::default());
    rig.core.step(0, &rig.inputs, &mut rig.wire);
    rig.send(HostMessage::Hello {
        protocol_version: PROTOCOL_VERSION,
    });
    let mut statuses = 0;
    for _ in 0..200 {
        rig.send(HostMessage::Heartbeat);
        rig.now += 1;
        rig.core.step(rig.now, &rig.inputs, &mut rig.wire);
        statuses += rig
            .replies()
            .iter()
            .filter(|m| matches!(m, BoardMessage::Status(_)))
            .count();
    }
    assert_eq!(statuses, 4, "one per 50 ms");
}

#[test]
fn a_new_session_starts_disarmed() {
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 150 });
    rig.advance(100);
    rig.send(HostMessage::Hello {
        protocol_version: PROTOCOL_VERSION,
    });
    assert!(!rig.core.is_armed());
    assert!(rig.advance(5) <= SERVO_STOP);
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(7),
        ..ProptestConfig::default()
    })]

    /// Arbitrary line noise into an armed, stopped board never moves the servo and is counted.
    #[test]
    fn noise_never_actuates(chunks in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 1..80), 1..20)) {
        let mut rig = Rig::new(BoardConfig::default());
        rig.arm();
        let before = rig.status().counters;
        for c in &chunks {
            rig.raw(c);
            rig.advance(2);
        }
        rig.raw(&[0]);
        prop_assert!(rig.max_output == SERVO_STOP);
        let after = rig.status().counters;
        // every non-empty block between delimiters is exactly one counted bad frame
        let mut stream: Vec<u8> = chunks.concat();
        stream.push(0);
        let blocks = stream.split(|&b| b == 0).filter(|s| !s.is_empty()).count() as u32;
        prop_assert_eq!(after.bad_frames() - before.bad_frames(), blocks);
    }
}

/// The simulated fingertip of `exograsp virtual-mcu`: rest + 4 counts per ‰ past contact.
fn glove_fsr(closure_permille: u16, contact_permille: u16) -> u16 {
    3 + closure_permille.saturating_sub(contact_permille) * 4
}

/// Steps the rig with the simulated fingertip for `ms`, keeping the host alive; returns the
/// largest FSR reading seen.
fn close_on_object(rig: &mut Rig, ms: u64, contact_permille: u16) -> u16 {
    let mut max_adc = 0;
    for k in 0..ms {
        rig.inputs.fsr_adc = glove_fsr(rig.core.closure_permille(), contact_permille);
        max_adc = max_adc.max(rig.inputs.fsr_adc);
        rig.advance(1);
        if k % 100 == 0 {
            rig.send(HostMessage::Heartbeat);
        }
    }
    max_adc
}

#[test]
fn force_limit_holds_within_10_percent_whatever_the_host_commands() {
    let fw = FirmwareConfig::default();
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 180 });
    let max_adc = close_on_object(&mut rig, 3000, 600);
    // 940 counts = 11 N (+10 %) with the paper's divider and the FSR 402 model; 934 = 10 N.
    assert!(max_adc <= 939, "overshoot: {max_adc}");
    assert!(
        max_adc + 10 >= fw.fsr_limit_adc,
        "reaches the limit: {max_adc}"
    );
    assert_eq!(rig.output, SERVO_STOP, "stopped at the limit");
    assert!(rig.status().has_flag(flags::AT_FORCE_LIMIT));
    // The close slows down in the band below the limit.
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 180 });
    let mut in_band = Vec::new();
    for _ in 0..3000 {
        rig.inputs.fsr_adc = glove_fsr(rig.core.closure_permille(), 600);
        rig.advance(1);
        if rig.inputs.fsr_adc + fw.fsr_slow_band_adc / 2 > fw.fsr_limit_adc {
            in_band.push(rig.output);
        }
        if rig.now % 100 == 0 {
            rig.send(HostMessage::Heartbeat);
        }
    }
    assert!(
        !in_band.is_empty() && in_band.iter().all(|&c| c < 150),
        "{in_band:?}"
    );
}

#[test]
fn fsr_short_disarms_and_releases_a_two_sample_glitch_is_enough() {
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 150 });
    rig.advance(200);
    assert!(rig.output > SERVO_STOP);
    rig.inputs.fsr_adc = 1022;
    rig.advance(2);
    rig.inputs.fsr_adc = 3;
    rig.advance(1);
    assert!(!rig.core.is_armed(), "disarmed by the short");
    rig.advance(20);
    assert!(rig.output < SERVO_STOP, "releasing");
    let s = rig.status();
    assert!(s.has_fault(faults::FSR_IMPLAUSIBLE), "{s:?}");
}

#[test]
fn stuck_or_open_fsr_refuses_closing() {
    // Stuck at 300 counts while closing: stopped after 100 ‰ of travel.
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    rig.inputs.fsr_adc = 300;
    rig.advance(1);
    rig.send(HostMessage::ServoCommand { command: 180 });
    for k in 0..1000 {
        rig.advance(1);
        if k % 100 == 0 {
            rig.send(HostMessage::Heartbeat);
        }
    }
    assert_eq!(rig.output, SERVO_STOP);
    let c = rig.core.closure_permille();
    assert!((100..=130).contains(&c), "{c}");
    assert!(rig.status().has_fault(faults::FSR_STUCK));
    // Open (reads 0): closing refused once the fault is there; opening still works.
    let mut rig = Rig::new(BoardConfig::default());
    rig.arm();
    rig.inputs.fsr_adc = 0;
    rig.advance(300);
    rig.send(HostMessage::Heartbeat);
    rig.send(HostMessage::ServoCommand { command: 180 });
    rig.advance(100);
    assert_eq!(rig.max_output, SERVO_STOP);
    assert!(rig.status().has_fault(faults::FSR_OPEN));
}

#[test]
fn a_board_resuming_from_a_freeze_drops_the_queued_commands() {
    let cfg = BoardConfig::default();
    let mut rig = Rig::new(cfg);
    rig.arm();
    rig.send(HostMessage::ServoCommand { command: 140 });
    rig.advance(360);
    let before = rig.core.closure_permille();
    assert!(before > 0);
    // Frozen for 5 s: no step, no byte. The host's close command and heartbeat were queued.
    rig.now += 5000;
    let r = rig.send(HostMessage::Heartbeat);
    assert_eq!(nak(&r), Some(NakReason::NotConnected), "{r:?}");
    let r = rig.send(HostMessage::ServoCommand { command: 180 });
    assert_eq!(nak(&r), Some(NakReason::NotConnected));
    assert!(!rig.core.is_armed());
    rig.advance(1);
    // At most one watchdog window of the old command was integrated.
    let after = rig.core.closure_permille();
    let window =
        u64::from(cfg.heartbeat_timeout_ms) * 50 / 90 * 1000 / u64::from(cfg.full_travel_ms);
    assert!(
        u64::from(after - before) <= window + 2,
        "{before} → {after}"
    );
    rig.advance(20);
    assert!(rig.output < SERVO_STOP, "releasing");
    rig.send(HostMessage::Hello {
        protocol_version: PROTOCOL_VERSION,
    });
    assert!(rig.status().has_fault(faults::HEARTBEAT_LOST));
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(11),
        ..ProptestConfig::default()
    })]

    /// Whatever the FSR reads and the host commands, the board never drives a close while the
    /// reading is at or above its force limit or an FSR fault is active, and it is armed only
    /// after an `Arm` the host sent.
    #[test]
    fn never_closes_at_the_limit_or_on_a_bad_fsr_and_never_arms_itself(
        steps in proptest::collection::vec((0u16..1024, 0u8..=180, 0u8..6, 1u64..40), 1..60)
    ) {
        let fw = FirmwareConfig::default();
        let mut rig = Rig::new(BoardConfig::default());
        rig.arm();
        for (adc, cmd, action, ms) in steps {
            rig.inputs.fsr_adc = adc;
            let armed_before = rig.core.is_armed();
            let mut sent_arm = false;
            match action {
                0 => { rig.send(HostMessage::ServoCommand { command: cmd }); }
                1 => { rig.send(HostMessage::Heartbeat); }
                2 => { rig.send(HostMessage::Arm); sent_arm = true; }
                _ => { rig.send(HostMessage::Heartbeat); rig.send(HostMessage::ServoCommand { command: cmd }); }
            }
            for _ in 0..ms {
                let out = rig.advance(1);
                let s = rig.core.status();
                let bad_fsr = s.faults
                    & (faults::FSR_OPEN | faults::FSR_SHORT | faults::FSR_STUCK | faults::FSR_IMPLAUSIBLE)
                    != 0;
                if adc >= fw.fsr_limit_adc || bad_fsr {
                    prop_assert!(out <= SERVO_STOP, "adc {adc}, faults {:#x}, out {out}", s.faults);
                }
            }
            if !armed_before && !sent_arm {
                prop_assert!(!rig.core.is_armed());
            }
        }
    }
}
