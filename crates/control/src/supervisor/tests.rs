use super::*;
use crate::event::{Event, EventKind, Phase, Reason, StepCtx};

fn inputs(frame: Option<u64>, hb: u32) -> SupervisorInputs<'static> {
    SupervisorInputs {
        frame: frame.map(|f| FrameInfo::from_counts(f, 90, 100)),
        depth_required: true,
        fsr_checked: true,
        heartbeat: Some(hb),
        ..SupervisorInputs::default()
    }
}

fn step(
    s: &mut Supervisor,
    i: SupervisorInputs<'_>,
    t: f64,
    ev: &mut Vec<Event>,
) -> SupervisorState {
    let mut ctx = StepCtx {
        now_s: t,
        frame: i.frame.map(|f| f.frame),
        events: ev,
    };
    s.step(&i, &mut ctx)
}

fn armed() -> (Supervisor, Vec<Event>) {
    let mut s = Supervisor::new(SupervisorConfig::default(), 0.0);
    let mut ev = Vec::new();
    let arm = SupervisorInputs {
        arm: true,
        ..inputs(Some(1), 1)
    };
    assert_eq!(step(&mut s, arm, 0.0, &mut ev), SupervisorState::Armed);
    (s, ev)
}

/// A frame with content `h` (fingerprint) and a spread of depths.
fn content(frame: u64, h: u64) -> FrameInfo {
    FrameInfo {
        fingerprint: Some(h),
        depth_range_mm: Some((400.0, 1200.0)),
        ..FrameInfo::from_counts(frame, 90, 100)
    }
}

#[test]
fn frame_numbers_drops_repeats_and_reordering() {
    let (mut s, mut ev) = armed();
    assert_eq!(
        step(&mut s, inputs(Some(4), 2), 0.1, &mut ev),
        SupervisorState::Armed
    );
    assert!(matches!(
        ev.last().unwrap().kind,
        EventKind::FramesDropped { count: 2 }
    ));
    assert_eq!(
        step(&mut s, inputs(Some(4), 3), 0.2, &mut ev),
        SupervisorState::Faulted
    );
    assert!(s.active().contains(Fault::FrameRepeated));
    assert_eq!(
        step(&mut s, inputs(Some(5), 4), 0.3, &mut ev),
        SupervisorState::Faulted
    );
    assert!(
        s.active().is_empty(),
        "condition gone with the next good frame"
    );
    assert_eq!(
        step(&mut s, inputs(Some(3), 5), 0.4, &mut ev),
        SupervisorState::Faulted
    );
    assert!(s.active().contains(Fault::FrameOutOfOrder));
    assert_eq!(
        s.latched(),
        FaultSet::from(vec![Fault::FrameRepeated, Fault::FrameOutOfOrder])
    );
    // Re-arm refused while active, accepted when gone.
    let arm = SupervisorInputs {
        arm: true,
        ..inputs(Some(3), 6)
    };
    assert_eq!(step(&mut s, arm, 0.5, &mut ev), SupervisorState::Faulted);
    assert!(
        matches!(&ev.last().unwrap().kind, EventKind::RearmRefused { active } if active.contains(&Fault::FrameOutOfOrder))
    );
    let arm = SupervisorInputs {
        arm: true,
        ..inputs(Some(6), 7)
    };
    assert_eq!(step(&mut s, arm, 0.6, &mut ev), SupervisorState::Armed);
    assert!(s.latched().is_empty());
    // Disarm is a plain safe state without a fault.
    let disarm = SupervisorInputs {
        disarm: true,
        ..inputs(Some(7), 8)
    };
    assert_eq!(
        step(&mut s, disarm, 0.7, &mut ev),
        SupervisorState::Disarmed
    );
    assert!(matches!(
        &ev.last().unwrap().kind,
        EventKind::Supervisor {
            from: SupervisorState::Armed,
            to: SupervisorState::Disarmed,
            reason: Reason::UserDisarm
        }
    ));
}

