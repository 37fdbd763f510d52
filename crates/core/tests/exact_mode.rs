//! Exact mode (`cloud.decimation = 1`, ~280k points) on the real UOIS frames 1 and 8: with the
//! fixed m₀ = 2000 PROSAC samples only object faces and runs into `prosac.max_iterations`; with
//! m₀ scaled to N (`prosac.m0_fraction`) it stops early on the table the decimated cloud finds.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod common;

use exograsp_core::config::PlaneRule;
use exograsp_core::{DepthImage, DetectConfig, Detector, NoClock, PlaneFit};

fn load(name: &str) -> DepthImage {
    common::load_fixture(&format!("uois_lab_tabletop/{name}_depth.png"))
}

fn plane(name: &str, cfg: DetectConfig) -> PlaneFit {
    let intr = common::uois_intrinsics();
    let mut det = Detector::new(cfg).unwrap();
    let r = det.detect(&load(name), &intr, &mut NoClock).unwrap();
    r.plane
        .unwrap_or_else(|| panic!("{name}: no plane ({:?})", r.reason))
}

#[test]
fn exact_mode_finds_the_table_before_the_iteration_cap() {
    for name in ["image_0001", "image_0008"] {
        let reference = plane(name, DetectConfig::default());
        let mut exact = DetectConfig::default();
        exact.cloud.decimation = 1;
        exact.plane.rule = PlaneRule::Largest;
        let cap = exact.prosac.max_iterations;
        let p = plane(name, exact.clone());
        assert!(
            p.iterations < cap / 4,
            "{name}: {} hypotheses (cap {cap})",
            p.iterations
        );
        let a = p.plane.angle_deg(&reference.plane);
        assert!(a < 2.0, "{name}: {a:.2}° from the decimated cloud's table");
        assert!(
            (p.plane.d_mm - reference.plane.d_mm).abs() < 15.0,
            "{name}: d {} vs {}",
            p.plane.d_mm,
            reference.plane.d_mm
        );
        // The fixed m0 of the decimated cloud runs into the cap.
        exact.prosac.m0_fraction = 0.0;
        let fixed = plane(name, exact);
        assert_eq!(fixed.iterations, cap, "{name}: fixed m0");
    }
}
