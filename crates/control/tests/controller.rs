//! End-to-end tests of `Controller` with the simulated glove and a fake clock (plain f64 s).

use exograsp_control::glove_sim::{GloveSim, GloveSimConfig, SimObject};
use exograsp_control::script::{Script, ScriptPlayer};
use exograsp_control::tau::TauModel;
use exograsp_control::{
    ActuatorStatus, Buttons, Controller, ControllerConfig, DepthInput, Event, EventKind, Fault,
    FrameInfo, Inputs, ModeKind, Phase, Reason, SupervisorState, UserCommands,
};
use exograsp_core::{Cluster, Detection, StageTimes, Status, Target};
use proptest::prelude::*;

const DT: f64 = 0.01; // 100 Hz control tick
const FRAME_EVERY: u64 = 3; // ≈ 33 fps depth

fn detection(z_mm: Option<f64>) -> Detection {
    let extent_mm = [190.0, 60.0, 36.0];
    match z_mm {
        Some(z) => Detection {
            status: Status::Ok,
            reason: None,
            points: 10_000,
            plane: None,
            clusters: vec![Cluster {
                id: 0,
                points: 800,
                centroid_mm: [0.0, 0.0, z],
                axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                eigenvalues_mm2: [3000.0, 300.0, 100.0],
                extent_mm,
                bbox_px: [0, 0, 10, 10],
            }],
            edges: vec![],
            target: Some(Target {
                id: 0,
                centroid_mm: [0.0, 0.0, z],
                distance_mm: z,
                z_mm: z,
                axis_distance_mm: 0.0,
            }),
            control_state: 90,
            timing_ms: StageTimes::default(),
        },
        None => Detection {
            status: Status::NoObjects,
            reason: Some("none".into()),
            points: 10_000,
            plane: None,
            clusters: vec![],
            edges: vec![],
            target: None,
            control_state: 90,
            timing_ms: StageTimes::default(),
        },
    }
}

/// A controller, a simulated glove and every input the test can script.
struct Rig {
    ctrl: Controller,
    glove: GloveSim,
    tick: u64,
    t: f64,
    frame: u64,
    /// Target depth of the next frames (None = no target).
    z_mm: Option<f64>,
    frames_on: bool,
    frame_override: Option<u64>,
    valid_fraction: f64,
    fsr_override: Option<u16>,
    estop: bool,
    release_button: bool,
    grasp_button: bool,
    events: Vec<Event>,
    commands: Vec<(f64, u8, SupervisorState)>,
}

impl Rig {
    fn new(cfg: ControllerConfig) -> Self {
        let mut glove = GloveSim::new(GloveSimConfig::default());
        glove.set_object(Some(SimObject::from_extent_mm([190.0, 60.0, 36.0], 120.0)));
        Self {
            ctrl: Controller::new(cfg).unwrap(),
            glove,
            tick: 0,
            t: 0.0,
            frame: 0,
            z_mm: Some(700.0),
            frames_on: true,
            frame_override: None,
            valid_fraction: 0.9,
            fsr_override: None,
            estop: false,
            release_button: false,
            grasp_button: false,
            events: Vec::new(),
            commands: Vec::new(),
        }
    }

    fn vision() -> Self {
        let mut cfg = ControllerConfig::default();
        cfg.vision.tau = TauModel::Fixed { tau_mm: 400.0 };
        Self::new(cfg)
    }

    fn step_with(&mut self, commands: UserCommands) -> exograsp_control::Output {
        let status = self.glove.status();
        let det = detection(self.z_mm);
        let new_frame = self.frames_on && self.tick % FRAME_EVERY == 0;
        if new_frame {
            self.frame += 1;
        }
        let total = 640 * 480;
        let depth = new_frame.then(|| DepthInput {
            info: FrameInfo {
                frame: self.frame_override.unwrap_or(self.frame),
                valid_pixels: (self.valid_fraction * total as f64) as usize,
                total_pixels: total,
            },
            detection: &det,
        });
        let fsr = [self.fsr_override.unwrap_or(status.fsr_adc)];
        let inputs = Inputs {
            depth,
            fsr_adc: &fsr,
            buttons: Buttons {
                grasp: self.grasp_button,
                release: self.release_button,
            },
            actuator: Some(status.actuator()),
            estop: self.estop,
            commands,
        };
        let out = self.ctrl.step(&inputs, self.t);
        self.glove.step(DT, out.servo_command);
        self.events.extend(out.events.iter().cloned());
        self.commands
            .push((self.t, out.servo_command, out.state.supervisor));
        self.tick += 1;
        self.t = self.tick as f64 * DT;
        out
    }

