//! End-to-end runs of `exograsp eval` on tiny sets written by `exograsp sim`.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod cli;

use cli::{exograsp, fails, ok, ok_json, sim, sim_small};
use std::path::Path;

/// Parameters for 160x120 frames (no decimation, smaller supports).
const SMALL: [&str; 8] = [
    "--set",
    "cloud.decimation=1",
    "--set",
    "prosac.min_support=200",
    "--set",
    "min_valid_points=200",
    "--min-object-px",
    "60",
];

fn scenes(out: &Path, count: &str) {
    sim_small(out, &["scenes", "--count", count, "--seed", "2"]);
}

#[test]
fn accuracy_table_json_and_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    scenes(&set, "3");
    let json = tmp.path().join("r.json");
    let mut args = vec![
        "eval",
        "accuracy",
        set.to_str().unwrap(),
        "--out",
        json.to_str().unwrap(),
    ];
    args.extend(SMALL);
    let table = ok(&exograsp(&args));
    assert!(table.contains("target accuracy"), "{table}");
    assert!(table.contains("labels sim"), "{table}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let report = &v["runs"][0]["sets"][0]["report"];
    assert_eq!(report["summary"]["frames"], 3);
    assert_eq!(report["frames"].as_array().unwrap().len(), 3);
    let acc = report["summary"]["target_accuracy"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&acc));
    // Correct count and frames agree.
    let correct = report["frames"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["outcome"] == "correct")
        .count();
    assert_eq!(
        report["summary"]["target_correct"].as_u64().unwrap() as usize,
        correct
    );
    // The JSON file is not replaced without --overwrite.
    let o = exograsp(&args);
    assert!(fails(&o).contains("exists; pass --overwrite"));
    // A sweep: one run per value, the value applied.
    let mut sweep = vec![
        "eval",
        "accuracy",
        set.to_str().unwrap(),
        "--format",
        "json",
        "--sweep",
        "dbscan.mu=5,10",
    ];
    sweep.extend(SMALL);
    let v = ok_json(&exograsp(&sweep));
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0]["config"]["dbscan"]["mu"], 5);
    assert_eq!(runs[1]["config"]["dbscan"]["mu"], 10);
    // The label holds the --set base too, then the swept value.
    assert_eq!(
        runs[1]["settings"].as_str().unwrap(),
        "cloud.decimation=1 prosac.min_support=200 min_valid_points=200 dbscan.mu=10"
    );
    let mut table_sweep = sweep.clone();
    table_sweep.retain(|a| *a != "--format" && *a != "json");
    let t = ok(&exograsp(&table_sweep));
    assert!(
        t.contains("dbscan.mu=5") && t.contains("dbscan.mu=10"),
        "{t}"
    );
}

#[test]
fn rsr_on_a_short_approach() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("approach");
    sim_small(
        &set,
        &[
            "approach", "--object", "cup", "--frames", "4", "--seed", "4",
        ],
    );
    let mut args = vec![
        "eval",
        "rsr",
        set.to_str().unwrap(),
        "--keyframe-step",
        "2",
        "--keyframe-span",
        "4",
        "--format",
        "json",
    ];
    args.extend(SMALL);
    let v = ok_json(&exograsp(&args));
    let r = &v["runs"][0]["report"];
    assert_eq!(r["keyframe_indices"], serde_json::json!([0, 2]));
    assert_eq!(r["all"]["keyframes"], 2);
    assert_eq!(r["groups"][0]["name"], "unseen");
    let succ = r["all"]["successes"].as_u64().unwrap();
    let mean = r["all"]["rsr_mean_pct"].as_f64().unwrap();
    assert!((mean - 100.0 * succ as f64 / 2.0).abs() < 1e-9);
    // Unknown object name.
    let mut bad = args.clone();
    bad.extend(["--object", "bananna"]);
    let e = fails(&exograsp(&bad));
    assert!(
        e.contains("unknown object `bananna`") && e.contains("cup"),
        "{e}"
    );
    // Keyframes beyond the sequence.
    let mut long = vec![
        "eval",
        "rsr",
        set.to_str().unwrap(),
        "--keyframe-step",
        "2",
        "--keyframe-span",
        "100",
    ];
    long.extend(SMALL);
    let e = fails(&exograsp(&long));
    assert!(e.contains("keyframe 4 is missing (4 frames here)"), "{e}");
}

