//! Sequences rendered from a real capture (`exograsp sim approach --from-real`): the committed
//! UOIS frame image_0000 (640×480, 283 k points) seen by a 640×480 D415 along a drawn grasp path —
//! the z-buffered splat render alone, a whole frame (render, sensor model, ground truth), the
//! capture's back-projection, and drawing one path with its checks.

use std::path::Path;

use exograsp_sim::real::{
    capture::Capture, load_captures, path::RealConfig, LoadOptions, RealSpec,
};
use exograsp_sim::{d415_intrinsics, SensorModel};

fn main() {
    divan::main();
}

fn input() -> exograsp_sim::real::CaptureInput {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/uois_lab_tabletop/image_0000_depth.png");
    load_captures(&file, &LoadOptions::default())
        .expect("capture")
        .remove(0)
}

fn spec() -> RealSpec {
    let captures = vec![Capture::build(&input(), 1).expect("build")];
    RealSpec {
        targets: RealSpec::every_object(&captures, 1),
        captures,
        config: RealConfig::default(),
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(640, 480).expect("size"),
        min_visible_px: 1080,
        seed: 1,
        fingers: Default::default(),
    }
}

/// The splats, the table fill and the fingers of one frame (no sensor model).
#[divan::bench(sample_count = 30)]
fn splat_render_640x480(bencher: divan::Bencher) {
    let spec = spec();
    let seq = spec.sequence(0).expect("draw").expect("a path");
    let n = seq.frames();
    let mut f = 0;
    bencher.bench_local(|| {
        f = (f + 7) % n;
        spec.ideal(&seq, f).expect("ideal")
    });
}

/// A whole frame: splats, D415 sensor model, ground truth (no I/O).
#[divan::bench(sample_count = 30)]
fn frame_640x480(bencher: divan::Bencher) {
    let spec = spec();
    let seq = spec.sequence(0).expect("draw").expect("a path");
    let n = seq.frames();
    let mut f = 0;
    bencher.bench_local(|| {
        f = (f + 7) % n;
        spec.frame(0, &seq, f).expect("frame")
    });
}

/// Back-projecting the capture (plane, points, cells, objects), once per capture of a set.
#[divan::bench(sample_count = 5)]
fn capture_build(bencher: divan::Bencher) {
    let input = input();
    bencher.bench_local(|| Capture::build(&input, 1).expect("build"));
}

/// Drawing one acceptable path (geometric checks and the quarter-resolution view test).
#[divan::bench(sample_count = 5)]
fn sequence_draw(bencher: divan::Bencher) {
    let spec = spec();
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % spec.targets.len();
        spec.sequence(i).expect("draw")
    });
}
