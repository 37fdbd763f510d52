//! What the run loop hands a visualiser (the CLI's Rerun logger, or any other): every
//! processed frame after its servo command went out, and every controller tick.

use exograsp_control::{Phase, SupervisorState};
use exograsp_core::{DepthImage, Detection, Detector, Intrinsics};

/// The controller side of one loop tick.
#[derive(Debug, Clone, Copy)]
pub struct Tick {
    /// Loop time, s.
    pub now_s: f64,
    /// Servo command sent.
    pub servo_command: u8,
    /// Phase after the step.
    pub phase: Phase,
    /// Supervisor state after the step.
    pub supervisor: SupervisorState,
    /// Closure, if measured.
    pub closure: Option<f64>,
    /// Fingertip force, N, if measured.
    pub force_n: Option<f64>,
}

/// What the run loop hands its frames and ticks to.
pub trait Visualiser {
    /// A processed frame (after the servo command went out). Must not block in real time.
    #[allow(clippy::too_many_arguments)]
    fn frame(
        &mut self,
        now_s: f64,
        frame_number: u64,
        det: &Detector,
        depth: &DepthImage,
        intrinsics: &Intrinsics,
        detection: &Detection,
        tau_mm: Option<f64>,
    );
    /// Every controller tick. Must not block in real time.
    fn tick(&mut self, tick: &Tick);
}