#[test]
fn wrong_input_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    scenes(&set, "2");
    // The wrong kind of set for the command says which command fits.
    let e = fails(&exograsp(&["eval", "rsr", set.to_str().unwrap()]));
    assert!(
        e.contains("no approach-sequence ground truth") && e.contains("eval accuracy"),
        "{e}"
    );
    let e = fails(&exograsp(&[
        "eval",
        "accuracy",
        tmp.path().to_str().unwrap(),
    ]));
    assert!(e.contains("sub-folders") && e.contains("eval rsr"), "{e}");
    let run = |extra: &[&str]| {
        let mut a = vec!["eval", "accuracy", set.to_str().unwrap()];
        a.extend(SMALL);
        a.extend(extra);
        exograsp(&a)
    };
    let e = fails(&run(&["--labels", "pcl"]));
    assert!(e.contains("expected sim, mosd or auto"), "{e}");
    let e = fails(&run(&["--set", "prosac.tau=3"]));
    assert!(e.contains("tau"), "{e}");
    let e = fails(&run(&["--iou", "0"]));
    assert!(e.contains("iou_threshold"), "{e}");
    let label = set.join("scene_0001_label.png");
    std::fs::remove_file(&label).unwrap();
    let e = fails(&run(&[]));
    assert!(e.contains("scene_0001_depth.png: no label image"), "{e}");
    std::fs::write(&label, b"not a png").unwrap();
    let e = fails(&run(&[]));
    assert!(e.contains("scene_0001_label.png"), "{e}");
    let e = fails(&exograsp(&[
        "eval",
        "accuracy",
        tmp.path().join("nope").to_str().unwrap(),
    ]));
    assert!(e.contains("nope"), "{e}");
}

/// `exograsp sim SIM_ARGS --out DIR`, then `exograsp eval EVAL DIR --format json` with the
/// default detector: the report.
fn generate_and_score(sim_args: &[&str], eval: &str) -> serde_json::Value {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    sim(&set, sim_args);
    ok_json(&exograsp(&[
        "eval",
        eval,
        set.to_str().unwrap(),
        "--format",
        "json",
    ]))
}

/// The first 100 scenes of the target-accuracy benchmark set (`scripts/eval/benchmark.sh`:
/// `sim scenes --count 1000 --seed 11`, 640×480; scene i depends only on the seed and i, so these
/// are byte for byte the set's first 100) scored with the default detector, as a user would: the
/// regression guard for the README's figure (0.981 on all 1000 scenes). Today these 100 give
/// target accuracy 0.96 (96/100), plane IoU 0.982, instance recall 0.962 (228/237); the floors
/// below allow one more miss, not a regression.
#[test]
fn benchmark_slice_scores_with_the_defaults() {
    let report = generate_and_score(&["scenes", "--count", "100", "--seed", "11"], "accuracy");
    let s = &report["runs"][0]["sets"][0]["report"]["summary"];
    assert_eq!(s["frames"], 100, "{s}");
    let acc = s["target_accuracy"].as_f64().unwrap();
    let plane = s["plane_iou_mean"].as_f64().unwrap();
    let recall = s["instance_recall"].as_f64().unwrap();
    assert!(acc >= 0.95, "target accuracy {acc}: {s}");
    assert!(plane >= 0.97, "plane IoU {plane}: {s}");
    assert!(recall >= 0.94, "instance recall {recall}: {s}");
}

/// Two approach sequences of the paper's RSR protocol at full size (640×480, 100 frames at 10 fps,
/// the object alone on the table), one seen and one unseen object, scored with the default
/// detector: the regression guard for the README's RSR figures. Today both reconstruct the object
/// in 5 of 5 keyframes; a floor of 4 of 5 each.
#[test]
fn rsr_slice_scores_with_the_defaults() {
    let report = generate_and_score(
        &["approach", "--objects", "banana,coffee_can", "--seed", "1"],
        "rsr",
    );
    let text = report.to_string();
    let groups = &report["runs"][0]["report"]["groups"];
    let group = |name: &str| {
        groups
            .as_array()
            .unwrap_or_else(|| panic!("no groups: {text}"))
            .iter()
            .find(|g| g["name"] == name)
            .unwrap_or_else(|| panic!("no group {name}: {text}"))
    };
    for name in ["seen", "unseen"] {
        let g = group(name);
        assert_eq!(g["sequences"], 1, "{g}");
        assert_eq!(g["keyframes"], 5, "{g}");
        let successes = g["successes"].as_u64().unwrap();
        assert!(successes >= 4, "{name}: {successes} of 5 keyframes: {g}");
    }
}

