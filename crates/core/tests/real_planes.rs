//! The support plane on real frames: the ClearGrasp RealSense D435 fixtures (1280×720, a table
//! against a wall; `fixtures/cleargrasp_real_d435/MANIFEST.md`).
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod common;

use exograsp_core::config::PlaneRule;
use exograsp_core::{DepthImage, DetectConfig, Detector, Intrinsics, NoClock, Status};

const FRAMES: [&str; 4] = ["000000080", "000000123", "000000130", "000000153"];

fn load(name: &str) -> DepthImage {
    common::load_fixture(&format!("cleargrasp_real_d435/{name}-depth-img-mm.png"))
}

fn intrinsics() -> Intrinsics {
    common::cleargrasp_intrinsics()
}

/// The plane's normal, or a panic naming the frame.
fn normal(cfg: &DetectConfig, name: &str) -> [f64; 3] {
    let mut det = Detector::new(cfg.clone()).unwrap();
    let r = det
        .detect(&load(name), &intrinsics(), &mut NoClock)
        .unwrap();
    assert_ne!(r.status, Status::NoPlane, "{name}: {:?}", r.reason);
    r.plane.unwrap().plane.normal
}

/// The table's normal points up and towards the camera: n_y < −0.6 (y is down). The wall's is
/// about (0.97, 0.19, −0.16).
fn is_table(n: [f64; 3]) -> bool {
    n[1] < -0.6 && n[0].abs() < 0.2
}

fn frames() -> impl Iterator<Item = String> {
    FRAMES
        .iter()
        .flat_map(|f| [format!("{f}-opaque"), format!("{f}-transparent")])
}

#[test]
fn every_cleargrasp_frame_gets_the_table_at_the_paper_decimation() {
    let mut cfg = DetectConfig::default();
    cfg.cloud.range_adaptive = false;
    cfg.prosac.m0_fraction = 0.0;
    cfg.prosac.max_points = 0;
    for name in frames() {
        let n = normal(&cfg, &name);
        assert!(is_table(n), "{name}: plane normal {n:?} is not the table");
    }
    // The paper's single-plane rule on the same clouds takes the wall on 123 and 130.
    cfg.plane.rule = PlaneRule::Largest;
    for name in ["000000123-opaque", "000000130-transparent"] {
        let n = normal(&cfg, name);
        assert!(
            n[0] > 0.9,
            "{name}: expected the wall with the paper's rule, got {n:?}"
        );
    }
}

#[test]
fn every_cleargrasp_frame_gets_the_table_with_the_defaults() {
    let cfg = DetectConfig::default();
    for name in frames() {
        let n = normal(&cfg, &name);
        assert!(is_table(n), "{name}: plane normal {n:?} is not the table");
    }
}
