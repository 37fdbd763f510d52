//! # exograsp-control
//!
//! The pure decision layer of exograsp: from a depth frame's [`exograsp_core::Detection`], FSR
//! readings, button levels and the actuator status — with the time supplied by the caller — to a
//! continuous-rotation servo command (0..=180, 90 = stationary) and a log of events. No I/O, no
//! threads, no clocks: the same inputs at the same times always give the same outputs.
//!
//! | concept | module | paper |
//! |---|---|---|
//! | vision mode: eq. 15, `motor_state`, 3 s delay, k-of-n hysteresis | [`vision`] | eq. 15, Alg. 1, Sec. III-A |
//! | cluster tracking across frames (stable ids, gating, merges, splits) | [`track`] | departs (eq. 14 is per frame) |
//! | intent rule: the approached object over time; withdraw / pass-by cancels | [`intent`] | departs from eq. 14 (option `vision.target_rule`) |
//! | adaptive trigger distance τ | [`tau`] | Sec. II-C |
//! | FSR divider, ADC, power-law model, calibration | [`fsr`] | Sec. II-B, II-D |
//! | force-sensing mode, Δ5 dead zone | [`force`] | Sec. II-D |
//! | push-button mode, debouncing | [`button`] | Sec. II-D |
//! | grasp cycle (closing, holding, releasing) | [`cycle`] | Sec. II-D, III |
//! | velocity PID, limits (S, 90 = stop) | [`servo`] | Sec. II-C |
//! | constant torque: servo stall torque, pulley, cable tension; actuation per mode | [`torque`] | Sec. II-B, II-D |
//! | safety supervisor, fault × phase reaction table | [`supervisor`] | — |
//! | run outcomes and exit codes | [`outcome`] | — |
//! | simulated glove | [`glove_sim`] | Sec. II-B |
//! | the combined controller | [`controller`] | — |
//! | scripted inputs | [`script`] | — |
//!
//! ```
//! use exograsp_control::{Controller, ControllerConfig, Inputs, UserCommands};
//! let mut c = Controller::new(ControllerConfig::default()).unwrap();
//! let arm = Inputs { commands: UserCommands { arm: true, ..Default::default() }, ..Default::default() };
//! let out = c.step(&arm, 0.0);
//! assert_eq!(out.servo_command, 90);
//! ```
#![deny(missing_docs)]

mod bounds;
pub mod button;
pub mod controller;
pub mod cycle;
pub mod error;
pub mod event;
pub mod force;
pub mod fsr;
pub mod glove_sim;
pub mod intent;
pub mod outcome;
pub mod script;
pub mod servo;
pub mod supervisor;
pub mod tau;
pub mod torque;
pub mod track;
pub mod vision;

pub use controller::{
    ActuatorStatus, Buttons, Controller, ControllerConfig, ControllerState, DepthInput, Inputs,
    ModeKind, Output, UserCommands,
};
pub use cycle::MotionRequest;
pub use error::ControlError;
pub use event::{Event, EventKind, ModeState, Phase, Reason};
pub use outcome::RunOutcome;
pub use supervisor::{
    reaction, reaction_table_markdown, Fault, FaultSet, FaultSource, FrameInfo, Reaction,
    SafetyInputs, SupervisorState,
};

/// Tolerance on time comparisons against configured durations, s (absorbs floating-point
/// accumulation in the caller's clock: a 3 s delay elapses at 3.0 s, also when 3.0 is reached by
/// adding 0.1 thirty times).
pub const TIME_EPS_S: f64 = 1e-9;
