//! The host link against the virtual board over real pseudo-terminals.
//!
//! `TTYPort::pair()` is not thread-safe, so every scenario runs in one `#[test]`, in sequence.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::time::{Duration, Instant};

use exograsp_link::{GloveLink, LinkConfig, LinkError, VirtualBoard, VirtualBoardConfig};
use exograsp_protocol::{board_id, faults, flags, NakReason, PROTOCOL_VERSION};

fn wait_for(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn link_against_virtual_board() {
    commands_reach_the_board_and_status_comes_back();
    heartbeat_loss_releases_within_the_timeout();
    release_button_refuses_arming();
    reconnects_after_the_port_comes_back();
    force_limit_holds_against_full_closing_commands();
    fsr_short_disarms_the_board();
    a_frozen_board_drops_the_queued_commands();
}

fn force_limit_holds_against_full_closing_commands() {
    let board = VirtualBoard::spawn(VirtualBoardConfig::default()).unwrap();
    let link = GloveLink::open(board.path(), LinkConfig::default()).unwrap();
    link.arm().unwrap();
    let t0 = Instant::now();
    let mut max_adc = 0;
    while t0.elapsed() < Duration::from_millis(2500) {
        let _ = link.send_servo(180);
        max_adc = max_adc.max(board.snapshot().fsr_adc);
        std::thread::sleep(Duration::from_millis(10));
    }
    let s = board.snapshot();
    // 934 counts = 10 N, 940 = 11 N with the paper's divider and the FSR 402 model.
    assert!(max_adc <= 939, "overshoot: {max_adc} counts");
    assert!(max_adc >= 900, "reaches the limit: {max_adc}");
    assert!(
        s.has_flag(flags::AT_FORCE_LIMIT) && s.servo_command == 90,
        "{s:?}"
    );
    eprintln!("virtual board, 10 N limit at 934 counts: peak {max_adc} counts");
    link.close();
}

fn fsr_short_disarms_the_board() {
    let board = VirtualBoard::spawn(VirtualBoardConfig::default()).unwrap();
    let link = GloveLink::open(board.path(), LinkConfig::default()).unwrap();
    link.arm().unwrap();
    link.send_servo(150).unwrap();
    wait_for("the close", Duration::from_secs(2), || {
        board.snapshot().closure_permille > 50
    });
    board.set_fsr_override(Some(1023));
    wait_for("the disarm", Duration::from_secs(1), || {
        !board.snapshot().has_flag(flags::ARMED)
    });
    let s = board.snapshot();
    assert!(
        s.has_fault(faults::FSR_SHORT) && s.has_flag(flags::RELEASING),
        "{s:?}"
    );
    board.set_fsr_override(None);
    link.close();
}

fn a_frozen_board_drops_the_queued_commands() {
    let board = VirtualBoard::spawn(VirtualBoardConfig::default()).unwrap();
    let link = GloveLink::open(
        board.path(),
        LinkConfig {
            reconnect: false,
            ..LinkConfig::default()
        },
    )
    .unwrap();
    link.arm().unwrap();
    link.send_servo(120).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let before = board.snapshot().closure_permille;
    board.freeze_for(Duration::from_millis(2000));
    // Commands sent while the board hangs are queued; they time out on the host side.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(1500) {
        let _ = link.send_servo(180);
        std::thread::sleep(Duration::from_millis(50));
    }
    wait_for("the board to resume", Duration::from_secs(3), || {
        board.snapshot().has_flag(flags::RELEASING) || board.snapshot().has_flag(flags::OPEN)
    });
    let s = board.snapshot();
    assert!(!s.has_flag(flags::ARMED), "{s:?}");
    assert!(s.has_fault(faults::HEARTBEAT_LOST), "{s:?}");
    // No queued close was executed: at most one watchdog window of the old 120 command.
    std::thread::sleep(Duration::from_millis(50));
    let after = board.snapshot().closure_permille;
    assert!(after <= before + 100, "{before} → {after}");
    eprintln!("frozen board: closure {before} ‰ before, {after} ‰ after resuming");
    drop(link);
}