    fn step(&mut self) -> exograsp_control::Output {
        self.step_with(UserCommands::default())
    }

    fn run(&mut self, seconds: f64) -> exograsp_control::Output {
        let n = (seconds / DT).round() as usize;
        let mut out = self.step();
        for _ in 1..n {
            out = self.step();
        }
        out
    }

    fn arm(&mut self) -> exograsp_control::Output {
        self.step_with(UserCommands {
            arm: true,
            ..Default::default()
        })
    }

    fn phase(&self) -> Phase {
        self.ctrl.state().mode.phase
    }

    fn mode_transitions(&self) -> Vec<(f64, Phase, Phase, Reason)> {
        self.events
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Mode { from, to, reason } => {
                    Some((e.time_s, *from, *to, reason.clone()))
                }
                _ => None,
            })
            .collect()
    }

    /// Approach from 700 mm at 100 mm/s until 300 mm, then hold still; returns the arming time.
    fn approach_until_closing(&mut self) -> f64 {
        let mut z = 700.0;
        while self.phase() != Phase::Closing {
            z = (z - 100.0 * DT).max(300.0);
            self.z_mm = Some(z);
            self.step();
            assert!(self.t < 20.0, "never closed");
        }
        self.mode_transitions()
            .iter()
            .find(|m| m.2 == Phase::Armed)
            .map(|m| m.0)
            .unwrap()
    }
}

#[test]
fn closed_loop_one_close_after_the_delay_contact_hold_release() {
    let mut r = Rig::vision();
    r.arm();
    let t_armed = r.approach_until_closing();
    let t_closing = r.t - DT;
    // The delay: closing starts 3 s after arming (to the control tick).
    assert!(
        (t_closing - t_armed - 3.0).abs() < DT + 1e-9,
        "armed {t_armed}, closing {t_closing}"
    );
    // Arming happened on the way in, below τ = 400 mm.
    let armed_reason = &r.mode_transitions()[0].3;
    assert!(
        matches!(armed_reason, Reason::TargetWithinTau { distance_mm, tau_mm }
        if *distance_mm < 400.0 && *tau_mm == 400.0),
        "{armed_reason:?}"
    );
    // Closing until the force limit; the glove touches the object (contact closure 0.7).
    r.run(4.0);
    assert_eq!(r.phase(), Phase::Holding);
    let s = r.glove.status();
    assert!(s.closure > 0.7, "{s:?}");
    assert!(
        s.contact_force_n >= 9.0 && s.contact_force_n < 11.5,
        "{s:?}"
    );
    // Holding: stationary, and it stays held.
    let out = r.run(3.0);
    assert_eq!(out.servo_command, 90);
    assert_eq!(r.phase(), Phase::Holding);
    // Release button (debounced), then the glove opens.
    r.release_button = true;
    r.run(0.1);
    r.release_button = false;
    assert_eq!(r.phase(), Phase::Releasing);
    r.run(3.0);
    assert_eq!(r.phase(), Phase::Idle);
    assert!(r.glove.status().closure < 0.05);
    // Object still within τ: no second close (post-grasp lockout).
    r.run(6.0);
    let phases: Vec<_> = r.mode_transitions().iter().map(|m| (m.1, m.2)).collect();
    assert_eq!(
        phases,
        vec![
            (Phase::Idle, Phase::Armed),
            (Phase::Armed, Phase::Closing),
            (Phase::Closing, Phase::Holding),
            (Phase::Holding, Phase::Releasing),
            (Phase::Releasing, Phase::Idle),
        ]
    );
    let reasons: Vec<_> = r.mode_transitions().into_iter().map(|m| m.3).collect();
    assert_eq!(reasons[1], Reason::DelayElapsed { delay_s: 3.0 });
    assert!(matches!(reasons[2], Reason::ForceLimit { force_n } if force_n >= 10.0));
    assert_eq!(reasons[3], Reason::ReleaseButton);
    assert_eq!(reasons[4], Reason::Opened);
    // Servo commands within 0..=180 and the glove within the travel limits throughout.
    assert!(r.commands.iter().all(|c| c.1 <= 180));
}

