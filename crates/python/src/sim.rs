//! `exograsp.sim`: the simulator's frames with ground truth, as `exograsp sim scenes` /
//! `exograsp sim approach` render them (same seeds, same frames), without writing files.

use exograsp_core::DetectConfig;
use exograsp_sim::catalogue::{object_by_name, object_set, parse_object_list};
use exograsp_sim::{
    d415_intrinsics, ApproachConfig, ApproachSpec, ObjectSpec, Protocol, SceneConfig, ScenesSpec,
    SensorModel, SimError,
};
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;

use crate::convert::json_to_py;
use crate::errors::{err, from_error, invalid, Kind};
use crate::source::{py_frame, PyFrame};

/// Options of both generators (the CLI's `Common` flags).
struct Common<'a> {
    seed: u64,
    width: u32,
    height: u32,
    objects: Option<&'a str>,
    object_set: &'a str,
    noise: bool,
    wall: bool,
    min_visible_px: Option<usize>,
}

impl Common<'_> {
    fn pool(&self) -> PyResult<Vec<&'static ObjectSpec>> {
        match self.objects {
            Some(list) => parse_object_list(list).map_err(|e| named("objects", e)),
            None => object_set(self.object_set).map_err(|e| named("object_set", e)),
        }
    }

    fn sensor(&self) -> SensorModel {
        if self.noise {
            SensorModel::d415()
        } else {
            SensorModel::ideal()
        }
    }

    fn intrinsics(&self) -> PyResult<exograsp_core::Intrinsics> {
        d415_intrinsics(self.width, self.height).map_err(|e| named("width/height", e))
    }

    fn min_visible_px(&self) -> usize {
        self.min_visible_px
            .unwrap_or_else(|| exograsp_sim::min_target_px(&DetectConfig::default()))
    }
}

/// A simulator error about argument `name`, as the CLI says it about its flag.
fn named(name: &str, e: SimError) -> PyErr {
    invalid(format!("{name}: {e}"))
}

/// A simulated frame as a Python `Frame`: raw depth, intrinsics, the ground truth as a dict
/// (the `NAME_gt.json` of `exograsp sim`) with the label image under `truth["label"]`.
fn sim_frame(
    py: Python<'_>,
    f: exograsp_sim::Frame,
    intrinsics: exograsp_core::Intrinsics,
    number: u64,
    timestamp_s: f64,
) -> PyResult<PyFrame> {
    let truth_json = serde_json::to_value(&f.truth)
        .map_err(|e| err(Kind::Error, format!("ground truth: {e}")))?;
    let truth = json_to_py(py, &truth_json)?;
    let (w, h) = (f.depth.width as usize, f.depth.height as usize);
    let label = Array2::from_shape_vec((h, w), f.label)
        .map_err(|e| err(Kind::Error, format!("label image: {e}")))?
        .into_pyarray(py);
    truth.set_item("label", label)?;
    let origin = f.truth.frame.clone();
    py_frame(
        py,
        exograsp_io::source::Frame {
            depth: f.depth,
            intrinsics,
            color: None,
            frame_number: number,
            timestamp_s,
            origin,
        },
        Some(truth.unbind()),
    )
}

/// Single seeded tabletop scenes (``exograsp sim scenes``), frame ``i`` named ``scene_NNNN``.
#[pyfunction]
#[pyo3(signature = (count, seed=0, width=640, height=480, objects=None, object_set="all",
    min_objects=2, max_objects=6, noise=true, wall=false, min_visible_px=None))]
#[allow(clippy::too_many_arguments)] // one per keyword of the Python signature
fn scenes(
    py: Python<'_>,
    count: usize,
    seed: u64,
    width: u32,
    height: u32,
    objects: Option<&str>,
    object_set: &str,
    min_objects: usize,
    max_objects: usize,
    noise: bool,
    wall: bool,
    min_visible_px: Option<usize>,
) -> PyResult<Vec<PyFrame>> {
    if count == 0 {
        return Err(invalid("count: expected at least 1 scene, got 0"));
    }
    let c = Common {
        seed,
        width,
        height,
        objects,
        object_set,
        noise,
        wall,
        min_visible_px,
    };
    let scene = SceneConfig {
        pool: c.pool()?,
        min_objects,
        max_objects,
        wall: c.wall,
        ..SceneConfig::default()
    };
    scene
        .validate()
        .map_err(|e| invalid(format!("scene options: {e}")))?;
    let intrinsics = c.intrinsics()?;
    let spec = ScenesSpec {
        scene,
        sensor: c.sensor(),
        intrinsics,
        min_visible_px: c.min_visible_px(),
        seed: c.seed,
    };
    let frames = py.detach(|| {
        (0..count)
            .map(|i| spec.frame(i))
            .collect::<Result<Vec<_>, _>>()
    });
    let frames = frames.map_err(from_error)?;
    frames
        .into_iter()
        .enumerate()
        .map(|(i, f)| sim_frame(py, f, intrinsics, i as u64, 0.0))
        .collect()
}

