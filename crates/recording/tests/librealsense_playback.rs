//! With the `realsense` feature: librealsense's own playback of the fixture recordings against
//! the pure-Rust readers, frame for frame and bit for bit (pixels, intrinsics, depth unit, frame
//! numbers, timestamps). Needs librealsense2 at run time (scripts/realsense/setup.sh).
#![cfg(feature = "realsense")]
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::{Path, PathBuf};

use exograsp_io::source::{DepthSource, Frame};
use exograsp_recording::live::librealsense::open_playback;
use exograsp_recording::{open_source, Recording};

fn recording(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/recordings")
        .join(name)
}

fn all_frames(src: &mut dyn DepthSource) -> Vec<Frame> {
    let mut frames = Vec::new();
    while let Some(f) = src
        .next_frame()
        .unwrap_or_else(|e| panic!("after {} frames: {e}", frames.len()))
    {
        frames.push(f);
        assert!(frames.len() <= 100, "playback does not end");
    }
    frames
}

fn check_against_pure_rust(name: &str) {
    let path = recording(name);
    let mut pure = Recording::open(&path).unwrap();
    let expected = all_frames(&mut pure);
    assert_eq!(expected.len(), 9);

    let mut playback = open_playback(&path).unwrap();
    let info = playback.info().unwrap().clone();
    assert_eq!(info.intrinsics, pure.info().intrinsics);
    assert_eq!(info.depth_unit_m, pure.info().depth_unit_m);
    assert_eq!(Some(info.fps), pure.info().stream.fps);
    let got = all_frames(&mut playback);
    assert_eq!(got.len(), expected.len(), "frame count");
    for (g, e) in got.iter().zip(&expected) {
        let n = e.frame_number;
        assert_eq!(g.frame_number, n);
        assert_eq!(g.intrinsics, e.intrinsics, "frame {n}: intrinsics");
        assert_eq!(
            g.depth.depth_unit_m, e.depth.depth_unit_m,
            "frame {n}: unit"
        );
        assert_eq!(
            (g.depth.width, g.depth.height),
            (e.depth.width, e.depth.height)
        );
        let differing = g
            .depth
            .data
            .iter()
            .zip(&e.depth.data)
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(differing, 0, "frame {n}: {differing} pixels differ");
        assert_eq!(g.timestamp_s, e.timestamp_s, "frame {n}: timestamp");
    }
    let stats = playback.stats();
    assert_eq!(stats.delivered, 9);
    assert_eq!(stats.duplicates, 0);
    // the end stays the end
    assert_eq!(playback.next_frame().unwrap(), None);
}

#[test]
fn bag_playback_equals_the_pure_rust_reader() {
    check_against_pure_rust("uois_lab_tabletop_9frames.bag");
}

#[test]
fn open_source_plays_through_librealsense() {
    let spec = format!(
        "realsense-bag:{}",
        recording("uois_lab_tabletop_9frames.bag").display()
    );
    let mut src = open_source(&spec).unwrap();
    let frames = all_frames(src.as_mut());
    let numbers: Vec<u64> = frames.iter().map(|f| f.frame_number).collect();
    assert_eq!(numbers, (1..=9).collect::<Vec<u64>>());
    assert_eq!(src.nominal_fps(), Some(10.0));
}

#[test]
fn playback_errors_name_the_file() {
    let e = open_source("realsense-bag:/nonexistent/x.bag")
        .err()
        .unwrap();
    assert!(e.message.contains("no such file"), "{e}");
    assert!(e.origin.contains("/nonexistent/x.bag"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.bag");
    std::fs::write(&junk, b"not a bag at all").unwrap();
    let e = open_source(&format!("realsense-bag:{}", junk.display()))
        .err()
        .unwrap();
    assert!(!e.recoverable);
    assert!(e.origin.contains("junk.bag"), "{e}");
}

/// No camera is attached where this runs (CI, the dev machine): asking for one must say so and
/// list what is connected, not hang or panic.
#[test]
fn a_missing_camera_is_reported() {
    let e = open_source("realsense:000000000000").err().unwrap();
    assert!(!e.recoverable);
    assert!(
        e.message.contains("no camera with serial 000000000000"),
        "{e}"
    );
}

/// librealsense 2.56 predates the ROS 2 format: playing a `.db3` must be a clear error naming
/// the file (the pure-Rust `bag:` reader is the way to read it), not a crash.
#[test]
fn db3_needs_a_newer_librealsense() {
    let path = recording("uois_lab_tabletop_9frames.db3");
    match open_playback(&path) {
        Err(e) => {
            assert!(!e.recoverable);
            assert!(e.message.contains("needs librealsense 2.57"), "{e}");
            assert!(e.origin.contains("uois_lab_tabletop_9frames.db3"), "{e}");
        }
        // A librealsense ≥ 2.57 at run time reads it: then it must agree with the pure reader.
        Ok(_) => check_against_pure_rust("uois_lab_tabletop_9frames.db3"),
    }
}

/// A reader slower than the recording (the detector at ~10 fps on a 10 fps file, plus overhead)
/// still gets every frame: playback is not in real time, librealsense waits for the reader.
#[test]
fn a_slow_reader_gets_every_frame() {
    let mut playback = open_playback(&recording("uois_lab_tabletop_9frames.bag")).unwrap();
    let mut numbers = Vec::new();
    while let Some(f) = playback.next_frame().unwrap() {
        numbers.push(f.frame_number);
        std::thread::sleep(std::time::Duration::from_millis(150));
    }
    assert_eq!(numbers, (1..=9).collect::<Vec<u64>>());
}
