//! The fault list: every condition the supervisor checks, the part of the system it is in, and
//! its name in logs and in `docs/safety.md`.

use serde::{Deserialize, Serialize};

/// A safety fault (or, for [`Fault::NoValidFrame`], an arming precondition).
///
/// Each variant says when the condition is active; a condition that is no longer active still
/// keeps the supervisor [`SupervisorState::Faulted`] until the user re-arms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Fault {
    /// Camera stale: no new frame for more than `stale_depth_timeout_s` (counted from the first
    /// step). Camera modes only.
    StaleDepth,
    /// Camera repeated: the last frame number equalled the one before (until a newer one arrives).
    FrameRepeated,
    /// Camera out of order: the last frame number or source timestamp went backwards, or its
    /// content repeats an earlier (not the previous) frame of the last `frame_history` frames —
    /// a scene jumping back even while the numbers increase (until a frame not seen before).
    FrameOutOfOrder,
    /// Camera invalid: the last `invalid_frames_to_fault` frames each had fewer than
    /// `min_valid_pixel_fraction` valid pixels. Expected at close range once the object fills
    /// the view: an alert only while closing or holding.
    InvalidFrame,
    /// FSR short / at a rail: `fsr_rail_samples` consecutive readings at ≥ ADC max −
    /// `fsr_rail_margin_counts` (sensor shorted or ADC saturated). A single rail reading already
    /// blocks any trigger into Closing.
    FsrAtRail,
    /// FSR reading above the ADC's maximum (corrupt data), for that reading.
    FsrOutOfRange,
    /// The actuator's heartbeat counter has not changed for more than `heartbeat_timeout_s`.
    ActuatorHeartbeatLost,
    /// The e-stop input is asserted.
    EStop,
    /// The caller's time is not finite or went backwards (that step).
    ClockInvalid,
    /// Camera frozen: `frozen_frames_to_fault` consecutive valid frames with identical content
    /// (depth fingerprint), whatever their numbers (a frozen driver); until a different frame.
    FrameFrozen,
    /// Camera implausible: `implausible_frames_to_fault` consecutive valid frames whose valid
    /// pixels all have one depth value (a constant image), or more than
    /// `max_out_of_range_fraction` of them outside the sensor's range.
    DepthImplausible,
    /// FSR open: while closing with a measured closure ([`SafetyInputs::closure_measured`]), the
    /// motor's effort says the fingers push on something (measured closure velocity below
    /// `loaded_velocity_fraction` of what the command gives unloaded, or below
    /// `loaded_relative_fraction` of this close's free motion, for `fsr_plausibility_time_s`) but
    /// the FSR reads less than `fsr_open_force_n` (an open wire reads 0). Active while that
    /// persists.
    FsrOpen,
    /// FSR stuck: while closing, the reading (above the dead zone `fsr_stuck_min_adc`) has not
    /// changed by a single count while the closure moved by `fsr_stuck_closure_delta`. Active
    /// until the reading changes.
    FsrStuck,
    /// FSR implausible jump: two consecutive readings differ by more than `fsr_max_jump_n`
    /// (that reading).
    FsrJump,
    /// Release not confirmed: while releasing, the actuator did not confirm within
    /// `release_confirm_timeout_s` (its own report says it is not releasing, or the measured
    /// closure did not decrease), or the release request itself failed. Escalates: exit code
    /// [`crate::RunOutcome::ActuatorFailure`].
    ReleaseNotConfirmed,
    /// Board fault: the actuator board reported a new fault bit (e.g. its own FSR open/short or
    /// watchdog); the board has already released. That step.
    BoardFault,
    /// A termination signal (SIGINT, SIGTERM, SIGHUP) was received: release, then end the run.
    /// Active while the caller reports it.
    Signal,
    /// Not a fault but an arming precondition: no valid, plausible frame within
    /// `stale_depth_timeout_s` (camera modes). Only ever listed in a refused arm request.
    NoValidFrame,
}

