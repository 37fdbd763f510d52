//! How much visualisation costs per 640×480 frame, next to the detection itself, on the real
//! UOIS fixture frame `image_0000`: the loop-side cost with [`Offload`] is what `run` pays.
//!
//! `cargo bench -p exograsp-viz --bench render` (add `--features rerun` for the Rerun rows;
//! `benches/run_rate.py` measures whole `exograsp run`s with and without visualisation).

use std::path::Path;

use divan::{black_box, Bencher};
use exograsp_core::{DepthImage, DetectConfig, Detection, Detector, Intrinsics, NoClock};
use exograsp_viz::image::PngSpeed;
use exograsp_viz::offload::Offload;
use exograsp_viz::shade::shaded_depth;
use exograsp_viz::{render_overlay, stage_points, write_ply, OverlayInfo, OverlayStyle, Stage};

fn main() {
    divan::main();
}

struct Frame {
    depth: DepthImage,
    intr: Intrinsics,
    det: Detector,
    detection: Detection,
    labels: Vec<u16>,
}

fn frame() -> Frame {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/uois_lab_tabletop");
    let path = dir.join("image_0000_depth.png");
    let (entry, _) = exograsp_io::intrinsics::find_intrinsics_entry_for(&path).expect("intrinsics");
    let (mut depth, _) =
        exograsp_io::read_depth_with_info(&path, entry.depth_unit_m).expect("fixture frame");
    entry.mask_invalid(&mut depth);
    let mut det = Detector::new(DetectConfig::default()).expect("config");
    let detection = det
        .detect(&depth, &entry.intrinsics, &mut NoClock)
        .expect("detect");
    let mut labels = Vec::new();
    det.label_image(&depth, &mut labels);
    Frame {
        depth,
        intr: entry.intrinsics,
        det,
        detection,
        labels,
    }
}

/// Algorithm 1 itself, for scale.
#[divan::bench(sample_count = 20)]
fn detect(b: Bencher) {
    let mut f = frame();
    b.bench_local(|| {
        black_box(
            f.det
                .detect(&f.depth, &f.intr, &mut NoClock)
                .expect("detect"),
        );
    });
}

#[divan::bench(sample_count = 30)]
fn label_image(b: Bencher) {
    let f = frame();
    let mut out = Vec::new();
    b.bench_local(|| f.det.label_image(&f.depth, black_box(&mut out)));
}

#[divan::bench(sample_count = 30)]
fn shaded_depth_640x480(b: Bencher) {
    let f = frame();
    b.bench_local(|| black_box(shaded_depth(&f.depth, &f.intr).expect("shade")));
}

#[divan::bench(sample_count = 30)]
fn overlay_640x480(b: Bencher) {
    let f = frame();
    let info = OverlayInfo {
        title: "IMAGE_0000".into(),
        tau_mm: Some(400.0),
    };
    let style = OverlayStyle::default();
    b.bench_local(|| {
        black_box(
            render_overlay(&f.depth, &f.intr, &f.labels, &f.detection, &info, &style)
                .expect("overlay"),
        )
    });
}

/// The overlay of the fixture frame with the default info and style.
fn default_overlay() -> exograsp_viz::RgbImage {
    let f = frame();
    render_overlay(
        &f.depth,
        &f.intr,
        &f.labels,
        &f.detection,
        &OverlayInfo::default(),
        &OverlayStyle::default(),
    )
    .expect("overlay")
}

#[divan::bench(sample_count = 30)]
fn overlay_png_encode(b: Bencher) {
    let img = default_overlay();
    b.bench_local(|| black_box(img.encode_png().expect("png")));
}

#[divan::bench(sample_count = 30)]
fn overlay_png_encode_fast(b: Bencher) {
    let img = default_overlay();
    b.bench_local(|| black_box(img.encode_png_with(PngSpeed::Fast).expect("png")));
}

#[divan::bench(sample_count = 30)]
fn ply_all_stages(b: Bencher) {
    let f = frame();
    b.bench_local(|| {
        for s in Stage::ALL {
            black_box(write_ply(&stage_points(&f.det, f.detection.status, s), ""));
        }
    });
}

/// What the control loop pays per frame with visualisation on: copy the frame's depth, labels
/// and detection into a snapshot and hand it to the background renderer, which renders and
/// encodes the overlay (frames arriving while it is busy are dropped, never waited for).
#[divan::bench(sample_count = 50)]
fn loop_side_offload_submit(b: Bencher) {
    let f = frame();
    let worker = Offload::spawn(
        "viz-bench",
        |s: (DepthImage, Intrinsics, Vec<u16>, Detection)| {
            let img = render_overlay(
                &s.0,
                &s.1,
                &s.2,
                &s.3,
                &OverlayInfo::default(),
                &OverlayStyle::default(),
            );
            if let Ok(img) = img {
                black_box(img.encode_png_with(PngSpeed::Fast).ok());
            }
        },
    )
    .expect("spawn");
    b.bench_local(|| {
        black_box(worker.submit((
            f.depth.clone(),
            f.intr,
            f.labels.clone(),
            f.detection.clone(),
        )))
    });
}

/// With `--features rerun`: what `exograsp run` pays per frame with `--rerun-save` on (the
/// snapshot of depth, cloud, labels, confidences and detection handed to the logger thread).
#[cfg(feature = "rerun")]
#[divan::bench(sample_count = 50)]
fn rerun_capture_loop_side(b: Bencher) {
    use exograsp_viz::rerun_log::FrameData;
    let f = frame();
    b.bench_local(|| black_box(FrameData::capture(&f.det, &f.depth, &f.intr, &f.detection)));
}

/// With `--features rerun`: the logger thread's work per frame (label image, every entity of
/// `rerun_log`), streaming to an `.rrd` file (encoding and writing continue on Rerun's own
/// threads).
#[cfg(feature = "rerun")]
#[divan::bench(sample_count = 30)]
fn rerun_log_frame_to_file(b: Bencher) {
    use exograsp_viz::rerun_log::{FrameData, RerunLogger};
    let f = frame();
    let data = FrameData::capture(&f.det, &f.depth, &f.intr, &f.detection);
    let dir = tempfile::tempdir().expect("tempdir");
    let log = RerunLogger::save(&dir.path().join("bench.rrd")).expect("rrd");
    let mut i = 0i64;
    b.bench_local(|| {
        log.set_time(Some(i), None);
        i += 1;
        log.log_frame(&data, Some(400.0)).expect("log");
    });
    log.flush().expect("flush");
}