#[test]
fn hold_time_releases_automatically() {
    let mut cfg = ControllerConfig::default();
    cfg.vision.tau = TauModel::Fixed { tau_mm: 400.0 };
    cfg.cycle.hold_time_s = Some(2.0);
    let mut r = Rig::new(cfg);
    r.arm();
    r.approach_until_closing();
    r.run(6.0);
    let m = r.mode_transitions();
    let hold = m.iter().find(|x| x.2 == Phase::Holding).unwrap().0;
    let rel = m.iter().find(|x| x.2 == Phase::Releasing).unwrap();
    assert_eq!(rel.3, Reason::HoldTimeElapsed { hold_s: 2.0 });
    assert!((rel.0 - hold - 2.0).abs() < DT + 1e-9);
}

#[test]
fn release_command_releases() {
    let mut r = Rig::vision();
    r.arm();
    r.approach_until_closing();
    r.run(0.5);
    r.step_with(UserCommands {
        release: true,
        ..Default::default()
    });
    assert_eq!(r.phase(), Phase::Releasing);
    assert_eq!(
        r.mode_transitions().last().unwrap().3,
        Reason::ReleaseCommand
    );
}

/// Every fault while holding → released and disarmed, latched, no automatic re-arm; re-arm is
/// refused while the condition persists and accepted once it is gone.
#[test]
fn every_fault_enters_the_safe_state_without_auto_rearm() {
    type Inject = fn(&mut Rig, bool);
    let cases: [(Fault, Inject); 8] = [
        (Fault::StaleDepth, |r, on| r.frames_on = !on),
        (Fault::FrameRepeated, |r, on| {
            r.frame_override = on.then_some(r.frame)
        }),
        (Fault::FrameOutOfOrder, |r, on| {
            r.frame_override = on.then_some(1)
        }),
        (Fault::InvalidFrame, |r, on| {
            r.valid_fraction = if on { 0.05 } else { 0.9 }
        }),
        (Fault::FsrAtRail, |r, on| {
            r.fsr_override = on.then_some(1023)
        }),
        (Fault::FsrOutOfRange, |r, on| {
            r.fsr_override = on.then_some(2000)
        }),
        (Fault::ActuatorHeartbeatLost, |r, on| {
            r.glove.set_heartbeat_running(!on)
        }),
        (Fault::EStop, |r, on| r.estop = on),
    ];
    for (fault, inject) in cases {
        let mut r = Rig::vision();
        r.arm();
        r.approach_until_closing();
        r.run(4.0);
        assert_eq!(r.phase(), Phase::Holding, "{fault:?}");
        let closed = r.glove.status().closure;
        assert!(closed > 0.7);
        let n_before = r.commands.len();
        inject(&mut r, true);
        r.run(4.0);
        // Safe state: faulted (disarmed), released, glove open, never a closing command.
        let st = r.ctrl.state();
        assert_eq!(st.supervisor, SupervisorState::Faulted, "{fault:?}");
        assert!(
            st.latched_faults.contains(fault),
            "{fault:?}: {:?}",
            st.latched_faults
        );
        assert_eq!(st.mode.phase, Phase::Idle, "{fault:?}");
        assert!(
            r.glove.status().closure < 0.1 || fault == Fault::ActuatorHeartbeatLost,
            "{fault:?}: {:?}",
            r.glove.status()
        );
        assert!(
            r.commands[n_before..].iter().all(|c| c.1 <= 90),
            "{fault:?}: closing command while faulted"
        );
        let released = r
            .mode_transitions()
            .iter()
            .any(|m| m.1 == Phase::Holding && m.2 == Phase::Releasing && m.3 == Reason::SafeState);
        assert!(released, "{fault:?}");
        let fault_event = r.events.iter().find(|e| {
            matches!(&e.kind, EventKind::Supervisor { from: SupervisorState::Armed, to: SupervisorState::Faulted, reason: Reason::Fault { fault: f, .. } } if *f == fault)
        });
        assert!(fault_event.is_some(), "{fault:?}: {:#?}", r.events);
        // Re-arm refused while the condition is active.
        let out = r.arm();
        assert_eq!(out.state.supervisor, SupervisorState::Faulted, "{fault:?}");
        assert!(
            out.events.iter().any(
                |e| matches!(&e.kind, EventKind::RearmRefused { active } if active.contains(&fault))
            ),
            "{fault:?}: {:?}",
            out.events
        );
        // Condition gone: still faulted (no automatic re-arm) …
        inject(&mut r, false);
        if fault == Fault::FrameOutOfOrder || fault == Fault::FrameRepeated {
            r.frame += 1; // the stream continues past the bad numbers
        }
        r.run(2.0);
        assert_eq!(
            r.ctrl.state().supervisor,
            SupervisorState::Faulted,
            "{fault:?}"
        );
        assert!(
            r.ctrl.state().active_faults.is_empty(),
            "{fault:?}: {:?}",
            r.ctrl.state()
        );
        // … until the user re-arms.
        let out = r.arm();
        assert_eq!(out.state.supervisor, SupervisorState::Armed, "{fault:?}");
        assert!(out.state.latched_faults.is_empty());
        // And after re-arming, the lockout still prevents an immediate close on the same object.
        r.run(5.0);
        assert_ne!(r.phase(), Phase::Closing, "{fault:?}");
    }
}