#[test]
fn invalid_frames_need_k_in_a_row_and_rail_needs_n_samples() {
    let (mut s, mut ev) = armed();
    let bad = |f: u64| SupervisorInputs {
        frame: Some(FrameInfo::from_counts(f, 10, 100)),
        ..inputs(None, f as u32)
    };
    assert_eq!(step(&mut s, bad(2), 0.03, &mut ev), SupervisorState::Armed);
    assert_eq!(step(&mut s, bad(3), 0.06, &mut ev), SupervisorState::Armed);
    assert_eq!(
        step(&mut s, inputs(Some(4), 4), 0.09, &mut ev),
        SupervisorState::Armed,
        "run reset"
    );
    step(&mut s, bad(5), 0.12, &mut ev);
    step(&mut s, bad(6), 0.15, &mut ev);
    assert_eq!(
        step(&mut s, bad(7), 0.18, &mut ev),
        SupervisorState::Faulted
    );
    assert!(s.active().contains(Fault::InvalidFrame));

    // Rail: 2 consecutive readings at >= 1021 (a 2-sample glitch is a fault).
    let (mut s, mut ev) = armed();
    let rail = |f: u64, adc: &'static [u16]| SupervisorInputs {
        fsr_adc: adc,
        ..inputs(Some(f), f as u32)
    };
    assert_eq!(
        step(&mut s, rail(2, &[1021]), 0.01, &mut ev),
        SupervisorState::Armed
    );
    assert!(s.fsr_suspect(), "one rail reading blocks any trigger");
    assert_eq!(
        step(&mut s, rail(3, &[1000]), 0.02, &mut ev),
        SupervisorState::Armed
    );
    assert!(!s.fsr_suspect());
    step(&mut s, rail(4, &[1022]), 0.03, &mut ev);
    assert_eq!(
        step(&mut s, rail(5, &[0, 1023]), 0.04, &mut ev),
        SupervisorState::Faulted
    );
    assert!(s.active().contains(Fault::FsrAtRail));
}

#[test]
fn depth_faults_do_not_apply_to_camera_free_modes() {
    let mut s = Supervisor::new(SupervisorConfig::default(), 0.0);
    let mut ev = Vec::new();
    let no_cam = |hb: u32, arm: bool| SupervisorInputs {
        depth_required: false,
        arm,
        ..inputs(None, hb)
    };
    step(&mut s, no_cam(1, true), 0.0, &mut ev);
    for k in 1..100 {
        assert_eq!(
            step(&mut s, no_cam(k + 1, false), k as f64 * 0.1, &mut ev),
            SupervisorState::Armed
        );
    }
}

#[test]
fn frozen_content_is_flagged_although_numbers_increase() {
    let (mut s, mut ev) = armed();
    let mut t = 0.0;
    for f in 2..=5u64 {
        t += 0.1;
        let i = SupervisorInputs {
            frame: Some(content(f, 77)),
            ..inputs(None, f as u32)
        };
        assert_eq!(step(&mut s, i, t, &mut ev), SupervisorState::Armed, "{f}");
    }
    // The fifth identical frame (0.5 s at 10 fps).
    let i = SupervisorInputs {
        frame: Some(content(6, 77)),
        ..inputs(None, 6)
    };
    assert_eq!(step(&mut s, i, t + 0.1, &mut ev), SupervisorState::Faulted);
    assert!(s.active().contains(Fault::FrameFrozen));
    // A different frame clears the condition (latched still).
    let i = SupervisorInputs {
        frame: Some(content(7, 78)),
        ..inputs(None, 7)
    };
    step(&mut s, i, t + 0.2, &mut ev);
    assert!(s.active().is_empty());
    assert!(s.latched().contains(Fault::FrameFrozen));
}

