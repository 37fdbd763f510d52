//! The run loop as a library: a closed-loop grasp on a simulated approach, built from typed
//! options, without the CLI.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use exograsp_control::vision::VisionTargetRule;
use exograsp_control::ModeKind;
use exograsp_runtime::{demo, run, EndReason, Outcome, Requests, RunOptions, Sinks};

/// The demo's run (`exograsp demo`: banana, seed 6, the whole grasp protocol at 320×240,
/// decimation 3, a 6 s hold, armed from the start, the product's defaults otherwise).
fn demo_options() -> RunOptions {
    demo::demo_options(demo::DEMO_OBJECT, demo::DEMO_SEED, false).unwrap()
}

/// Runs `options` to the end; the outcome (or the error) and the timeline lines.
fn run_collecting(options: &RunOptions) -> (anyhow::Result<Outcome>, Vec<String>) {
    let mut lines = Vec::new();
    let mut timeline = |l: &str| lines.push(l.to_string());
    let mut stats = |_: &str| {};
    let mut sinks = Sinks {
        log: None,
        timeline: &mut timeline,
        stats: &mut stats,
        viz: None,
    };
    let outcome = run(options, &mut sinks, &Requests::default());
    (outcome, lines)
}

#[test]
fn a_simulated_approach_is_grasped_held_and_released() {
    let (outcome, lines) = run_collecting(&demo_options());
    let outcome = outcome.unwrap();
    assert_eq!(outcome.end, EndReason::EndOfStream);
    assert_eq!(outcome.closes, 1);
    assert!(!outcome.faulted);
    assert!(outcome.released.as_ref().unwrap().open);
    assert_eq!(outcome.summary.frames_processed, 152);
    let text = lines.join("\n");
    for step in [
        "target locked",
        "closing: delay 3.0 s elapsed",
        "holding",
        "release",
    ] {
        assert!(text.contains(step), "no `{step}` in\n{text}");
    }
}

#[test]
fn the_library_defaults_are_the_products() {
    // What `exograsp run` runs without options: the target rule `intent`, as the demo.
    let options = RunOptions::default();
    assert_eq!(
        options.controller.vision.target_rule,
        VisionTargetRule::Intent
    );
    assert_eq!(
        options.controller.vision,
        demo_options().controller.vision,
        "the demo changes no vision-mode setting"
    );
}

#[test]
fn the_same_options_give_the_same_timeline() {
    let options = demo_options();
    assert_eq!(run_collecting(&options).1, run_collecting(&options).1);
}

#[test]
fn bad_options_are_refused_before_anything_moves() {
    let (e, lines) = run_collecting(&RunOptions::default());
    let e = e.unwrap_err().to_string();
    assert!(e.contains("--mode vision needs --source"), "{e}");
    assert!(lines.is_empty());
    let mut force = RunOptions::default();
    force.controller.mode = ModeKind::Force;
    force.tick_hz = 0.0;
    force.duration_s = Some(1.0);
    let (e, lines) = run_collecting(&force);
    let e = e.unwrap_err().to_string();
    assert!(e.contains("--tick-hz"), "{e}");
    assert!(lines.is_empty());
}
