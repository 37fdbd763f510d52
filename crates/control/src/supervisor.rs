//! The safety supervisor wrapped around every mode.
//!
//! Every fault condition is evaluated in every step; what happens when one becomes active depends
//! on the fault **and the grasp phase at that moment**: [`reaction`] is the table (rendered by
//! [`reaction_table_markdown`] into `docs/safety.md`, so the documentation cannot drift from the
//! code). The reactions are:
//!
//! * [`Reaction::Stop`] — servo 90 now: a closing grasp stops where it is (→ Holding), an armed
//!   vision countdown is cancelled (→ Idle); nothing new may close.
//! * [`Reaction::KeepHoldingAndAlert`] — the held object stays held (servo 90), the fault is
//!   logged; only the wearer's release (button or command) opens. A camera that goes blind at
//!   close range must not drop a hot cup.
//! * [`Reaction::Open`] — the glove is released (→ Releasing → Idle).
//! * [`Reaction::AlertOnly`] — logged, not latched, no change: a condition that is expected in
//!   this phase (invalid frames once the object fills the view after the commit to close).
//!
//! Every reaction except `AlertOnly` **latches**: the supervisor goes to
//! [`SupervisorState::Faulted`] and stays there. There is **no automatic re-arm**: only an
//! explicit user `arm` leaves it, and only when no fault condition is active any more and the
//! system is healthy ([`Supervisor::readiness`]: a valid frame in camera modes, a live actuator
//! heartbeat when the actuator reports one, the FSR in range); a refused request is logged with
//! the conditions still in the way ([`crate::EventKind::RearmRefused`]). The wearer's release
//! always works, in every state.
//!
//! The controller also starts [`SupervisorState::Disarmed`]: arming is always a user action.
//!
//! Fault conditions and when each one is "gone" (so that re-arming is allowed) are listed in
//! [`Fault`]; the thresholds are in [`SupervisorConfig`], each with a safe range.

use serde::{Deserialize, Serialize};

use crate::error::{check_range, check_range_u32, ControlError};
use crate::event::{EventKind, Phase, Reason, StepCtx};

/// Supervisor state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupervisorState {
    /// Not armed by the user (start-up, or after `disarm`): safe state, no fault.
    Disarmed,
    /// Armed: the mode may close the glove.
    Armed,
    /// A fault occurred: latched until an explicit `arm` with no active fault and a healthy
    /// system. The phase reaction of [`reaction`] was applied when it occurred.
    Faulted,
}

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

    fn bit(self) -> u32 {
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

/// What the controller does when a fault becomes active, by phase (see [`reaction`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reaction {
    /// Logged, not latched, nothing changes (a condition expected in this phase).
    AlertOnly,
    /// Keep the held object (servo 90), alert, latch; only the wearer's release opens.
    KeepHoldingAndAlert,
    /// Servo 90 now: Closing → Holding, Armed → Idle; latch.
    Stop,
    /// Release the glove (→ Releasing → Idle); latch.
    Open,
}

impl Reaction {
    /// Whether the reaction latches the supervisor in [`SupervisorState::Faulted`].
    pub fn latches(self) -> bool {
        self != Reaction::AlertOnly
    }

    /// Short name, as in `docs/safety.md`.
    pub fn name(self) -> &'static str {
        match self {
            Reaction::AlertOnly => "alert only",
            Reaction::KeepHoldingAndAlert => "keep holding + alert",
            Reaction::Stop => "stop",
            Reaction::Open => "open",
        }
    }
}

/// Every phase, in cycle order (the columns of the reaction table).
pub const PHASES: [Phase; 5] = [
    Phase::Idle,
    Phase::Armed,
    Phase::Closing,
    Phase::Holding,
    Phase::Releasing,
];

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Idle => "idle",
        Phase::Armed => "armed",
        Phase::Closing => "closing",
        Phase::Holding => "holding",
        Phase::Releasing => "releasing",
    }
}

/// The reaction to `fault` becoming active while the grasp is in `phase`.
///
/// * Camera faults stop a close that has not committed and while holding keep the hold: a blind
///   camera never drops a held object. Invalid frames (too few valid pixels) are expected at
///   close range after the commit: an alert only while closing or holding.
/// * FSR faults stop (a force reading that cannot be trusted cannot limit the force) and keep a
///   hold.
/// * Actuator faults, the e-stop and a signal open the glove (the board's own watchdog releases
///   as well).
/// * While releasing, every fault lets the release continue: the wearer's release always works.
pub fn reaction(fault: Fault, phase: Phase) -> Reaction {
    use Reaction::*;
    match (fault.source(), phase) {
        (FaultSource::Actuator | FaultSource::User, _) => Open,
        (_, Phase::Releasing) if fault == Fault::InvalidFrame => AlertOnly,
        (_, Phase::Releasing) => Open,
        (FaultSource::Camera, Phase::Closing | Phase::Holding) if fault == Fault::InvalidFrame => {
            AlertOnly
        }
        (_, Phase::Holding) => KeepHoldingAndAlert,
        (_, Phase::Idle | Phase::Armed | Phase::Closing) => Stop,
    }
}

