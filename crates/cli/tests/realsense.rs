//! End-to-end with the `realsense` feature: `exograsp record` from librealsense's own playback
//! of the fixture `.bag` writes the same frame folder, byte for byte, as from the pure-Rust
//! reader; and a camera that is not connected is a clear error. Needs librealsense2 at run time
//! (scripts/realsense/setup.sh).
#![cfg(feature = "realsense")]
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bag() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/recordings/uois_lab_tabletop_9frames.bag")
}

fn record(source: &str, out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_exograsp"))
        .args(["record", "--source", source, "--out"])
        .arg(out)
        .output()
        .expect("the binary runs")
}

/// Every file of a folder, by name, with its bytes.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn librealsense_playback_records_the_same_folder_as_the_pure_reader() {
    let tmp = tempfile::tempdir().unwrap();
    let (pure, rs) = (tmp.path().join("pure"), tmp.path().join("librealsense"));
    let o = record(&format!("bag:{}", bag().display()), &pure);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = record(&format!("realsense-bag:{}", bag().display()), &rs);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (files(&pure), files(&rs));
    assert_eq!(
        a.len(),
        9 + 2,
        "9 frames, intrinsics.json, timestamps.txt: {:?}",
        a.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b));
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs");
    }
}

#[test]
fn a_camera_that_is_not_connected_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let o = record("realsense:000000000000?fps=90", &tmp.path().join("out"));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no camera with serial 000000000000"), "{err}");
}
