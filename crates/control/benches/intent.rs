//! Per-frame cost of the cluster tracker plus the intent rule with 5 clusters (the bar: ≤ 0.2 ms
//! per frame), and of the vision mode's whole `observe` + `decide` with target rule `intent`.

use exograsp_control::cycle::GraspCycle;
use exograsp_control::event::StepCtx;
use exograsp_control::intent::{IntentConfig, IntentRule};
use exograsp_control::track::{Tracker, TrackerConfig};
use exograsp_control::vision::{VisionConfig, VisionMode, VisionTargetRule};
use exograsp_core::{Cluster, Detection, Plane, PlaneFit, StageTimes, Status};

fn main() {
    divan::main();
}

/// Frame `k` of an approach at 10 fps: 5 objects, the camera closing on the middle one at
/// 100 mm/s with tremor; cluster ids rotate every frame.
fn detection(k: u64) -> Detection {
    let s = 10.0 * (k % 50) as f64;
    let tremor = 2.0 * (k as f64 * 2.3).sin();
    let base = [
        [0.0, 0.0, 800.0],
        [180.0, 40.0, 700.0],
        [-200.0, 30.0, 760.0],
        [90.0, -110.0, 880.0],
        [-120.0, 120.0, 650.0],
    ];
    let clusters = (0..5)
        .map(|i| {
            let b = base[(i + k as usize) % 5];
            Cluster {
                id: i as u32,
                points: 600,
                centroid_mm: [b[0] + tremor, b[1], b[2] - s],
                axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                eigenvalues_mm2: [900.0, 400.0, 100.0],
                extent_mm: [110.0, 70.0, 40.0],
                bbox_px: [0, 0, 10, 10],
                near_mm: 0.0,
            }
        })
        .collect();
    Detection {
        status: Status::Ok,
        reason: None,
        points: 10_000,
        plane: Some(PlaneFit {
            plane: Plane {
                normal: [0.0, -0.7, -0.714],
                d_mm: 300.0,
            },
            inliers: 20_000,
            iterations: 40,
        }),
        clusters,
        edges: vec![],
        target: None,
        control_state: 90,
        timing_ms: StageTimes::default(),
        point_weight: 1.0,
    }
}

#[divan::bench]
fn tracker_and_intent_5_clusters(bencher: divan::Bencher) {
    let frames: Vec<Detection> = (0..50).map(detection).collect();
    let mut tracker = Tracker::new(TrackerConfig::default());
    let mut intent = IntentRule::new(IntentConfig::default());
    let mut k = 0usize;
    bencher.bench_local(|| {
        let t = k as f64 * 0.1;
        tracker.update(divan::black_box(&frames[k % frames.len()]), t);
        intent.update(&tracker, t);
        k += 1;
        divan::black_box(intent.selected().map(|e| e.track_id))
    });
}

#[divan::bench]
fn vision_mode_intent_5_clusters(bencher: divan::Bencher) {
    let frames: Vec<Detection> = (0..50).map(detection).collect();
    let mut mode = VisionMode::new(VisionConfig {
        target_rule: VisionTargetRule::Intent,
        ..VisionConfig::default()
    });
    let mut cycle = GraspCycle::new(0.0);
    let mut events = Vec::new();
    let mut k = 0usize;
    bencher.bench_local(|| {
        let t = k as f64 * 0.1;
        let mut ctx = StepCtx {
            now_s: t,
            frame: Some(k as u64),
            events: &mut events,
        };
        mode.on_detection(
            divan::black_box(&frames[k % frames.len()]),
            true,
            &mut cycle,
            &mut ctx,
        );
        events.clear();
        k += 1;
        divan::black_box(mode.target())
    });
}
