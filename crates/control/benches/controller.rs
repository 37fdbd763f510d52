//! Cost of one `Controller::step` (vision mode, a frame with a target, armed).
#![allow(clippy::unwrap_used)] // A benchmark: a failed unwrap ends it with its place.

use exograsp_control::glove_sim::{GloveSim, GloveSimConfig};
use exograsp_control::{
    ActuatorStatus, Controller, ControllerConfig, DepthInput, FrameInfo, Inputs, UserCommands,
};
use exograsp_core::{Cluster, Detection, StageTimes, Status, Target};

fn main() {
    divan::main();
}

fn detection(z_mm: f64) -> Detection {
    Detection {
        status: Status::Ok,
        reason: None,
        points: 10_000,
        plane: None,
        clusters: vec![Cluster {
            id: 0,
            points: 500,
            centroid_mm: [0.0, 0.0, z_mm],
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            eigenvalues_mm2: [3000.0, 300.0, 100.0],
            extent_mm: [190.0, 60.0, 36.0],
            bbox_px: [0, 0, 10, 10],
            near_mm: 0.0,
        }],
        edges: vec![],
        target: Some(Target {
            id: 0,
            centroid_mm: [0.0, 0.0, z_mm],
            distance_mm: z_mm,
            z_mm,
            axis_distance_mm: 0.0,
        }),
        control_state: 90,
        timing_ms: StageTimes::default(),
        point_weight: 1.0,
    }
}

#[divan::bench]
fn step_vision_frame(bencher: divan::Bencher) {
    // The paper's per-frame rule (eq. 14); the intent rule has its own bench (`intent`).
    let mut cfg = ControllerConfig::default();
    cfg.vision.target_rule = exograsp_control::vision::VisionTargetRule::Eq14;
    let mut c = Controller::new(cfg).unwrap();
    let arm = Inputs {
        commands: UserCommands {
            arm: true,
            ..Default::default()
        },
        ..Default::default()
    };
    c.step(&arm, 0.0);
    let det = detection(600.0);
    let glove = GloveSim::new(GloveSimConfig::default());
    let mut frame = 0u64;
    let mut t = 0.0;
    bencher.bench_local(|| {
        frame += 1;
        t += 1.0 / 30.0;
        let inputs = Inputs {
            depth: Some(DepthInput {
                info: FrameInfo::from_counts(frame, 300_000, 307_200),
                detection: &det,
            }),
            fsr_adc: &[0],
            actuator: Some(ActuatorStatus {
                heartbeat: frame as u32,
                ..glove.status().actuator()
            }),
            ..Default::default()
        };
        divan::black_box(c.step(divan::black_box(&inputs), t))
    });
}
