//! Frames per second of the scene generator: ray casting + sensor model of a 640×480 scene, and
//! the same with writing the two PNGs and the ground-truth JSON.

use exograsp_core::DetectConfig;
use exograsp_sim::{d415_intrinsics, min_target_px, output, SceneConfig, ScenesSpec, SensorModel};

fn main() {
    divan::main();
}

fn spec() -> ScenesSpec {
    ScenesSpec {
        scene: SceneConfig::default(),
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(640, 480).expect("valid size"),
        min_visible_px: min_target_px(&DetectConfig::default()),
        seed: 1,
    }
}

/// Scene drawing, ray casting, sensor model and ground truth (no I/O).
#[divan::bench(sample_count = 20)]
fn render_640x480(bencher: divan::Bencher) {
    let spec = spec();
    let mut i = 0;
    bencher.bench_local(|| {
        i += 1;
        spec.frame(i % 16).expect("frame")
    });
}

/// The same plus writing depth PNG, label PNG and ground-truth JSON to a temporary directory.
#[divan::bench(sample_count = 20)]
fn render_and_write_640x480(bencher: divan::Bencher) {
    let spec = spec();
    let dir = tempfile::tempdir().expect("temp dir");
    let mut i = 0;
    bencher.bench_local(|| {
        i += 1;
        let f = spec.frame(i % 16).expect("frame");
        output::write_frame(dir.path(), &f).expect("write");
    });
}

/// Ray casting alone (ideal render of a drawn scene).
#[divan::bench(sample_count = 20)]
fn raycast_only_640x480(bencher: divan::Bencher) {
    let spec = spec();
    let mut rng = exograsp_core::rng::Rng::new(5);
    let (scene, pose) = exograsp_sim::generate_scene(&spec.scene, &mut rng).expect("scene");
    let (solids, planes) = (scene.solids(), scene.planes());
    bencher.bench_local(|| exograsp_sim::render::render(&solids, &planes, &pose, &spec.intrinsics));
}

/// The sensor model alone, on a fixed ideal render.
#[divan::bench(sample_count = 20)]
fn sensor_only_640x480(bencher: divan::Bencher) {
    let spec = spec();
    let mut rng = exograsp_core::rng::Rng::new(5);
    let (scene, pose) = exograsp_sim::generate_scene(&spec.scene, &mut rng).expect("scene");
    let ideal =
        exograsp_sim::render::render(&scene.solids(), &scene.planes(), &pose, &spec.intrinsics);
    bencher.bench_local(|| {
        spec.sensor
            .apply(&ideal, &spec.intrinsics, &mut rng)
            .expect("sensor")
    });
}
