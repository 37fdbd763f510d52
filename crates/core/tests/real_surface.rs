//! The support surface (`crate::surface`) on real RealSense D435 frames
//! (`fixtures/cleargrasp_real_d435`, 1280×720, Apache-2.0, see its MANIFEST.md): on the white
//! sheet of frame 153 the D435 bends the table by 14 mm across the image, and the plane band alone
//! leaves strips of it as clusters; where the table is flat enough (080, 130) nothing changes.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod common;

use exograsp_core::{DepthImage, DetectConfig, Detection, Detector, NoClock};

fn load(name: &str) -> DepthImage {
    common::load_fixture(&format!("cleargrasp_real_d435/{name}-depth-img-mm.png"))
}

fn detect(name: &str, max_bend_mm: f64) -> (Detection, bool) {
    let mut cfg = DetectConfig::default();
    cfg.plane.max_bend_mm = max_bend_mm;
    let mut det = Detector::new(cfg).unwrap();
    let r = det
        .detect(&load(name), &common::cleargrasp_intrinsics(), &mut NoClock)
        .unwrap();
    (r, det.support_surface().is_active())
}

#[test]
fn the_bent_sheet_of_frame_153_is_support_not_clusters() {
    for name in ["000000153-opaque", "000000153-transparent"] {
        let (plane, _) = detect(name, 0.0);
        let (surface, active) = detect(name, 25.0);
        assert!(active, "{name}: no bend applied");
        // Measured: 36 → 12 (opaque) and 28 → 9 (transparent) clusters; three bottles lie there.
        assert!(
            2 * surface.clusters.len() <= plane.clusters.len(),
            "{name}: {} clusters with the plane, {} with the surface",
            plane.clusters.len(),
            surface.clusters.len()
        );
        assert_eq!(surface.status, plane.status);
    }
}

#[test]
fn flat_enough_tables_keep_their_detection() {
    for name in [
        "000000080-transparent",
        "000000130-opaque",
        "000000130-transparent",
    ] {
        let (plane, _) = detect(name, 0.0);
        let (surface, active) = detect(name, 25.0);
        assert!(!active, "{name}: a bend was applied");
        assert_eq!(surface.clusters.len(), plane.clusters.len(), "{name}");
        for (a, b) in surface.clusters.iter().zip(&plane.clusters) {
            assert_eq!(a.points, b.points, "{name}");
        }
    }
}
