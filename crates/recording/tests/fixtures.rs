//! Both fixture recordings (written by librealsense itself) against the source PNGs, pixel for
//! pixel, plus truncation and corruption of the files.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::{Path, PathBuf};

use exograsp_io::source::DepthSource;
use exograsp_recording::{open_source, Format, Recording};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn bag() -> PathBuf {
    fixtures().join("recordings/uois_lab_tabletop_9frames.bag")
}

fn db3() -> PathBuf {
    fixtures().join("recordings/uois_lab_tabletop_9frames.db3")
}

/// The source frame `image_000{i}_depth.png`, decoded with the `png` crate.
fn reference(i: usize) -> (u32, u32, Vec<u16>) {
    let path = fixtures().join(format!("uois_lab_tabletop/image_{i:04}_depth.png"));
    let file = std::fs::File::open(&path).unwrap();
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
    assert_eq!(info.color_type, png::ColorType::Grayscale);
    let data = buf[..info.buffer_size()]
        .chunks_exact(2)
        .map(|p| u16::from_be_bytes([p[0], p[1]]))
        .collect();
    (info.width, info.height, data)
}

fn check_recording(path: &Path, format: Format) {
    let mut rec = Recording::open(path).unwrap();
    let info = rec.info().clone();
    assert_eq!(info.format, format);
    assert_eq!(info.stream.width, 640);
    assert_eq!(info.stream.height, 480);
    assert_eq!(info.stream.fps, Some(10.0));
    assert_eq!(info.frame_count, Some(9));
    assert_eq!(info.depth_unit_m, 0.001);
    let k = info.intrinsics;
    assert_eq!((k.width, k.height), (640, 480));
    assert_eq!(
        (k.fx, k.fy, k.cx, k.cy),
        (612.937, 613.173, 322.549, 248.158)
    );
    assert!(info.distortion_coeffs.iter().all(|&c| c == 0.0));
    assert_eq!(rec.nominal_fps(), Some(10.0));

    for i in 0..9 {
        let frame = rec
            .read_frame()
            .unwrap_or_else(|e| panic!("frame {i}: {e}"))
            .unwrap_or_else(|| panic!("stream ended after {i} frames"));
        let (w, h, expected) = reference(i);
        assert_eq!((frame.depth.width, frame.depth.height), (w, h));
        assert_eq!(frame.depth.data.len(), expected.len());
        let differing = frame
            .depth
            .data
            .iter()
            .zip(&expected)
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(differing, 0, "frame {i}: {differing} pixels differ");
        assert_eq!(frame.depth.depth_unit_m, 0.001);
        assert_eq!(frame.intrinsics, k);
        assert_eq!(frame.frame_number, i as u64 + 1);
        assert!(
            (frame.timestamp_s - 0.1 * i as f64).abs() < 1e-9,
            "frame {i}: timestamp {}",
            frame.timestamp_s
        );
        assert!(frame.origin.starts_with("bag:"), "{}", frame.origin);
        assert!(
            frame.origin.ends_with(&format!("#{}", i + 1)),
            "{}",
            frame.origin
        );
    }
    assert!(rec.read_frame().unwrap().is_none());
    assert!(rec.read_frame().unwrap().is_none());
}

#[test]
fn ros1_bag_matches_the_source_pngs() {
    check_recording(&bag(), Format::Ros1Bag);
}

#[test]
fn ros2_db3_matches_the_source_pngs() {
    check_recording(&db3(), Format::Ros2Db3);
}

#[test]
fn durations_span_the_frame_timestamps() {
    for path in [bag(), db3()] {
        let rec = Recording::open(&path).unwrap();
        let d = rec.info().duration_s.unwrap();
        assert!((d - 0.8).abs() < 1e-9, "{}: {d}", path.display());
    }
}

#[test]
fn open_source_reads_both_formats() {
    for path in [bag(), db3()] {
        let mut src = open_source(&format!("bag:{}", path.display())).unwrap();
        let mut n = 0;
        while let Some(f) = src.next_frame().unwrap() {
            n += 1;
            assert_eq!(f.frame_number, n);
        }
        assert_eq!(n, 9);
    }
}

#[cfg(not(feature = "realsense"))]
#[test]
fn realsense_without_the_feature_is_a_clear_error() {
    let e = open_source("realsense").err().unwrap();
    assert!(
        e.message.contains("built without the `realsense` feature"),
        "{e}"
    );
    let e = open_source("realsense:123456?fps=90").err().unwrap();
    assert!(e.message.contains("`realsense` feature"), "{e}");
    assert_eq!(e.origin, "realsense:123456");
    let e = open_source("realsense-bag:x.bag").err().unwrap();
    assert!(e.message.contains("`realsense` feature"), "{e}");
}

#[test]
fn open_source_errors_are_clear() {
    // camera options are checked in every build, before any camera is looked for
    let e = open_source("realsense?fps=fast").err().unwrap();
    assert!(e.message.contains("fps to be a whole number"), "{e}");
    let e = open_source("realsense:1?exposure=3").err().unwrap();
    assert!(e.message.contains("unknown option `exposure`"), "{e}");
    let e = open_source("realsense-bag:").err().unwrap();
    assert!(e.message.contains("realsense-bag:FILE"), "{e}");
    let e = open_source("realsensex").err().unwrap();
    assert!(e.message.contains("unknown source"), "{e}");
    let e = open_source("camera:0").err().unwrap();
    assert!(e.message.contains("bag:FILE"), "{e}");
    let e = open_source("bag:/nonexistent/x.bag").err().unwrap();
    assert!(e.origin.contains("/nonexistent/x.bag"), "{e}");
}

