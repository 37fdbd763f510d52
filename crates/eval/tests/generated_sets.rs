//! The loader and the evaluation on small sets written by `exograsp-sim`, and the loader's errors
//! on broken sets.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::Path;

use exograsp_core::config::TargetRule;
use exograsp_core::{DetectConfig, Detector, NoClock};
use exograsp_eval::loader::{list_sequences, load_sequence, load_set, LoadOptions};
use exograsp_eval::{
    evaluate_accuracy, evaluate_rsr, keyframe_indices, LabelConvention, LabelsOption, ScoreConfig,
};
use exograsp_sim::{
    d415_intrinsics, output, ApproachConfig, ApproachSpec, SceneConfig, ScenesSpec, SensorModel,
};

fn opts(labels: LabelsOption) -> LoadOptions {
    LoadOptions {
        labels,
        intrinsics: None,
        depth_unit_m: None,
    }
}

fn scenes(dir: &Path, count: usize) {
    let spec = ScenesSpec {
        scene: SceneConfig::default(),
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(160, 120).unwrap(),
        min_visible_px: 60,
        seed: 3,
    };
    output::prepare_output_dir(dir, false).unwrap();
    output::write_scenes(dir, &spec, count, 2).unwrap();
}

fn small_detector() -> Detector {
    // 160x120 frames: no decimation, smaller supports than the 640x480 defaults.
    let cfg = DetectConfig::from_toml_with_overrides(
        "",
        &[
            "cloud.decimation=1".into(),
            "prosac.min_support=200".into(),
            "min_valid_points=200".into(),
            "target.min_cluster_points=30".into(),
        ],
    )
    .unwrap();
    Detector::new(cfg).unwrap()
}

#[test]
fn sim_scenes_load_with_ground_truth_and_score() {
    let dir = tempfile::tempdir().unwrap();
    scenes(dir.path(), 4);
    let (conv, frames) = load_set(dir.path(), &opts(LabelsOption::Auto)).unwrap();
    assert_eq!(conv, LabelConvention::Sim);
    assert_eq!(frames.len(), 4);
    for f in &frames {
        let gt: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(f.name.replace("_depth.png", "_gt.json")))
                .unwrap(),
        )
        .unwrap();
        // At the generator's threshold the recomputed targets are the JSON's (by name).
        let name = |t: Option<usize>| t.map(|j| f.objects[j].name.as_str());
        assert_eq!(
            name(f.true_target(TargetRule::Norm, 60)),
            gt["target"]["name"].as_str(),
            "{}",
            f.name
        );
        assert_eq!(
            name(f.true_target(TargetRule::OpticalAxis, 60)),
            gt["target_optical_axis"]["name"].as_str(),
            "{}",
            f.name
        );
        // Above the JSON target's visible pixels it is no candidate: the next nearest eligible
        // object (by the JSON's numbers) becomes the target.
        if let Some(t) = gt["target"]["name"].as_str() {
            let objs = gt["objects"].as_array().unwrap();
            let px = |o: &serde_json::Value| o["visible_px"].as_u64().unwrap() as usize;
            let t_px = objs.iter().find(|o| o["name"] == t).map(px).unwrap();
            let dist = |o: &serde_json::Value| {
                let c = o["visible_centroid_mm"].as_array().unwrap();
                c.iter()
                    .map(|x| x.as_f64().unwrap().powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            let want = objs
                .iter()
                .filter(|o| px(o) > t_px)
                .min_by(|a, b| dist(a).total_cmp(&dist(b)))
                .and_then(|o| o["name"].as_str());
            assert_eq!(name(f.true_target(TargetRule::Norm, t_px + 1)), want);
        }
        // Every object named in the JSON is known, with its group.
        assert_eq!(f.objects.len(), gt["objects"].as_array().unwrap().len());
        // Pixel counts are those of the label image with depth (measured_px).
        for (j, o) in f.objects.iter().enumerate() {
            let g = gt["objects"]
                .as_array()
                .unwrap()
                .iter()
                .find(|x| x["name"] == o.name.as_str())
                .unwrap();
            assert_eq!(
                f.truth.object_px[j] as u64,
                g["measured_px"].as_u64().unwrap()
            );
        }
    }
    let mut det = small_detector();
    let r = evaluate_accuracy(
        &frames,
        &mut det,
        &mut NoClock,
        &ScoreConfig {
            min_object_px: 60,
            ..ScoreConfig::default()
        },
    )
    .unwrap();
    assert_eq!(r.summary.frames, 4);
    assert!(r.summary.plane_iou_mean.unwrap() > 0.8, "{:?}", r.summary);
    assert!(r.summary.objects_evaluated > 0);
    assert!(r.summary.instance_recall.unwrap() > 0.5, "{:?}", r.summary);
}