/// Scenes of `--layout mixed` (contact pairs, stacks, wall objects): `eval accuracy` counts every
/// pair of the ground truth and says what became of each. This tests the reporting, not how well
/// the detector splits touching objects.
#[test]
fn accuracy_reports_touching_pairs() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("mixed");
    sim_small(
        &set,
        &[
            "scenes",
            "--layout",
            "mixed",
            "--contact-pairs",
            "2",
            "--max-objects",
            "7",
            "--count",
            "4",
            "--seed",
            "12",
        ],
    );
    // The pairs and wall objects of the ground truth, read from the files.
    let (mut contact, mut stack, mut wall) = (0, 0, 0);
    for i in 0..4 {
        let gt: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(set.join(format!("scene_{i:04}_gt.json"))).unwrap(),
        )
        .unwrap();
        for c in gt["contacts"].as_array().unwrap() {
            match c["kind"].as_str().unwrap() {
                "contact" => contact += 1,
                "stack" => stack += 1,
                k => panic!("kind {k}"),
            }
        }
        wall += gt["wall_contacts"].as_array().unwrap().len();
    }
    assert_eq!((contact, stack, wall), (8, 4, 4));
    let mut args = vec![
        "eval",
        "accuracy",
        set.to_str().unwrap(),
        "--format",
        "json",
    ];
    args.extend(SMALL);
    let v = ok_json(&exograsp(&args));
    let report = &v["runs"][0]["sets"][0]["report"];
    let rows = report["touching"]["pairs"].as_array().unwrap();
    let kinds: Vec<&str> = rows.iter().map(|r| r["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["contact", "stack", "all"]);
    let n = |r: &serde_json::Value, k: &str| r[k].as_u64().unwrap() as usize;
    assert_eq!(n(&rows[0], "pairs"), contact);
    assert_eq!(n(&rows[1], "pairs"), stack);
    assert_eq!(n(&rows[2], "pairs"), contact + stack);
    // The per-frame outcomes add up to the rows.
    let frames = report["frames"].as_array().unwrap();
    for (row, kind) in rows.iter().zip(["contact", "stack"]) {
        let outcomes: Vec<String> = frames
            .iter()
            .flat_map(|f| f["pairs"].as_array().cloned().unwrap_or_default())
            .filter(|p| p["kind"] == kind)
            .map(|p| p["outcome"].as_str().unwrap().to_string())
            .collect();
        assert_eq!(outcomes.len(), n(row, "pairs"));
        let count = |o: &str| outcomes.iter().filter(|x| *x == o).count();
        assert_eq!(count("split"), n(row, "split"), "{kind}");
        assert_eq!(count("merged"), n(row, "merged"), "{kind}");
        assert_eq!(count("unmatched"), n(row, "unmatched"), "{kind}");
        let scored = n(row, "scored");
        assert_eq!(scored, n(row, "pairs") - count("not_scored"));
        assert_eq!(
            scored,
            n(row, "split") + n(row, "merged") + n(row, "unmatched")
        );
        match row["separation_rate"].as_f64() {
            Some(r) => assert!((r - n(row, "split") as f64 / scored as f64).abs() < 1e-12),
            None => assert_eq!(scored, 0),
        }
    }
    assert_eq!(n(&report["touching"]["wall"], "objects"), wall);
    // The table shows them too.
    let mut table = vec!["eval", "accuracy", set.to_str().unwrap()];
    table.extend(SMALL);
    let t = ok(&exograsp(&table));
    assert!(
        t.contains("touching pairs") && t.contains("separation"),
        "{t}"
    );
    assert!(t.contains("objects against the wall"), "{t}");
    // A default-layout set has no touching section.
    let plain = tmp.path().join("plain");
    scenes(&plain, "2");
    let mut args = vec![
        "eval",
        "accuracy",
        plain.to_str().unwrap(),
        "--format",
        "json",
    ];
    args.extend(SMALL);
    let v = ok_json(&exograsp(&args));
    assert!(v["runs"][0]["sets"][0]["report"].get("touching").is_none());
}

/// Objects side by side: the separation stage (`separation.enabled`, the default) splits
/// touching pairs that DBSCAN alone joins, on 640×480 scenes of every catalogue object.
#[test]
fn separation_splits_touching_pairs_dbscan_joins() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("contact");
    sim(
        &set,
        &[
            "scenes",
            "--layout",
            "contact",
            "--contact-pairs",
            "2",
            "--count",
            "16",
            "--seed",
            "31",
        ],
    );
    let split = |enabled: &str| {
        let v = ok_json(&exograsp(&[
            "eval",
            "accuracy",
            set.to_str().unwrap(),
            "--set",
            &format!("separation.enabled={enabled}"),
            "--format",
            "json",
        ]));
        let row = &v["runs"][0]["sets"][0]["report"]["touching"]["pairs"][0];
        assert_eq!(row["kind"], "contact");
        (
            row["split"].as_u64().unwrap(),
            row["scored"].as_u64().unwrap(),
        )
    };
    let (off, scored) = split("false");
    let (on, scored_on) = split("true");
    assert_eq!(scored, scored_on);
    assert!(scored >= 8, "{scored} scored pairs");
    assert!(
        on > off && on * 10 >= scored * 6,
        "split {on}/{scored} with separation, {off}/{scored} without"
    );
    // A sweep's table gives each setting's pair separation rate.
    let (header, rates) = separation_sweep(&set);
    assert!(header.ends_with("pairs split"), "{header}");
    for (rate, n) in rates.into_iter().zip([off, on]) {
        assert!(
            (rate - n as f64 / scored as f64).abs() < 6e-4,
            "{rate}: {n}/{scored}"
        );
    }
}