#[test]
fn a_scene_jumping_back_is_out_of_order() {
    let (mut s, mut ev) = armed();
    for f in 2..=20u64 {
        let i = SupervisorInputs {
            frame: Some(content(f, 1000 + f)),
            ..inputs(None, f as u32)
        };
        assert_eq!(
            step(&mut s, i, f as f64 * 0.1, &mut ev),
            SupervisorState::Armed
        );
    }
    // Frame 21 carries the content of frame 11: ten frames back.
    let i = SupervisorInputs {
        frame: Some(content(21, 1011)),
        ..inputs(None, 21)
    };
    assert_eq!(step(&mut s, i, 2.1, &mut ev), SupervisorState::Faulted);
    assert!(s.active().contains(Fault::FrameOutOfOrder));
    assert!(ev.iter().any(|e| matches!(&e.kind,
        EventKind::Fault { fault: Fault::FrameOutOfOrder, detail } if detail.contains("10 frames back"))));
    // Source timestamps going backwards.
    let (mut s, mut ev) = armed();
    let ts = |f: u64, t: f64| SupervisorInputs {
        frame: Some(content(f, f).with_source_time_s(t)),
        ..inputs(None, f as u32)
    };
    step(&mut s, ts(2, 5.0), 0.1, &mut ev);
    assert_eq!(
        step(&mut s, ts(3, 4.0), 0.2, &mut ev),
        SupervisorState::Faulted
    );
    assert!(s.active().contains(Fault::FrameOutOfOrder));
}

#[test]
fn constant_or_out_of_range_depth_is_implausible() {
    for range in [(1000.0, 1000.0), (12_000.0, 15_000.0)] {
        let (mut s, mut ev) = armed();
        let mut st = SupervisorState::Armed;
        for f in 2..=4u64 {
            let fi = FrameInfo {
                depth_range_mm: Some(range),
                out_of_range_pixels: if range.0 > 10_000.0 { 90 } else { 0 },
                fingerprint: Some(f),
                ..FrameInfo::from_counts(f, 90, 100)
            };
            let i = SupervisorInputs {
                frame: Some(fi),
                ..inputs(None, f as u32)
            };
            st = step(&mut s, i, f as f64 * 0.1, &mut ev);
            assert_eq!(st == SupervisorState::Faulted, f == 4, "{range:?} {f}");
        }
        assert_eq!(st, SupervisorState::Faulted);
        assert!(s.active().contains(Fault::DepthImplausible));
    }
}

#[test]
fn from_depth_fingerprints_and_ranges() {
    let img = |data: Vec<u16>| exograsp_core::DepthImage {
        width: 2,
        height: 2,
        depth_unit_m: 0.001,
        data,
    };
    let a = FrameInfo::from_depth(1, &img(vec![0, 500, 600, 20_000]));
    let b = FrameInfo::from_depth(2, &img(vec![0, 500, 600, 20_000]));
    let c = FrameInfo::from_depth(3, &img(vec![0, 500, 601, 20_000]));
    assert_eq!(a.fingerprint, b.fingerprint);
    assert_ne!(a.fingerprint, c.fingerprint);
    assert_eq!(a.valid_pixels, 3);
    assert_eq!(a.depth_range_mm, Some((500.0, 20_000.0)));
    assert_eq!(a.out_of_range_pixels, 1);
    let blank = FrameInfo::from_depth(4, &img(vec![0; 4]));
    assert_eq!(blank.depth_range_mm, None);
}

