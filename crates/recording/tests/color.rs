//! The colour streams of the fixture recordings written by librealsense
//! (`fixtures/recordings/uois_lab_tabletop_color_3frames.{bag,db3}`), aligned to depth, against
//! librealsense's own `rs.align(rs.stream.depth)` (`fixtures/recordings/color_reference`, made by
//! `scripts/realsense/align_reference.py` with pyrealsense2 2.59.1): for every depth pixel, which
//! colour pixel it took.
#![allow(clippy::unwrap_used)] // A test: a failed unwrap is a failed test, with its place.

use std::path::{Path, PathBuf};

use exograsp_io::source::{ColorMode, DepthSource};
use exograsp_recording::align::{source_pixel_rounded, Rounding};
use exograsp_recording::{open_source, Recording};

fn recordings() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/recordings")
}

fn bag() -> PathBuf {
    recordings().join("uois_lab_tabletop_color_3frames.bag")
}

fn db3() -> PathBuf {
    recordings().join("uois_lab_tabletop_color_3frames.db3")
}

/// librealsense's choice for each depth pixel: (column + 1, row + 1) of the colour pixel, 0 none.
fn reference_sources(dir: &str, frame: u64) -> (u32, u32, Vec<(u16, u16)>) {
    let path = recordings().join(format!("color_reference/{dir}/source_{frame:06}.png"));
    let file = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let px = buf[..info.buffer_size()]
        .chunks_exact(6)
        .map(|p| {
            (
                u16::from_be_bytes([p[0], p[1]]),
                u16::from_be_bytes([p[2], p[3]]),
            )
        })
        .collect();
    (info.width, info.height, px)
}

/// For every frame of `path`: the pixels where exograsp's choice of colour pixel differs from
/// librealsense's (`dir` of the reference), and the depth pixels compared.
fn compare(path: &Path, dir: &str, rounding: Rounding) -> Vec<(u64, usize, usize)> {
    let mut rec = Recording::open(path).unwrap();
    let stream = rec.info().color.clone().expect("a colour stream");
    let mut out = Vec::new();
    while let Some(f) = rec.read_frame().unwrap() {
        let (w, h, want) = reference_sources(dir, f.frame_number);
        assert_eq!((w, h), (f.depth.width, f.depth.height));
        let mut differ = 0;
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let d = f.depth.data[i];
                let got = if d == 0 {
                    None
                } else {
                    source_pixel_rounded(
                        &stream.depth_intrinsics,
                        &stream.intrinsics,
                        &stream.depth_to_color,
                        x,
                        y,
                        f.depth.depth_unit_m as f32 * f32::from(d),
                        rounding,
                    )
                };
                let got = got.map_or((0, 0), |(u, v)| (u as u16 + 1, v as u16 + 1));
                if got != want[i] {
                    differ += 1;
                }
            }
        }
        out.push((f.frame_number, differ, want.len()));
    }
    out
}

#[test]
fn bag_colour_aligns_as_librealsense_does() {
    let got = compare(&bag(), "librealsense-2.59.1-bag", Rounding::Truncate);
    assert_eq!(got.len(), 3, "{got:?}");
    for (n, differ, of) in got {
        assert_eq!(differ, 0, "frame {n}: {differ} of {of} depth pixels differ");
    }
}

#[test]
fn db3_colour_aligns_as_librealsense_does() {
    let got = compare(&db3(), "librealsense-2.59.1-db3", Rounding::Truncate);
    assert_eq!(got.len(), 3, "{got:?}");
    for (n, differ, of) in got {
        assert_eq!(differ, 0, "frame {n}: {differ} of {of} depth pixels differ");
    }
}

#[test]
fn librealsense_2_56_rounds_the_corners_to_nearest() {
    let got = compare(&bag(), "librealsense-2.56.5-bag", Rounding::NearestEven);
    assert_eq!(got.len(), 3, "{got:?}");
    for (n, differ, of) in got {
        assert_eq!(differ, 0, "frame {n}: {differ} of {of} depth pixels differ");
    }
    // …and 2.59's rule is not 2.56's: most pixels differ.
    let other = compare(&bag(), "librealsense-2.56.5-bag", Rounding::Truncate);
    assert!(other.iter().all(|(_, d, of)| *d > of / 4), "{other:?}");
}