#[test]
fn without_json_the_values_decide_or_the_user_must() {
    let dir = tempfile::tempdir().unwrap();
    scenes(dir.path(), 2);
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let p = e.unwrap().path();
        if p.to_string_lossy().ends_with("_gt.json") {
            std::fs::remove_file(p).unwrap();
        }
    }
    // Sim label images hold object labels 10–19, which mosd does not define → sim.
    let (conv, frames) = load_set(dir.path(), &opts(LabelsOption::Auto)).unwrap();
    assert_eq!(conv, LabelConvention::Sim);
    // Names fall back to ids; the target is eq. 14 on the labels.
    assert!(frames[0]
        .objects
        .iter()
        .all(|o| o.name.starts_with("object ")));
    // Read as mosd, labels 10–19 are undefined: a clear error.
    let e = load_set(
        dir.path(),
        &opts(LabelsOption::Fixed(LabelConvention::Mosd)),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("is not defined by the `mosd` convention"),
        "{e}"
    );
}

#[test]
fn broken_sets_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    scenes(dir.path(), 2);
    // Partly missing JSON → auto refuses.
    let gt1 = dir.path().join("scene_0001_gt.json");
    let saved = std::fs::read(&gt1).unwrap();
    std::fs::remove_file(&gt1).unwrap();
    let e = load_set(dir.path(), &opts(LabelsOption::Auto)).unwrap_err();
    assert!(
        e.to_string()
            .contains("some frames have a ground-truth JSON"),
        "{e}"
    );
    std::fs::write(&gt1, &saved).unwrap();
    // Missing label file.
    let l0 = dir.path().join("scene_0000_label.png");
    let labels = std::fs::read(&l0).unwrap();
    std::fs::remove_file(&l0).unwrap();
    let e = load_set(dir.path(), &opts(LabelsOption::Auto)).unwrap_err();
    assert!(
        e.to_string()
            .contains("scene_0000_depth.png: no label image; expected")
            && e.to_string().contains("scene_0000_label.png"),
        "{e}"
    );
    // Label image of another size.
    exograsp_io::write_label_png(&l0, 80, 60, &vec![1u16; 80 * 60]).unwrap();
    let e = load_set(dir.path(), &opts(LabelsOption::Auto)).unwrap_err();
    assert!(
        e.to_string()
            .contains("label image is 80x60 but its depth frame"),
        "{e}"
    );
    std::fs::write(&l0, &labels).unwrap();
    // A JSON that does not list an object of the label image.
    let text = String::from_utf8(saved).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let visible = v["objects"]
        .as_array()
        .unwrap()
        .iter()
        .position(|o| o["measured_px"].as_u64().unwrap() > 0)
        .unwrap();
    v["objects"].as_array_mut().unwrap().remove(visible);
    v["target"] = serde_json::Value::Null;
    v["target_optical_axis"] = serde_json::Value::Null;
    std::fs::write(&gt1, serde_json::to_vec(&v).unwrap()).unwrap();
    let e = load_set(dir.path(), &opts(LabelsOption::Auto)).unwrap_err();
    assert!(e.to_string().contains("has no entry in `objects`"), "{e}");
}

#[test]
fn approach_sequence_keyframes_and_rsr() {
    let dir = tempfile::tempdir().unwrap();
    let spec = ApproachSpec {
        scene: SceneConfig::default(),
        approach: ApproachConfig {
            frames: 6,
            ..ApproachConfig::default()
        },
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(160, 120).unwrap(),
        min_visible_px: 60,
        seed: 5,
        approached: vec![exograsp_sim::object_by_name("cup").unwrap()],
    };
    output::prepare_output_dir(dir.path(), false).unwrap();
    output::write_approach(dir.path(), &spec, 2).unwrap();
    let seqs = list_sequences(dir.path()).unwrap();
    assert_eq!(seqs.len(), 1);
    let idx = keyframe_indices(2, 6).unwrap();
    assert_eq!(idx, vec![0, 2, 4]);
    let s = load_sequence(&seqs[0], &idx, &opts(LabelsOption::Auto)).unwrap();
    assert_eq!(s.object, "cup");
    assert_eq!(s.group, Some(exograsp_eval::Group::Unseen));
    assert_eq!(
        s.frames
            .iter()
            .map(|f| f.sequence.as_ref().unwrap().frame_index)
            .collect::<Vec<_>>(),
        idx
    );
    let mut det = small_detector();
    let r = evaluate_rsr(&[s], &idx, &mut det, &mut NoClock, &ScoreConfig::default()).unwrap();
    assert_eq!(r.all.keyframes, 3);
    assert_eq!(r.groups.len(), 1);
    assert_eq!(r.groups[0].name, "unseen");
    // A keyframe beyond the sequence is a clear error.
    let e = load_sequence(&seqs[0], &[0, 10], &opts(LabelsOption::Auto)).unwrap_err();
    assert!(
        e.to_string()
            .contains("keyframe 10 is missing (6 frames here)"),
        "{e}"
    );
}
