//! The committed development / validation split of the mOSD learn frames
//! (`scripts/eval/mosd_split.toml`, read by `scripts/eval/real.sh`): every frame in exactly one
//! scene, every scene in one half, every OSD category of the learn set in both halves.

use std::collections::{BTreeMap, BTreeSet};

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Split {
    scene: Vec<Scene>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Scene {
    name: String,
    split: String,
    category: String,
    frames: Vec<String>,
}

fn split() -> Split {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scripts/eval/mosd_split.toml"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    toml::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn every_learn_frame_is_in_exactly_one_scene() {
    let s = split();
    let mut seen = BTreeMap::new();
    for sc in &s.scene {
        assert!(!sc.frames.is_empty(), "scene {} has no frames", sc.name);
        for f in &sc.frames {
            if let Some(other) = seen.insert(f.clone(), sc.name.clone()) {
                panic!("{f} is in scenes {other} and {}", sc.name);
            }
        }
    }
    let want: BTreeSet<String> = (0..45).map(|i| format!("learn{i:02}")).collect();
    let got: BTreeSet<String> = seen.into_keys().collect();
    assert_eq!(got, want);
}

#[test]
fn both_halves_hold_every_category_and_scenes_are_consecutive_frames() {
    let s = split();
    let mut by_half: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    let mut names = BTreeSet::new();
    for sc in &s.scene {
        assert!(names.insert(&sc.name), "scene name {} twice", sc.name);
        assert!(
            sc.split == "development" || sc.split == "validation",
            "scene {}: split {:?}",
            sc.name,
            sc.split
        );
        by_half.entry(&sc.split).or_default().insert(&sc.category);
        let idx: Vec<u32> = sc.frames.iter().map(|f| f[5..].parse().unwrap()).collect();
        assert!(
            idx.windows(2).all(|w| w[1] == w[0] + 1),
            "scene {}: frames {idx:?} are not consecutive",
            sc.name
        );
    }
    let categories: BTreeSet<&str> = s.scene.iter().map(|sc| sc.category.as_str()).collect();
    assert_eq!(categories.len(), 4, "{categories:?}");
    for half in ["development", "validation"] {
        assert_eq!(by_half[half], categories, "{half}");
    }
}
