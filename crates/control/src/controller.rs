//! The top-level [`Controller`]: one mode + grasp cycle + velocity PID, wrapped by the safety
//! supervisor, behind one `step(inputs, now_s) -> Output` call per frame / per tick.
//!
//! Order of one step:
//! 1. clock check (time must be finite and non-decreasing; else `clock_invalid`, and the step
//!    uses the last valid time);
//! 2. latch the actuator status and the FSR readings; debounce the buttons;
//! 3. the supervisor evaluates every fault condition and the user's arm/disarm;
//! 4. the wearer's release (button / command) always applies; a fault that became active applies
//!    its reaction from [`crate::supervisor::reaction`] (stop, keep holding, open); disarmed: the
//!    grasp is released; armed: the mode's trigger (vision: the new frame and the delay; force:
//!    the readings; push-button: the grasp press), with `motor_state` = armed ∧ actuator
//!    enabled ∧ no FSR reading at the rail;
//! 5. the grasp cycle's automatic rules (force limit, travel limit, stall, hold, opened);
//! 6. the mode's actuation ([`crate::torque::Actuation`]) turns the phase's request into the
//!    servo command: the velocity PID (vision mode by default), or the paper's constant torque
//!    (force and push-button modes by default: a constant closing command while closing and holding,
//!    stopped at the closing travel limit and at `torque.force_cap_n`); while not armed the
//!    command is never above 90 (never closes).

use exograsp_core::Detection;
use serde::{Deserialize, Serialize};

use crate::button::{ButtonConfig, Debouncer, Edge, PushButtonMode};
use crate::cycle::{CycleConfig, Feedback, GraspCycle, MotionRequest};
use crate::error::ControlError;
use crate::event::Phase;
use crate::event::{Event, ModeState, Reason, StepCtx};
use crate::force::{ForceMode, ForceModeConfig};
use crate::fsr::FsrConfig;
use crate::servo::{LimitFlags, ServoConfig, VelocityPid, SERVO_STOP};
use crate::supervisor::{
    FaultSet, FrameInfo, Reaction, SafetyInputs, Supervisor, SupervisorConfig, SupervisorInputs,
    SupervisorState,
};
use crate::torque::{Actuation, TorqueConfig};
use crate::vision::{TargetIdentity, TargetObservation, VisionConfig, VisionMode};

/// Which control mode drives the glove.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    /// Vision-based (eq. 15, the paper's contribution).
    Vision,
    /// Force-sensing (fingertip FSR).
    Force,
    /// Push-button.
    Button,
}

/// Everything the controller needs, loadable from TOML (every field optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// Control mode. Default vision.
    pub mode: ModeKind,
    /// Arm without a user action as soon as the system is healthy (a valid frame in the vision
    /// mode, a live heartbeat, the FSR in range), once, for unattended runs such as `demo`;
    /// never after a fault. Default false: the controller starts disarmed.
    pub start_armed: bool,
    /// Vision mode.
    pub vision: VisionConfig,
    /// Force-sensing mode.
    pub force: ForceModeConfig,
    /// FSR circuit and calibration.
    pub fsr: FsrConfig,
    /// Buttons.
    pub buttons: ButtonConfig,
    /// Grasp cycle (velocities, hold, timeouts).
    pub cycle: CycleConfig,
    /// Velocity PID and limits.
    pub servo: ServoConfig,
    /// Constant-torque actuation (servo, pulley, cable) and the actuation of each mode.
    pub torque: TorqueConfig,
    /// Safety supervisor.
    pub supervisor: SupervisorConfig,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            mode: ModeKind::Vision,
            start_armed: false,
            vision: VisionConfig::default(),
            force: ForceModeConfig::default(),
            fsr: FsrConfig::default(),
            buttons: ButtonConfig::default(),
            cycle: CycleConfig::default(),
            servo: ServoConfig::default(),
            torque: TorqueConfig::default(),
            supervisor: SupervisorConfig::default(),
        }
    }
}

impl ControllerConfig {
    /// The actuation of the configured mode.
    pub fn actuation(&self) -> Actuation {
        match self.mode {
            ModeKind::Vision => self.torque.vision_mode,
            ModeKind::Force => self.torque.force_mode,
            ModeKind::Button => self.torque.button_mode,
        }
    }