#[test]
fn clock_going_backwards_is_a_fault() {
    let mut c = Controller::new(ControllerConfig {
        mode: ModeKind::Button,
        ..Default::default()
    })
    .unwrap();
    let act = ActuatorStatus {
        heartbeat: 0,
        closure: Some(0.0),
        enabled: true,
    };
    let inputs = |hb: u32, arm: bool| Inputs {
        actuator: Some(ActuatorStatus {
            heartbeat: hb,
            ..act
        }),
        commands: UserCommands {
            arm,
            ..Default::default()
        },
        ..Default::default()
    };
    assert_eq!(
        c.step(&inputs(1, true), 1.0).state.supervisor,
        SupervisorState::Armed
    );
    let out = c.step(&inputs(2, false), 0.5);
    assert_eq!(out.state.supervisor, SupervisorState::Faulted);
    assert!(out.state.latched_faults.contains(Fault::ClockInvalid));
    let out = c.step(&inputs(3, false), f64::NAN);
    assert_eq!(out.state.supervisor, SupervisorState::Faulted);
    assert_eq!(
        c.step(&inputs(4, false), 1.1).state.supervisor,
        SupervisorState::Faulted
    );
    assert_eq!(
        c.step(&inputs(5, true), 1.2).state.supervisor,
        SupervisorState::Armed
    );
}

#[test]
fn starts_disarmed_and_never_closes_before_arming() {
    let mut r = Rig::vision();
    r.z_mm = Some(300.0);
    r.run(6.0);
    assert_eq!(r.ctrl.state().supervisor, SupervisorState::Disarmed);
    assert_eq!(r.phase(), Phase::Idle);
    assert!(r.commands.iter().all(|c| c.1 == 90));
}

#[test]
fn button_mode_from_a_script_with_bounces() {
    let script = Script::parse(
        "time_s,event,value\n0.0,arm\n\
         # a 10 ms bounce: ignored\n0.50,grasp_button,1\n0.51,grasp_button,0\n\
         # a real press\n1.00,grasp_button,1\n1.01,grasp_button,0\n1.02,grasp_button,1\n1.20,grasp_button,0\n\
         4.00,release_button,1\n4.20,release_button,0\n",
    )
    .unwrap();
    let cfg = ControllerConfig {
        mode: ModeKind::Button,
        ..Default::default()
    };
    let mut player = ScriptPlayer::new(&script, cfg.fsr.clone());
    let mut r = Rig::new(cfg);
    r.frames_on = false; // button mode needs no camera
    let mut transitions = Vec::new();
    for k in 0..700 {
        let t = k as f64 * DT;
        let tick = player.advance(t);
        r.grasp_button = tick.buttons.grasp;
        r.release_button = tick.buttons.release;
        let out = r.step_with(tick.commands);
        for e in out.events {
            if let EventKind::Mode { to, reason, .. } = e.kind {
                transitions.push((e.time_s, to, reason));
            }
        }
    }
    assert!(player.finished());
    assert_eq!(
        r.ctrl.state().supervisor,
        SupervisorState::Armed,
        "no camera faults"
    );
    let closing: Vec<_> = transitions
        .iter()
        .filter(|x| x.1 == Phase::Closing)
        .collect();
    assert_eq!(closing.len(), 1, "{transitions:?}");
    // Debounce 30 ms from the last raw change at 1.02 s.
    assert!((closing[0].0 - 1.05).abs() < 1e-9, "{transitions:?}");
    assert_eq!(closing[0].2, Reason::GraspButton);
    let releasing = transitions
        .iter()
        .find(|x| x.1 == Phase::Releasing)
        .unwrap();
    assert!((releasing.0 - 4.03).abs() < 1e-9);
    assert_eq!(r.phase(), Phase::Idle);
}

