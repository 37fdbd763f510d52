//! End-to-end runs of `exograsp sim`.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod cli;

use std::path::Path;
use std::process::Output;

use cli::exograsp;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("read json")).expect("parse json")
}

/// All files of a directory tree, sorted, with their bytes.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p
                    .strip_prefix(dir)
                    .expect("prefix")
                    .to_string_lossy()
                    .into_owned();
                out.push((rel, std::fs::read(&p).expect("read")));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn scenes_are_complete_consistent_and_reproducible() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    let c = tmp.path().join("c");
    let args = |out: &Path, seed: &str| {
        exograsp(&[
            "sim",
            "scenes",
            "--out",
            out.to_str().unwrap(),
            "--count",
            "4",
            "--seed",
            seed,
            "--width",
            "128",
            "--height",
            "96",
            "--set",
            "seen",
            "--wall",
            "--min-target-px",
            "20",
        ])
    };
    let o = args(&a, "5");
    assert!(o.status.success(), "{}", stderr(&o));
    for i in 0..4 {
        for suffix in ["depth.png", "label.png", "gt.json"] {
            assert!(
                a.join(format!("scene_{i:04}_{suffix}")).is_file(),
                "scene {i} {suffix}"
            );
        }
    }
    let intr = read_json(&a.join("intrinsics.json"));
    assert_eq!(intr["width"], 128);
    assert_eq!(intr["depth_scale"], 0.001);
    // Depth and label agree pixel for pixel, and every object is a seen one.
    for i in 0..4 {
        let depth =
            exograsp_io::read_depth(a.join(format!("scene_{i:04}_depth.png")), None).unwrap();
        let label = exograsp_io::read_label_png(a.join(format!("scene_{i:04}_label.png"))).unwrap();
        assert_eq!((depth.width, depth.height), (128, 96));
        for (&d, &l) in depth.data.iter().zip(&label.labels) {
            assert_eq!(d == 0, l == 0);
        }
        let gt = read_json(&a.join(format!("scene_{i:04}_gt.json")));
        for o in gt["objects"].as_array().unwrap() {
            assert_eq!(o["category"], "seen");
            let l = o["label"].as_u64().unwrap() as u16;
            let n = label.labels.iter().filter(|&&x| x == l).count();
            assert_eq!(n as u64, o["measured_px"].as_u64().unwrap());
        }
    }
    // Same seed → identical files; another seed → different depth.
    assert!(args(&b, "5").status.success());
    assert_eq!(tree(&a), tree(&b));
    assert!(args(&c, "6").status.success());
    assert_ne!(
        std::fs::read(a.join("scene_0000_depth.png")).unwrap(),
        std::fs::read(c.join("scene_0000_depth.png")).unwrap()
    );
}

#[test]
fn d435_scenes_have_the_d435_colour_intrinsics() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("d435");
    let o = exograsp(&[
        "sim",
        "scenes",
        "--out",
        out.to_str().unwrap(),
        "--count",
        "1",
        "--width",
        "128",
        "--height",
        "96",
        "--sensor",
        "d435",
        "--camera-distance-m",
        "0.8",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let intr = read_json(&out.join("intrinsics.json"));
    // 42.5° vertical FOV: fx = 48 / tan(21.25°) = 123.4 px (the D415’s 40° gives 131.9).
    let fx = intr["fx"].as_f64().unwrap();
    assert!((fx - 123.43).abs() < 0.01, "{intr}");
}

#[test]
fn refuses_a_non_empty_directory_unless_forced() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("mine.txt"), b"keep").unwrap();
    let out = tmp.path().to_str().unwrap();
    let base = [
        "sim", "scenes", "--out", out, "--count", "1", "--width", "64", "--height", "48",
    ];
    let o = exograsp(&base);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not empty"), "{}", stderr(&o));
    assert!(!tmp.path().join("scene_0000_depth.png").exists());
    assert!(stderr(&o).contains("--overwrite"), "{}", stderr(&o));
    // `--overwrite`, as in every other command (`--force`: the old spelling, deprecated).
    for flag in ["--overwrite", "--force"] {
        let mut forced = base.to_vec();
        forced.push(flag);
        assert!(exograsp(&forced).status.success(), "{flag}");
        assert!(tmp.path().join("scene_0000_depth.png").is_file());
    }
    // The object set is `--object-set` (`--set` is KEY=VALUE everywhere else; still accepted).
    for flag in ["--object-set", "--set"] {
        let mut seen = base.to_vec();
        seen.extend_from_slice(&["--overwrite", flag, "unseen"]);
        assert!(exograsp(&seen).status.success(), "{flag}");
        let pool = read_json(&tmp.path().join("manifest.json"))["config"]["pool"].to_string();
        assert!(
            pool.contains("coffee_can") && !pool.contains("banana"),
            "{flag}: {pool}"
        );
    }
    assert_eq!(std::fs::read(tmp.path().join("mine.txt")).unwrap(), b"keep");
}