/// The reaction table as Markdown (faults × phases), as written into `docs/safety.md`.
pub fn reaction_table_markdown() -> String {
    let mut s = String::from("| fault | source |");
    for p in PHASES {
        s.push_str(&format!(" {} |", phase_name(p)));
    }
    s.push_str("\n|---|---|");
    for _ in PHASES {
        s.push_str("---|");
    }
    s.push('\n');
    for f in Fault::TABLE {
        s.push_str(&format!("| `{}` | {} |", f.name(), f.source().name()));
        for p in PHASES {
            s.push_str(&format!(" {} |", reaction(f, p).name()));
        }
        s.push('\n');
    }
    s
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

/// A set of faults (a bit set; serialises as a list).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(from = "Vec<Fault>", into = "Vec<Fault>")]
pub struct FaultSet(u32);

impl FaultSet {
    /// The empty set.
    pub const EMPTY: FaultSet = FaultSet(0);

    /// Whether `f` is in the set.
    pub fn contains(self, f: Fault) -> bool {
        self.0 & f.bit() != 0
    }
    /// Adds `f`.
    pub fn insert(&mut self, f: Fault) {
        self.0 |= f.bit();
    }
    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// The union of two sets.
    pub fn union(self, other: FaultSet) -> FaultSet {
        FaultSet(self.0 | other.0)
    }
    /// The faults in the set, in [`Fault::ALL`] order.
    pub fn iter(self) -> impl Iterator<Item = Fault> {
        Fault::ALL.into_iter().filter(move |f| self.contains(*f))
    }
}

impl From<Vec<Fault>> for FaultSet {
    fn from(v: Vec<Fault>) -> Self {
        let mut s = FaultSet::EMPTY;
        for f in v {
            s.insert(f);
        }
        s
    }
}

impl From<FaultSet> for Vec<Fault> {
    fn from(s: FaultSet) -> Self {
        s.iter().collect()
    }
}

/// Thresholds of the fault conditions. Every field has a safe range (checked by
/// [`SupervisorConfig::validate`]), chosen for a 10–90 fps camera and 100 Hz control ticks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupervisorConfig {
    /// Stale depth: no new frame for longer than this, s. Default 0.5 s (5 frames at 10 fps).
    /// Range 0.05..=2 s.
    pub stale_depth_timeout_s: f64,
    /// A frame with fewer valid pixels than this fraction of all pixels is invalid. Default 0.2.
    /// Range 0.01..=0.9.
    pub min_valid_pixel_fraction: f64,
    /// This many consecutive invalid frames raise `invalid_frame`. Default 3. Range 1..=30
    /// (3 s at 10 fps).
    pub invalid_frames_to_fault: u32,
    /// This many consecutive valid frames with identical content raise `frame_frozen`.
    /// Default 5 (0.5 s at 10 fps). Range 2..=30.
    pub frozen_frames_to_fault: u32,
    /// Content fingerprints of this many past frames are kept: a frame repeating one of them
    /// (other than the previous) is `frame_out_of_order`. Default 30. Range 2..=300.
    pub frame_history: u32,
    /// This many consecutive implausible frames raise `depth_implausible`. Default 3.
    /// Range 1..=30.
    pub implausible_frames_to_fault: u32,
    /// A frame with more than this fraction of its valid pixels outside the sensor's range
    /// ([`FrameInfo::SENSOR_MIN_DEPTH_MM`]..=[`FrameInfo::SENSOR_MAX_DEPTH_MM`]) is implausible.
    /// Default 0.5. Range 0.05..=1.
    pub max_out_of_range_fraction: f64,
    /// Heartbeat loss: the actuator's heartbeat counter unchanged for longer than this, s.
    /// Default 0.5 s. Range 0.1..=2 s (the board's status period is 50 ms).
    pub heartbeat_timeout_s: f64,
    /// A reading at or above ADC max − this is at the rail. Default 2 (1021..=1023 on a 10-bit
    /// ADC). Range 0..=64 counts.
    pub fsr_rail_margin_counts: u16,
    /// Consecutive rail readings that raise `fsr_at_rail`. Default 2 (a 2-sample glitch is a
    /// fault). Range 1..=10.
    pub fsr_rail_samples: u32,
    /// Two consecutive readings further apart than this are `fsr_jump`, N. Default 8 N (the
    /// simulated glove's fastest contact adds ≈1 N per 10 ms). Range 1..=50 N.
    pub fsr_max_jump_n: f64,
    /// Below this force the FSR counts as reading nothing (for `fsr_open`), N. Default 0.2 N
    /// (the FSR 402's turn-on force). Range 0..=2 N.
    pub fsr_open_force_n: f64,
    /// The motor counts as loaded when the measured closure velocity is below this fraction of
    /// the unloaded velocity of its command. Default 0.4. Range 0.05..=0.9.
    pub loaded_velocity_fraction: f64,
    /// … or below this fraction of the best velocity ratio seen since `effort_settle_s` in this
    /// close (the glove's own free motion, whatever its servo model error). Default 0.85
    /// (≈5 N of contact on the simulated glove). Range 0.3..=0.95.
    pub loaded_relative_fraction: f64,
    /// The load check starts this long after closing began (servo lag and slew), s.
    /// Default 0.25 s. Range 0.05..=1 s.
    pub effort_settle_s: f64,
    /// Loaded with no force for this long is `fsr_open`, s. Default 0.02 s. Range 0.01..=0.5 s.
    pub fsr_plausibility_time_s: f64,
    /// An unchanged reading over this much closure travel while closing is `fsr_stuck`.
    /// Default 0.1 (15 N of contact at the simulated glove's stiffness). Range 0.02..=0.5.
    pub fsr_stuck_closure_delta: f64,
    /// Readings at or below this are "no contact" for the stuck check, counts. Default 5 (the
    /// paper's Δ5 dead zone). Range 0..=100.
    pub fsr_stuck_min_adc: u16,
    /// A release the actuator does not confirm within this is `release_not_confirmed`, s.
    /// Default 0.5 s. Range 0.05..=2 s.
    pub release_confirm_timeout_s: f64,
    /// Check the FSR in every mode, not just the force-sensing mode (e.g. when the FSR also
    /// feeds the servo's force limit). Default true.
    pub check_fsr_always: bool,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            stale_depth_timeout_s: 0.5,
            min_valid_pixel_fraction: 0.2,
            invalid_frames_to_fault: 3,
            frozen_frames_to_fault: 5,
            frame_history: 30,
            implausible_frames_to_fault: 3,
            max_out_of_range_fraction: 0.5,
            heartbeat_timeout_s: 0.5,
            fsr_rail_margin_counts: 2,
            fsr_rail_samples: 2,
            fsr_max_jump_n: 8.0,
            fsr_open_force_n: 0.2,
            loaded_velocity_fraction: 0.4,
            loaded_relative_fraction: 0.85,
            effort_settle_s: 0.25,
            fsr_plausibility_time_s: 0.02,
            fsr_stuck_closure_delta: 0.1,
            fsr_stuck_min_adc: 5,
            release_confirm_timeout_s: 0.5,
            check_fsr_always: true,
        }
    }
}

