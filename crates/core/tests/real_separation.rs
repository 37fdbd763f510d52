//! Object separation on real frames (`crates/core/src/separate.rs`): the occlusion and foot
//! bands part objects that a stereo camera's smoothed depth edges join, and leave whole the
//! objects whose parts they also cut (a mug's handle, a lidded box).
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod common;

use exograsp_core::{DepthImage, DetectConfig, Detector, Intrinsics, NoClock};

/// Per-pixel labels of `depth` (0 none, 1 plane, 2 noise, 3 + k cluster k).
fn label_image(depth: &DepthImage, intr: &Intrinsics, cfg: DetectConfig) -> Vec<u16> {
    let mut det = Detector::new(cfg).unwrap();
    det.detect(depth, intr, &mut NoClock).unwrap();
    let mut out = Vec::new();
    det.label_image(depth, &mut out);
    out
}

/// The most frequent cluster label in the 7 × 7 pixels around (u, v); panics if none is a
/// cluster.
fn cluster_at(labels: &[u16], width: u32, (u, v): (u32, u32)) -> u16 {
    let mut counts = std::collections::HashMap::new();
    for y in v - 3..=v + 3 {
        for x in u - 3..=u + 3 {
            let l = labels[(y * width + x) as usize];
            if l >= 3 {
                *counts.entry(l).or_insert(0) += 1;
            }
        }
    }
    let best = counts.into_iter().max_by_key(|&(l, c)| (c, l));
    best.unwrap_or_else(|| panic!("no cluster at ({u}, {v})")).0
}

fn bands_off() -> DetectConfig {
    let mut cfg = DetectConfig::default();
    cfg.separation.occlusion_deg = 0.0;
    cfg.separation.foot_mm = 0.0;
    cfg
}

#[test]
fn uois_0008_the_bottle_and_the_two_mugs_are_three_objects() {
    // The teal bottle stands behind the orange mug; the green mug is in front of both. The
    // stereo camera smooths the bottle's occluded edge into a ramp of 12–17 mm per grid step,
    // within ε, and the mugs meet at a shallow valley down to the table.
    let depth = common::load_fixture("uois_lab_tabletop/image_0008_depth.png");
    let intr = common::uois_intrinsics();
    let (bottle, green_mug, orange_mug) = ((355, 110), (325, 255), (395, 225));
    let on = label_image(&depth, &intr, DetectConfig::default());
    let l = [bottle, green_mug, orange_mug].map(|p| cluster_at(&on, intr.width, p));
    assert!(
        l[0] != l[1] && l[1] != l[2] && l[0] != l[2],
        "bottle, green mug, orange mug: clusters {l:?}"
    );
    let off = label_image(&depth, &intr, bands_off());
    let l = [bottle, green_mug, orange_mug].map(|p| cluster_at(&off, intr.width, p));
    assert!(
        l[0] == l[1] && l[1] == l[2],
        "without the bands the three are one cluster: {l:?}"
    );
}

#[test]
fn cleargrasp_130_the_mug_keeps_its_handle() {
    // The handle is in front of the mug's body, across a smoothed depth edge: the occlusion band
    // cuts it off, and the size rule (`separation.band_min_segment_mm2`) joins it back.
    let depth = common::load_fixture("cleargrasp_real_d435/000000130-opaque-depth-img-mm.png");
    let intr = common::cleargrasp_intrinsics();
    let (body, handle) = ((470, 380), (574, 386));
    let on = label_image(&depth, &intr, DetectConfig::default());
    assert_eq!(
        cluster_at(&on, intr.width, body),
        cluster_at(&on, intr.width, handle)
    );
    let mut any_size = DetectConfig::default();
    any_size.separation.band_min_segment_mm2 = 0.0;
    let cut = label_image(&depth, &intr, any_size);
    assert_ne!(
        cluster_at(&cut, intr.width, body),
        cluster_at(&cut, intr.width, handle),
        "without the size rule the handle is its own cluster"
    );
}

#[test]
fn uois_0005_the_lidded_container_stays_whole() {
    // The red container's lid overhangs its body: a steep step, but no depth edge.
    let depth = common::load_fixture("uois_lab_tabletop/image_0005_depth.png");
    let intr = common::uois_intrinsics();
    let on = label_image(&depth, &intr, DetectConfig::default());
    let (lid, front) = ((228, 86), (234, 137));
    assert_eq!(
        cluster_at(&on, intr.width, lid),
        cluster_at(&on, intr.width, front)
    );
}
