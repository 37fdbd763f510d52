//! The short human-readable timeline of a run (what `exograsp demo` prints): approach, target
//! locked, delay, closing, holding, release, faults.

use exograsp_control::{Event, EventKind, Phase, Reason, SupervisorState};
use exograsp_core::Detection;

use crate::source::FrameTruth;

/// Measurements of the step an event happened in.
#[derive(Debug, Clone)]
pub struct StepView {
    /// Servo command of the step.
    pub command: u8,
    /// Measured closure.
    pub closure: Option<f64>,
    /// Contact / fingertip force, N.
    pub force_n: Option<f64>,
    /// Configured vision delay, s.
    pub delay_s: f64,
    /// Ground truth of this step's frame, in words (simulator only).
    pub truth: Option<String>,
    /// The controller's phase before this step (when a fault was detected): the supervisor's
    /// reaction depends on it.
    pub phase_before: Phase,
}

/// Builds timeline lines.
#[derive(Debug, Default)]
pub struct Timeline {
    announced_target: bool,
}

/// One line: `t=  4.1 s  frame 41    text`.
pub fn line(time_s: f64, frame: Option<u64>, text: &str) -> String {
    let f = frame.map_or_else(String::new, |f| format!("frame {f}"));
    format!("t={time_s:>5.1} s  {f:<10}  {text}")
}

/// ` [truth: banana at 380 mm]` for a simulated frame, empty otherwise.
pub fn truth_note(truth: Option<&FrameTruth>) -> String {
    match truth {
        Some(t) => match (&t.target_name, t.target_z_mm) {
            (Some(n), Some(z)) => format!(" [truth: {n} at {z:.0} mm]"),
            _ => " [truth: no eligible target]".into(),
        },
        None => String::new(),
    }
}

impl Timeline {
    /// A new timeline.
    pub fn new() -> Self {
        Self::default()
    }

    /// The first frame with a target is announced once.
    pub fn frame(
        &mut self,
        time_s: f64,
        frame: u64,
        det: &Detection,
        distance_mm: Option<f64>,
        tau_mm: Option<f64>,
        truth: Option<&FrameTruth>,
    ) -> Option<String> {
        if self.announced_target {
            return None;
        }
        let (t, d) = (det.target?, distance_mm?);
        self.announced_target = true;
        let tau = tau_mm.map_or_else(String::new, |x| format!(" (τ {x:.0} mm)"));
        Some(line(
            time_s,
            Some(frame),
            &format!(
                "approach: target cluster {} at {d:.0} mm{tau}{}",
                t.id,
                truth_note(truth)
            ),
        ))
    }

