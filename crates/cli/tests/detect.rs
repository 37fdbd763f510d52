//! End-to-end runs of `exograsp detect` on the bundled real frames and on broken input.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_exograsp"))
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn lines(out: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("each stdout line is a JSON object"))
        .collect()
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().expect("array");
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).abs();
    let na = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let nb = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    (d / (na * nb)).min(1.0).acos().to_degrees()
}

fn write_png(
    path: &Path,
    w: u32,
    h: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(color);
    enc.set_depth(depth);
    enc.write_header().unwrap().write_image_data(data).unwrap();
}

fn write_depth16(path: &Path, w: u32, h: u32, depth: &[u16]) {
    let bytes: Vec<u8> = depth.iter().flat_map(|d| d.to_be_bytes()).collect();
    write_png(
        path,
        w,
        h,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &bytes,
    );
}

fn write_intrinsics(dir: &Path, w: u32, h: u32) {
    let f = 0.9 * w as f64;
    let json = format!(
        r#"{{"width": {w}, "height": {h}, "fx": {f}, "fy": {f}, "ppx": {}, "ppy": {}, "depth_scale": 0.001}}"#,
        w as f64 / 2.0 - 0.5,
        h as f64 / 2.0 - 0.5
    );
    std::fs::write(dir.join("intrinsics.json"), json).unwrap();
}

/// A camera 600 mm above a table seen straight down, with a 60 mm box on it.
fn table_with_box(w: u32, h: u32) -> Vec<u16> {
    let mut d = vec![600u16; (w * h) as usize];
    for v in h / 3..h / 2 {
        for u in w / 3..w / 2 {
            d[(v * w + u) as usize] = 540;
        }
    }
    d
}

/// Plane normals and targets of the nine UOIS frames, checked by looking at the label images
/// next to the colour images (the table is the plane; the hatched target is the object nearest
/// the camera). Frame 5's target merges a container with an edge of the coffee table, so only
/// its plane is pinned.
/// (file, table normal, table offset d_mm, target centroid_mm).
type Expected = (&'static str, [f64; 3], f64, Option<[f64; 3]>);

const UOIS: [Expected; 9] = [
    (
        "image_0000_depth.png",
        [0.001, -0.657, -0.754],
        697.0,
        Some([-114.0, 142.0, 738.0]),
    ),
    (
        "image_0001_depth.png",
        [0.002, -0.657, -0.754],
        697.0,
        Some([162.0, 73.0, 659.0]),
    ),
    (
        "image_0002_depth.png",
        [-0.072, -0.691, -0.719],
        578.0,
        Some([-204.0, -40.0, 706.0]),
    ),
    (
        "image_0003_depth.png",
        [-0.073, -0.690, -0.720],
        578.0,
        Some([-203.0, -41.0, 705.0]),
    ),
    (
        "image_0004_depth.png",
        [-0.087, -0.831, -0.549],
        383.0,
        Some([125.0, 23.0, 537.0]),
    ),
    (
        "image_0005_depth.png",
        [-0.009, -0.794, -0.608],
        460.0,
        None,
    ),
    (
        "image_0006_depth.png",
        [-0.175, -0.647, -0.742],
        657.0,
        Some([218.0, 145.0, 656.0]),
    ),
    (
        "image_0007_depth.png",
        [0.097, -0.866, -0.490],
        331.0,
        Some([-203.0, 10.0, 543.0]),
    ),
    (
        "image_0008_depth.png",
        [0.015, -0.891, -0.453],
        449.0,
        Some([-69.0, 37.0, 610.0]),
    ),
];

#[test]
fn real_uois_frames_find_the_table_and_the_nearest_object() {
    let dir = fixtures().join("uois_lab_tabletop");
    let out = exe().arg("detect").arg(&dir).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = lines(&out);
    assert_eq!(rows.len(), 9);
    for (row, (name, normal, d_mm, target)) in rows.iter().zip(UOIS) {
        assert!(
            row["frame"].as_str().unwrap().ends_with(name),
            "order: {}",
            row["frame"]
        );
        assert_eq!(row["status"], "ok", "{name}: {row}");
        let plane = &row["plane"];
        let a = angle_deg(vec3(&plane["normal"]), normal);
        assert!(
            a < 3.0,
            "{name}: plane normal {} is {a:.1}° from the table",
            plane["normal"]
        );
        assert!(
            (plane["d_mm"].as_f64().unwrap() - d_mm).abs() < 20.0,
            "{name}: d {}",
            plane["d_mm"]
        );
        // The table is the largest surface in view.
        assert!(
            plane["inliers"].as_u64().unwrap() * 4 > row["points"].as_u64().unwrap(),
            "{name}"
        );
        assert!(
            row["clusters"].as_array().unwrap().len() >= 3,
            "{name}: objects come out as clusters"
        );
        if let Some(t) = target {
            let c = vec3(&row["target"]["centroid_mm"]);
            let dist =
                ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2) + (c[2] - t[2]).powi(2)).sqrt();
            assert!(dist < 30.0, "{name}: target at {c:?}, expected near {t:?}");
            // Eq. 14 picks the cluster with the smallest ‖c‖.
            let tn = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            for cl in row["clusters"].as_array().unwrap() {
                if cl["points"].as_u64().unwrap() >= 30 {
                    let g = vec3(&cl["centroid_mm"]);
                    assert!((g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt() >= tn - 1e-9);
                }
            }
        }
        // Timings present and the schema's fields are there.
        for key in [
            "cloud", "density", "prosac", "residual", "dbscan", "scene", "total",
        ] {
            assert!(
                row["timing_ms"][key].as_f64().is_some(),
                "{name}: timing_ms.{key}"
            );
        }
        let s = row["control_state"].as_u64().unwrap();
        assert!(s == 90 || s == 180);
    }
}