    /// Parses and validates a TOML document (missing fields keep their defaults; unknown fields
    /// are rejected).
    pub fn from_toml_str(text: &str) -> Result<Self, ControlError> {
        let cfg: ControllerConfig =
            toml::from_str(text).map_err(|e| ControlError::Toml(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every parameter against its safe range; the error names the field and the range,
    /// e.g. `supervisor.stale_depth_timeout_s: expected 0.05..=2 s, got 1e9`.
    pub fn validate(&self) -> Result<(), ControlError> {
        self.vision.validate("vision")?;
        crate::bounds::vision(&self.vision, "vision")?;
        self.force.validate("force")?;
        self.fsr.validate("fsr")?;
        self.buttons.validate("buttons")?;
        self.cycle.validate("cycle")?;
        self.servo.validate("servo")?;
        self.torque.validate("torque")?;
        self.supervisor.validate("supervisor")
    }
}

/// Raw button levels of this step (true = pressed), debounced inside.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Buttons {
    /// Grasp button.
    pub grasp: bool,
    /// Release button.
    pub release: bool,
}

/// One-shot user / host commands of this step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct UserCommands {
    /// Arm, or re-arm after a fault (refused while a fault condition is active).
    pub arm: bool,
    /// Disarm (safe state without a fault).
    pub disarm: bool,
    /// Release the grasp now.
    pub release: bool,
}

/// What the actuator reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ActuatorStatus {
    /// Heartbeat counter; it must change at least every heartbeat timeout.
    pub heartbeat: u32,
    /// Measured tendon closure 0..=1, if the actuator measures it.
    pub closure: Option<f64>,
    /// Motor powered and ready (Algorithm 1's `motor_state`, together with the supervisor).
    pub enabled: bool,
}

/// A new depth frame and its detection.
#[derive(Debug, Clone, Copy)]
pub struct DepthInput<'a> {
    /// Frame number and valid-pixel count.
    pub info: FrameInfo,
    /// Algorithm 1's result for the frame.
    pub detection: &'a Detection,
}

/// Inputs of one step; every field may be absent/empty when nothing new arrived.
#[derive(Debug, Clone, Copy, Default)]
pub struct Inputs<'a> {
    /// A new depth frame, if one arrived since the last step.
    pub depth: Option<DepthInput<'a>>,
    /// New FSR readings (one per sensor), ADC counts; empty if none arrived.
    pub fsr_adc: &'a [u16],
    /// Raw button levels.
    pub buttons: Buttons,
    /// The actuator status, if one arrived.
    pub actuator: Option<ActuatorStatus>,
    /// E-stop asserted.
    pub estop: bool,
    /// User commands.
    pub commands: UserCommands,
}

/// A snapshot of the controller after a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// Supervisor state.
    pub supervisor: SupervisorState,
    /// Mode phase.
    pub mode: ModeState,
    /// Fault conditions active now.
    pub active_faults: FaultSet,
    /// Faults seen since the last arm.
    pub latched_faults: FaultSet,
    /// Algorithm 1's `motor_state` (armed and actuator enabled).
    pub motor_state: bool,
    /// τ in effect (vision mode), mm.
    pub tau_mm: Option<f64>,
    /// Gated target distance of the last frame (vision mode), mm.
    pub target_distance_mm: Option<f64>,
    /// The vision mode's target: track id, cluster id, centroid (camera frame, mm), whether it
    /// is locked (see [`TargetIdentity`]); `None` in the other modes or without a target.
    #[serde(default)]
    pub target: Option<TargetIdentity>,
    /// Last measured fingertip force, N.
    pub force_n: Option<f64>,
    /// Last measured closure.
    pub closure: Option<f64>,
}

/// Result of one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Output {
    /// Servo command 0..=180 (90 = stationary, > 90 closes).
    pub servo_command: u8,
    /// The request the command implements.
    pub request: MotionRequest,
    /// State after the step.
    pub state: ControllerState,
    /// Transitions and faults of this step, in order.
    pub events: Vec<Event>,
}

#[derive(Debug, Clone, PartialEq)]
enum Mode {
    Vision(Box<VisionMode>),
    Force(ForceMode),
    Button(PushButtonMode),
}

/// Mode + cycle + servo + supervisor.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    cfg: ControllerConfig,
    mode: Mode,
    cycle: GraspCycle,
    pid: VelocityPid,
    supervisor: Supervisor,
    grasp_button: Debouncer,
    release_button: Debouncer,
    last_now_s: Option<f64>,
    closure: Option<f64>,
    enabled: bool,
    force_n: Option<f64>,
    target_distance_mm: Option<f64>,
    last_command: u8,
    start_arm_pending: bool,
}