#[test]
fn wrong_input_gives_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x");
    let out = out.to_str().unwrap();
    let cases: [(&[&str], &str); 12] = [
        (
            &["sim", "scenes", "--out", out, "--sensor", "d455"],
            "--sensor: expected d415 or d435, got \"d455\"",
        ),
        (
            &["sim", "scenes", "--out", out, "--camera-distance-m", "9"],
            "--camera-distance-m",
        ),
        (
            &["sim", "scenes", "--out", out, "--objects", "apple,tomato"],
            "unknown object \"tomato\"",
        ),
        (
            &["sim", "scenes", "--out", out, "--object-set", "fruit"],
            "unknown object set",
        ),
        (&["sim", "scenes", "--out", out, "--count", "0"], "--count"),
        (
            &["sim", "scenes", "--out", out, "--width", "0"],
            "width/height",
        ),
        (
            &[
                "sim",
                "scenes",
                "--out",
                out,
                "--min-objects",
                "5",
                "--max-objects",
                "2",
            ],
            "min_objects",
        ),
        (
            &["sim", "scenes", "--out", out, "--layout", "pile"],
            "expected one of random, contact, stack, wall, mixed",
        ),
        (
            &[
                "sim", "scenes", "--out", out, "--layout", "contact", "--stacks", "1",
            ],
            "--stacks: invalid stacks: expected 0 unless the layout is stack or mixed",
        ),
        (
            &[
                "sim",
                "scenes",
                "--out",
                out,
                "--layout",
                "mixed",
                "--max-objects",
                "4",
            ],
            "--max-objects: invalid max_objects",
        ),
        (
            &["sim", "approach", "--out", out, "--object", "spoon"],
            "unknown object \"spoon\"",
        ),
        (
            &["sim", "approach", "--out", out, "--grasp-range-mm", "150"],
            "grasp range",
        ),
    ];
    for (args, expected) in cases {
        let o = exograsp(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(expected), "{args:?}: {}", stderr(&o));
    }
    assert!(
        !tmp.path().join("x").exists(),
        "nothing written on bad input"
    );
}

