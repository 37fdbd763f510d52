//! The D435 sensor model's bend against the detector's support surface: on simulated D435 frames
//! at 0.7–1.0 m the support surface takes in table that the plane band alone leaves as residual,
//! and on frames without a bend it is the plane.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use exograsp_core::{DetectConfig, Detector, NoClock, LABEL_PLANE};
use exograsp_sim::scene::Range;
use exograsp_sim::{d435_intrinsics, SceneConfig, ScenesSpec, SensorModel};

/// Per frame: the table pixels (sim label 1) with a cloud point, and those the detector labels
/// plane.
fn table_counts(spec: &ScenesSpec, frames: usize, max_bend_mm: f64) -> Vec<(usize, usize)> {
    let mut cfg = DetectConfig::default();
    cfg.plane.max_bend_mm = max_bend_mm;
    let mut det = Detector::new(cfg).unwrap();
    (0..frames)
        .map(|i| {
            let f = spec.frame(i).unwrap();
            det.detect(&f.depth, &spec.intrinsics, &mut NoClock)
                .unwrap();
            let (cloud, labels) = (det.cloud(), det.point_labels());
            let mut n = (0, 0);
            for (k, &p) in cloud.pixel.iter().enumerate() {
                if f.label[p as usize] == 1 {
                    n.0 += 1;
                    n.1 += usize::from(labels[k] == LABEL_PLANE);
                }
            }
            n
        })
        .collect()
}

fn share(n: &[(usize, usize)]) -> f64 {
    let (all, on) = n.iter().fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    on as f64 / all.max(1) as f64
}

fn spec(sensor: SensorModel) -> ScenesSpec {
    let mut scene = SceneConfig::default();
    scene.camera.distance_m = Range::new(0.7, 1.0);
    ScenesSpec {
        scene,
        sensor,
        intrinsics: d435_intrinsics(640, 480).unwrap(),
        min_visible_px: 200,
        seed: 7,
    }
}

#[test]
fn the_support_surface_takes_in_the_d435_bend() {
    // The bend of the ClearGrasp D435 frame 123 (15 mm at 0.8 m: 23 mm at 1 m) drawn on every
    // frame: 8–40 mm at 1 m.
    let d435 = spec(SensorModel {
        bend_mm_at_1m: 40.0,
        ..SensorModel::d435()
    });
    let plane = table_counts(&d435, 6, 0.0);
    let surface = table_counts(&d435, 6, 25.0);
    for (i, (p, s)) in plane.iter().zip(&surface).enumerate() {
        assert!(
            s.1 >= p.1,
            "frame {i}: {} table points on the surface, {} on the plane",
            s.1,
            p.1
        );
    }
    let (p, s) = (share(&plane), share(&surface));
    // Measured: 0.902 with the plane, 0.934 with the surface (seed 7).
    assert!(
        s > p + 0.02,
        "table labelled plane: {p:.3} with the plane, {s:.3} with the surface"
    );
}

#[test]
fn without_a_bend_the_surface_is_the_plane() {
    // The D415 model has no bend: the surface step leaves its frames as they were.
    let d415 = spec(SensorModel::d415());
    assert_eq!(table_counts(&d415, 3, 0.0), table_counts(&d415, 3, 25.0));
}