#[test]
fn a_sweep_on_a_wall_set_gives_the_wall_objects_recall() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("wall");
    sim(
        &set,
        &["scenes", "--layout", "wall", "--count", "6", "--seed", "7"],
    );
    let v = ok_json(&exograsp(&[
        "eval",
        "accuracy",
        set.to_str().unwrap(),
        "--format",
        "json",
    ]));
    let wall = &v["runs"][0]["sets"][0]["report"]["touching"]["wall"];
    let recall = wall["recall"].as_f64().unwrap_or_else(|| panic!("{wall}"));
    let (header, recalls) = separation_sweep(&set);
    // The wall layout has no touching pairs: only the wall column is added.
    assert!(
        header.ends_with("wall rec") && !header.contains("pairs split"),
        "{header}"
    );
    assert!(
        (recalls[1] - recall).abs() < 6e-4,
        "{recalls:?} vs {recall}"
    );
}

/// The `--sweep separation.enabled=false,true` table of `set`: its header line and the last
/// column of each setting's line.
fn separation_sweep(set: &Path) -> (String, [f64; 2]) {
    let table = ok(&exograsp(&[
        "eval",
        "accuracy",
        set.to_str().unwrap(),
        "--sweep",
        "separation.enabled=false,true",
    ]));
    let line = |start: &str| {
        table
            .lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no `{start}` line in\n{table}"))
            .to_string()
    };
    let last = |l: String| -> f64 { l.split_whitespace().last().unwrap().parse().unwrap() };
    (
        line("settings"),
        [
            last(line("separation.enabled=false ")),
            last(line("separation.enabled=true ")),
        ],
    )
}

/// The occlusion bands (`separation.occlusion_deg`, the second separation pass) cut a stereo
/// camera's smoothed depth edges, not faces seen edge-on: in seed 1's scene 9 the camera sees a
/// storage box's top at ~66° from facing it — steep throughout, with a depth jump over a chord —
/// and the box stays one object (without the surface-beyond rule the bands cut it in two).
#[test]
fn a_face_seen_edge_on_is_not_cut_by_the_occlusion_bands() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("scenes");
    sim(&set, &["scenes", "--count", "10", "--seed", "1"]);
    let frame = set.join("scene_0009_depth.png");
    let sizes = |extra: &[&str]| {
        let mut args = vec!["detect", frame.to_str().unwrap()];
        args.extend_from_slice(extra);
        let v = ok_json(&exograsp(&args));
        let mut s: Vec<u64> = v["clusters"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["points"].as_u64().unwrap())
            .filter(|&p| p >= 30)
            .collect();
        s.sort_unstable();
        s
    };
    let off = sizes(&[
        "--set",
        "separation.occlusion_deg=0",
        "--set",
        "separation.foot_mm=0",
    ]);
    assert_eq!(off.len(), 2, "the box and the other object: {off:?}");
    assert_eq!(sizes(&[]), off);
}