#[test]
fn fsr_jump_stuck_and_open() {
    let cfg = SupervisorConfig::default();
    // Jump: 0.5 N → 30 N between two readings.
    let (mut s, mut ev) = armed();
    let r = |f: u64, adc: &'static [u16], n: f64| SupervisorInputs {
        fsr_adc: adc,
        fsr_force_n: Some(n),
        ..inputs(Some(f), f as u32)
    };
    step(&mut s, r(2, &[300], 0.5), 0.01, &mut ev);
    assert_eq!(
        step(&mut s, r(3, &[990], 30.0), 0.02, &mut ev),
        SupervisorState::Faulted
    );
    assert!(s.active().contains(Fault::FsrJump));

    // Stuck: closing, the reading does not change while the closure moves by 0.1.
    let (mut s, mut ev) = armed();
    let mut st = SupervisorState::Armed;
    let mut t_fault = None;
    for k in 0..40u64 {
        let t = 0.01 * k as f64;
        let i = SupervisorInputs {
            fsr_adc: &[800],
            fsr_force_n: Some(3.0),
            phase: Phase::Closing,
            phase_since_s: 0.0,
            closure: Some(0.3 + 0.005 * k as f64),
            velocity_per_s: 0.5,
            expected_velocity_per_s: 0.55,
            ..inputs(Some(2 + k), 2 + k as u32)
        };
        st = step(&mut s, i, t, &mut ev);
        if st == SupervisorState::Faulted && t_fault.is_none() {
            t_fault = Some(t);
        }
    }
    assert_eq!(st, SupervisorState::Faulted);
    assert!(s.latched().contains(Fault::FsrStuck));
    let t = t_fault.unwrap();
    assert!((t - 0.2).abs() < 0.011, "after 0.1 closure at 0.5 /s: {t}");

    // Open: closing, loaded (0.1 /s measured, 0.6 /s expected), FSR reads 0.
    let (mut s, mut ev) = armed();
    let mut t_fault = None;
    for k in 0..60u64 {
        let t = 0.01 * k as f64;
        let i = SupervisorInputs {
            fsr_adc: &[0],
            fsr_force_n: Some(0.0),
            phase: Phase::Closing,
            phase_since_s: 0.0,
            closure: Some(0.5),
            velocity_per_s: if t < 0.3 { 0.5 } else { 0.1 },
            expected_velocity_per_s: 0.6,
            safety: SafetyInputs {
                closure_measured: true,
                ..SafetyInputs::default()
            },
            ..inputs(Some(2 + k), 2 + k as u32)
        };
        if step(&mut s, i, t, &mut ev) == SupervisorState::Faulted && t_fault.is_none() {
            t_fault = Some(t);
        }
    }
    let t = t_fault.expect("fsr_open");
    assert!(s.latched().contains(Fault::FsrOpen));
    assert!(
        (t - (0.3 + cfg.fsr_plausibility_time_s)).abs() < 0.011,
        "{t}"
    );
}

#[test]
fn release_must_be_confirmed() {
    // The closure does not decrease while releasing.
    let (mut s, mut ev) = armed();
    let mut t_fault = None;
    for k in 0..100u64 {
        let t = 0.01 * k as f64;
        let i = SupervisorInputs {
            phase: Phase::Releasing,
            phase_since_s: 0.0,
            closure: Some(0.8),
            ..inputs(Some(2 + k), 2 + k as u32)
        };
        if step(&mut s, i, t, &mut ev) == SupervisorState::Faulted && t_fault.is_none() {
            t_fault = Some(t);
            assert_eq!(s.reaction().map(|r| r.0), Some(Reaction::Open));
        }
    }
    let t = t_fault.expect("release_not_confirmed");
    assert!((t - 0.5).abs() < 0.011, "{t}");
    assert!(s.latched().contains(Fault::ReleaseNotConfirmed));
    // A failed release request: at once.
    let (mut s, mut ev) = armed();
    let i = SupervisorInputs {
        phase: Phase::Releasing,
        safety: SafetyInputs {
            release_failed: true,
            ..SafetyInputs::default()
        },
        ..inputs(Some(2), 2)
    };
    assert_eq!(step(&mut s, i, 0.01, &mut ev), SupervisorState::Faulted);
    // The actuator's own report: not releasing for 0.5 s.
    let (mut s, mut ev) = armed();
    let mut t_fault = None;
    for k in 0..100u64 {
        let t = 0.01 * k as f64;
        let i = SupervisorInputs {
            phase: Phase::Releasing,
            safety: SafetyInputs {
                release_confirmed: Some(false),
                ..SafetyInputs::default()
            },
            ..inputs(Some(2 + k), 2 + k as u32)
        };
        if step(&mut s, i, t, &mut ev) == SupervisorState::Faulted && t_fault.is_none() {
            t_fault = Some(t);
        }
    }
    assert!((t_fault.unwrap() - 0.5).abs() < 0.011);
}