    /// A controller event, if it belongs on the timeline.
    pub fn event(&mut self, ev: &Event, v: &StepView) -> Option<String> {
        let text = match &ev.kind {
            EventKind::Mode { from, to, reason } => mode_text(*from, *to, reason, v)?,
            EventKind::Supervisor { to, reason, .. } => match (to, reason) {
                (SupervisorState::Armed, _) => "armed".into(),
                (SupervisorState::Disarmed, _) => "disarmed (safe state)".into(),
                (SupervisorState::Faulted, Reason::Fault { fault, detail }) => {
                    use exograsp_control::supervisor::{reaction, Reaction};
                    let what = match reaction(*fault, v.phase_before) {
                        Reaction::Open => "safe state, glove released",
                        Reaction::Stop => "servo stopped",
                        Reaction::KeepHoldingAndAlert => "keeping the hold (servo stopped), alert",
                        Reaction::AlertOnly => "alert",
                    };
                    format!("FAULT {}: {detail} — {what}", fault_name(*fault))
                }
                (SupervisorState::Faulted, r) => format!("FAULT ({r:?}) — safe state"),
            },
            EventKind::Fault { .. } => return None,
            EventKind::RearmRefused { active } => format!(
                "re-arm refused: still active: {}",
                active
                    .iter()
                    .map(|f| fault_name(*f))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            EventKind::FramesDropped { .. } => return None,
        };
        Some(line(ev.time_s, ev.frame, &text))
    }
}

/// The snake_case name of a fault (as in the log).
pub fn fault_name(f: exograsp_control::Fault) -> String {
    serde_json::to_value(f)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{f:?}"))
}

fn mode_text(from: Phase, to: Phase, reason: &Reason, v: &StepView) -> Option<String> {
    Some(match (to, reason) {
        (
            Phase::Armed,
            Reason::TargetWithinTau {
                distance_mm,
                tau_mm,
            },
        ) => format!(
            "target locked: {distance_mm:.0} mm < τ {tau_mm:.0} mm — closing in {:.1} s{}",
            v.delay_s,
            v.truth.as_deref().unwrap_or("")
        ),
        (
            Phase::Armed,
            Reason::Intent(r @ exograsp_control::intent::IntentReason::Locked { .. }),
        ) => {
            format!(
                "target locked: {} — closing in {:.1} s{}",
                r.to_string().trim_start_matches("locked "),
                v.delay_s,
                v.truth.as_deref().unwrap_or("")
            )
        }
        (Phase::Idle, r) if from == Phase::Armed => format!("cancelled: {}", reason_text(r)),
        (Phase::Closing, r) => format!(
            "closing: {} (servo {}){}",
            reason_text(r),
            v.command,
            v.truth.as_deref().unwrap_or("")
        ),
        (Phase::Holding, r) => format!(
            "holding: {}{}{}",
            reason_text(r),
            v.force_n
                .map_or_else(String::new, |f| format!(", contact {f:.1} N")),
            v.closure
                .map_or_else(String::new, |c| format!(", closure {c:.2}"))
        ),
        (Phase::Releasing, r) => format!("release: {}", reason_text(r)),
        (Phase::Idle, _) => format!(
            "open{}",
            v.closure
                .map_or_else(String::new, |c| format!(" (closure {c:.2})"))
        ),
        (Phase::Armed, r) => format!("armed: {}", reason_text(r)),
    })
}

fn reason_text(r: &Reason) -> String {
    match r {
        Reason::TargetWithinTau {
            distance_mm,
            tau_mm,
        } => format!("target {distance_mm:.0} mm < τ {tau_mm:.0} mm"),
        Reason::DelayElapsed { delay_s } => format!("delay {delay_s:.1} s elapsed"),
        Reason::TargetLost => "target lost".into(),
        Reason::TargetMovedAway {
            distance_mm,
            tau_mm,
        } => format!("target moved away ({distance_mm:.0} mm, τ {tau_mm:.0} mm)"),
        Reason::TargetJumped { jump_mm } => format!("target jumped {jump_mm:.0} mm"),
        Reason::MotorStateFalse => "motor_state false".into(),
        Reason::ForceAboveThreshold { adc, force_n } => {
            format!("FSR {adc} counts ({force_n:.1} N) above the threshold")
        }
        Reason::GraspButton => "grasp button".into(),
        Reason::ReleaseButton => "release button".into(),
        Reason::ReleaseCommand => "release command".into(),
        Reason::HoldTimeElapsed { hold_s } => format!("hold time {hold_s:.1} s elapsed"),
        Reason::ForceLimit { force_n } => format!("force limit ({force_n:.1} N)"),
        Reason::ClosingLimit { closure } => format!("closing limit ({closure:.2})"),
        Reason::Stalled { closure } => format!("stalled on the object ({closure:.2})"),
        Reason::CloseTimeout => "closing timed out".into(),
        Reason::Opened => "opened".into(),
        Reason::OpenTimeout => "opening timed out".into(),
        Reason::SafeState => "safe state".into(),
        Reason::Fault { fault, detail } => format!("fault {}: {detail}", fault_name(*fault)),
        Reason::UserArm => "armed by the user".into(),
        Reason::UserDisarm => "disarmed by the user".into(),
        Reason::Intent(r) => r.to_string(),
    }
}
