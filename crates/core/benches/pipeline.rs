//! Speed of Algorithm 1 on the real UOIS tabletop frames (640×480 RealSense-class depth):
//! the whole pipeline per frame with the default configuration and the exact no-downsampling
//! configuration, and each stage on its own.
//!
//! Also the 1280×720 ClearGrasp D435 frames with the defaults and with the paper's plane rule.
//!
//! `cargo bench -p exograsp-core --bench pipeline`

#[path = "../tests/common/mod.rs"]
mod common;

use exograsp_core::cloud::PointCloud;
use exograsp_core::config::DetectConfig;
use exograsp_core::density::Density;
use exograsp_core::grid::Grid;
use exograsp_core::prosac::Prosac;
use exograsp_core::{DepthImage, Detector, Intrinsics, NoClock};

fn main() {
    divan::main();
}

const FRAMES: [&str; 9] = [
    "image_0000_depth.png",
    "image_0001_depth.png",
    "image_0002_depth.png",
    "image_0003_depth.png",
    "image_0004_depth.png",
    "image_0005_depth.png",
    "image_0006_depth.png",
    "image_0007_depth.png",
    "image_0008_depth.png",
];

fn intrinsics() -> Intrinsics {
    common::uois_intrinsics()
}

fn load(name: &str) -> DepthImage {
    common::load_fixture(&format!("uois_lab_tabletop/{name}"))
}

/// Full pipeline, default configuration (decimation 6), one frame per iteration.
#[divan::bench(args = FRAMES)]
fn detect_default(bencher: divan::Bencher, name: &str) {
    let depth = load(name);
    let intr = intrinsics();
    let mut det = Detector::new(DetectConfig::default()).expect("config");
    bencher.bench_local(|| det.detect(&depth, &intr, &mut NoClock).expect("detect"));
}

/// The ClearGrasp RealSense D435 frames (1280×720, `fixtures/cleargrasp_real_d435`).
const CLEARGRASP: [&str; 8] = [
    "000000080-opaque",
    "000000080-transparent",
    "000000123-opaque",
    "000000123-transparent",
    "000000130-opaque",
    "000000130-transparent",
    "000000153-opaque",
    "000000153-transparent",
];

fn load_cleargrasp(name: &str) -> (DepthImage, Intrinsics) {
    let depth = common::load_fixture(&format!("cleargrasp_real_d435/{name}-depth-img-mm.png"));
    let intr = common::cleargrasp_intrinsics();
    (depth, intr)
}

/// Full pipeline on the 1280×720 ClearGrasp frames, default configuration (every stage on).
#[divan::bench(args = CLEARGRASP)]
fn detect_default_cleargrasp(bencher: divan::Bencher, name: &str) {
    let (depth, intr) = load_cleargrasp(name);
    let mut det = Detector::new(DetectConfig::default()).expect("config");
    bencher.bench_local(|| det.detect(&depth, &intr, &mut NoClock).expect("detect"));
}

/// The same with the paper's single-plane rule and fixed sampling (`--preset paper`'s plane and
/// cloud settings), for the cost of the support-plane search.
#[divan::bench(args = CLEARGRASP)]
fn detect_paper_plane_cleargrasp(bencher: divan::Bencher, name: &str) {
    let (depth, intr) = load_cleargrasp(name);
    let mut cfg = DetectConfig::default();
    cfg.plane.rule = exograsp_core::config::PlaneRule::Largest;
    cfg.cloud.range_adaptive = false;
    cfg.prosac.m0_fraction = 0.0;
    let mut det = Detector::new(cfg).expect("config");
    bencher.bench_local(|| det.detect(&depth, &intr, &mut NoClock).expect("detect"));
}

/// Full pipeline without any downsampling (every valid pixel a point, ~300k points).
#[divan::bench(args = ["image_0000_depth.png", "image_0007_depth.png"], sample_count = 5, sample_size = 1)]
fn detect_exact_no_downsampling(bencher: divan::Bencher, name: &str) {
    let depth = load(name);
    let intr = intrinsics();
    let mut cfg = DetectConfig::default();
    cfg.cloud.decimation = 1;
    let mut det = Detector::new(cfg).expect("config");
    bencher.bench_local(|| det.detect(&depth, &intr, &mut NoClock).expect("detect"));
}

/// Stage 1 alone: back-projection + decimation.
#[divan::bench]
fn stage_cloud(bencher: divan::Bencher) {
    let depth = load(FRAMES[0]);
    let intr = intrinsics();
    let cfg = DetectConfig::default();
    let mut cloud = PointCloud::default();
    bencher.bench_local(|| cloud.build(&depth, &intr, &cfg.cloud));
}

/// The default cloud of frame 0 and the default configuration, for the stage benches.
fn default_cloud() -> (PointCloud, DetectConfig) {
    let cfg = DetectConfig::default();
    let mut cloud = PointCloud::default();
    cloud.build(&load(FRAMES[0]), &intrinsics(), &cfg.cloud);
    (cloud, cfg)
}

/// Part of stage 2: the ε-grid alone (cell keys, radix sort, neighbourhood runs).
#[divan::bench]
fn stage_grid_build(bencher: divan::Bencher) {
    let (cloud, cfg) = default_cloud();
    let mut grid = Grid::default();
    bencher.bench_local(|| grid.build(&cloud.x, &cloud.y, &cloud.z, cfg.density.epsilon_mm as f32));
}

/// Stage 2 alone: grid + exact densities + confidence order.
#[divan::bench]
fn stage_density(bencher: divan::Bencher) {
    let (cloud, cfg) = default_cloud();
    let mut grid = Grid::default();
    let mut density = Density::default();
    bencher.bench_local(|| {
        grid.build(&cloud.x, &cloud.y, &cloud.z, cfg.density.epsilon_mm as f32);
        density.compute(&mut grid);
    });
}

/// Stage 3 alone: PROSAC + refit.
#[divan::bench]
fn stage_prosac(bencher: divan::Bencher) {
    let (cloud, cfg) = default_cloud();
    let mut grid = Grid::default();
    let mut density = Density::default();
    grid.build(&cloud.x, &cloud.y, &cloud.z, cfg.density.epsilon_mm as f32);
    density.compute(&mut grid);
    let mut prosac = Prosac::default();
    bencher.bench_local(|| prosac.fit(&cloud.x, &cloud.y, &cloud.z, &density.order, &cfg.prosac));
}