#[test]
fn board_fault_signal_and_readiness() {
    let (mut s, mut ev) = armed();
    let i = SupervisorInputs {
        safety: SafetyInputs {
            board_faults: 0x4,
            ..SafetyInputs::default()
        },
        ..inputs(Some(2), 2)
    };
    assert_eq!(step(&mut s, i, 0.01, &mut ev), SupervisorState::Faulted);
    assert!(s.latched().contains(Fault::BoardFault));
    // The board's bits stay set (latched on the board) but are not new: re-arm allowed.
    let i = SupervisorInputs {
        arm: true,
        safety: SafetyInputs {
            board_faults: 0x4,
            ..SafetyInputs::default()
        },
        ..inputs(Some(3), 3)
    };
    assert_eq!(step(&mut s, i, 0.02, &mut ev), SupervisorState::Armed);

    let (mut s, mut ev) = armed();
    let i = SupervisorInputs {
        safety: SafetyInputs {
            signal: true,
            ..SafetyInputs::default()
        },
        ..inputs(Some(2), 2)
    };
    assert_eq!(step(&mut s, i, 0.01, &mut ev), SupervisorState::Faulted);
    assert_eq!(s.reaction().map(|r| r.0), Some(Reaction::Open));

    // Arming needs a valid frame (camera modes) and the FSR in range.
    let mut s = Supervisor::new(SupervisorConfig::default(), 0.0);
    let mut ev = Vec::new();
    let i = SupervisorInputs {
        arm: true,
        ..inputs(None, 1)
    };
    assert_eq!(step(&mut s, i, 0.0, &mut ev), SupervisorState::Disarmed);
    assert!(matches!(&ev.last().unwrap().kind,
        EventKind::RearmRefused { active } if active == &vec![Fault::NoValidFrame]));
    let i = SupervisorInputs {
        arm: true,
        fsr_adc: &[1023],
        ..inputs(Some(1), 2)
    };
    assert_eq!(step(&mut s, i, 0.01, &mut ev), SupervisorState::Disarmed);
    assert!(matches!(&ev.last().unwrap().kind,
        EventKind::RearmRefused { active } if active == &vec![Fault::FsrAtRail]));
    let i = SupervisorInputs {
        arm: true,
        fsr_adc: &[3],
        ..inputs(Some(2), 3)
    };
    assert_eq!(step(&mut s, i, 0.02, &mut ev), SupervisorState::Armed);
}

#[test]
fn reaction_table_rules() {
    for f in Fault::TABLE {
        // The wearer's release continues in every case.
        assert!(matches!(
            reaction(f, Phase::Releasing),
            Reaction::Open | Reaction::AlertOnly
        ));
        if matches!(f.source(), FaultSource::Camera) {
            assert_ne!(reaction(f, Phase::Holding), Reaction::Open, "{f:?}");
        }
    }
    assert_eq!(
        reaction(Fault::InvalidFrame, Phase::Closing),
        Reaction::AlertOnly
    );
    assert_eq!(
        reaction(Fault::StaleDepth, Phase::Holding),
        Reaction::KeepHoldingAndAlert
    );
    assert_eq!(
        reaction(Fault::ActuatorHeartbeatLost, Phase::Holding),
        Reaction::Open
    );
    let md = reaction_table_markdown();
    assert_eq!(md.lines().count(), 2 + Fault::TABLE.len());
    assert!(
        md.contains(
            "| `frame_frozen` | camera | stop | stop | stop | keep holding + alert | open |"
        ),
        "{md}"
    );
}

#[test]
fn config_ranges_name_the_key() {
    let cfg = SupervisorConfig {
        stale_depth_timeout_s: 1e9,
        ..SupervisorConfig::default()
    };
    let e = cfg.validate("supervisor").unwrap_err().to_string();
    assert!(
        e.contains("supervisor.stale_depth_timeout_s: expected 0.05..=2 s, got 1e9"),
        "{e}"
    );
    let cfg = SupervisorConfig {
        heartbeat_timeout_s: 1e5,
        ..SupervisorConfig::default()
    };
    let e = cfg.validate("supervisor").unwrap_err().to_string();
    assert!(
        e.contains("supervisor.heartbeat_timeout_s: expected 0.1..=2 s"),
        "{e}"
    );
    let cfg = SupervisorConfig {
        invalid_frames_to_fault: 1_000_000,
        ..SupervisorConfig::default()
    };
    let e = cfg.validate("supervisor").unwrap_err().to_string();
    assert!(
        e.contains(
            "supervisor.invalid_frames_to_fault: expected an integer in 1..=30, got 1000000"
        ),
        "{e}"
    );
    SupervisorConfig::default().validate("supervisor").unwrap();
}
