//! `exograsp.eval`: the accuracy evaluation of `exograsp eval accuracy` on labelled sets, with
//! the report the CLI writes with `--out FILE`.

use std::path::PathBuf;

use exograsp_core::Detector;
use exograsp_eval::loader::load_set;
use exograsp_eval::report::{accuracy_json, AccuracyRun};
use exograsp_eval::{evaluate_accuracy, LabelsOption, LoadOptions, ScoreConfig};
use exograsp_runtime::detect::WallClock;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::json_to_py;
use crate::detector::config_overrides;
use crate::errors::{from_anyhow, from_error, invalid, resolve_detector};

/// Target accuracy (eq. 14 target IoU ≥ ``iou``), plane IoU, instance recall, over-/under-
/// segmentation and timing over labelled sets (folders of ``NAME_depth.png`` +
/// ``NAME_label.png`` [+ ``NAME_gt.json``], e.g. written by ``exograsp sim scenes``), as
/// ``exograsp eval accuracy DIR... --format json`` reports it: ``{"command", "score", "runs":
/// [{"settings", "overrides", "config", "sets": [{"dir", "labels", "report"}]}]}``.
///
/// ``config`` / ``preset`` / ``overrides`` choose the detector as for ``Detector``; ``labels``
/// is ``"auto"``, ``"sim"`` or ``"mosd"``; the other keywords are the CLI's flags.
#[pyfunction]
#[pyo3(signature = (dirs, config=None, preset=None, labels="auto", intrinsics=None,
    depth_unit=None, iou=0.5, coverage=0.1, min_object_px=480, min_target_px=None, **overrides))]
#[allow(clippy::too_many_arguments)] // one per keyword of the Python signature
fn accuracy(
    py: Python<'_>,
    dirs: &Bound<'_, PyAny>,
    config: Option<&Bound<'_, PyAny>>,
    preset: Option<&str>,
    labels: &str,
    intrinsics: Option<PathBuf>,
    depth_unit: Option<f64>,
    iou: f64,
    coverage: f64,
    min_object_px: usize,
    min_target_px: Option<usize>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<Py<PyAny>> {
    let dirs: Vec<PathBuf> = match dirs.extract::<PathBuf>() {
        Ok(one) => vec![one],
        Err(_) => dirs.extract().map_err(|_| {
            invalid("dirs: expected a folder or a list of folders of labelled frames")
        })?,
    };
    if dirs.is_empty() {
        return Err(invalid("dirs: expected at least one folder"));
    }
    let labels: LabelsOption = labels
        .parse()
        .map_err(|e: String| invalid(format!("labels: {e}")))?;
    if let Some(u) = depth_unit {
        if !(u.is_finite() && u > 0.0) {
            return Err(invalid(format!(
                "depth_unit: expected metres per depth unit (> 0), got {u}"
            )));
        }
    }
    let (file, set) = config_overrides(config, preset, overrides)?;
    let cfg = resolve_detector(file, preset, set.clone())?;
    let score = ScoreConfig {
        iou_threshold: iou,
        coverage,
        min_object_px,
        min_target_px,
    };
    score
        .validate()
        .map_err(|e| invalid(format!("iou/coverage: {e}")))?;
    let opts = LoadOptions {
        labels,
        intrinsics: match &intrinsics {
            Some(p) => Some(exograsp_io::read_intrinsics(p).map_err(from_error)?),
            None => None,
        },
        depth_unit_m: depth_unit,
    };
    for d in &dirs {
        if let Err(source) = std::fs::metadata(d) {
            return Err(from_error(exograsp_io::IoError::Read {
                path: d.clone(),
                source,
            }));
        }
    }
    let result = py.detach(|| -> anyhow::Result<serde_json::Value> {
        let mut det = Detector::new(cfg.clone())?;
        let mut clock = WallClock::start();
        let mut reports = Vec::new();
        for d in &dirs {
            let (conv, frames) = load_set(d, &opts)?;
            let r = evaluate_accuracy(&frames, &mut det, &mut clock, &score)?;
            reports.push((d.display().to_string(), conv.name(), r));
        }
        let label = if set.is_empty() {
            "defaults".to_string()
        } else {
            set.join(" ")
        };
        let run = AccuracyRun {
            settings: &label,
            overrides: &set,
            config: &cfg,
            sets: reports.iter().map(|(d, c, r)| (d.clone(), *c, r)).collect(),
        };
        Ok(accuracy_json(&score, &[run]))
    });
    let report = result.map_err(|e| from_anyhow(&e))?;
    Ok(json_to_py(py, &report)?.unbind())
}

/// Adds `_eval_accuracy` (wrapped by `exograsp.eval`).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("_eval_accuracy", wrap_pyfunction!(accuracy, m.py())?)?;
    Ok(())
}
