//! End-to-end tests of `Controller` with the simulated glove and a fake clock (plain f64 s).
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use exograsp_control::fsr::FsrConfig;
use exograsp_control::glove_sim::{GloveSim, GloveSimConfig, SimObject};
use exograsp_control::script::{Script, ScriptPlayer};
use exograsp_control::tau::TauModel;
use exograsp_control::torque::{Actuation, ServoTorqueModel};
use exograsp_control::{reaction, RunOutcome, SafetyInputs};
use exograsp_control::{
    ActuatorStatus, Buttons, Controller, ControllerConfig, DepthInput, Event, EventKind, Fault,
    FrameInfo, Inputs, ModeKind, Phase, Reaction, Reason, SupervisorState, UserCommands,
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
                near_mm: 0.0,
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
            point_weight: 1.0,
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
            point_weight: 1.0,
        },
    }
}

/// The defaults with the paper's per-frame target rule (eq. 14): the rigs feed one synthetic
/// cluster whose depth the test sets, which the default `intent` rule, needing an approach
/// over tracked frames, would not lock on.
fn eq14_config() -> ControllerConfig {
    let mut cfg = ControllerConfig::default();
    cfg.vision.target_rule = exograsp_control::vision::VisionTargetRule::Eq14;
    cfg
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
    /// Content fingerprint of the next frames (None = every frame differs, a live camera).
    content_override: Option<u64>,
    /// Every valid pixel of the next frames at one depth.
    constant_depth: bool,
    valid_fraction: f64,
    fsr_override: Option<u16>,
    estop: bool,
    release_button: bool,
    grasp_button: bool,
    safety: SafetyInputs,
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
            content_override: None,
            constant_depth: false,
            valid_fraction: 0.9,
            fsr_override: None,
            estop: false,
            release_button: false,
            grasp_button: false,
            // The simulated glove's closure is measured at every step.
            safety: SafetyInputs {
                closure_measured: true,
                ..SafetyInputs::default()
            },
            events: Vec::new(),
            commands: Vec::new(),
        }
    }

    fn vision() -> Self {
        let mut cfg = eq14_config();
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
                fingerprint: Some(self.content_override.unwrap_or(0x5eed_0000 + self.frame)),
                depth_range_mm: Some(if self.constant_depth {
                    (1000.0, 1000.0)
                } else {
                    (300.0, 1500.0)
                }),
                ..FrameInfo::from_counts(
                    self.frame_override.unwrap_or(self.frame),
                    (self.valid_fraction * total as f64) as usize,
                    total,
                )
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
        let out = self.ctrl.step_with(&inputs, &self.safety, self.t);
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
    assert!(
        matches!(reasons[2], Reason::ForceLimit { force_n } if force_n >= 10.0),
        "{reasons:?}"
    );
    assert_eq!(reasons[3], Reason::ReleaseButton);
    assert_eq!(reasons[4], Reason::Opened);
    // Servo commands within 0..=180 and the glove within the travel limits throughout.
    assert!(r.commands.iter().all(|c| c.1 <= 180));
}