impl SupervisorConfig {
    /// Checks every field against its safe range; `field` is the path of this value in the
    /// configuration.
    pub fn validate(&self, field: &str) -> Result<(), ControlError> {
        let f = |n: &str| format!("{field}.{n}");
        for (n, v, lo, hi, unit) in [
            (
                "stale_depth_timeout_s",
                self.stale_depth_timeout_s,
                0.05,
                2.0,
                "s",
            ),
            (
                "min_valid_pixel_fraction",
                self.min_valid_pixel_fraction,
                0.01,
                0.9,
                "",
            ),
            (
                "max_out_of_range_fraction",
                self.max_out_of_range_fraction,
                0.05,
                1.0,
                "",
            ),
            (
                "heartbeat_timeout_s",
                self.heartbeat_timeout_s,
                0.1,
                2.0,
                "s",
            ),
            ("fsr_max_jump_n", self.fsr_max_jump_n, 1.0, 50.0, "N"),
            ("fsr_open_force_n", self.fsr_open_force_n, 0.0, 2.0, "N"),
            (
                "loaded_velocity_fraction",
                self.loaded_velocity_fraction,
                0.05,
                0.9,
                "",
            ),
            (
                "loaded_relative_fraction",
                self.loaded_relative_fraction,
                0.3,
                0.95,
                "",
            ),
            ("effort_settle_s", self.effort_settle_s, 0.05, 1.0, "s"),
            (
                "fsr_plausibility_time_s",
                self.fsr_plausibility_time_s,
                0.01,
                0.5,
                "s",
            ),
            (
                "fsr_stuck_closure_delta",
                self.fsr_stuck_closure_delta,
                0.02,
                0.5,
                "",
            ),
            (
                "release_confirm_timeout_s",
                self.release_confirm_timeout_s,
                0.05,
                2.0,
                "s",
            ),
        ] {
            check_range(&f(n), v, lo, hi, unit)?;
        }
        for (n, v, lo, hi) in [
            (
                "invalid_frames_to_fault",
                self.invalid_frames_to_fault,
                1,
                30,
            ),
            ("frozen_frames_to_fault", self.frozen_frames_to_fault, 2, 30),
            ("frame_history", self.frame_history, 2, 300),
            (
                "implausible_frames_to_fault",
                self.implausible_frames_to_fault,
                1,
                30,
            ),
            ("fsr_rail_samples", self.fsr_rail_samples, 1, 10),
            (
                "fsr_rail_margin_counts",
                u32::from(self.fsr_rail_margin_counts),
                0,
                64,
            ),
            (
                "fsr_stuck_min_adc",
                u32::from(self.fsr_stuck_min_adc),
                0,
                100,
            ),
        ] {
            check_range_u32(&f(n), v, lo, hi)?;
        }
        Ok(())
    }
}