#[test]
fn other_files_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.bag");
    std::fs::write(&path, b"hello, not a bag").unwrap();
    let e = Recording::open(&path).err().unwrap();
    let msg = e.to_string();
    assert!(
        msg.contains("notes.bag") && msg.contains("#ROSBAG V2.0"),
        "{msg}"
    );
}

/// Writes the first `len` bytes of `src` to a temp file.
fn cut(src: &Path, len: usize, dir: &Path) -> PathBuf {
    let bytes = std::fs::read(src).unwrap();
    let ext = src.extension().unwrap().to_str().unwrap();
    let path = dir.join(format!("cut_{len}.{ext}"));
    std::fs::write(&path, &bytes[..len]).unwrap();
    path
}

/// Reads a (damaged) recording to its end: the frames that came out, and the final error.
fn drain(path: &Path) -> (Vec<u64>, Option<String>) {
    let mut rec = match Recording::open(path) {
        Ok(r) => r,
        Err(e) => return (vec![], Some(e.to_string())),
    };
    let mut frames = vec![];
    loop {
        match rec.read_frame() {
            Ok(Some(f)) => {
                let (_, _, expected) = reference(frames.len());
                assert_eq!(
                    f.depth.data,
                    expected,
                    "{}: frame {}",
                    path.display(),
                    f.frame_number
                );
                frames.push(f.frame_number);
            }
            Ok(None) => return (frames, None),
            Err(e) => {
                // After an error the stream is over.
                assert!(rec.read_frame().unwrap().is_none());
                return (frames, Some(e.to_string()));
            }
        }
    }
}

#[test]
fn truncated_bags_give_the_good_frames_then_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::metadata(bag()).unwrap().len() as usize;
    let mut seen_partial = false;
    for frac in [0.01, 0.2, 0.35, 0.5, 0.75, 0.95, 0.99] {
        let len = (full as f64 * frac) as usize;
        let path = cut(&bag(), len, dir.path());
        let (frames, err) = drain(&path);
        let err = err.unwrap_or_else(|| panic!("cut at {len}: no error"));
        assert!(err.contains(&format!("cut_{len}.bag")), "{err}");
        assert!(err.contains("truncated"), "cut at {len}: {err}");
        // Frame numbers come out in order, without gaps.
        assert_eq!(frames, (1..=frames.len() as u64).collect::<Vec<_>>());
        if !frames.is_empty() && frames.len() < 9 {
            seen_partial = true;
        }
    }
    assert!(seen_partial, "no cut kept some but not all frames");
    // The data section ends before the index: cutting only the index keeps all nine frames.
    let (frames, _) = drain(&cut(&bag(), full - 200, dir.path()));
    assert_eq!(frames.len(), 9);
}

#[test]
fn truncated_db3_gives_the_good_frames_then_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::metadata(db3()).unwrap().len() as usize;
    let mut seen_partial = false;
    for frac in [0.01, 0.2, 0.5, 0.75, 0.95, 0.999] {
        let len = (full as f64 * frac) as usize;
        let path = cut(&db3(), len, dir.path());
        let (frames, err) = drain(&path);
        let err = err.unwrap_or_else(|| panic!("cut at {len}: no error"));
        assert!(err.contains(&format!("cut_{len}.db3")), "{err}");
        assert!(
            err.contains("truncated") || err.contains("SQLite"),
            "cut at {len}: {err}"
        );
        assert_eq!(frames, (1..=frames.len() as u64).collect::<Vec<_>>());
        if !frames.is_empty() && frames.len() < 9 {
            seen_partial = true;
        }
    }
    assert!(seen_partial, "no cut kept some but not all frames");
}

#[test]
fn a_corrupted_chunk_is_reported_not_decoded() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(bag()).unwrap();
    // Flip a byte well inside the second chunk's LZ4 data.
    let pos = bytes.len() / 3;
    bytes[pos] ^= 0x55;
    let path = dir.path().join("flipped.bag");
    std::fs::write(&path, &bytes).unwrap();
    let (frames, err) = drain(&path);
    let err = err.expect("a flipped byte must be noticed");
    assert!(
        err.contains("flipped.bag") && err.contains("corrupt"),
        "{err}"
    );
    assert!(frames.len() < 9);
}

#[test]
fn a_cut_chunk_still_gives_its_complete_lz4_blocks() {
    // Layout of the fixture: chunk 1 ends at byte 409661 (frames 1-2); chunk 2 (frames 3-4,
    // 372697 compressed bytes from byte 409709) has two LZ4 blocks, the first (1 MiB) holding
    // frame 3. Cut inside the second block: frame 3 must still come out.
    let dir = tempfile::tempdir().unwrap();
    let (frames, err) = drain(&cut(&bag(), 775_000, dir.path()));
    assert_eq!(frames, vec![1, 2, 3]);
    assert!(err.unwrap().contains("truncated"));
}
