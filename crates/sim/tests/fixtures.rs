//! The committed benchmark set `fixtures/sim/` regenerates bit for bit.
//!
//! The specs below are exactly what `exograsp sim scenes|approach` builds from the commands in
//! `fixtures/sim/README.md`. Set `EXOGRASP_REGENERATE_FIXTURES=1` to rewrite the fixtures instead.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::{Path, PathBuf};

use exograsp_core::DetectConfig;
use exograsp_sim::catalogue::{object_set, parse_object_list};
use exograsp_sim::{
    d415_intrinsics, min_target_px, output, ApproachConfig, ApproachSpec, SceneConfig, ScenesSpec,
    SensorModel,
};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/sim")
}

/// `exograsp sim scenes --out fixtures/sim/scenes --count 30 --seed 2024 --width 256 --height 192`
fn scenes_spec() -> ScenesSpec {
    ScenesSpec {
        scene: SceneConfig {
            pool: object_set("all").unwrap(),
            ..SceneConfig::default()
        },
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(256, 192).unwrap(),
        min_visible_px: min_target_px(&DetectConfig::default()),
        seed: 2024,
    }
}

/// `exograsp sim approach --out fixtures/sim/approach --objects banana,plum,coffee_can
/// --frames 100 --fps 10 --seed 2024 --width 96 --height 72 --no-noise` (noise-free, so that
/// 300 frames stay small: noisy depth does not compress)
fn approach_spec() -> ApproachSpec {
    let pool = parse_object_list("banana,plum,coffee_can").unwrap();
    ApproachSpec {
        scene: SceneConfig {
            pool: pool.clone(),
            min_objects: 1,
            ..SceneConfig::default()
        },
        approach: ApproachConfig::default(),
        sensor: SensorModel::ideal(),
        intrinsics: d415_intrinsics(96, 72).unwrap(),
        min_visible_px: min_target_px(&DetectConfig::default()),
        seed: 2024,
        approached: pool,
    }
}

fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn committed_fixtures_regenerate_bit_identically() {
    let regenerate = std::env::var_os("EXOGRASP_REGENERATE_FIXTURES").is_some();
    let tmp = tempfile::tempdir().unwrap();
    let root = if regenerate {
        fixtures()
    } else {
        tmp.path().to_path_buf()
    };
    let scenes = root.join("scenes");
    let approach = root.join("approach");
    output::prepare_output_dir(&scenes, regenerate).unwrap();
    output::write_scenes(&scenes, &scenes_spec(), 30, 2).unwrap();
    output::prepare_output_dir(&approach, regenerate).unwrap();
    output::write_approach(&approach, &approach_spec(), 2).unwrap();
    if !regenerate {
        let committed = fixtures();
        let a = tree(&scenes);
        assert_eq!(a.len(), 30 * 3 + 2);
        assert!(
            a == tree(&committed.join("scenes")),
            "fixtures/sim/scenes differ from a regeneration"
        );
        let b = tree(&approach);
        assert_eq!(b.len(), 3 * (100 * 3 + 1) + 1);
        assert!(
            b == tree(&committed.join("approach")),
            "fixtures/sim/approach differ from a regeneration"
        );
    }
}