/// Frame-level facts the supervisor checks (cheap to compute by the caller, one pass over the
/// depth buffer in [`FrameInfo::from_depth`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameInfo {
    /// Frame number from the source, strictly increasing in a healthy stream.
    pub frame: u64,
    /// Pixels with a non-zero depth (0 = unknown, never "near").
    pub valid_pixels: usize,
    /// All pixels of the frame.
    pub total_pixels: usize,
    /// 64-bit FNV-1a fingerprint of the depth buffer (values and size); `None` = not computed
    /// (the content checks `frame_frozen` / repeated content are skipped).
    pub fingerprint: Option<u64>,
    /// Smallest and largest valid depth, mm; `None` = not computed or no valid pixel.
    pub depth_range_mm: Option<(f64, f64)>,
    /// Valid pixels outside [`FrameInfo::SENSOR_MIN_DEPTH_MM`]..=[`FrameInfo::SENSOR_MAX_DEPTH_MM`].
    pub out_of_range_pixels: usize,
    /// The source's timestamp of the frame, s, if it has one (set with
    /// [`FrameInfo::with_source_time_s`]); going backwards is `frame_out_of_order`.
    pub source_time_s: Option<f64>,
}

impl FrameInfo {
    /// Nearest depth a RealSense D4xx reports, mm (below its minimum Z it reports 0).
    pub const SENSOR_MIN_DEPTH_MM: f64 = 50.0;
    /// Farthest plausible depth of a D4xx, mm (its RMS error exceeds 2 % beyond ≈10 m).
    pub const SENSOR_MAX_DEPTH_MM: f64 = 10_000.0;

    /// Counts, fingerprints and ranges a depth image in one pass.
    pub fn from_depth(frame: u64, depth: &exograsp_core::DepthImage) -> Self {
        const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
        const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;
        let mut h = FNV_OFFSET;
        for b in [depth.width, depth.height] {
            h = (h ^ u64::from(b)).wrapping_mul(FNV_PRIME);
        }
        let unit_mm = depth.depth_unit_m * 1000.0;
        let lo_raw = Self::SENSOR_MIN_DEPTH_MM / unit_mm;
        let hi_raw = Self::SENSOR_MAX_DEPTH_MM / unit_mm;
        let mut valid = 0usize;
        let mut out = 0usize;
        let mut min = u16::MAX;
        let mut max = 0u16;
        for &d in &depth.data {
            h = (h ^ u64::from(d)).wrapping_mul(FNV_PRIME);
            if d != 0 {
                valid += 1;
                min = min.min(d);
                max = max.max(d);
                let x = f64::from(d);
                if x < lo_raw || x > hi_raw {
                    out += 1;
                }
            }
        }
        Self {
            frame,
            valid_pixels: valid,
            total_pixels: depth.data.len(),
            fingerprint: Some(h),
            depth_range_mm: (valid > 0)
                .then(|| (f64::from(min) * unit_mm, f64::from(max) * unit_mm)),
            out_of_range_pixels: out,
            source_time_s: None,
        }
    }

    /// Facts from pixel counts only (no content checks), e.g. for tests and benchmarks.
    pub fn from_counts(frame: u64, valid_pixels: usize, total_pixels: usize) -> Self {
        Self {
            frame,
            valid_pixels,
            total_pixels,
            fingerprint: None,
            depth_range_mm: None,
            out_of_range_pixels: 0,
            source_time_s: None,
        }
    }

    /// The same facts with the source's timestamp of the frame, s.
    pub fn with_source_time_s(self, t_s: f64) -> Self {
        Self {
            source_time_s: Some(t_s),
            ..self
        }
    }
}

/// What the supervisor looks at in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorInputs<'a> {
    /// A new depth frame arrived in this step.
    pub frame: Option<FrameInfo>,
    /// Whether depth faults apply (the active mode uses the camera).
    pub depth_required: bool,
    /// FSR readings of this step (empty if none arrived).
    pub fsr_adc: &'a [u16],
    /// Force of the largest reading of this step, N (`None` if none arrived or out of range).
    pub fsr_force_n: Option<f64>,
    /// The ADC's maximum count.
    pub fsr_adc_max: u16,
    /// Whether FSR faults apply.
    pub fsr_checked: bool,
    /// The actuator's heartbeat counter, if a status arrived in this step.
    pub heartbeat: Option<u32>,
    /// Grasp phase at the start of this step, and when it was entered, s.
    pub phase: Phase,
    /// When `phase` was entered, s.
    pub phase_since_s: f64,
    /// Last measured closure, if the actuator measures it.
    pub closure: Option<f64>,
    /// Measured closure velocity, 1/s (the servo PID's estimate).
    pub velocity_per_s: f64,
    /// Closure velocity the last servo command gives an unloaded glove, 1/s (servo model).
    pub expected_velocity_per_s: f64,
    /// The closure is at the opening travel limit.
    pub at_opening_limit: bool,
    /// See [`SafetyInputs`].
    pub safety: SafetyInputs,
    /// E-stop asserted.
    pub estop: bool,
    /// The clock check failed in this step.
    pub clock_invalid: bool,
    /// User action: arm / re-arm.
    pub arm: bool,
    /// Start-up arm for unattended runs (`start_armed`): arm as soon as the system is healthy,
    /// silently until then; never after a fault.
    pub arm_when_ready: bool,
    /// User action: disarm.
    pub disarm: bool,
    /// A pending grasp's locked object was last seen within the contact range (the vision
    /// mode's `intent.contact_range_mm`): the hand is at the object, whose near surface is
    /// inside the camera's minimum range, so invalid frames are expected in Armed as they are
    /// in Closing — an alert, not a stop.
    pub close_range: bool,
}