#[test]
fn force_mode_from_a_script_dead_zone_and_trigger() {
    let script = Script::parse(
        "0.0,arm\n0.5,fsr_adc,3\n1.0,fsr_adc,5\n1.5,force_n,0.0\n2.0,force_n,2.0\n2.5,force_n,0.0\n",
    )
    .unwrap();
    let cfg = ControllerConfig {
        mode: ModeKind::Force,
        ..Default::default()
    };
    let mut player = ScriptPlayer::new(&script, cfg.fsr.clone());
    let mut r = Rig::new(cfg);
    r.frames_on = false;
    let mut first_close = None;
    for k in 0..600 {
        let t = k as f64 * DT;
        let tick = player.advance(t);
        // The fingertip reads the larger of the user's touch (script) and the glove's contact.
        let glove_adc = r.glove.status().fsr_adc;
        r.fsr_override = Some(tick.fsr_adc.unwrap_or(0).max(glove_adc));
        let out = r.step_with(tick.commands);
        if first_close.is_none() && out.state.mode.phase == Phase::Closing {
            first_close = Some(t);
        }
    }
    let t = first_close.expect("closed");
    // 3 and 5 counts are inside the Δ5 dead zone; 2 N at 2.0 s triggers after 2 samples.
    assert!((t - 2.01).abs() < 1e-9, "{t}");
    let m = r.mode_transitions();
    assert!(
        matches!(m[0].3, Reason::ForceAboveThreshold { force_n, .. } if (force_n - 2.0).abs() < 0.05)
    );
    assert_eq!(r.phase(), Phase::Holding);
    assert_eq!(
        m.iter().filter(|x| x.2 == Phase::Closing).count(),
        1,
        "{m:?}"
    );
}