/// One approach sequence (``exograsp sim approach --object OBJECT``, sequence
/// ``seq_000_OBJECT``): the wrist camera moving toward ``object`` with hand tremor, frames
/// named ``frame_NNNN`` with the sequence's clock.
#[pyfunction]
#[pyo3(signature = (object="banana", seed=0, frames=None, fps=10.0, width=640, height=480,
    protocol="approach", distractors=(0, 0), objects=None, object_set="all",
    grasp_range_mm=400.0, approached_not_nearest=false, noise=true, wall=false,
    min_visible_px=None))]
#[allow(clippy::too_many_arguments)] // one per keyword of the Python signature
fn approach(
    py: Python<'_>,
    object: &str,
    seed: u64,
    frames: Option<usize>,
    fps: f64,
    width: u32,
    height: u32,
    protocol: &str,
    distractors: (usize, usize),
    objects: Option<&str>,
    object_set: &str,
    grasp_range_mm: f64,
    approached_not_nearest: bool,
    noise: bool,
    wall: bool,
    min_visible_px: Option<usize>,
) -> PyResult<Vec<PyFrame>> {
    let c = Common {
        seed,
        width,
        height,
        objects,
        object_set,
        noise,
        wall,
        min_visible_px,
    };
    let protocol: Protocol = protocol.parse().map_err(|e| named("protocol", e))?;
    if frames.is_some() && protocol != Protocol::Approach {
        return Err(invalid(format!(
            "frames: applies to protocol=\"approach\" only; a {protocol} sequence's length \
             follows from its durations and fps"
        )));
    }
    let approached = object_by_name(object).map_err(|e| named("object", e))?;
    let approach = ApproachConfig {
        protocol,
        approached_not_nearest,
        frames: frames.unwrap_or(ApproachConfig::default().frames),
        fps,
        grasp_range_mm,
        distractors,
        ..ApproachConfig::default()
    };
    approach
        .validate()
        .map_err(|e| named("approach options", e))?;
    let intrinsics = c.intrinsics()?;
    let spec = ApproachSpec {
        scene: SceneConfig {
            pool: c.pool()?,
            min_objects: 1,
            wall: c.wall,
            ..SceneConfig::default()
        },
        approach,
        sensor: c.sensor(),
        intrinsics,
        min_visible_px: c.min_visible_px(),
        seed: c.seed,
        approached: vec![approached],
    };
    let rendered = py.detach(|| {
        let seq = spec.sequence(0)?;
        (0..seq.poses.len())
            .map(|i| {
                let t = seq.times_s.get(i).copied().unwrap_or(i as f64 / fps);
                spec.frame(0, &seq, i).map(|f| (f, t))
            })
            .collect::<Result<Vec<_>, SimError>>()
    });
    let rendered = rendered.map_err(from_error)?;
    rendered
        .into_iter()
        .enumerate()
        .map(|(i, (f, t))| sim_frame(py, f, intrinsics, i as u64, t))
        .collect()
}

/// The simulator's 15 objects: name, set (seen / unseen) and grasp type.
#[pyfunction]
fn objects() -> Vec<(String, String, String)> {
    exograsp_sim::CATALOGUE
        .iter()
        .map(|o| {
            (
                o.name.to_string(),
                format!("{:?}", o.category).to_lowercase(),
                format!("{:?}", o.grasp).to_lowercase(),
            )
        })
        .collect()
}

/// Adds `_sim_scenes`, `_sim_approach`, `_sim_objects` (wrapped by `exograsp.sim`).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("_sim_scenes", wrap_pyfunction!(scenes, py)?)?;
    m.add("_sim_approach", wrap_pyfunction!(approach, py)?)?;
    m.add("_sim_objects", wrap_pyfunction!(objects, py)?)?;
    Ok(())
}