impl Default for SupervisorInputs<'_> {
    fn default() -> Self {
        Self {
            frame: None,
            depth_required: false,
            fsr_adc: &[],
            fsr_force_n: None,
            fsr_adc_max: 1023,
            fsr_checked: false,
            heartbeat: None,
            phase: Phase::Idle,
            phase_since_s: 0.0,
            closure: None,
            velocity_per_s: 0.0,
            expected_velocity_per_s: 0.0,
            at_opening_limit: false,
            safety: SafetyInputs::default(),
            estop: false,
            clock_invalid: false,
            arm: false,
            arm_when_ready: false,
            disarm: false,
            close_range: false,
        }
    }
}

/// Facts only the run loop knows, fed with [`crate::Controller::step_with`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SafetyInputs {
    /// A termination signal (SIGINT, SIGTERM, SIGHUP) has been received; keep it set.
    pub signal: bool,
    /// The board's fault bits (`exograsp_protocol::faults`) from its last status; a bit that
    /// appears raises `board_fault`.
    pub board_faults: u16,
    /// The actuator's own report of the release: `Some(true)` releasing or open, `Some(false)`
    /// holding / following commands, `None` unknown (e.g. the simulated glove).
    pub release_confirmed: Option<bool>,
    /// A release request to the actuator failed in this step (e.g. the link refused or timed
    /// out): `release_not_confirmed` at once.
    pub release_failed: bool,
    /// The actuator's closure is a measurement taken at every step (the simulated glove, a
    /// glove with an encoder), not an estimate integrated from the commands (the board's dead
    /// reckoning, updated every 50 ms): only then does the motor's effort tell a load, and the
    /// effort-based `fsr_open` check apply.
    pub closure_measured: bool,
}

/// The supervisor.
#[derive(Debug, Clone, PartialEq)]
pub struct Supervisor {
    cfg: SupervisorConfig,
    state: SupervisorState,
    active: FaultSet,
    latched: FaultSet,
    reaction: Option<(Reaction, Fault, String)>,
    last_frame: Option<u64>,
    last_source_time_s: Option<f64>,
    last_frame_s: f64,
    last_frame_bad_order: Option<Fault>,
    last_valid_frame_s: Option<f64>,
    invalid_run: u32,
    history: Vec<u64>,
    frozen_run: u32,
    content_repeat: Option<usize>,
    implausible_run: u32,
    heartbeat: Option<u32>,
    heartbeat_s: f64,
    rail_run: u32,
    rail_now: bool,
    out_of_range: bool,
    last_force_n: Option<f64>,
    jump: Option<(f64, f64)>,
    loaded_since_s: Option<f64>,
    free_ratio: Option<f64>,
    stuck_ref: Option<(u16, f64)>,
    stuck: bool,
    release_progress: Option<(f64, f64)>,
    release_unconfirmed_since_s: Option<f64>,
    board_faults: u16,
    prev_phase: Phase,
}

impl Supervisor {
    /// Disarmed, with the stale-depth and heartbeat timers starting at `now_s`.
    pub fn new(cfg: SupervisorConfig, now_s: f64) -> Self {
        Self {
            cfg,
            state: SupervisorState::Disarmed,
            active: FaultSet::EMPTY,
            latched: FaultSet::EMPTY,
            reaction: None,
            last_frame: None,
            last_source_time_s: None,
            last_frame_s: now_s,
            last_frame_bad_order: None,
            last_valid_frame_s: None,
            invalid_run: 0,
            history: Vec::new(),
            frozen_run: 0,
            content_repeat: None,
            implausible_run: 0,
            heartbeat: None,
            heartbeat_s: now_s,
            rail_run: 0,
            rail_now: false,
            out_of_range: false,
            last_force_n: None,
            jump: None,
            loaded_since_s: None,
            free_ratio: None,
            stuck_ref: None,
            stuck: false,
            release_progress: None,
            release_unconfirmed_since_s: None,
            board_faults: 0,
            prev_phase: Phase::Idle,
        }
    }

    /// Current state.
    pub fn state(&self) -> SupervisorState {
        self.state
    }

    /// Whether the mode may act (state is Armed).
    pub fn is_armed(&self) -> bool {
        self.state == SupervisorState::Armed
    }

    /// Fault conditions active in the last step.
    pub fn active(&self) -> FaultSet {
        self.active
    }

    /// Faults seen since the last (re-)arm.
    pub fn latched(&self) -> FaultSet {
        self.latched
    }

    /// The reaction to apply in this step (the strongest of the faults that became active in
    /// the last [`Supervisor::step`], with the fault and its detail), if any.
    pub fn reaction(&self) -> Option<&(Reaction, Fault, String)> {
        self.reaction.as_ref()
    }

    /// The last FSR reading was at or above the rail (or out of range): no trigger may start a
    /// close on it, even before `fsr_rail_samples` make it a fault.
    pub fn fsr_suspect(&self) -> bool {
        self.rail_now || self.out_of_range
    }

