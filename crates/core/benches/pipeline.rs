//! Speed of Algorithm 1 on the real UOIS tabletop frames (640×480 RealSense-class depth):
//! the whole pipeline per frame with the default configuration and the exact no-downsampling
//! configuration, and each stage on its own.
//!
//! `cargo bench -p exograsp-core --bench pipeline`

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
    Intrinsics {
        width: 640,
        height: 480,
        fx: 612.937,
        fy: 613.173,
        cx: 322.549,
        cy: 248.158,
    }
}

fn load(name: &str) -> DepthImage {
    let path = format!(
        "{}/../../fixtures/uois_lab_tabletop/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    let file = std::fs::File::open(&path).expect("fixture frame");
    let mut r = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).expect("png data");
    let data = buf[..info.buffer_size()]
        .chunks_exact(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect();
    DepthImage::new(info.width, info.height, 0.001, data).expect("depth")
}

/// Full pipeline, default configuration (decimation 6), one frame per iteration.
#[divan::bench(args = FRAMES)]
fn detect_default(bencher: divan::Bencher, name: &str) {
    let depth = load(name);
    let intr = intrinsics();
    let mut det = Detector::new(DetectConfig::default()).expect("config");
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