impl Controller {
    /// Validates `cfg` and builds a disarmed controller (timers start at the first step).
    pub fn new(cfg: ControllerConfig) -> Result<Self, ControlError> {
        cfg.validate()?;
        let mode = match cfg.mode {
            ModeKind::Vision => Mode::Vision(Box::new(VisionMode::new(cfg.vision.clone()))),
            ModeKind::Force => Mode::Force(ForceMode::new(cfg.force.clone(), &cfg.fsr)),
            ModeKind::Button => Mode::Button(PushButtonMode),
        };
        Ok(Self {
            mode,
            cycle: GraspCycle::new(0.0),
            pid: VelocityPid::new(cfg.servo.clone()),
            supervisor: Supervisor::new(cfg.supervisor.clone(), 0.0),
            grasp_button: Debouncer::new(cfg.buttons.debounce_ms),
            release_button: Debouncer::new(cfg.buttons.debounce_ms),
            last_now_s: None,
            closure: None,
            enabled: false,
            force_n: None,
            target_distance_mm: None,
            last_command: SERVO_STOP,
            start_arm_pending: cfg.start_armed,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// The state now.
    pub fn state(&self) -> ControllerState {
        ControllerState {
            supervisor: self.supervisor.state(),
            mode: self.cycle.state(),
            active_faults: self.supervisor.active(),
            latched_faults: self.supervisor.latched(),
            motor_state: self.supervisor.is_armed() && self.enabled,
            tau_mm: match &self.mode {
                Mode::Vision(v) => Some(v.tau_mm()),
                _ => None,
            },
            target_distance_mm: self.target_distance_mm,
            target: match &self.mode {
                Mode::Vision(v) => v.target(),
                _ => None,
            },
            force_n: self.force_n,
            closure: self.closure,
        }
    }

    /// One step at caller time `now_s` (seconds, non-decreasing); see the module documentation.
    /// Same as [`Controller::step_with`] with no run-loop safety facts.
    pub fn step(&mut self, inputs: &Inputs<'_>, now_s: f64) -> Output {
        self.step_with(inputs, &SafetyInputs::default(), now_s)
    }

    /// One step with the facts only the run loop knows (signal received, the board's fault
    /// bits, the actuator's confirmation of a release, a failed release request).
    pub fn step_with(&mut self, inputs: &Inputs<'_>, safety: &SafetyInputs, now_s: f64) -> Output {
        let mut events = Vec::new();
        let first = self.last_now_s.is_none();
        let clock_invalid = !now_s.is_finite() || self.last_now_s.is_some_and(|t| now_s < t);
        let now = if clock_invalid {
            self.last_now_s.unwrap_or(0.0)
        } else {
            now_s
        };
        if first {
            self.supervisor = Supervisor::new(self.cfg.supervisor.clone(), now);
            self.cycle = GraspCycle::new(now);
        }
        let dt = self.last_now_s.map_or(0.0, |t| (now - t).max(0.0));
        self.last_now_s = Some(now);
        let mut ctx = StepCtx {
            now_s: now,
            frame: inputs.depth.map(|d| d.info.frame),
            events: &mut events,
        };

        // 2. Latch measurements, debounce buttons.
        if let Some(a) = inputs.actuator {
            self.closure = a.closure.filter(|c| c.is_finite());
            self.enabled = a.enabled;
        }
        let adc_max = self.cfg.fsr.adc.max_count();
        let mut fsr_force_n = None;
        if let Some(max) = inputs.fsr_adc.iter().copied().max() {
            self.force_n = (max <= adc_max).then(|| self.cfg.fsr.force_n_from_adc(max));
            fsr_force_n = self.force_n;
        }
        let grasp_edge = self.grasp_button.update(inputs.buttons.grasp, now) == Some(Edge::Pressed);
        let release_edge =
            self.release_button.update(inputs.buttons.release, now) == Some(Edge::Pressed);

        // 3. Supervisor.
        let vision = matches!(self.mode, Mode::Vision(_));
        let tol = self.cfg.cycle.travel_tolerance;
        let expected_velocity_per_s = if self.last_command > SERVO_STOP {
            self.cfg.servo.max_velocity_per_s * f64::from(self.last_command - SERVO_STOP) / 90.0
        } else {
            0.0
        };
        let cycle_state = self.cycle.state();
        let sup_in = SupervisorInputs {
            frame: inputs.depth.map(|d| d.info),
            depth_required: vision,
            fsr_adc: inputs.fsr_adc,
            fsr_force_n,
            fsr_adc_max: adc_max,
            fsr_checked: matches!(self.mode, Mode::Force(_))
                || self.cfg.supervisor.check_fsr_always,
            heartbeat: inputs.actuator.map(|a| a.heartbeat),
            phase: cycle_state.phase,
            phase_since_s: cycle_state.since_s,
            closure: self.closure,
            velocity_per_s: self.pid.measured_velocity_per_s(),
            expected_velocity_per_s,
            at_opening_limit: self
                .closure
                .is_some_and(|c| c <= self.cfg.servo.closure_min + tol),
            safety: *safety,
            estop: inputs.estop,
            clock_invalid,
            arm: inputs.commands.arm,
            arm_when_ready: self.start_arm_pending,
            disarm: inputs.commands.disarm,
            close_range: matches!(&self.mode, Mode::Vision(v) if v.at_close_range()),
        };
        self.supervisor.step(&sup_in, &mut ctx);
        if self.supervisor.state() != SupervisorState::Disarmed || inputs.commands.disarm {
            self.start_arm_pending = false;
        }
        let armed = self.supervisor.is_armed();
        let motor_state = armed && self.enabled && !self.supervisor.fsr_suspect();

        // 4. Mode.
        let observation = inputs
            .depth
            .and_then(|d| TargetObservation::from_detection(d.detection, self.cfg.vision.gate));
        if let Some(d) = inputs.depth {
            self.target_distance_mm = match &mut self.mode {
                Mode::Vision(v) => {
                    v.observe(d.detection, now);
                    v.target().map(|t| t.distance_mm)
                }
                _ => observation.map(|o| o.distance_mm),
            };
        }
        // The wearer's release always works.
        if release_edge {
            self.cycle.release(Reason::ReleaseButton, &mut ctx);
        } else if inputs.commands.release {
            self.cycle.release(Reason::ReleaseCommand, &mut ctx);
        }
        if let Some((r, fault, detail)) = self.supervisor.reaction().cloned() {
            let reason = Reason::Fault { fault, detail };
            match r {
                Reaction::Open => self.cycle.release(reason, &mut ctx),
                Reaction::Stop | Reaction::KeepHoldingAndAlert => match self.cycle.phase() {
                    Phase::Closing => self.cycle.transition(Phase::Holding, reason, &mut ctx),
                    Phase::Armed => self.cycle.transition(Phase::Idle, reason, &mut ctx),
                    Phase::Idle | Phase::Holding | Phase::Releasing => {}
                },
                Reaction::AlertOnly => {}
            }
        }
        if !armed {
            match self.supervisor.state() {
                // Faulted: the reaction above was applied; nothing may close or count down.
                SupervisorState::Faulted => match self.cycle.phase() {
                    Phase::Closing => {
                        self.cycle
                            .transition(Phase::Holding, Reason::SafeState, &mut ctx)
                    }
                    Phase::Armed => self
                        .cycle
                        .transition(Phase::Idle, Reason::SafeState, &mut ctx),
                    Phase::Idle | Phase::Holding | Phase::Releasing => {}
                },
                _ => self.cycle.release(Reason::SafeState, &mut ctx),
            }
            if let Mode::Vision(v) = &mut self.mode {
                v.reset_window();
            }
        } else {
            match &mut self.mode {
                Mode::Vision(v) => {
                    if inputs.depth.is_some() {
                        v.decide(motor_state, &mut self.cycle, &mut ctx);
                    } else {
                        v.tick(motor_state, &mut self.cycle, &mut ctx);
                    }
                }
                Mode::Force(f) => f.step(
                    inputs.fsr_adc,
                    &self.cfg.fsr,
                    motor_state,
                    &mut self.cycle,
                    &mut ctx,
                ),
                Mode::Button(b) => b.step(
                    grasp_edge && !release_edge,
                    motor_state,
                    &mut self.cycle,
                    &mut ctx,
                ),
            }
        }

        // 5. Cycle rules.
        let constant_torque = self.cfg.actuation() == Actuation::ConstantTorque;
        let force_cap_n = if constant_torque {
            self.cfg.torque.force_cap_n
        } else {
            self.cfg.servo.force_limit_n
        };
        let limits = LimitFlags {
            force_limited: self.force_n.is_some_and(|f| f >= force_cap_n),
            ..LimitFlags::at(&self.cfg.servo, self.closure, self.force_n)
        };
        let fb = Feedback {
            closure: self.closure,
            force_n: self.force_n,
            at_closing_limit: self
                .closure
                .is_some_and(|c| c >= self.cfg.servo.closure_max - tol),
            at_opening_limit: self
                .closure
                .is_some_and(|c| c <= self.cfg.servo.closure_min + tol),
            force_limited: limits.force_limited,
        };
        self.cycle.update(&self.cfg.cycle, &fb, &mut ctx);

        // 6. Servo.
        let mut request = self.cycle.request(&self.cfg.cycle);
        if !armed && matches!(request, MotionRequest::Close { .. }) {
            request = MotionRequest::Stop;
        }
        let torque_phase = matches!(self.cycle.phase(), Phase::Closing | Phase::Holding);
        let mut servo_command = if constant_torque && armed && torque_phase {
            // The servo's own current loop holds the torque; the PID only keeps its velocity
            // estimate (for the supervisor) and is reset.
            self.pid
                .step(MotionRequest::Stop, self.closure, self.force_n, dt);
            if limits.closing_blocked || limits.force_limited {
                SERVO_STOP
            } else {
                self.cfg.torque.close_command
            }
        } else {
            self.pid.step(request, self.closure, self.force_n, dt)
        };
        if !armed && servo_command > SERVO_STOP {
            servo_command = SERVO_STOP;
        }
        self.last_command = servo_command;
        Output {
            servo_command,
            request,
            state: self.state(),
            events,
        }
    }
}