    /// Conditions that prevent arming now besides the active faults: no valid frame within the
    /// stale timeout (camera modes), an FSR reading at the rail or out of range.
    pub fn readiness(&self, depth_required: bool, fsr_checked: bool, now_s: f64) -> FaultSet {
        let mut s = FaultSet::EMPTY;
        if depth_required
            && !self
                .last_valid_frame_s
                .is_some_and(|t| now_s - t <= self.cfg.stale_depth_timeout_s)
        {
            s.insert(Fault::NoValidFrame);
        }
        if fsr_checked && self.rail_now {
            s.insert(Fault::FsrAtRail);
        }
        if fsr_checked && self.out_of_range {
            s.insert(Fault::FsrOutOfRange);
        }
        if self.heartbeat.is_some() && now_s - self.heartbeat_s > self.cfg.heartbeat_timeout_s {
            s.insert(Fault::ActuatorHeartbeatLost);
        }
        s
    }

    fn set_state(&mut self, to: SupervisorState, reason: Reason, ctx: &mut StepCtx<'_>) {
        if self.state != to {
            ctx.push(EventKind::Supervisor {
                from: self.state,
                to,
                reason,
            });
            self.state = to;
        }
    }

    fn frame_checks(&mut self, fi: &FrameInfo, now: f64, ctx: &mut StepCtx<'_>) {
        let mut bad = None;
        if let Some(last) = self.last_frame {
            if fi.frame == last {
                bad = Some(Fault::FrameRepeated);
            } else if fi.frame < last {
                bad = Some(Fault::FrameOutOfOrder);
            } else if fi.frame > last + 1 {
                ctx.push(EventKind::FramesDropped {
                    count: fi.frame - last - 1,
                });
            }
        }
        if let (Some(t), Some(prev)) = (fi.source_time_s, self.last_source_time_s) {
            if (t < prev || t.is_nan()) && bad.is_none() {
                bad = Some(Fault::FrameOutOfOrder);
            }
        }
        self.last_frame_bad_order = bad;
        if bad.is_some() {
            return;
        }
        self.last_frame = Some(fi.frame);
        if fi.source_time_s.is_some() {
            self.last_source_time_s = fi.source_time_s;
        }
        self.last_frame_s = now;
        let enough = fi.total_pixels > 0
            && fi.valid_pixels as f64 >= self.cfg.min_valid_pixel_fraction * fi.total_pixels as f64;
        self.invalid_run = if enough { 0 } else { self.invalid_run + 1 };
        // Content: only frames with enough valid pixels (blank frames at close range are all
        // alike and are counted as invalid instead).
        self.content_repeat = None;
        if !enough {
            self.frozen_run = 0;
            return;
        }
        if let Some(h) = fi.fingerprint {
            if self.history.last() == Some(&h) {
                self.frozen_run += 1;
            } else {
                self.frozen_run = 0;
                let n = self.history.len();
                self.content_repeat = self.history.iter().rposition(|&x| x == h).map(|i| n - i);
            }
            self.history.push(h);
            let cap = self.cfg.frame_history.max(2) as usize;
            if self.history.len() > cap {
                let excess = self.history.len() - cap;
                self.history.drain(..excess);
            }
        }
        let constant = fi
            .depth_range_mm
            .is_some_and(|(lo, hi)| fi.valid_pixels >= 2 && lo == hi);
        let out_of_range = fi.valid_pixels > 0
            && fi.out_of_range_pixels as f64
                > self.cfg.max_out_of_range_fraction * fi.valid_pixels as f64;
        self.implausible_run = if constant || out_of_range {
            self.implausible_run + 1
        } else {
            0
        };
        if self.implausible_run == 0 && self.frozen_run == 0 && self.content_repeat.is_none() {
            self.last_valid_frame_s = Some(now);
        }
    }

