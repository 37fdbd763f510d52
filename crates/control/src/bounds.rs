//! Safe ranges of the vision-mode parameters whose own validation only checks finiteness (the
//! vision module checks the window counts and τ's paper range itself). Kept apart from
//! `vision.rs` so the ranges live with the other safety bounds.

use crate::error::{check_range, ControlError};
use crate::tau::TauModel;
use crate::vision::VisionConfig;

/// Ranges: `delay_s` 0..=10 s (the paper's 3 s), `hysteresis_mm` 0..=500 mm, `jump_mm`
/// 10..=1000 mm, τ's hand model `hand_length_mm` 100..=300 mm, `camera_to_wrist_mm`
/// 0..=300 mm, `approach_lead_mm` −200..=500 mm.
pub(crate) fn vision(v: &VisionConfig, field: &str) -> Result<(), ControlError> {
    let f = |n: &str| format!("{field}.{n}");
    check_range(&f("delay_s"), v.delay_s, 0.0, 10.0, "s")?;
    check_range(&f("hysteresis_mm"), v.hysteresis_mm, 0.0, 500.0, "mm")?;
    check_range(&f("jump_mm"), v.jump_mm, 10.0, 1000.0, "mm")?;
    if let TauModel::HandReach {
        hand,
        approach_lead_mm,
        ..
    } = &v.tau
    {
        check_range(
            &f("tau.hand.hand_length_mm"),
            hand.hand_length_mm,
            100.0,
            300.0,
            "mm",
        )?;
        check_range(
            &f("tau.hand.camera_to_wrist_mm"),
            hand.camera_to_wrist_mm,
            0.0,
            300.0,
            "mm",
        )?;
        check_range(
            &f("tau.approach_lead_mm"),
            *approach_lead_mm,
            -200.0,
            500.0,
            "mm",
        )?;
    }
    Ok(())
}
