//! End-to-end: `exograsp record` turns the librealsense-written fixture recordings into frame
//! folders whose PNGs equal the source frames.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::{Path, PathBuf};
use std::process::Command;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn record(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_exograsp"))
        .arg("record")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn check_folder(out: &Path, frames: usize) {
    let intr = exograsp_io::intrinsics::read_intrinsics(out.join("intrinsics.json")).unwrap();
    let times = std::fs::read_to_string(out.join("timestamps.txt")).unwrap();
    let lines: Vec<&str> = times.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(lines.len(), frames);
    for (i, line) in lines.iter().enumerate() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        let name = format!("frame_{i:06}_depth.png");
        assert_eq!(fields[0], name);
        assert_eq!(fields[1].parse::<u64>().unwrap(), i as u64 + 1);
        let t: f64 = fields[2].parse().unwrap();
        assert!((t - 0.1 * i as f64).abs() < 1e-9, "{line}");

        let got = exograsp_io::read_depth(out.join(&name), None).unwrap();
        let expected = exograsp_io::read_depth(
            fixtures().join(format!("uois_lab_tabletop/image_{i:04}_depth.png")),
            None,
        )
        .unwrap();
        assert_eq!(got.data, expected.data, "{name}");
        assert_eq!(got.depth_unit_m, 0.001);
        let (k, unit) = intr.for_frame(&out.join(&name)).unwrap();
        assert_eq!((k.width, k.height), (640, 480));
        assert_eq!(
            (k.fx, k.fy, k.cx, k.cy),
            (612.937, 613.173, 322.549, 248.158)
        );
        assert_eq!(unit, Some(0.001));
    }
    let pngs = std::fs::read_dir(out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert_eq!(pngs, frames);
}

#[test]
fn records_a_ros1_bag_to_a_frame_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let bag = fixtures().join("recordings/uois_lab_tabletop_9frames.bag");
    let o = record(&[
        "--source",
        &format!("bag:{}", bag.display()),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    check_folder(&out, 9);
}

#[test]
fn records_the_first_frames_of_a_ros2_db3() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let db3 = fixtures().join("recordings/uois_lab_tabletop_9frames.db3");
    let o = record(&[
        "--source",
        &format!("bag:{}", db3.display()),
        "--out",
        out.to_str().unwrap(),
        "--max-frames",
        "3",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    check_folder(&out, 3);
}

#[test]
fn refuses_a_non_empty_folder_and_leaves_it_alone() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("keep.txt"), "mine").unwrap();
    let bag = fixtures().join("recordings/uois_lab_tabletop_9frames.bag");
    let o = record(&[
        "--source",
        &format!("bag:{}", bag.display()),
        "--out",
        tmp.path().to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("not empty"), "{err}");
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 1);
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("keep.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn a_truncated_bag_saves_the_good_frames_and_fails() {
    let tmp = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(fixtures().join("recordings/uois_lab_tabletop_9frames.bag")).unwrap();
    let cut = tmp.path().join("cut.bag");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = tmp.path().join("out");
    let o = record(&[
        "--source",
        &format!("bag:{}", cut.display()),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cut.bag") && err.contains("truncated"),
        "{err}"
    );
    let saved = std::fs::read_to_string(out.join("timestamps.txt"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(saved > 0 && saved < 9, "{saved} frames");
    check_folder(&out, saved);
}

/// Without the feature, a live camera is a clear error (with it, the error is about the camera).
#[cfg(not(feature = "realsense"))]
#[test]
fn a_live_camera_needs_the_feature() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = record(&["--source", "realsense", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("`realsense` feature"), "{err}");
    // A source that cannot be opened leaves no output folder behind.
    assert!(!out.exists());
}

#[test]
fn a_missing_recording_or_a_bad_simulated_source_creates_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let missing = tmp.path().join("missing.bag");
    let o = record(&[
        "--source",
        &format!("bag:{}", missing.display()),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.bag"));
    assert!(!out.exists());
    let o = record(&[
        "--source",
        "sim:approach:teapot",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("unknown object \"teapot\""), "{err}");
    assert!(!out.exists());
}

/// One `--source` grammar for every command: `record` saves simulated frames (and says that
/// their ground truth is `sim approach`'s), `detect` reads them.
#[test]
fn record_and_detect_take_the_simulator_as_a_source() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let spec = "sim:approach:cup?frames=3&size=160x120&seed=4";
    let o = record(&["--source", spec, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("exograsp sim approach"), "{err}");
    let pngs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert_eq!(pngs, 3);
    let o = Command::new(env!("CARGO_BIN_EXE_exograsp"))
        .args(["detect", "--source", spec])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 3);
}

/// `detect` and `run` take the same live-camera specs as `record` (and say the same without the
/// feature), rather than mistaking them for folder names.
#[cfg(not(feature = "realsense"))]
#[test]
fn detect_and_run_accept_live_camera_specs() {
    for args in [
        vec!["detect", "--source", "realsense:123456?fps=90"],
        vec!["run", "--source", "realsense?rate=10", "--mode", "vision"],
        vec!["run", "--source", "realsense-bag:x.bag", "--mode", "vision"],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_exograsp"))
            .args(&args)
            .output()
            .unwrap();
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("`realsense` feature"), "{args:?}: {err}");
        assert!(!err.contains("not a directory"), "{args:?}: {err}");
    }
}

/// A recording's colour stream, aligned to depth, is kept as `frame_NNNNNN_color.png` beside each
/// depth frame, and the folder gives back the same colour as the recording.
#[test]
fn a_recorded_folder_keeps_its_colour() {
    use exograsp_io::source::DepthSource;
    for name in [
        "uois_lab_tabletop_color_3frames.bag",
        "uois_lab_tabletop_color_3frames.db3",
    ] {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("frames");
        let rec = fixtures().join("recordings").join(name);
        let spec = format!("bag:{}", rec.display());
        let o = record(&["--source", &spec, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut recording = exograsp_recording::open_source(&spec).unwrap();
        let mut folder = exograsp_io::FolderSource::open(&out, Default::default()).unwrap();
        for i in 0..3 {
            assert!(out.join(format!("frame_{i:06}_color.png")).is_file());
            let a = recording.next_frame().unwrap().unwrap();
            let b = folder.next_frame().unwrap().unwrap();
            assert_eq!(a.depth.data, b.depth.data);
            assert!(a.color.is_some());
            assert_eq!(a.color, b.color, "{name} frame {i}");
        }
        assert!(folder.next_frame().unwrap().is_none());
        // Depth only when asked.
        let out2 = tmp.path().join("depth_only");
        let o = record(&[
            "--source",
            &format!("{spec}?color=off"),
            "--out",
            out2.to_str().unwrap(),
        ]);
        assert!(o.status.success());
        assert!(!out2.join("frame_000000_color.png").exists());
    }
}