#[test]
fn approach_sequence_closes_in_on_the_object() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("seq");
    let o = exograsp(&[
        "sim",
        "approach",
        "--out",
        out.to_str().unwrap(),
        "--object",
        "banana",
        "--frames",
        "12",
        "--fps",
        "10",
        "--width",
        "96",
        "--height",
        "72",
        "--seed",
        "3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dir = out.join("seq_000_banana");
    assert!(dir.join("intrinsics.json").is_file());
    let mut dist = Vec::new();
    for i in 0..12 {
        let gt = read_json(&dir.join(format!("frame_{i:04}_gt.json")));
        let s = &gt["sequence"];
        assert_eq!(s["approached_name"], "banana");
        assert!((s["time_s"].as_f64().unwrap() - i as f64 / 10.0).abs() < 1e-9);
        dist.push(s["camera_to_object_mm"].as_f64().unwrap());
    }
    assert!(dist[0] > 650.0, "{dist:?}");
    assert!(dist[11] < 400.0, "{dist:?}");
    let last = read_json(&dir.join("frame_0011_gt.json"));
    assert_eq!(last["sequence"]["within_grasp_range"], true);
    assert_eq!(read_json(&out.join("manifest.json"))["kind"], "approach");
}

#[test]
fn approach_has_one_object_unless_distractors_are_asked_for() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| {
        let out = tmp.path().join(name);
        let mut args = vec![
            "sim",
            "approach",
            "--out",
            out.to_str().unwrap(),
            "--object",
            "cup",
            "--frames",
            "2",
            "--width",
            "96",
            "--height",
            "72",
        ];
        args.extend_from_slice(extra);
        let o = exograsp(&args);
        (o, out.join("seq_000_cup"))
    };
    let (o, dir) = run("alone", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let gt = read_json(&dir.join("frame_0000_gt.json"));
    assert_eq!(gt["objects"].as_array().unwrap().len(), 1);
    let (o, dir) = run("cluttered", &["--distractors", "2-3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let gt = read_json(&dir.join("frame_0000_gt.json"));
    let n = gt["objects"].as_array().unwrap().len();
    assert!((3..=4).contains(&n), "{n} objects");
    let manifest = read_json(&tmp.path().join("cluttered/manifest.json"));
    assert_eq!(
        manifest["config"]["approach"]["distractors"],
        serde_json::json!([2, 3])
    );
    // The ground truth's candidate threshold defaults to what the default detector can pick.
    assert_eq!(gt["min_visible_px"], 30 * 6 * 6);
    for bad in ["3-1", "x", "2-x"] {
        let (o, _) = run(&format!("bad{bad}"), &["--distractors", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {o:?}");
        assert!(stderr(&o).contains("--distractors"), "{}", stderr(&o));
    }
}

#[test]
fn committed_fixtures_regenerate_bit_identically() {
    // The exact commands are in fixtures/sim/README.md.
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/sim");
    if !fixtures.join("scenes").is_dir() {
        panic!("fixtures/sim/scenes missing");
    }
    let tmp = tempfile::tempdir().unwrap();
    let scenes = tmp.path().join("scenes");
    let approach = tmp.path().join("approach");
    let o = exograsp(&fixture_scenes_args(&scenes));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(tree(&scenes), tree(&fixtures.join("scenes")));
    let o = exograsp(&fixture_approach_args(&approach));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(tree(&approach), tree(&fixtures.join("approach")));
}

fn fixture_scenes_args(out: &Path) -> Vec<&str> {
    let out: &'static str = Box::leak(out.to_str().unwrap().to_owned().into_boxed_str());
    vec![
        "sim", "scenes", "--out", out, "--count", "30", "--seed", "2024", "--width", "256",
        "--height", "192",
    ]
}

fn fixture_approach_args(out: &Path) -> Vec<&str> {
    let out: &'static str = Box::leak(out.to_str().unwrap().to_owned().into_boxed_str());
    vec![
        "sim",
        "approach",
        "--out",
        out,
        "--objects",
        "banana,plum,coffee_can",
        "--frames",
        "100",
        "--fps",
        "10",
        "--seed",
        "2024",
        "--width",
        "96",
        "--height",
        "72",
        "--no-noise",
    ]
}

#[test]
fn grasp_protocol_sequence_has_its_phases_and_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("grasp");
    let args = |out: &Path| {
        exograsp(&[
            "sim",
            "approach",
            "--out",
            out.to_str().unwrap(),
            "--protocol",
            "grasp",
            "--object",
            "cup",
            "--distractors",
            "2..3",
            "--approached-not-nearest",
            "--reach-s",
            "2",
            "--hold-before-lift-s",
            "1",
            "--palm-down-s",
            "1..1.5",
            "--min-range-m",
            "0.16",
            "--width",
            "96",
            "--height",
            "72",
            "--min-target-px",
            "20",
            "--seed",
            "7",
        ])
    };
    let o = args(&out);
    assert!(o.status.success(), "{}", stderr(&o));
    let manifest = read_json(&out.join("manifest.json"));
    let cfg = &manifest["config"]["approach"];
    assert_eq!(cfg["protocol"], "grasp");
    assert_eq!(cfg["approached_not_nearest"], true);
    assert_eq!(
        cfg["timing"]["hold_s"],
        serde_json::json!({"min": 1.0, "max": 1.0})
    );
    assert_eq!(cfg["timing"]["pronation_deg"], 180.0);
    assert_eq!(manifest["sensor"]["min_range_m"], 0.16);
    let frames = manifest["config"]["sequence_frames"][0].as_u64().unwrap() as usize;
    let dir = out.join("seq_000_cup");
    let mut phases = Vec::new();
    let mut dist = Vec::new();
    for i in 0..frames {
        let gt = read_json(&dir.join(format!("frame_{i:04}_gt.json")));
        let s = &gt["sequence"];
        assert_eq!(s["protocol"], "grasp");
        assert_eq!(s["grasp_expected"], true);
        assert_eq!(s["frames"].as_u64().unwrap() as usize, frames);
        let k = s["approached_object"].as_u64().unwrap();
        assert_eq!(gt["objects"][k as usize]["name"], "cup");
        assert_eq!(s["approached_label"].as_u64().unwrap(), 10 + k);
        if i == 0 {
            // Not the nearest at the start: eq. 14's target is another object.
            assert_ne!(gt["target"]["index"].as_u64(), Some(k), "{}", gt["target"]);
            assert!(gt["target"].is_object());
        }
        let phase = s["phase"].as_str().unwrap().to_string();
        assert_eq!(
            s["held"],
            matches!(phase.as_str(), "hold" | "lift_pronate" | "palm_down")
        );
        if phases.last() != Some(&phase) {
            phases.push(phase);
        }
        dist.push(s["camera_to_object_mm"].as_f64().unwrap());
    }
    assert_eq!(
        phases,
        [
            "approach",
            "contact",
            "hold",
            "lift_pronate",
            "palm_down",
            "release"
        ]
    );
    // 2 s reach + 0.5–1 s contact + 1 s hold + ~1 s lift + 1–1.5 s palm-down + 1 s release.
    assert!((65..=76).contains(&frames), "{frames} frames");
    assert!(dist[0] > 650.0, "{dist:?}");
    assert!(dist.iter().copied().fold(f64::INFINITY, f64::min) <= 130.0);
    // Same seed, same files.
    let again = tmp.path().join("again");
    assert!(args(&again).status.success());
    assert_eq!(tree(&out), tree(&again));
}

#[test]
fn no_grasp_protocols_name_no_approached_object_or_pull_back() {
    let tmp = tempfile::tempdir().unwrap();
    for (protocol, approached) in [("withdraw", true), ("pass-by", false), ("rest", false)] {
        let out = tmp.path().join(protocol);
        let o = exograsp(&[
            "sim",
            "approach",
            "--out",
            out.to_str().unwrap(),
            "--protocol",
            protocol,
            "--object",
            "apple",
            "--distractors",
            "1",
            "--rest-s",
            "2",
            "--width",
            "64",
            "--height",
            "48",
        ]);
        assert!(o.status.success(), "{protocol}: {}", stderr(&o));
        let gt = read_json(&out.join("seq_000_apple/frame_0003_gt.json"));
        let s = &gt["sequence"];
        assert_eq!(s["grasp_expected"], false, "{protocol}");
        assert_eq!(s["approached_object"].is_null(), !approached, "{protocol}");
        let d = s["camera_to_object_mm"].as_f64().unwrap();
        assert!(d > 250.0, "{protocol}: {d} mm");
    }
}

#[test]
fn bad_protocol_options_name_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x");
    let out = out.to_str().unwrap();
    let base = [
        "sim", "approach", "--out", out, "--width", "64", "--height", "48",
    ];
    let cases: [(&[&str], &str); 9] = [
        (
            &["--protocol", "grasp", "--hand-occlusion", "0.9"],
            "--hand-occlusion",
        ),
        (&["--protocol", "hover"], "--protocol"),
        (&["--min-range-m", "-0.1"], "--min-range-m"),
        (
            &["--protocol", "grasp", "--hold-before-lift-s", "-1"],
            "--hold-before-lift-s",
        ),
        (&["--protocol", "grasp", "--reach-s", "6..4"], "min <= max"),
        (&["--protocol", "grasp", "--lift-s", "x"], "--lift-s"),
        (&["--protocol", "grasp", "--frames", "50"], "--frames"),
        (
            &["--protocol", "grasp", "--approached-not-nearest"],
            "--approached-not-nearest",
        ),
        (
            &[
                "--protocol",
                "rest",
                "--distractors",
                "2",
                "--approached-not-nearest",
            ],
            "--approached-not-nearest",
        ),
    ];
    for (extra, expected) in cases {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let o = exograsp(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        assert!(stderr(&o).contains(expected), "{extra:?}: {}", stderr(&o));
    }
    assert!(
        !tmp.path().join("x").exists(),
        "nothing written on bad input"
    );
}

/// `sim approach --from-real` on one committed real capture (UOIS image_0007, unlabelled: its
/// objects found by geometry), small and short for the test.
fn from_real(out: &Path, protocol: &str, extra: &[&str]) -> Output {
    let capture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/uois_lab_tabletop/image_0007_depth.png");
    let mut args = vec![
        "sim",
        "approach",
        "--from-real",
        capture.to_str().unwrap(),
        "--protocol",
        protocol,
        "--per-capture",
        "1",
        "--seed",
        "3",
        "--width",
        "160",
        "--height",
        "120",
        "--min-target-px",
        "60",
        "--reach-s",
        "2.5",
        "--hold-before-lift-s",
        "1",
        "--palm-down-s",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    exograsp(&args)
}

#[test]
fn sequences_from_a_real_capture_carry_the_simulators_truth_and_are_reproducible() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    cli::ok(&from_real(&a, "grasp", &[]));
    cli::ok(&from_real(&b, "grasp", &[]));
    assert_eq!(tree(&a), tree(&b), "same seed, same files");
    let m = read_json(&a.join("manifest.json"));
    assert_eq!(m["kind"], "approach_real");
    let seqs = m["config"]["sequences"].as_array().unwrap();
    assert_eq!(seqs.len(), 1, "{m}");
    let name = seqs[0]["name"].as_str().unwrap();
    let frames = seqs[0]["frames"].as_u64().unwrap() as usize;
    let dir = a.join(name);
    assert!(dir.join("intrinsics.json").is_file());
    let mut phases = std::collections::BTreeSet::new();
    for f in 0..frames {
        let gt = read_json(&dir.join(format!("frame_{f:04}_gt.json")));
        let s = &gt["sequence"];
        assert_eq!(s["protocol"], "grasp");
        assert_eq!(s["source"], "uois_lab_tabletop/image_0007");
        assert!(s["near_surface_mm"].as_f64().unwrap() > 0.0);
        assert_eq!(s["object_extent_mm"].as_array().unwrap().len(), 3);
        phases.insert(s["phase"].as_str().unwrap().to_string());
        assert!(dir.join(format!("frame_{f:04}_depth.png")).is_file());
    }
    for p in [
        "approach",
        "contact",
        "hold",
        "lift_pronate",
        "palm_down",
        "release",
    ] {
        assert!(phases.contains(p), "{phases:?}");
    }
    // eval grasp scores it, by source set and size band.
    let report = cli::ok_json(&exograsp(&[
        "eval",
        "grasp",
        a.to_str().unwrap(),
        "--threads",
        "1",
        "--format",
        "json",
    ]));
    assert_eq!(report["total"]["grasp_sequences"], 1);
    assert!(
        report["by_source"]["uois_lab_tabletop"]["sequences"] == 1,
        "{report}"
    );
    assert_eq!(report["by_size"].as_object().unwrap().len(), 1, "{report}");
    let o = &report["sequences"][0];
    assert_eq!(o["source"], "uois_lab_tabletop/image_0007");
    assert!(o["size_band"].is_string());
}

#[test]
fn from_real_refuses_what_it_cannot_do_and_names_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let e = cli::fails(&from_real(&out, "grasp", &["--objects", "banana"]));
    assert!(e.contains("--objects") && e.contains("--from-real"), "{e}");
    let e = cli::fails(&from_real(&out, "approach", &[]));
    assert!(e.contains("protocol") && e.contains("grasp"), "{e}");
    let e = cli::fails(&from_real(&out, "grasp", &["--labels", "crayon"]));
    assert!(e.contains("--labels") && e.contains("mosd"), "{e}");
    let e = cli::fails(&exograsp(&[
        "sim",
        "approach",
        "--from-real",
        tmp.path().join("missing").to_str().unwrap(),
        "--protocol",
        "grasp",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(e.contains("missing") && e.contains("no such file"), "{e}");
    // The capture's top-left corner is the room behind the table, not an object.
    let e = cli::fails(&exograsp(&[
        "sim",
        "approach",
        "--from-real",
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/uois_lab_tabletop/image_0007_depth.png")
            .to_str()
            .unwrap(),
        "--protocol",
        "grasp",
        "--target-pixel",
        "0,0",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(
        e.contains("--target-pixel") && e.contains("not an object"),
        "{e}"
    );
    assert!(
        !out.join("manifest.json").exists(),
        "nothing written on bad input"
    );
}
