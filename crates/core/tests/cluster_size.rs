//! `target.min_cluster_measure`: with range-adaptive sampling the decimation changes from frame
//! to frame (UOIS `image_0008`, median depth ≈ 1 m, is sampled at d = 4, a 1280 × 720 ClearGrasp
//! frame at d = 7, for a configured 6). Counted in `pixels` (the default) the smallest target keeps its
//! image area, `target.min_cluster_points` points of the configured decimation; counted in
//! `points` it changes with d.

mod common;

use exograsp_core::config::ClusterMeasure;
use exograsp_core::{DetectConfig, Detector, NoClock};

#[test]
fn the_smallest_target_keeps_its_image_area_whatever_the_decimation() {
    let cases = [
        (
            common::load_fixture("uois_lab_tabletop/image_0008_depth.png"),
            common::uois_intrinsics(),
        ),
        (
            common::load_fixture("cleargrasp_real_d435/000000153-opaque-depth-img-mm.png"),
            common::cleargrasp_intrinsics(),
        ),
    ];
    // Clusters the two measures judge differently (over both frames).
    let mut differ = 0;
    for (depth, intr) in &cases {
        let cfg = DetectConfig::default();
        let mut det = Detector::new(cfg.clone()).unwrap();
        let r = det.detect(depth, intr, &mut NoClock).unwrap();
        let d = det.sampling().0;
        assert_ne!(d, cfg.cloud.decimation, "the case needs another decimation");
        let w = (f64::from(d) / f64::from(cfg.cloud.decimation)).powi(2);
        assert!(
            (r.point_weight - w).abs() < 1e-12,
            "{} vs {w}",
            r.point_weight
        );
        // The minimum in this frame's points: ⌈30 · 36 / d²⌉.
        let min = (30.0 * 36.0 / f64::from(d * d)).ceil() as usize;
        let target = r.target.as_ref().expect("a target");
        let t = r.clusters.iter().find(|c| c.id == target.id).unwrap();
        assert!(
            t.points >= min,
            "target of {} points, minimum {min}",
            t.points
        );
        for c in &r.clusters {
            assert_eq!(r.has_size(c, 30), c.points >= min, "{} points", c.points);
            differ += usize::from(r.has_size(c, 30) != (c.points >= 30));
        }
        // Counted in points, each point counts once.
        let mut points = cfg.clone();
        points.target.min_cluster_measure = ClusterMeasure::Points;
        let mut det = Detector::new(points).unwrap();
        let r = det.detect(depth, intr, &mut NoClock).unwrap();
        assert_eq!(r.point_weight, 1.0);
    }
    assert!(
        differ > 0,
        "no cluster between the two minimums: the case tests nothing"
    );
}

#[test]
fn a_frame_without_a_large_enough_cluster_names_the_minimum_in_its_points() {
    let depth = common::load_fixture("uois_lab_tabletop/image_0008_depth.png");
    let mut cfg = DetectConfig::default();
    cfg.target.min_cluster_points = 100_000;
    let mut det = Detector::new(cfg).unwrap();
    let r = det
        .detect(&depth, &common::uois_intrinsics(), &mut NoClock)
        .unwrap();
    let reason = r.reason.expect("no target");
    let d = det.sampling().0;
    let min = (100_000.0 * 36.0 / f64::from(d * d)).ceil();
    assert!(
        reason.contains("target.min_cluster_points = 100000 points")
            && reason.contains(&format!("({min:.0} at this frame's decimation {d})")),
        "{reason}"
    );
}

#[test]
fn every_cluster_reports_its_near_surface_in_front_of_its_centroid() {
    let z_min = DetectConfig::default().cloud.z_min_mm;
    for (depth, intr) in [
        (
            common::load_fixture("uois_lab_tabletop/image_0008_depth.png"),
            common::uois_intrinsics(),
        ),
        (
            common::load_fixture("cleargrasp_real_d435/000000153-opaque-depth-img-mm.png"),
            common::cleargrasp_intrinsics(),
        ),
    ] {
        let mut det = Detector::new(DetectConfig::default()).unwrap();
        let r = det.detect(&depth, &intr, &mut NoClock).unwrap();
        assert!(!r.clusters.is_empty());
        for c in &r.clusters {
            let z = c.centroid_mm[2];
            let diagonal = c.extent_mm.iter().map(|v| v * v).sum::<f64>().sqrt();
            // In front of the centroid, by at most the diagonal of the cluster's PCA box (its
            // points and its centroid lie in that box), and not nearer than the cloud's cut.
            assert!(
                c.near_mm >= z_min && c.near_mm < z && c.near_mm >= z - diagonal - 1.0,
                "near {} centroid depth {z} extent {:?}",
                c.near_mm,
                c.extent_mm
            );
            assert_eq!(c.near_surface_mm(), c.near_mm);
        }
    }
}