    /// Evaluates every fault condition, applies the reaction table (the reaction to apply is
    /// then [`Supervisor::reaction`]), then the user's arm/disarm; returns the new state.
    pub fn step(&mut self, inp: &SupervisorInputs<'_>, ctx: &mut StepCtx<'_>) -> SupervisorState {
        let now = ctx.now_s;
        let cfg = self.cfg.clone();
        let mut active = FaultSet::EMPTY;
        let mut details: Vec<(Fault, String)> = Vec::new();
        let mut raise = |f: Fault, detail: String, active: &mut FaultSet| {
            active.insert(f);
            details.push((f, detail));
        };
        if inp.phase != self.prev_phase {
            self.loaded_since_s = None;
            self.free_ratio = None;
            self.stuck_ref = None;
            self.stuck = false;
            self.release_progress = None;
            self.release_unconfirmed_since_s = None;
        }

        // Depth stream.
        if let Some(fi) = inp.frame {
            self.frame_checks(&fi, now, ctx);
        }
        if inp.depth_required {
            let age = now - self.last_frame_s;
            if age > cfg.stale_depth_timeout_s {
                raise(
                    Fault::StaleDepth,
                    format!(
                        "no new frame for {age:.3} s (timeout {} s)",
                        cfg.stale_depth_timeout_s
                    ),
                    &mut active,
                );
            }
            if let Some(f) = self.last_frame_bad_order {
                let (n, t) = inp
                    .frame
                    .map(|f| (f.frame, f.source_time_s))
                    .unwrap_or((0, None));
                raise(
                    f,
                    format!(
                        "frame {n} (source time {t:?} s) after frame {} (source time {:?} s)",
                        self.last_frame.unwrap_or_default(),
                        self.last_source_time_s
                    ),
                    &mut active,
                );
            } else if let Some(k) = self.content_repeat {
                raise(
                    Fault::FrameOutOfOrder,
                    format!(
                        "frame {} has the content of the frame {k} frames back",
                        self.last_frame.unwrap_or_default()
                    ),
                    &mut active,
                );
            }
            if self.frozen_run + 1 >= cfg.frozen_frames_to_fault {
                raise(
                    Fault::FrameFrozen,
                    format!(
                        "{} consecutive frames with identical content (limit {})",
                        self.frozen_run + 1,
                        cfg.frozen_frames_to_fault
                    ),
                    &mut active,
                );
            }
            if self.invalid_run >= cfg.invalid_frames_to_fault {
                let (v, t) = inp
                    .frame
                    .map(|f| (f.valid_pixels, f.total_pixels))
                    .unwrap_or((0, 0));
                raise(
                    Fault::InvalidFrame,
                    format!(
                        "{} consecutive frames below {} valid pixels (last: {v} of {t})",
                        self.invalid_run, cfg.min_valid_pixel_fraction
                    ),
                    &mut active,
                );
            }
            if self.implausible_run >= cfg.implausible_frames_to_fault {
                let r = inp.frame.and_then(|f| f.depth_range_mm);
                raise(
                    Fault::DepthImplausible,
                    format!(
                        "{} consecutive frames with constant depth or depth outside {}..={} mm (last range {r:?} mm)",
                        self.implausible_run,
                        FrameInfo::SENSOR_MIN_DEPTH_MM,
                        FrameInfo::SENSOR_MAX_DEPTH_MM
                    ),
                    &mut active,
                );
            }
        }

        // FSR.
        self.jump = None;
        if let Some(max) = inp.fsr_adc.iter().copied().max() {
            self.out_of_range = max > inp.fsr_adc_max;
            let rail = inp.fsr_adc_max.saturating_sub(cfg.fsr_rail_margin_counts);
            self.rail_now = !self.out_of_range && max >= rail;
            self.rail_run = if self.rail_now { self.rail_run + 1 } else { 0 };
            let force = if self.out_of_range {
                None
            } else {
                inp.fsr_force_n.filter(|f| f.is_finite())
            };
            if let (Some(f), Some(prev)) = (force, self.last_force_n) {
                if (f - prev).abs() > cfg.fsr_max_jump_n {
                    self.jump = Some((prev, f));
                }
            }
            if force.is_some() {
                self.last_force_n = force;
            }
            // Stuck: an identical reading while the closure moves (closing only).
            if inp.phase == Phase::Closing && max > cfg.fsr_stuck_min_adc && !self.out_of_range {
                if let Some(c) = inp.closure {
                    match self.stuck_ref {
                        Some((adc, c0)) if adc == max => {
                            self.stuck = (c - c0).abs() >= cfg.fsr_stuck_closure_delta;
                        }
                        _ => {
                            self.stuck_ref = Some((max, c));
                            self.stuck = false;
                        }
                    }
                }
            } else {
                self.stuck_ref = None;
                self.stuck = false;
            }
        }
        // Open: the motor is loaded but the FSR reads nothing (closing only).
        let mut loaded = false;
        if inp.phase == Phase::Closing
            && inp.safety.closure_measured
            && now - inp.phase_since_s >= cfg.effort_settle_s
            && inp.closure.is_some()
            && inp.expected_velocity_per_s >= 0.1
        {
            let ratio = inp.velocity_per_s / inp.expected_velocity_per_s;
            loaded = ratio < cfg.loaded_velocity_fraction
                || self
                    .free_ratio
                    .is_some_and(|r| ratio < cfg.loaded_relative_fraction * r);
            if !loaded {
                self.free_ratio = Some(self.free_ratio.map_or(ratio, |r| r.max(ratio)));
            }
        }
        if loaded {
            self.loaded_since_s.get_or_insert(now);
        } else {
            self.loaded_since_s = None;
        }
        if inp.fsr_checked {
            if self.out_of_range {
                raise(
                    Fault::FsrOutOfRange,
                    format!(
                        "reading {:?} above the ADC maximum {}",
                        inp.fsr_adc, inp.fsr_adc_max
                    ),
                    &mut active,
                );
            }
            if self.rail_run >= cfg.fsr_rail_samples {
                raise(
                    Fault::FsrAtRail,
                    format!(
                        "{} consecutive readings at the rail (>= {} counts)",
                        self.rail_run,
                        inp.fsr_adc_max.saturating_sub(cfg.fsr_rail_margin_counts)
                    ),
                    &mut active,
                );
            }
            if let Some((a, b)) = self.jump {
                raise(
                    Fault::FsrJump,
                    format!(
                        "force jumped from {a:.2} N to {b:.2} N between two readings (limit {} N)",
                        cfg.fsr_max_jump_n
                    ),
                    &mut active,
                );
            }
            if self.stuck {
                raise(
                    Fault::FsrStuck,
                    format!(
                        "reading stuck at {:?} counts while the closure moved by >= {}",
                        self.stuck_ref.map(|s| s.0),
                        cfg.fsr_stuck_closure_delta
                    ),
                    &mut active,
                );
            }
            if let Some(since) = self.loaded_since_s {
                let f = self.last_force_n.unwrap_or(0.0);
                if now - since >= cfg.fsr_plausibility_time_s - crate::TIME_EPS_S
                    && f < cfg.fsr_open_force_n
                {
                    raise(
                        Fault::FsrOpen,
                        format!(
                            "motor loaded (closure velocity {:.3} /s, {:.3} /s expected) but the FSR reads {f:.2} N",
                            inp.velocity_per_s, inp.expected_velocity_per_s
                        ),
                        &mut active,
                    );
                }
            }
        }

        // Actuator heartbeat.
        if let Some(h) = inp.heartbeat {
            if self.heartbeat != Some(h) {
                self.heartbeat = Some(h);
                self.heartbeat_s = now;
            }
        }
        let hb_age = now - self.heartbeat_s;
        if hb_age > cfg.heartbeat_timeout_s {
            raise(
                Fault::ActuatorHeartbeatLost,
                format!(
                    "heartbeat unchanged for {hb_age:.3} s (timeout {} s)",
                    cfg.heartbeat_timeout_s
                ),
                &mut active,
            );
        }

        // Release confirmation.
        if inp.phase == Phase::Releasing {
            let s = &inp.safety;
            if s.release_failed {
                raise(
                    Fault::ReleaseNotConfirmed,
                    "the release request to the actuator failed".into(),
                    &mut active,
                );
            }
            if s.release_confirmed == Some(false) {
                let since = *self.release_unconfirmed_since_s.get_or_insert(now);
                if now - since >= cfg.release_confirm_timeout_s - crate::TIME_EPS_S {
                    raise(
                        Fault::ReleaseNotConfirmed,
                        format!(
                            "the actuator has not reported releasing for {:.3} s (timeout {} s)",
                            now - since,
                            cfg.release_confirm_timeout_s
                        ),
                        &mut active,
                    );
                }
            } else {
                self.release_unconfirmed_since_s = None;
            }
            if let Some(c) = inp.closure.filter(|_| !inp.at_opening_limit) {
                let (c0, t0) = *self.release_progress.get_or_insert((c, now));
                if c < c0 - 0.01 {
                    self.release_progress = Some((c, now));
                } else if now - t0 >= cfg.release_confirm_timeout_s - crate::TIME_EPS_S {
                    raise(
                        Fault::ReleaseNotConfirmed,
                        format!(
                            "closure {c:.3} has not decreased for {:.3} s while releasing (timeout {} s)",
                            now - t0,
                            cfg.release_confirm_timeout_s
                        ),
                        &mut active,
                    );
                }
            }
        }
        let s = &inp.safety;
        let new_bits = s.board_faults & !self.board_faults;
        self.board_faults = s.board_faults;
        if new_bits != 0 {
            raise(
                Fault::BoardFault,
                format!("the board reported fault bits {new_bits:#06x}"),
                &mut active,
            );
        }
        if s.signal {
            raise(
                Fault::Signal,
                "termination signal received".into(),
                &mut active,
            );
        }
        if inp.estop {
            raise(Fault::EStop, "e-stop asserted".into(), &mut active);
        }
        if inp.clock_invalid {
            raise(
                Fault::ClockInvalid,
                "time not finite or went backwards".into(),
                &mut active,
            );
        }

        // Log newly active conditions; latch them and react by the table.
        self.reaction = None;
        let mut first_latching: Option<(Fault, String)> = None;
        for f in active.iter() {
            if self.active.contains(f) {
                continue;
            }
            let detail = details
                .iter()
                .find(|d| d.0 == f)
                .map(|d| d.1.clone())
                .unwrap_or_default();
            ctx.push(EventKind::Fault {
                fault: f,
                detail: detail.clone(),
            });
            let r = if f == Fault::InvalidFrame && inp.close_range && inp.phase == Phase::Armed {
                Reaction::AlertOnly
            } else {
                reaction(f, inp.phase)
            };
            if r.latches() {
                self.latched.insert(f);
                if first_latching.is_none() {
                    first_latching = Some((f, detail.clone()));
                }
            }
            if self.reaction.as_ref().is_none_or(|(r0, _, _)| r > *r0) {
                self.reaction = Some((r, f, detail));
            }
        }
        self.active = active;
        if let Some((fault, detail)) = first_latching {
            self.set_state(
                SupervisorState::Faulted,
                Reason::Fault { fault, detail },
                ctx,
            );
        }
        self.prev_phase = inp.phase;

        // User actions.
        if inp.disarm {
            if self.state == SupervisorState::Armed {
                self.set_state(SupervisorState::Disarmed, Reason::UserDisarm, ctx);
            }
        } else if (inp.arm && self.state != SupervisorState::Armed)
            || (inp.arm_when_ready && self.state == SupervisorState::Disarmed)
        {
            // Conditions that only alert in this phase still block arming.
            let blocking =
                self.active
                    .union(self.readiness(inp.depth_required, inp.fsr_checked, now));
            if blocking.is_empty() {
                self.latched = FaultSet::EMPTY;
                self.set_state(SupervisorState::Armed, Reason::UserArm, ctx);
            } else if inp.arm {
                ctx.push(EventKind::RearmRefused {
                    active: blocking.iter().collect(),
                });
            }
        }
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::Event;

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
}