/// The UOIS frame's own registered colour (`fixtures/uois_lab_tabletop`), the recording's source.
fn registered_color(name: &str) -> exograsp_core::ColorImage {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../fixtures/uois_lab_tabletop/{name}_color.jpg"));
    exograsp_io::read_color(&p).unwrap()
}

/// The frames' colour, aligned by the reader: black exactly where librealsense gives none, and
/// close to the colour the frame was recorded from (the recording's colour camera saw it from
/// 15 mm away at 424×240: mean absolute difference per channel of the same pixel, out of 255,
/// 5.3–9.8 on these frames; 14–16 with the colour 6 pixels off, 26–28 with red and blue swapped).
fn check_frames(path: &Path, spec_or_open: Result<Box<dyn DepthSource>, String>) {
    let mut src = spec_or_open.unwrap();
    let names = ["image_0000", "image_0004", "image_0008"];
    let mut n = 0;
    while let Some(f) = src.next_frame().unwrap() {
        let c = f
            .color
            .as_ref()
            .unwrap_or_else(|| panic!("{}: no colour", f.origin));
        assert_eq!((c.width, c.height), (f.depth.width, f.depth.height));
        let (_, _, want) = reference_sources("librealsense-2.59.1-bag", f.frame_number);
        let orig = registered_color(names[n]);
        let (mut sum, mut count) = (0.0f64, 0usize);
        for (i, w) in want.iter().enumerate() {
            let px = &c.data[3 * i..3 * i + 3];
            if *w == (0, 0) {
                assert_eq!(px, [0, 0, 0], "{}: pixel {i}", path.display());
            } else {
                count += 1;
                sum += px
                    .iter()
                    .zip(&orig.data[3 * i..3 * i + 3])
                    .map(|(a, b)| f64::from(a.abs_diff(*b)))
                    .sum::<f64>()
                    / 3.0;
            }
        }
        let mean = sum / count as f64;
        assert!(count > 250_000, "{count}");
        assert!(mean < 12.0, "{}: mean |difference| {mean:.2}", names[n]);
        n += 1;
    }
    assert_eq!(n, 3);
}

#[test]
fn frames_carry_colour_close_to_what_was_recorded() {
    for path in [bag(), db3()] {
        let spec = format!("bag:{}", path.display());
        check_frames(&path, open_source(&spec).map_err(|e| e.to_string()));
    }
}

#[test]
fn colour_off_required_or_absent() {
    let spec = |p: &Path, q: &str| format!("bag:{}{q}", p.display());
    for path in [bag(), db3()] {
        let mut src = open_source(&spec(&path, "?color=off")).unwrap();
        assert!(src.next_frame().unwrap().unwrap().color.is_none());
        let mut src = open_source(&spec(&path, "?color=require")).unwrap();
        assert!(src.next_frame().unwrap().unwrap().color.is_some());
    }
    // The depth-only recordings: no colour, or an error naming what is missing when required.
    for name in [
        "uois_lab_tabletop_9frames.bag",
        "uois_lab_tabletop_9frames.db3",
    ] {
        let path = recordings().join(name);
        let mut src = open_source(&spec(&path, "")).unwrap();
        assert!(src.next_frame().unwrap().unwrap().color.is_none());
        let e = open_source(&spec(&path, "?color=require")).err().unwrap();
        assert!(
            e.to_string().contains(name) && e.to_string().contains("no colour stream"),
            "{e}"
        );
        assert!(Recording::open_with(&path, ColorMode::Require).is_err());
    }
    let e = open_source(&spec(&bag(), "?colour=off")).err().unwrap();
    assert!(e.to_string().contains("unknown option `colour`"), "{e}");
}