#[test]
fn same_frames_from_the_bag_recording_give_the_same_detections() {
    let pngs = exe()
        .arg("detect")
        .arg(fixtures().join("uois_lab_tabletop"))
        .output()
        .unwrap();
    let bag = exe()
        .arg("detect")
        .arg("--source")
        .arg(format!(
            "bag:{}",
            fixtures()
                .join("recordings/uois_lab_tabletop_9frames.bag")
                .display()
        ))
        .output()
        .unwrap();
    assert!(
        bag.status.success(),
        "{}",
        String::from_utf8_lossy(&bag.stderr)
    );
    let (a, b) = (lines(&pngs), lines(&bag));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        for key in [
            "status",
            "points",
            "plane",
            "clusters",
            "target",
            "control_state",
        ] {
            assert_eq!(x[key], y[key], "{key} differs for {}", x["frame"]);
        }
    }
}

#[test]
fn frame_folder_source_matches_the_file_arguments() {
    let files = exe()
        .arg("detect")
        .arg(fixtures().join("uois_lab_tabletop"))
        .output()
        .unwrap();
    let dir = exe()
        .arg("detect")
        .arg("--source")
        .arg(format!(
            "dir:{}",
            fixtures().join("uois_lab_tabletop").display()
        ))
        .output()
        .unwrap();
    assert!(
        dir.status.success(),
        "{}",
        String::from_utf8_lossy(&dir.stderr)
    );
    let (a, b) = (lines(&files), lines(&dir));
    assert_eq!(a.len(), 9);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        for key in ["status", "points", "plane", "clusters", "target"] {
            assert_eq!(x[key], y[key], "{key} differs for {}", x["frame"]);
        }
    }
    let bad = exe()
        .args(["detect", "--source", "dir:/nonexistent/frames"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("/nonexistent/frames"));
}