#[test]
fn events_log_as_json_and_config_loads_from_toml() {
    let mut r = Rig::vision();
    r.arm();
    r.approach_until_closing();
    for e in &r.events {
        let line = serde_json::to_string(e).unwrap();
        let back: Event = serde_json::from_str(&line).unwrap();
        assert_eq!(&back, e);
    }
    let line = serde_json::to_string(r.events.last().unwrap()).unwrap();
    assert!(
        line.contains("\"event\":\"mode\"") && line.contains("\"to\":\"closing\""),
        "{line}"
    );
    assert!(line.contains("\"code\":\"delay_elapsed\""), "{line}");

    let cfg = ControllerConfig::from_toml_str(
        "mode = \"force\"\n[vision]\ndelay_s = 2.5\n[vision.tau]\nmodel = \"fixed\"\ntau_mm = 450.0\n\
         [force]\nthreshold = { adc = 300 }\n[fsr]\nadc = { bits = 12, v_ref_v = 3.3 }\n\
         divider = { v_plus_v = 5.0, r_m_ohm = 3000.0 }\n\
         calibration = [{ adc = 0, force_n = 0.0 }, { adc = 2000, force_n = 5.0 }]\n\
         [cycle]\nhold_time_s = 6.0\n",
    )
    .unwrap();
    assert_eq!(cfg.mode, ModeKind::Force);
    assert_eq!(cfg.vision.delay_s, 2.5);
    assert_eq!(cfg.vision.tau, TauModel::Fixed { tau_mm: 450.0 });
    assert_eq!(cfg.fsr.force_n_from_adc(1000), 2.5);
    let e = ControllerConfig::from_toml_str("[servo]\nclosure_max = 1.5\n").unwrap_err();
    assert!(e.to_string().contains("servo.closure_max"), "{e}");
    let e = ControllerConfig::from_toml_str("[vision]\ndelay = 3\n").unwrap_err();
    assert!(e.to_string().contains("delay"), "{e}");
    let e = ControllerConfig::from_toml_str("[vision.tau]\nmodel = \"fixed\"\ntau_mm = 50.0\n")
        .unwrap_err();
    assert!(e.to_string().contains("200..=10000"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    /// Whatever the inputs, the command is within 0..=180, and never closes (> 90) unless the
    /// supervisor is armed; never closes past the travel limit.
    #[test]
    fn supervisor_never_outputs_close_while_not_armed(
        steps in proptest::collection::vec(
            (any::<bool>(), prop_oneof![Just(None), (200.0f64..900.0).prop_map(Some)], 0u16..1100,
             any::<bool>(), any::<bool>(), 0u8..20, any::<bool>()),
            1..400)
    ) {
        let mut cfg = ControllerConfig::default();
        cfg.vision.delay_s = 0.05;
        let mut c = Controller::new(cfg).unwrap();
        let mut glove = GloveSim::new(GloveSimConfig::default());
        glove.set_object(Some(SimObject { contact_closure: 0.6 }));
        let mut frame = 0u64;
        for (k, (new_frame, z, adc, estop, release, cmd, hb)) in steps.into_iter().enumerate() {
            let det = detection(z);
            if new_frame { frame += if cmd == 0 { 0 } else { 1 }; }
            let s = glove.status();
            let fsr = [adc.max(s.fsr_adc)];
            let inputs = Inputs {
                depth: new_frame.then_some(DepthInput {
                    info: FrameInfo { frame, valid_pixels: if cmd == 1 { 0 } else { 100 }, total_pixels: 100 },
                    detection: &det,
                }),
                fsr_adc: &fsr,
                buttons: Buttons { grasp: cmd == 2, release },
                actuator: Some(ActuatorStatus { heartbeat: if hb { k as u32 } else { 0 }, ..s.actuator() }),
                estop,
                commands: UserCommands { arm: cmd >= 10, disarm: cmd == 3, release: cmd == 4 },
            };
            let out = c.step(&inputs, k as f64 * 0.02);
            prop_assert!(out.servo_command <= 180);
            if out.state.supervisor != SupervisorState::Armed {
                prop_assert!(out.servo_command <= 90, "{:?}", out);
            }
            let g = glove.step(0.02, out.servo_command);
            prop_assert!((0.0..=1.0).contains(&g.closure));
            prop_assert!(g.closure <= 0.98 + 0.02, "{g:?}");
        }
    }
}

#[test]
fn intent_rule_locks_closes_and_exposes_the_target() {
    let mut cfg = ControllerConfig::default();
    cfg.vision.tau = TauModel::Fixed { tau_mm: 400.0 };
    cfg.vision.target_rule = exograsp_control::vision::VisionTargetRule::Intent;
    let mut r = Rig::new(cfg);
    r.arm();
    // Approach from 700 mm at 100 mm/s on to the object (150 mm), then hidden by the hand.
    let mut z = 700.0;
    let mut locked = None;
    while r.phase() != Phase::Closing {
        z -= 100.0 * DT;
        r.z_mm = (z > 150.0).then_some(z);
        let out = r.step();
        if out.state.mode.phase == Phase::Armed {
            let t = out.state.target.expect("a locked target in the state");
            assert!(t.locked);
            assert!(t.cluster_id == Some(0) || z <= 150.0, "{t:?} at {z}");
            assert!(
                (t.centroid_mm[2] - z).abs() < 20.0 || z <= 150.0,
                "{t:?} at {z}"
            );
            locked.get_or_insert(t.track_id);
        }
        assert!(r.t < 20.0, "never closed: {:?}", r.mode_transitions());
    }
    let m = r.mode_transitions();
    assert!(matches!(&m[0].3, Reason::Intent(_)), "{m:?}");
    assert!((m[1].0 - m[0].0 - 3.0).abs() < DT + 1e-9, "{m:?}");
    let locked = locked.expect("armed").expect("tracked");
    let out = r.run(1.0);
    assert_eq!(out.state.target.unwrap().track_id, Some(locked));
    // The state serialises with the target.
    let json = serde_json::to_string(&out.state).unwrap();
    assert!(json.contains("\"target\":{\"track_id\":"), "{json}");
}
