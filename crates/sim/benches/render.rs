//! Frames per second of the scene generator: ray casting + sensor model of a 640×480 scene, and
//! the same with writing the two PNGs and the ground-truth JSON; frames of an `approach` and of
//! a whole `grasp` sequence (3 distractors) rendered live by `ApproachSource`.

use exograsp_core::DetectConfig;
use exograsp_io::source::DepthSource;
use exograsp_sim::{
    d415_intrinsics, min_target_px, object_by_name, output, ApproachConfig, ApproachSource,
    ApproachSpec, Protocol, SceneConfig, ScenesSpec, SensorModel,
};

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

fn approach_source(protocol: Protocol) -> ApproachSource {
    let spec = ApproachSpec {
        scene: SceneConfig {
            min_objects: 1,
            ..SceneConfig::default()
        },
        approach: ApproachConfig {
            protocol,
            distractors: (3, 3),
            ..ApproachConfig::default()
        },
        sensor: SensorModel::d415(),
        intrinsics: d415_intrinsics(640, 480).expect("valid size"),
        min_visible_px: min_target_px(&DetectConfig::default()),
        seed: 1,
        approached: vec![object_by_name("cup").expect("cup")],
    };
    ApproachSource::new(spec, 0).expect("sequence")
}

/// Every frame of a sequence in turn, rendered live (trajectory drawn once), 640×480.
fn bench_sequence(bencher: divan::Bencher, protocol: Protocol) {
    let mut src = approach_source(protocol);
    bencher.bench_local(|| match src.next_frame().expect("frame") {
        Some(f) => f,
        None => {
            src = approach_source(protocol);
            src.next_frame().expect("frame").expect("a first frame")
        }
    });
}

/// A frame of the RSR approach (`--protocol approach`, 3 distractors).
#[divan::bench(sample_count = 20, sample_size = 10)]
fn approach_sequence_frame_640x480(bencher: divan::Bencher) {
    bench_sequence(bencher, Protocol::Approach);
}

/// A frame of the whole grasp protocol (`--protocol grasp`, 3 distractors: contact, the held
/// object moving with the camera, the fingers in view).
#[divan::bench(sample_count = 20, sample_size = 10)]
fn grasp_sequence_frame_640x480(bencher: divan::Bencher) {
    bench_sequence(bencher, Protocol::Grasp);
}