#[test]
fn labels_out_writes_a_label_image_per_frame_and_keeps_existing_files() {
    let tmp = tempfile::tempdir().unwrap();
    let frame = fixtures().join("uois_lab_tabletop/image_0007_depth.png");
    let out = exe()
        .arg("detect")
        .arg("--labels-out")
        .arg(tmp.path())
        .arg(&frame)
        .output()
        .unwrap();
    assert!(out.status.success());
    let row = &lines(&out)[0];
    let path = tmp.path().join("image_0007_depth_labels.png");
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(
        (info.width, info.height, info.bit_depth),
        (640, 480, png::BitDepth::Sixteen)
    );
    let labels: Vec<u16> = buf
        .chunks_exact(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect();
    let plane_px = labels.iter().filter(|&&l| l == 1).count() as u64;
    // Each plane point stands for up to a 6×6 block of pixels.
    let inliers = row["plane"]["inliers"].as_u64().unwrap();
    assert!(
        plane_px >= inliers && plane_px <= inliers * 36,
        "{plane_px} plane pixels, {inliers} inliers"
    );
    let tid = row["target"]["id"].as_u64().unwrap() as u16;
    assert!(labels.iter().any(|&l| l == 3 + tid), "target cluster drawn");
    assert!(labels
        .iter()
        .all(|&l| l <= 3 + row["clusters"].as_array().unwrap().len() as u16));
    // Running again must not overwrite without --overwrite.
    std::fs::write(&path, b"the user's file").unwrap();
    let written = std::fs::read(&path).unwrap();
    let again = exe()
        .arg("detect")
        .arg("--labels-out")
        .arg(tmp.path())
        .arg(&frame)
        .output()
        .unwrap();
    // Refused before any frame (no JSON line), naming the file and the way out; the file is
    // untouched.
    assert_eq!(again.status.code(), Some(2));
    assert!(lines(&again).is_empty());
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        err.contains("image_0007_depth_labels.png")
            && err.contains("already exist")
            && err.contains("--overwrite"),
        "{err}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), written);
    let forced = exe()
        .args(["detect", "--overwrite", "--labels-out"])
        .arg(tmp.path())
        .arg(&frame)
        .output()
        .unwrap();
    assert!(forced.status.success());
}

#[test]
fn label_files_are_one_per_frame_for_streams_and_never_shared() {
    let tmp = tempfile::tempdir().unwrap();
    // A recording: its frames share one origin (`bag:FILE#N`); the files are numbered by stream
    // index.
    let labels = tmp.path().join("bag_labels");
    let bag = fixtures().join("recordings/uois_lab_tabletop_9frames.bag");
    let out = exe()
        .arg("detect")
        .arg("--labels-out")
        .arg(&labels)
        .arg("--source")
        .arg(format!("bag:{}", bag.display()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut names: Vec<String> = std::fs::read_dir(&labels)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 9, "{names:?}");
    assert_eq!(names[0], "uois_lab_tabletop_9frames_000000_labels.png");
    assert_eq!(names[8], "uois_lab_tabletop_9frames_000008_labels.png");
    // Two files of the same name in different folders would write one label file: refused before
    // any frame, naming both.
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for d in [&a, &b] {
        std::fs::create_dir(d).unwrap();
        for f in ["image_0000_depth.png", "intrinsics.json"] {
            std::fs::copy(fixtures().join("uois_lab_tabletop").join(f), d.join(f)).unwrap();
        }
    }
    let clash = tmp.path().join("clash");
    let out = exe()
        .arg("detect")
        .arg("--labels-out")
        .arg(&clash)
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("would both write") && err.contains("image_0000_depth_labels.png"),
        "{err}"
    );
    assert!(!clash.exists());
}

#[test]
fn broken_frames_get_their_own_error_line_and_the_batch_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let (w, h) = (64u32, 48u32);
    write_intrinsics(dir, w, h);
    // a_: fine, b_: truncated, c_: 8-bit, d_: RGB, e_: all zero, f_: fine again.
    write_depth16(&dir.join("a_depth.png"), w, h, &table_with_box(w, h));
    let good = std::fs::read(dir.join("a_depth.png")).unwrap();
    std::fs::write(dir.join("b_depth.png"), &good[..good.len() / 2]).unwrap();
    write_png(
        &dir.join("c_depth.png"),
        w,
        h,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
        &vec![7u8; (w * h) as usize],
    );
    write_png(
        &dir.join("d_depth.png"),
        w,
        h,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &vec![7u8; (w * h * 3) as usize],
    );
    write_depth16(
        &dir.join("e_depth.png"),
        w,
        h,
        &vec![0u16; (w * h) as usize],
    );
    write_depth16(&dir.join("f_depth.png"), w, h, &table_with_box(w, h));
    let out = exe()
        .args([
            "detect",
            "--set",
            "min_valid_points=100",
            "--set",
            "prosac.min_support=100",
            "--set",
            "cloud.decimation=1",
        ])
        .arg(dir)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "a frame failed to load → non-zero exit"
    );
    let rows = lines(&out);
    let status: Vec<&str> = rows.iter().map(|r| r["status"].as_str().unwrap()).collect();
    assert_eq!(
        status,
        ["ok", "error", "error", "error", "invalid_frame", "ok"]
    );
    let reason = |i: usize| rows[i]["reason"].as_str().unwrap().to_string();
    assert!(reason(1).contains("b_depth.png"), "{}", reason(1));
    assert!(
        reason(2).contains("8-bit") && reason(2).contains("16-bit"),
        "{}",
        reason(2)
    );
    assert!(reason(3).to_lowercase().contains("rgb"), "{}", reason(3));
    assert!(reason(4).contains("min_valid_points"), "{}", reason(4));
    // The box is the target, 540 mm away.
    assert!((rows[0]["target"]["z_mm"].as_f64().unwrap() - 540.0).abs() < 2.0);
}