fn commands_reach_the_board_and_status_comes_back() {
    let board = VirtualBoard::spawn(VirtualBoardConfig::default()).unwrap();
    let link = GloveLink::open(board.path(), LinkConfig::default()).unwrap();
    let hello = link.board();
    assert_eq!(hello.protocol_version, PROTOCOL_VERSION);
    assert_eq!(hello.board_id, board_id::VIRTUAL);
    assert_eq!(hello.adc_bits, 10);
    let s = link.query_status().unwrap();
    assert!(s.has_flag(flags::CONNECTED) && s.has_flag(flags::OPEN) && !s.has_flag(flags::ARMED));
    assert!(!s.has_flag(flags::FSR_CONTACT), "no contact at rest: {s:?}");
    assert_eq!(s.faults, 0);
    match link.send_servo(150) {
        Err(LinkError::Refused {
            reason: NakReason::NotArmed,
            ..
        }) => {}
        other => panic!("servo while disarmed: {other:?}"),
    }
    link.arm().unwrap();
    link.send_servo(150).unwrap();
    wait_for("the close", Duration::from_secs(2), || {
        board.snapshot().closure_permille > 100
    });
    let s = link.query_status().unwrap();
    assert_eq!(s.servo_target, 150);
    assert!(s.servo_command > 90);
    // the status stream arrives on its own
    wait_for("a streamed status", Duration::from_secs(1), || {
        link.status()
            .is_some_and(|(s, age)| s.closure_permille > 0 && age < Duration::from_millis(200))
    });
    link.release().unwrap();
    wait_for("the release", Duration::from_secs(5), || {
        board.snapshot().has_flag(flags::OPEN)
    });
    assert!(link.stats().heartbeats_sent > 0 || link.stats().frames_sent > 5);
    link.close();
    // close() disarms
    assert!(!board.snapshot().has_flag(flags::ARMED));
}

fn heartbeat_loss_releases_within_the_timeout() {
    let mut board = VirtualBoard::spawn(VirtualBoardConfig::default()).unwrap();
    let events = board.take_events().unwrap();
    // A host whose heartbeat thread is stuck: no periodic heartbeats at all.
    let cfg = LinkConfig {
        heartbeat_period: Duration::from_secs(3600),
        ..LinkConfig::default()
    };
    let link = GloveLink::open(board.path(), cfg).unwrap();
    link.arm().unwrap();
    link.send_servo(170).unwrap();
    // The last frame is a status query: its answer carries the board time it was processed at.
    let last_frame = link.query_status().unwrap().uptime_ms;
    wait_for("the watchdog", Duration::from_secs(2), || {
        board.snapshot().has_fault(faults::HEARTBEAT_LOST)
    });
    let released = events
        .try_iter()
        .find(|e| e.status.has_fault(faults::HEARTBEAT_LOST))
        .expect("an event for the watchdog");
    let after_ms = released.t_ms - u64::from(last_frame);
    // default timeout 500 ms: never early; late only by the board's 1 ms tick plus thread
    // scheduling on a loaded machine
    assert!(
        (500..=550).contains(&after_ms),
        "released {after_ms} ms after the last frame"
    );
    assert!(!released.status.has_flag(flags::ARMED));
    assert!(released.status.servo_command <= 90);
    drop(link);
}

fn release_button_refuses_arming() {
    let board = VirtualBoard::spawn(VirtualBoardConfig::default()).unwrap();
    let link = GloveLink::open(board.path(), LinkConfig::default()).unwrap();
    board.set_release_button(true);
    wait_for("the debounced press", Duration::from_secs(1), || {
        board.snapshot().has_flag(flags::RELEASE_BUTTON)
    });
    assert!(matches!(
        link.arm(),
        Err(LinkError::Refused {
            reason: NakReason::EstopActive,
            ..
        })
    ));
    board.set_release_button(false);
    wait_for("the button up", Duration::from_secs(1), || {
        !board.snapshot().has_flag(flags::RELEASE_BUTTON)
    });
    link.arm().unwrap();
}

fn reconnects_after_the_port_comes_back() {
    // A stable path (a symlink, like a udev by-id link) whose target goes away and comes back.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("glove");
    let first = VirtualBoard::spawn(VirtualBoardConfig::default()).unwrap();
    std::os::unix::fs::symlink(first.path(), &path).unwrap();
    let cfg = LinkConfig {
        backoff_initial: Duration::from_millis(10),
        backoff_max: Duration::from_millis(80),
        ..LinkConfig::default()
    };
    let link = GloveLink::open(path.to_str().unwrap(), cfg).unwrap();
    link.arm().unwrap();
    first.stop(); // the board vanishes (USB unplugged)
    wait_for("the link to notice", Duration::from_secs(2), || {
        !link.is_connected()
    });
    assert!(matches!(
        link.send_servo(120),
        Err(LinkError::Disconnected { .. })
    ));
    let second = VirtualBoard::spawn(VirtualBoardConfig::default()).unwrap();
    std::fs::remove_file(&path).unwrap();
    std::os::unix::fs::symlink(second.path(), &path).unwrap();
    wait_for("the reconnect", Duration::from_secs(3), || {
        link.is_connected()
    });
    assert_eq!(link.stats().reconnects, 1);
    // the new board is disarmed: re-arm, then it takes commands
    assert!(matches!(
        link.send_servo(120),
        Err(LinkError::Refused {
            reason: NakReason::NotArmed,
            ..
        })
    ));
    wait_for("a heartbeat", Duration::from_secs(1), || link.arm().is_ok());
    link.send_servo(120).unwrap();
    // The board acks while it reads the command and publishes its status after the step that
    // follows: wait for that step rather than race it.
    wait_for(
        "the board to take the command",
        Duration::from_secs(1),
        || second.snapshot().servo_target == 120,
    );
}