impl Fault {
    /// Every fault, in a fixed order.
    pub const ALL: [Fault; 18] = [
        Fault::StaleDepth,
        Fault::FrameRepeated,
        Fault::FrameOutOfOrder,
        Fault::InvalidFrame,
        Fault::FsrAtRail,
        Fault::FsrOutOfRange,
        Fault::ActuatorHeartbeatLost,
        Fault::EStop,
        Fault::ClockInvalid,
        Fault::FrameFrozen,
        Fault::DepthImplausible,
        Fault::FsrOpen,
        Fault::FsrStuck,
        Fault::FsrJump,
        Fault::ReleaseNotConfirmed,
        Fault::BoardFault,
        Fault::Signal,
        Fault::NoValidFrame,
    ];

    /// The faults of the reaction table (every fault but the precondition
    /// [`Fault::NoValidFrame`]), grouped camera, FSR, actuator, user, host.
    pub const TABLE: [Fault; 17] = [
        Fault::StaleDepth,
        Fault::FrameFrozen,
        Fault::FrameRepeated,
        Fault::FrameOutOfOrder,
        Fault::InvalidFrame,
        Fault::DepthImplausible,
        Fault::FsrOpen,
        Fault::FsrAtRail,
        Fault::FsrStuck,
        Fault::FsrJump,
        Fault::FsrOutOfRange,
        Fault::ActuatorHeartbeatLost,
        Fault::ReleaseNotConfirmed,
        Fault::BoardFault,
        Fault::EStop,
        Fault::Signal,
        Fault::ClockInvalid,
    ];

    pub(super) fn bit(self) -> u32 {
        1 << (self as u32)
    }

    /// The snake_case name used in logs and in `docs/safety.md`.
    pub fn name(self) -> &'static str {
        match self {
            Fault::StaleDepth => "stale_depth",
            Fault::FrameRepeated => "frame_repeated",
            Fault::FrameOutOfOrder => "frame_out_of_order",
            Fault::InvalidFrame => "invalid_frame",
            Fault::FsrAtRail => "fsr_at_rail",
            Fault::FsrOutOfRange => "fsr_out_of_range",
            Fault::ActuatorHeartbeatLost => "actuator_heartbeat_lost",
            Fault::EStop => "e_stop",
            Fault::ClockInvalid => "clock_invalid",
            Fault::FrameFrozen => "frame_frozen",
            Fault::DepthImplausible => "depth_implausible",
            Fault::FsrOpen => "fsr_open",
            Fault::FsrStuck => "fsr_stuck",
            Fault::FsrJump => "fsr_jump",
            Fault::ReleaseNotConfirmed => "release_not_confirmed",
            Fault::BoardFault => "board_fault",
            Fault::Signal => "signal",
            Fault::NoValidFrame => "no_valid_frame",
        }
    }

    /// Which part of the system the fault is in.
    pub fn source(self) -> FaultSource {
        match self {
            Fault::StaleDepth
            | Fault::FrameRepeated
            | Fault::FrameOutOfOrder
            | Fault::InvalidFrame
            | Fault::FrameFrozen
            | Fault::DepthImplausible
            | Fault::NoValidFrame => FaultSource::Camera,
            Fault::FsrAtRail
            | Fault::FsrOutOfRange
            | Fault::FsrOpen
            | Fault::FsrStuck
            | Fault::FsrJump => FaultSource::Fsr,
            Fault::ActuatorHeartbeatLost | Fault::ReleaseNotConfirmed | Fault::BoardFault => {
                FaultSource::Actuator
            }
            Fault::EStop | Fault::Signal => FaultSource::User,
            Fault::ClockInvalid => FaultSource::Host,
        }
    }
}

/// The part of the system a [`Fault`] is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultSource {
    /// The depth camera.
    Camera,
    /// The fingertip force sensor.
    Fsr,
    /// The actuator (board, link, servo).
    Actuator,
    /// The wearer or the operator (e-stop, signal).
    User,
    /// The host itself (its clock).
    Host,
}

impl FaultSource {
    /// Short name, as in `docs/safety.md`.
    pub fn name(self) -> &'static str {
        match self {
            FaultSource::Camera => "camera",
            FaultSource::Fsr => "FSR",
            FaultSource::Actuator => "actuator",
            FaultSource::User => "user",
            FaultSource::Host => "host",
        }
    }
}