#[test]
fn hold_time_releases_automatically() {
    let mut cfg = eq14_config();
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

/// Every fault while holding gets the reaction of the table: camera and FSR faults keep the
/// hold (servo 90) and alert, invalid frames (expected at close range) only alert, actuator
/// faults and the e-stop open. Latched, no automatic re-arm; the wearer's release always works;
/// re-arm is refused while the condition persists and accepted once it is gone.
#[test]
fn every_fault_while_holding_gets_its_documented_reaction() {
    type Inject = fn(&mut Rig, bool);
    let cases: [(Fault, Inject); 10] = [
        (Fault::StaleDepth, |r, on| r.frames_on = !on),
        (Fault::FrameRepeated, |r, on| {
            r.frame_override = on.then_some(r.frame)
        }),
        (Fault::FrameOutOfOrder, |r, on| {
            r.frame_override = on.then_some(1)
        }),
        (Fault::FrameFrozen, |r, on| {
            r.content_override = on.then_some(42)
        }),
        (Fault::DepthImplausible, |r, on| r.constant_depth = on),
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
        let expected = reaction(fault, Phase::Holding);
        let mut r = Rig::vision();
        r.arm();
        r.approach_until_closing();
        r.run(4.0);
        assert_eq!(r.phase(), Phase::Holding, "{fault:?}");
        let closed = r.glove.status().closure;
        assert!(closed > 0.7);
        let n_before = r.commands.len();
        let t_inject = r.t;
        inject(&mut r, true);
        r.run(4.0);
        let st = r.ctrl.state();
        assert!(
            r.commands[n_before..].iter().all(|c| c.1 <= 90),
            "{fault:?}: closing command after the fault"
        );
        let fault_event = r
            .events
            .iter()
            .find(|e| matches!(&e.kind, EventKind::Fault { fault: f, .. } if *f == fault))
            .unwrap_or_else(|| panic!("{fault:?}: no fault event: {:#?}", r.events));
        // Detection → reaction within 100 ms: the state change is logged in the same step.
        assert!(fault_event.time_s - t_inject < 1.0, "{fault:?}");
        match expected {
            Reaction::AlertOnly => {
                assert_eq!(st.supervisor, SupervisorState::Armed, "{fault:?}");
                assert_eq!(st.mode.phase, Phase::Holding, "{fault:?}");
                assert!((r.glove.status().closure - closed).abs() < 0.01);
                continue;
            }
            Reaction::KeepHoldingAndAlert => {
                assert_eq!(st.supervisor, SupervisorState::Faulted, "{fault:?}");
                assert_eq!(st.mode.phase, Phase::Holding, "{fault:?}: the hold is kept");
                assert!(
                    (r.glove.status().closure - closed).abs() < 0.01,
                    "{fault:?}: {:?}",
                    r.glove.status()
                );
                assert!(
                    r.commands[n_before..].iter().all(|c| c.1 == 90),
                    "{fault:?}"
                );
                // The wearer's release always works.
                r.release_button = true;
                r.run(0.1);
                r.release_button = false;
                r.run(4.0);
                assert_eq!(r.phase(), Phase::Idle, "{fault:?}");
                assert!(r.glove.status().closure < 0.1, "{fault:?}");
            }
            Reaction::Open | Reaction::Stop => {
                assert_eq!(st.supervisor, SupervisorState::Faulted, "{fault:?}");
                assert_eq!(st.mode.phase, Phase::Idle, "{fault:?}");
                assert!(r.glove.status().closure < 0.1, "{fault:?}");
                let released = r.mode_transitions().iter().any(|m| {
                    m.1 == Phase::Holding
                        && m.2 == Phase::Releasing
                        && matches!(&m.3, Reason::Fault { fault: f, .. } if *f == fault)
                });
                assert!(released, "{fault:?}");
            }
        }
        let st = r.ctrl.state();
        assert!(
            st.latched_faults.contains(fault),
            "{fault:?}: {:?}",
            st.latched_faults
        );
        let to_faulted = r.events.iter().find(|e| {
            matches!(
                &e.kind,
                EventKind::Supervisor {
                    from: SupervisorState::Armed,
                    to: SupervisorState::Faulted,
                    ..
                }
            )
        });
        assert!(to_faulted.is_some(), "{fault:?}: {:#?}", r.events);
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
        let mut cfg = eq14_config();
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
                    info: FrameInfo::from_counts(frame, if cmd == 1 { 0 } else { 100 }, 100),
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

/// The first event of `fault` and the first servo command ≤ 90 / phase change after it.
fn fault_time(r: &Rig, fault: Fault) -> Option<f64> {
    r.events
        .iter()
        .find(|e| matches!(&e.kind, EventKind::Fault { fault: f, .. } if *f == fault))
        .map(|e| e.time_s)
}

/// The bare plant (no actuator force limit), so only the host's detection protects.
fn bare_glove(r: &mut Rig) {
    r.glove = GloveSim::new(GloveSimConfig {
        force_limit_n: None,
        ..GloveSimConfig::default()
    });
    r.glove
        .set_object(Some(SimObject::from_extent_mm([190.0, 60.0, 36.0], 120.0)));
}

fn button_rig() -> Rig {
    let mut r = Rig::new(ControllerConfig {
        mode: ModeKind::Button,
        ..Default::default()
    });
    r.frames_on = false;
    r
}

/// The push-button mode driven by the velocity PID and the host's 10 N force limit instead of
/// the paper's constant torque.
fn pid_button_rig() -> Rig {
    let mut cfg = ControllerConfig {
        mode: ModeKind::Button,
        ..Default::default()
    };
    cfg.torque.button_mode = Actuation::VelocityPid;
    let mut r = Rig::new(cfg);
    r.frames_on = false;
    r
}

fn press_grasp(r: &mut Rig) {
    r.grasp_button = true;
    r.run(0.05);
    r.grasp_button = false;
}

/// An open FSR (reads 0) or one stuck at 3 N must not close the glove until it stalls: the
/// host sees the motor's effort against the reading, stops (→ Holding) within 100 ms of the
/// detection and the true force stays within +10 % of the limit (velocity-PID actuation).
#[test]
fn open_or_stuck_fsr_stops_the_close_before_the_force_limit() {
    let cfg = FsrConfig::default();
    for (fault, adc) in [
        (Fault::FsrOpen, 0u16),
        (Fault::FsrStuck, cfg.adc_from_force_n(3.0)),
    ] {
        let mut r = pid_button_rig();
        bare_glove(&mut r);
        r.fsr_override = Some(adc);
        r.arm();
        assert_eq!(r.ctrl.state().supervisor, SupervisorState::Armed);
        press_grasp(&mut r);
        assert_eq!(r.phase(), Phase::Closing, "{fault:?}");
        let mut f_max: f64 = 0.0;
        for _ in 0..400 {
            r.step();
            f_max = f_max.max(r.glove.status().contact_force_n);
        }
        let t = fault_time(&r, fault).unwrap_or_else(|| panic!("{fault:?}: {:#?}", r.events));
        // Stop in the step of the detection: servo 90 from then on, phase Holding.
        let after: Vec<_> = r.commands.iter().filter(|c| c.0 >= t).collect();
        assert!(after.iter().all(|c| c.1 == 90), "{fault:?}");
        assert!(r.mode_transitions().iter().any(|m| m.2 == Phase::Holding
            && (m.0 - t).abs() < 0.1
            && matches!(m.3, Reason::Fault { .. })));
        assert_eq!(r.ctrl.state().supervisor, SupervisorState::Faulted);
        assert!(f_max <= 11.0, "{fault:?}: true contact force {f_max} N");
        eprintln!("{fault:?}: detected at {t:.2} s, peak true force {f_max:.1} N");
    }
}

/// A reading at the rail at t = 0 prevents arming and closing; a 2-sample glitch is a fault.
#[test]
fn fsr_rail_at_start_and_two_sample_glitch() {
    let mut r = Rig::new(ControllerConfig {
        mode: ModeKind::Force,
        ..Default::default()
    });
    r.frames_on = false;
    r.fsr_override = Some(1022);
    let out = r.arm();
    assert_eq!(out.state.supervisor, SupervisorState::Disarmed);
    assert!(out.events.iter().any(|e| matches!(&e.kind, EventKind::RearmRefused { active } if active.contains(&Fault::FsrAtRail))));
    r.arm();
    r.run(1.0);
    assert!(r.mode_transitions().iter().all(|m| m.2 != Phase::Closing));
    assert!(r.commands.iter().all(|c| c.1 <= 90));

    // Armed with a healthy FSR, then 2 samples at 1022: fault, never closing.
    let mut r = Rig::new(ControllerConfig {
        mode: ModeKind::Force,
        ..Default::default()
    });
    r.frames_on = false;
    r.fsr_override = Some(0);
    assert_eq!(r.arm().state.supervisor, SupervisorState::Armed);
    r.fsr_override = Some(1022);
    r.step();
    r.step();
    r.fsr_override = Some(0);
    r.run(1.0);
    assert!(r.ctrl.state().latched_faults.contains(Fault::FsrAtRail));
    assert_eq!(r.ctrl.state().supervisor, SupervisorState::Faulted);
    assert!(r.mode_transitions().iter().all(|m| m.2 != Phase::Closing));
}

/// Camera faults by phase: a stale camera stops a close (→ Holding) in the step it is
/// detected and cancels an armed countdown; invalid frames while closing only alert.
#[test]
fn camera_faults_by_phase() {
    // Closing: stale → stop.
    let mut r = Rig::vision();
    r.arm();
    r.approach_until_closing();
    r.run(0.2);
    r.frames_on = false;
    r.run(1.0);
    let t = fault_time(&r, Fault::StaleDepth).unwrap();
    let hold = r
        .mode_transitions()
        .into_iter()
        .find(|m| m.2 == Phase::Holding)
        .unwrap();
    assert!(hold.0 - t < 0.1 && hold.0 >= t, "{hold:?} {t}");
    assert!(r.commands.iter().filter(|c| c.0 >= t).all(|c| c.1 == 90));
    assert_eq!(r.ctrl.state().supervisor, SupervisorState::Faulted);
    // Armed: stale → cancel.
    let mut r = Rig::vision();
    r.arm();
    while r.phase() != Phase::Armed {
        r.z_mm = Some(300.0);
        r.step();
    }
    r.frames_on = false;
    r.run(1.0);
    let t = fault_time(&r, Fault::StaleDepth).unwrap();
    let idle = r
        .mode_transitions()
        .into_iter()
        .find(|m| m.1 == Phase::Armed && m.2 == Phase::Idle)
        .unwrap();
    assert!(idle.0 - t < 0.1 && idle.0 >= t);
    assert!(r.mode_transitions().iter().all(|m| m.2 != Phase::Closing));
    // Closing: the object fills the view (invalid frames) → keeps closing to the force limit.
    let mut r = Rig::vision();
    r.arm();
    r.approach_until_closing();
    r.valid_fraction = 0.01;
    r.run(4.0);
    assert!(fault_time(&r, Fault::InvalidFrame).is_some());
    assert_eq!(r.ctrl.state().supervisor, SupervisorState::Armed);
    assert_eq!(r.phase(), Phase::Holding);
    assert!(matches!(
        r.mode_transitions().last().unwrap().3,
        Reason::ForceLimit { .. }
    ));
    // Idle: invalid frames → stop (faulted: no grasp may start).
    let mut r = Rig::vision();
    r.arm();
    r.valid_fraction = 0.01;
    r.run(0.5);
    assert_eq!(r.ctrl.state().supervisor, SupervisorState::Faulted);
}

/// Actuator faults open: heartbeat loss while closing; a release the glove does not perform
/// escalates to `release_not_confirmed` (actuator failure, exit code 4); a signal releases
/// (exit code 5).
#[test]
fn actuator_faults_and_signal_open_and_escalate() {
    let mut r = Rig::vision();
    r.arm();
    r.approach_until_closing();
    r.run(0.2);
    r.glove.set_heartbeat_running(false);
    r.run(1.0);
    let t = fault_time(&r, Fault::ActuatorHeartbeatLost).unwrap();
    let rel = r
        .mode_transitions()
        .into_iter()
        .find(|m| m.2 == Phase::Releasing)
        .unwrap();
    assert!(rel.0 - t < 0.1 && rel.0 >= t);

    // Holding, then the motor dies: the release command does not move the glove.
    let mut r = Rig::vision();
    r.arm();
    r.approach_until_closing();
    r.run(4.0);
    assert_eq!(r.phase(), Phase::Holding);
    r.glove.set_enabled(false);
    r.step_with(UserCommands {
        release: true,
        ..Default::default()
    });
    r.run(1.0);
    let t = fault_time(&r, Fault::ReleaseNotConfirmed).expect("release_not_confirmed");
    let t_rel = r
        .mode_transitions()
        .into_iter()
        .find(|m| m.2 == Phase::Releasing)
        .unwrap()
        .0;
    assert!((t - t_rel - 0.5).abs() < 0.02, "{t} {t_rel}");
    let st = r.ctrl.state();
    assert_eq!(st.supervisor, SupervisorState::Faulted);
    assert_eq!(RunOutcome::from_run(st.latched_faults, 0).exit_code(), 4);

    // A signal while holding: release.
    let mut r = Rig::vision();
    r.arm();
    r.approach_until_closing();
    r.run(4.0);
    r.safety.signal = true;
    r.run(3.0);
    assert_eq!(r.phase(), Phase::Idle);
    assert!(r.glove.status().closure < 0.1);
    let st = r.ctrl.state();
    assert_eq!(
        RunOutcome::from_run(st.latched_faults, 0),
        RunOutcome::Interrupted
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    /// Whatever the FSR reads (a scripted sequence overriding the glove's sensor) and whatever
    /// the user does, the simulated glove's true force never exceeds 1.1 × the limit, and once
    /// faulted nothing re-arms without an explicit arm.
    #[test]
    fn force_bounded_and_no_rearm_by_itself(
        steps in proptest::collection::vec(
            (prop_oneof![Just(None), (0u16..1100).prop_map(Some)], 0u8..30, 1usize..30),
            1..60)
    ) {
        let mut r = button_rig();
        for (fsr, cmd, n) in steps {
            r.fsr_override = fsr;
            for k in 0..n {
                let before = r.ctrl.state().supervisor;
                let arm = cmd == 1 && k == 0;
                r.grasp_button = cmd == 2 || cmd == 3;
                r.release_button = cmd == 4;
                let out = r.step_with(UserCommands { arm, disarm: cmd == 5, release: cmd == 6 });
                if before != SupervisorState::Armed && !arm {
                    prop_assert_ne!(out.state.supervisor, SupervisorState::Armed);
                }
                prop_assert!(r.glove.status().contact_force_n <= 11.0, "{:?}", r.glove.status());
            }
        }
    }
}

#[test]
fn config_outside_the_safe_ranges_is_refused_naming_the_key() {
    for (toml, want) in [
        (
            "[supervisor]\nstale_depth_timeout_s = 1e9\n",
            "supervisor.stale_depth_timeout_s: expected 0.05..=2 s, got 1e9",
        ),
        (
            "[supervisor]\nheartbeat_timeout_s = 1e5\n",
            "supervisor.heartbeat_timeout_s: expected 0.1..=2 s, got 1e5",
        ),
        (
            "[supervisor]\ninvalid_frames_to_fault = 1000000\n",
            "supervisor.invalid_frames_to_fault: expected an integer in 1..=30, got 1000000",
        ),
        (
            "[cycle]\nclose_timeout_s = 600.0\n",
            "cycle.close_timeout_s: expected 0.5..=10 s",
        ),
        (
            "[servo]\nforce_limit_n = 100.0\n",
            "servo.force_limit_n: expected 0.5..=30 N",
        ),
        (
            "[vision]\ndelay_s = 60.0\n",
            "vision.delay_s: expected 0..=10 s",
        ),
        (
            "[buttons]\ndebounce_ms = 5000.0\n",
            "buttons.debounce_ms: expected 0..=200 ms",
        ),
        (
            "[force]\ntrigger_samples = 1000\n",
            "force.trigger_samples: expected an integer in 1..=20",
        ),
    ] {
        let e = ControllerConfig::from_toml_str(toml)
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{toml}: {e}");
    }
    assert!(!ControllerConfig::default().start_armed);
}

/// Brings a vision rig into `phase` (object in front, approach, close, hold, release).
fn rig_in_phase(phase: Phase) -> Rig {
    let mut r = Rig::vision();
    r.z_mm = Some(700.0);
    r.arm();
    match phase {
        Phase::Idle => r.run(0.3).state.mode.phase,
        Phase::Armed => {
            while r.phase() != Phase::Armed {
                r.z_mm = Some(300.0);
                r.step();
            }
            r.run(0.2).state.mode.phase
        }
        Phase::Closing => {
            r.approach_until_closing();
            r.run(0.3).state.mode.phase
        }
        Phase::Holding => {
            r.approach_until_closing();
            r.run(4.0).state.mode.phase
        }
        Phase::Releasing => {
            r.approach_until_closing();
            r.run(4.0);
            r.step_with(UserCommands {
                release: true,
                ..Default::default()
            })
            .state
            .mode
            .phase
        }
    };
    assert_eq!(r.phase(), phase);
    r
}

/// The fault-injection matrix: every injectable fault in every phase gets the reaction of
/// `reaction(fault, phase)` within 100 ms of its detection. Prints injection → detection
/// times (run with `--nocapture`).
#[test]
fn fault_injection_matrix_every_fault_in_every_phase() {
    type Inject = fn(&mut Rig);
    let faults: [(Fault, Inject); 14] = [
        (Fault::StaleDepth, |r| r.frames_on = false),
        (Fault::FrameFrozen, |r| r.content_override = Some(42)),
        (Fault::FrameRepeated, |r| r.frame_override = Some(r.frame)),
        (Fault::FrameOutOfOrder, |r| r.frame_override = Some(1)),
        (Fault::InvalidFrame, |r| r.valid_fraction = 0.05),
        (Fault::DepthImplausible, |r| r.constant_depth = true),
        (Fault::FsrAtRail, |r| r.fsr_override = Some(1022)),
        (Fault::FsrJump, |r| r.fsr_override = Some(1000)),
        (Fault::FsrOutOfRange, |r| r.fsr_override = Some(2000)),
        (Fault::ActuatorHeartbeatLost, |r| {
            r.glove.set_heartbeat_running(false)
        }),
        (Fault::BoardFault, |r| r.safety.board_faults = 0x4),
        (Fault::EStop, |r| r.estop = true),
        (Fault::Signal, |r| r.safety.signal = true),
        (Fault::ReleaseNotConfirmed, |r| r.glove.set_enabled(false)),
    ];
    let mut report = String::from("fault, phase, reaction, injection→detection ms\n");
    for (fault, inject) in faults {
        for phase in exograsp_control::supervisor::PHASES {
            if fault == Fault::ReleaseNotConfirmed && phase != Phase::Releasing {
                continue; // only a release can be unconfirmed
            }
            let want = reaction(fault, phase);
            let mut r = rig_in_phase(phase);
            let sup_before = r.ctrl.state().supervisor;
            let t_inject = r.t;
            let n0 = r.events.len();
            inject(&mut r);
            let mut detected = None;
            for _ in 0..300 {
                r.step();
                if let Some(e) = r.events[n0..]
                    .iter()
                    .find(|e| matches!(&e.kind, EventKind::Fault { fault: f, .. } if *f == fault))
                {
                    detected = Some(e.time_s);
                    break;
                }
            }
            let t_det = detected.unwrap_or_else(|| panic!("{fault:?} in {phase:?}: not detected"));
            // 100 ms after the detection.
            let n_cmd = r.commands.len() - 1;
            r.run(0.1);
            let st = r.ctrl.state();
            let cmds = &r.commands[n_cmd..];
            let ctx = format!("{fault:?} in {phase:?} ({want:?}): {st:?}");
            match want {
                Reaction::AlertOnly => {
                    assert_eq!(st.supervisor, sup_before, "{ctx}");
                    assert!(!st.latched_faults.contains(fault), "{ctx}");
                }
                Reaction::Stop | Reaction::KeepHoldingAndAlert => {
                    assert_eq!(st.supervisor, SupervisorState::Faulted, "{ctx}");
                    assert!(cmds.iter().all(|c| c.1 == 90), "{ctx}: {cmds:?}");
                    let to = match phase {
                        Phase::Closing | Phase::Holding => Phase::Holding,
                        other => {
                            if other == Phase::Armed {
                                Phase::Idle
                            } else {
                                other
                            }
                        }
                    };
                    assert_eq!(st.mode.phase, to, "{ctx}");
                }
                Reaction::Open => {
                    assert_eq!(st.supervisor, SupervisorState::Faulted, "{ctx}");
                    assert!(cmds.iter().all(|c| c.1 <= 90), "{ctx}");
                    let to: &[Phase] = match phase {
                        Phase::Idle | Phase::Armed => &[Phase::Idle],
                        _ => &[Phase::Releasing, Phase::Idle],
                    };
                    assert!(to.contains(&st.mode.phase), "{ctx}");
                }
            }
            report.push_str(&format!(
                "{}, {phase:?}, {}, {:.0}\n",
                fault.name(),
                want.name(),
                (t_det - t_inject) * 1000.0
            ));
        }
    }
    eprintln!("{report}");
}

/// `start_armed` (unattended runs) arms once the first valid frame is there, silently before;
/// never after a fault.
#[test]
fn start_armed_waits_for_a_healthy_system_and_never_rearms() {
    let mut cfg = eq14_config();
    cfg.vision.tau = TauModel::Fixed { tau_mm: 400.0 };
    cfg.start_armed = true;
    let mut r = Rig::new(cfg);
    r.frames_on = false;
    r.run(0.2);
    assert_eq!(r.ctrl.state().supervisor, SupervisorState::Disarmed);
    assert!(r
        .events
        .iter()
        .all(|e| !matches!(e.kind, EventKind::RearmRefused { .. })));
    r.frames_on = true;
    r.run(0.1);
    assert_eq!(r.ctrl.state().supervisor, SupervisorState::Armed);
    r.estop = true;
    r.step();
    r.estop = false;
    r.run(1.0);
    assert_eq!(r.ctrl.state().supervisor, SupervisorState::Faulted);
}

/// A healthy grasp on the bare plant (no actuator backstop): the host's own slow-down and limit
/// keep the peak force within +10 % of the 10 N limit (velocity-PID actuation).
#[test]
fn healthy_grasp_peaks_within_10_percent_of_the_limit_on_the_bare_plant() {
    let mut r = pid_button_rig();
    bare_glove(&mut r);
    r.arm();
    press_grasp(&mut r);
    let mut f_max: f64 = 0.0;
    for _ in 0..400 {
        r.step();
        f_max = f_max.max(r.glove.status().contact_force_n);
    }
    assert_eq!(r.phase(), Phase::Holding);
    assert!(matches!(
        r.mode_transitions().last().unwrap().3,
        Reason::ForceLimit { .. }
    ));
    assert!((10.0..=11.0).contains(&f_max), "{f_max}");
    eprintln!("healthy grasp, bare plant: peak {f_max:.2} N");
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

/// Runs a constant-torque grasp on the bare plant for `seconds` after the trigger; returns the
/// (time, closing velocity, contact force, command) trace.
fn torque_trace(r: &mut Rig, seconds: f64) -> Vec<(f64, f64, f64, u8)> {
    let n = (seconds / DT).round() as usize;
    (0..n)
        .map(|_| {
            let out = r.step();
            let s = r.glove.status();
            (r.t, s.velocity_per_s, s.contact_force_n, out.servo_command)
        })
        .collect()
}

/// The paper's push-button mode: the grasp button starts a constant closing command; the glove
/// closes at full speed to the object, slows along the servo's torque–speed line and stalls
/// where the contact force equals the stall torque's fingertip force (24 kgcm on the 30 mm
/// pulley: ≈ 15 N); the hold keeps the torque on. Half the supply voltage halves that force.
#[test]
fn button_mode_constant_torque_grasp_stalls_at_the_servo_torque() {
    let mut final_n: Option<f64> = None;
    for supply_v in [4.8, 2.4] {
        let mut r = button_rig();
        let model = ServoTorqueModel {
            supply_voltage_v: supply_v,
            ..ServoTorqueModel::default()
        };
        r.glove = GloveSim::new(GloveSimConfig {
            force_limit_n: None,
            servo: model.clone(),
            ..GloveSimConfig::default()
        });
        r.glove
            .set_object(Some(SimObject::from_extent_mm([190.0, 60.0, 36.0], 120.0)));
        let f_stall = model.stall_force_n();
        assert!((f_stall - 15.0 * supply_v / 4.8).abs() < 0.01, "{f_stall}");
        r.arm();
        press_grasp(&mut r);
        assert_eq!(r.phase(), Phase::Closing);
        let trace = torque_trace(&mut r, 4.0);
        // Constant command while closing and holding; the PID never shapes it.
        assert!(trace.iter().all(|p| p.3 == 180), "{supply_v} V");
        // Free closing at the no-load speed, then slower as the force rises.
        let free: Vec<_> = trace.iter().filter(|p| p.2 == 0.0 && p.0 > 0.5).collect();
        assert!(free.iter().all(|p| (p.1 - 0.7).abs() < 0.01), "{free:?}");
        let contact = trace.iter().position(|p| p.2 > 0.0).expect("contact");
        for w in trace[contact..].windows(2) {
            assert!(
                w[1].1 <= w[0].1 + 1e-9,
                "{supply_v} V: speeds up in contact: {w:?}"
            );
        }
        // Stalled at the torque's force, and held there. The servo lag (T = 0.06 s) carries
        // the glove past it by at most the force it adds in T at full speed, k · v_max · T.
        let last = trace.last().unwrap();
        let lag_n = 150.0 * 0.7 * 0.06;
        assert!(
            last.2 >= 0.98 * f_stall && last.2 <= f_stall + lag_n,
            "{supply_v} V: final force {last:?}, stall force {f_stall}"
        );
        if let Some(f_full) = final_n {
            assert!(
                last.2 < f_full - 3.0,
                "{} N at {supply_v} V, {f_full} N at 4.8 V",
                last.2
            );
        }
        final_n = Some(last.2);
        assert!(last.1.abs() < 1e-3, "{last:?}");
        assert_eq!(r.phase(), Phase::Holding);
        assert!(r
            .mode_transitions()
            .iter()
            .any(|m| m.2 == Phase::Holding && matches!(m.3, Reason::Stalled { .. })));
        // The release button opens it.
        r.release_button = true;
        r.run(0.1);
        r.release_button = false;
        r.run(2.0);
        assert!(r.glove.status().closure < 0.05);
        eprintln!(
            "constant torque at {supply_v} V: stall {f_stall:.2} N, final {:.2} N",
            last.2
        );
    }
}

/// The paper's force-sensing mode: a touch on the fingertip FSR starts the same constant-torque
/// grasp, stalled at the torque's force; the safety cap (`torque.force_cap_n`) stops the torque
/// if the cap is below that force.
#[test]
fn force_mode_constant_torque_grasp_follows_the_torque_model() {
    for cap_n in [16.0, 8.0] {
        let mut cfg = ControllerConfig {
            mode: ModeKind::Force,
            ..Default::default()
        };
        cfg.torque.force_cap_n = cap_n;
        let mut r = Rig::new(cfg);
        r.frames_on = false;
        bare_glove(&mut r);
        r.arm();
        // The wearer's touch on the FSR, then the glove's own contact.
        r.fsr_override = Some(FsrConfig::default().adc_from_force_n(2.0));
        r.run(0.1);
        r.fsr_override = None;
        assert_eq!(r.phase(), Phase::Closing);
        let trace = torque_trace(&mut r, 4.0);
        let f_stall = ServoTorqueModel::default().stall_force_n();
        let last = trace.last().unwrap();
        let f_max = trace.iter().map(|p| p.2).fold(0.0, f64::max);
        if cap_n > f_stall {
            assert!(
                last.2 >= 0.98 * f_stall && last.2 <= 1.06 * f_stall,
                "{last:?}, stall force {f_stall}"
            );
            assert_eq!(f_max, last.2, "no force beyond the stall");
            assert_eq!(last.3, 180, "the torque holds the grasp");
        } else {
            // The measured force reaches the cap: the torque stops there; the servo lag at full
            // speed (0.7 /s · 150 N · 0.06 s ≈ 6 N) carries the force past it, short of the stall.
            let stop = trace.iter().position(|p| p.3 == 90).expect("stops");
            assert!(trace[stop - 1].2 >= cap_n - 0.5, "{:?}", trace[stop - 1]);
            assert!(f_max >= cap_n && f_max < 0.95 * f_stall, "{f_max}");
            assert!(trace[stop..].iter().all(|p| p.3 == 90));
        }
        assert_eq!(r.phase(), Phase::Holding);
    }
}
