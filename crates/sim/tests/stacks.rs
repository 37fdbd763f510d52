//! Stacked objects (`--layout stack`: an object resting on another's top face) against the
//! detector's stack cut (`separation.stacks`, core's `stack` module): simulated D415 scenes.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use exograsp_core::{DetectConfig, Detector, NoClock};
use exograsp_sim::{d415_intrinsics, Layout, LayoutConfig, SceneConfig, ScenesSpec, SensorModel};

/// Stack pairs scored (both objects with at least 200 pixels of depth) and those whose two
/// objects' majority clusters differ.
fn split_stacks(stacks: bool, frames: usize) -> (usize, usize) {
    let spec = ScenesSpec {
        scene: SceneConfig {
            layout: LayoutConfig {
                stacks: 2,
                ..LayoutConfig::of(Layout::Stack)
            },
            min_objects: 4,
            max_objects: 6,
            ..SceneConfig::default()
        },
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(640, 480).unwrap(),
        min_visible_px: 200,
        seed: 22,
    };
    let mut cfg = DetectConfig::default();
    cfg.separation.stacks = stacks;
    let mut det = Detector::new(cfg).unwrap();
    let (mut scored, mut split) = (0, 0);
    let mut labels = Vec::new();
    for i in 0..frames {
        let f = spec.frame(i).unwrap();
        det.detect(&f.depth, &spec.intrinsics, &mut NoClock)
            .unwrap();
        det.label_image(&f.depth, &mut labels);
        // The cluster covering most of each object's pixels (0 when none).
        let majority = |truth: u16| {
            let mut count = std::collections::HashMap::<u16, usize>::new();
            let mut px = 0;
            for (t, &l) in f.label.iter().zip(&labels) {
                if *t == truth {
                    px += 1;
                    if l >= exograsp_core::LABEL_CLUSTER0 {
                        *count.entry(l).or_default() += 1;
                    }
                }
            }
            let best = count.into_iter().max_by_key(|&(l, c)| (c, u16::MAX - l));
            (px, best.map_or(0, |b| b.0))
        };
        for c in &f.truth.contacts {
            let (a, b) = (majority(c.labels[0]), majority(c.labels[1]));
            if a.0 < 200 || b.0 < 200 || a.1 == 0 || b.1 == 0 {
                continue;
            }
            scored += 1;
            split += usize::from(a.1 != b.1);
        }
    }
    (scored, split)
}

#[test]
fn objects_standing_on_others_are_cut_off() {
    let (scored, without) = split_stacks(false, 12);
    let (scored_with, with) = split_stacks(true, 12);
    assert_eq!(scored, scored_with);
    eprintln!("stacks apart: {without}/{scored} without the cut, {with}/{scored} with it");
    // Measured (seed 22, 12 scenes): 7/14 without the cut, 10/14 with it.
    assert!(
        with >= without + 2,
        "stacks apart: {without}/{scored} without the cut, {with}/{scored} with it"
    );
}
