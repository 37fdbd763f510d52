//! End-to-end runs of `exograsp eval accuracy --predicted-labels` on tiny sets written by
//! `exograsp sim scenes`: the ground truth as the prediction, a merged prediction, times from
//! `timing.csv`, and bad folders.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

mod cli;

use cli::{exograsp, fails, ok, ok_json, sim_small};
use std::path::Path;

/// Scorer settings for 160x120 frames (the truth's target threshold follows decimation 1).
const SMALL: [&str; 4] = ["--set", "cloud.decimation=1", "--min-object-px", "60"];

fn scenes(out: &Path) {
    sim_small(out, &["scenes", "--count", "6", "--seed", "2"]);
}

fn summary(set: &Path, pred: &Path) -> serde_json::Value {
    let mut args = vec![
        "eval",
        "accuracy",
        set.to_str().unwrap(),
        "--predicted-labels",
        pred.to_str().unwrap(),
        "--format",
        "json",
    ];
    args.extend(SMALL);
    let v = ok_json(&exograsp(&args));
    assert_eq!(v["predicted_labels"][0], pred.to_str().unwrap());
    v["runs"][0]["sets"][0]["report"].clone()
}

fn read_labels(p: &Path) -> (u32, u32, Vec<u16>) {
    let mut r = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(p).unwrap()))
        .read_info()
        .unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let v = match info.bit_depth {
        png::BitDepth::Sixteen => buf[..info.buffer_size()]
            .chunks_exact(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]))
            .collect(),
        _ => buf[..info.buffer_size()]
            .iter()
            .map(|&b| u16::from(b))
            .collect(),
    };
    (info.width, info.height, v)
}

fn write_labels(p: &Path, w: u32, h: u32, labels: &[u16]) {
    let mut e = png::Encoder::new(std::fs::File::create(p).unwrap(), w, h);
    e.set_color(png::ColorType::Grayscale);
    e.set_depth(png::BitDepth::Sixteen);
    let bytes: Vec<u8> = labels.iter().flat_map(|l| l.to_be_bytes()).collect();
    e.write_header().unwrap().write_image_data(&bytes).unwrap();
}

/// Writes `f(labels)` of every ground-truth label image of `set` into `out`.
fn transformed(set: &Path, out: &Path, f: impl Fn(&mut [u16])) -> usize {
    std::fs::create_dir_all(out).unwrap();
    let mut n = 0;
    for e in std::fs::read_dir(set).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with("_label.png") {
            let (w, h, mut l) = read_labels(&p);
            f(&mut l);
            write_labels(&out.join(&name), w, h, &l);
            n += 1;
        }
    }
    n
}

#[test]
fn the_truth_scores_one_and_a_merged_prediction_lowers_recall() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    scenes(&set);

    // The simulator's labels use the predicted convention: the truth itself as the prediction.
    let r = summary(&set, &set);
    let s = &r["summary"];
    assert_eq!(s["frames"], 6);
    assert_eq!(s["target_accuracy"], 1.0, "{s}");
    assert_eq!(s["instance_recall"], 1.0, "{s}");
    assert_eq!(s["plane_iou_mean"], 1.0, "{s}");
    assert_eq!(s["merged"], 0, "{s}");
    // No timing.csv: no times.
    assert!(r["timing"]["median_ms"].is_null(), "{}", r["timing"]);
    let evaluated = s["objects_evaluated"].as_u64().unwrap();
    assert!(evaluated >= 8, "{s}");
    let multi = r["frames"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["objects_evaluated"].as_u64().unwrap() >= 2)
        .count();
    assert!(multi >= 2, "the set needs frames with several objects");

    // Every object of a frame in one segment: objects sharing a frame are merged.
    let merged = tmp.path().join("merged");
    assert_eq!(
        transformed(&set, &merged, |l| l
            .iter_mut()
            .filter(|v| **v >= 10)
            .for_each(|v| *v = 10)),
        6
    );
    std::fs::write(
        merged.join("timing.csv"),
        "frame,total_ms\nscene_0000_depth.png,4\nscene_0001_depth.png,8\n\
         scene_0002_depth.png,1\nscene_0003_depth.png,2\nscene_0004_depth.png,3\n",
    )
    .unwrap();
    let r = summary(&set, &merged);
    let s = &r["summary"];
    let recall = s["instance_recall"].as_f64().unwrap();
    assert!(recall < 1.0, "{s}");
    assert!(s["merged"].as_u64().unwrap() >= 4, "{s}");
    assert!(s["under_segmenting_clusters"].as_u64().unwrap() >= 2, "{s}");
    assert_eq!(s["plane_iou_mean"], 1.0, "{s}");
    // Five frames timed (scene_0005 is not in the file): median of 1, 2, 3, 4, 8.
    assert_eq!(r["timing"]["median_ms"], 3.0, "{}", r["timing"]);
    assert_eq!(r["timing"]["max_ms"], 8.0, "{}", r["timing"]);

    // The table says where the labels and times come from.
    let mut args = vec![
        "eval",
        "accuracy",
        set.to_str().unwrap(),
        "--predicted-labels",
        merged.to_str().unwrap(),
    ];
    args.extend(SMALL);
    let table = ok(&exograsp(&args));
    assert!(table.contains("predicted labels"), "{table}");
    assert!(table.contains("times from its timing.csv"), "{table}");
    assert!(table.contains("instance recall"), "{table}");
}

#[test]
fn bad_prediction_folders_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    scenes(&set);
    let s = set.to_str().unwrap();
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = fails(&exograsp(&[
        "eval",
        "accuracy",
        s,
        "--predicted-labels",
        empty.to_str().unwrap(),
    ]));
    assert!(
        e.contains("no predicted label image for frame scene_0000_depth.png")
            && e.contains("scene_0000_label.png"),
        "{e}"
    );
    let e = fails(&exograsp(&[
        "eval",
        "accuracy",
        s,
        s,
        "--predicted-labels",
        s,
    ]));
    assert!(e.contains("1 folder(s) for 2 set(s)"), "{e}");
    let e = fails(&exograsp(&[
        "eval",
        "accuracy",
        s,
        "--predicted-labels",
        s,
        "--sweep",
        "prosac.tau_mm=8,10",
    ]));
    assert!(e.contains("--sweep: not with --predicted-labels"), "{e}");
    // A label value the convention does not define, and a bad timing file.
    let bad = tmp.path().join("bad");
    transformed(&set, &bad, |l| l[0] = 5);
    let e = fails(&exograsp(&[
        "eval",
        "accuracy",
        s,
        "--predicted-labels",
        bad.to_str().unwrap(),
    ]));
    assert!(e.contains("_label.png: label 5"), "{e}");
    std::fs::write(set.join("timing.csv"), "frame,ms\n").unwrap();
    let e = fails(&exograsp(&["eval", "accuracy", s, "--predicted-labels", s]));
    assert!(
        e.contains("timing.csv: line 1: no `total_ms` column"),
        "{e}"
    );
}