#[test]
fn mismatched_intrinsics_missing_intrinsics_and_no_plane() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let (w, h) = (64u32, 48u32);
    write_depth16(&dir.join("x_depth.png"), w, h, &table_with_box(w, h));
    // No intrinsics anywhere: the error says where it looked.
    let out = exe()
        .arg("detect")
        .arg(dir.join("x_depth.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let r = lines(&out)[0]["reason"].as_str().unwrap().to_string();
    assert!(
        r.contains("intrinsics.json") && r.contains("--intrinsics"),
        "{r}"
    );
    // Intrinsics of another size.
    let other = tempfile::tempdir().unwrap();
    write_intrinsics(other.path(), 640, 480);
    let out = exe()
        .arg("detect")
        .arg("--intrinsics")
        .arg(other.path().join("intrinsics.json"))
        .arg(dir.join("x_depth.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let r = lines(&out)[0]["reason"].as_str().unwrap().to_string();
    assert!(r.contains("640x480") && r.contains("64x48"), "{r}");
    // Scattered points with no plane.
    write_intrinsics(dir, w, h);
    let mut d = vec![0u16; (w * h) as usize];
    let mut s = 12345u32;
    for v in d.iter_mut() {
        s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        *v = 300 + (s >> 16) as u16 % 3000;
    }
    write_depth16(&dir.join("x_depth.png"), w, h, &d);
    let out = exe()
        .args([
            "detect",
            "--set",
            "min_valid_points=100",
            "--set",
            "cloud.decimation=1",
        ])
        .arg(dir.join("x_depth.png"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let row = &lines(&out)[0];
    assert_eq!(row["status"], "no_plane", "{row}");
    assert!(row["target"].is_null());
    assert_eq!(row["control_state"], 90);
}

#[test]
fn no_frames_is_an_error_that_creates_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let labels = tmp.path().join("labels");
    let missing_bag = tmp.path().join("missing.bag");
    for (input, says) in [
        (
            vec![empty.to_str().unwrap().to_string()],
            "no depth images in this directory",
        ),
        (vec![], "no frames given"),
        (
            vec![
                "--source".to_string(),
                format!("bag:{}", missing_bag.display()),
            ],
            "missing.bag",
        ),
    ] {
        let out = exe()
            .arg("detect")
            .arg("--labels-out")
            .arg(&labels)
            .args(&input)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{input:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{input:?}: {err}");
        // The label folder is made only for a run that has frames.
        assert!(!labels.exists(), "{input:?}");
    }
}

#[test]
fn float_npy_with_nan_is_read_as_unknown_depth() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let (w, h) = (64u32, 48u32);
    write_intrinsics(dir, w, h);
    let mut vals: Vec<f32> = table_with_box(w, h)
        .iter()
        .map(|&d| d as f32 / 1000.0)
        .collect();
    for v in vals.iter_mut().step_by(7) {
        *v = f32::NAN;
    }
    let header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({h}, {w}), }}");
    let mut head = header.into_bytes();
    while (10 + head.len() + 1) % 64 != 0 {
        head.push(b' ');
    }
    head.push(b'\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(head.len() as u16).to_le_bytes());
    bytes.extend_from_slice(&head);
    for v in &vals {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(dir.join("n_depth.npy"), bytes).unwrap();
    let out = exe()
        .args([
            "detect",
            "--set",
            "min_valid_points=100",
            "--set",
            "prosac.min_support=100",
            "--set",
            "cloud.decimation=1",
        ])
        .arg(dir.join("n_depth.npy"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row = &lines(&out)[0];
    assert_eq!(row["status"], "ok", "{row}");
    let valid = (w * h) as u64 - (w * h).div_ceil(7) as u64;
    assert_eq!(
        row["points"].as_u64().unwrap(),
        valid,
        "NaN pixels are no depth"
    );
}

#[test]
fn bad_configuration_names_the_field() {
    let frame = fixtures().join("uois_lab_tabletop/image_0000_depth.png");
    let out = exe()
        .args(["detect", "--set", "prosac.m0=1"])
        .arg(&frame)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("prosac.m0") && err.contains(">= 3"), "{err}");
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("bad.toml");
    std::fs::write(&cfg, "[dbscan]\nmu = \"ten\"\n").unwrap();
    let out = exe()
        .arg("detect")
        .arg("--config")
        .arg(&cfg)
        .arg(&frame)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("mu"), "{err}");
}

#[test]
fn output_is_deterministic() {
    let frame = fixtures().join("uois_lab_tabletop/image_0003_depth.png");
    let run = || {
        let mut v = lines(&exe().arg("detect").arg(&frame).output().unwrap()).remove(0);
        v.as_object_mut().unwrap().remove("timing_ms");
        v
    };
    assert_eq!(run(), run());
}

/// Without the `rerun` feature the flags exist but refuse clearly, before any output is made.
#[cfg(not(feature = "rerun"))]
#[test]
fn rerun_flags_without_the_feature_say_how_to_get_it() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("out.rrd");
    let frame = fixtures().join("uois_lab_tabletop/image_0000_depth.png");
    for flags in [
        vec!["--rerun-save".to_string(), rrd.display().to_string()],
        vec!["--rerun".to_string()],
    ] {
        let out = exe()
            .arg("detect")
            .args(&flags)
            .arg(&frame)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&flags[0]) && err.contains("--features rerun"),
            "{flags:?}: {err}"
        );
        assert!(out.stdout.is_empty(), "{flags:?}: no frame is processed");
    }
    assert!(!rrd.exists());
}

#[test]
fn preset_paper_is_the_single_plane_rule_and_the_defaults_find_the_table() {
    let frame = fixtures()
        .join("cleargrasp_real_d435")
        .join("000000123-opaque-depth-img-mm.png");
    let normal = |extra: &[&str]| {
        let out = exe()
            .arg("detect")
            .args(extra)
            .arg(&frame)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        vec3(&lines(&out)[0]["plane"]["normal"])
    };
    // The table against a wall: Algorithm 1 as written takes the wall (normal along x) ...
    let n = normal(&["--preset", "paper"]);
    assert!(n[0] > 0.9, "paper preset: {n:?}");
    // ... the defaults the table (normal up, y < 0), and a --set on top of the preset wins.
    for extra in [
        &[][..],
        &["--preset", "paper", "--set", "plane.rule=support"],
    ] {
        let n = normal(extra);
        assert!(n[1] < -0.6 && n[0].abs() < 0.2, "{extra:?}: {n:?}");
    }
    let out = exe()
        .args(["detect", "--preset", "papr"])
        .arg(&frame)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--preset") && err.contains("paper"), "{err}");
}

/// Colour beside the frames is read and checked, and changes nothing while the detector does
/// not use it (`color.mode = "off"`, the default): the JSON lines with and without it are the
/// same (timing aside).
#[test]
fn colour_is_read_and_checked_and_the_depth_only_output_stays_the_same() {
    let dir = fixtures().join("uois_lab_tabletop");
    let run_with = |color: &str, set: &[&str]| {
        let out = exe()
            .args(["detect", "--color", color])
            .args(set)
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut rows = lines(&out);
        for r in &mut rows {
            r.as_object_mut().unwrap().remove("timing_ms");
        }
        rows
    };
    let run = |color: &str| run_with(color, &[]);
    let off = run("off");
    assert_eq!(off.len(), 9);
    assert_eq!(off, run("require"));
    // The colour step on (`color.mode = "boundary"`) uses the colour: the same frames give
    // other clusters with it than without it.
    let on = ["--set", "color.mode=\"boundary\""];
    assert_eq!(run_with("off", &on), off, "on, without colour: depth only");
    assert_ne!(run_with("require", &on), off, "on, with colour");

    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let (w, h) = (64u32, 48u32);
    write_intrinsics(t, w, h);
    for name in ["a", "b", "c", "d"] {
        write_depth16(
            &t.join(format!("{name}_depth.png")),
            w,
            h,
            &table_with_box(w, h),
        );
    }
    let rgb = |w: u32, h: u32| vec![120u8; (3 * w * h) as usize];
    let (rgb8, grey8) = (png::ColorType::Rgb, png::ColorType::Grayscale);
    let eight = png::BitDepth::Eight;
    write_png(&t.join("a_color.png"), w, h, rgb8, eight, &rgb(w, h));
    write_png(
        &t.join("b_color.png"),
        w,
        h,
        grey8,
        eight,
        &vec![9u8; (w * h) as usize],
    );
    write_png(&t.join("c_color.png"), w, w, rgb8, eight, &rgb(w, w));
    let detect = |args: &[&str]| {
        let out = exe()
            .args([
                "detect",
                "--set",
                "min_valid_points=100",
                "--set",
                "prosac.min_support=100",
            ])
            .args(["--set", "cloud.decimation=1"])
            .args(args)
            .output()
            .unwrap();
        (out.status.code(), lines(&out))
    };
    let t_arg = t.to_str().unwrap();
    let (code, rows) = detect(&[t_arg]);
    assert_eq!(code, Some(1));
    let status: Vec<&str> = rows.iter().map(|r| r["status"].as_str().unwrap()).collect();
    assert_eq!(status, ["ok", "error", "error", "ok"]);
    let reason = |i: usize| rows[i]["reason"].as_str().unwrap().to_string();
    assert!(
        reason(1).contains("b_color.png") && reason(1).contains("greyscale"),
        "{}",
        reason(1)
    );
    assert!(
        reason(2).contains("c_color.png") && reason(2).contains("aspect"),
        "{}",
        reason(2)
    );
    // A frame without colour when colour is required: its own error, naming what was looked for.
    let (code, rows) = detect(&[
        "--color",
        "require",
        t.join("d_depth.png").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1));
    let r = rows[0]["reason"].as_str().unwrap();
    assert!(
        r.contains("d_depth.png") && r.contains("d_color.jpg"),
        "{r}"
    );
    // The same through a folder source.
    let (_, rows) = detect(&["--source", &format!("dir:{t_arg}?color=require")]);
    let status: Vec<&str> = rows.iter().map(|r| r["status"].as_str().unwrap()).collect();
    assert_eq!(status, ["ok", "error", "error", "error"]);
    // Off: none of the colour files is read.
    let (code, _) = detect(&["--color", "off", t_arg]);
    assert_eq!(code, Some(0));
}
