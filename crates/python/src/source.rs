//! `exograsp.open(spec)`: every `--source` spec as an iterator of frames, and
//! `exograsp.load_frame(path)`: one depth file as `exograsp detect` reads it.

use std::path::{Path, PathBuf};

use exograsp_core::DetectConfig;
use exograsp_io::source::{DepthSource, Frame};
use exograsp_io::IoError;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::errors::{err, from_error, invalid, Kind};
use crate::intrinsics::PyIntrinsics;

/// One depth frame: ``depth`` (a ``uint16`` (height, width) array of raw units),
/// ``intrinsics`` (with ``depth_unit_m``, so ``Detector.detect(f.depth, f.intrinsics)`` uses the
/// frame's unit), ``timestamp_s`` on the source's clock, ``frame_number`` as the source counts,
/// ``origin`` (file path, ``bag:FILE#12``, …). Frames of the simulator also carry ``truth``.
#[pyclass(name = "Frame", module = "exograsp", frozen, get_all)]
pub struct PyFrame {
    /// Raw depth values, ``uint16`` (height, width); 0 = no depth.
    pub depth: Py<PyArray2<u16>>,
    /// Intrinsics of the depth image, with its unit.
    pub intrinsics: Py<PyIntrinsics>,
    /// Metres per raw depth unit.
    pub depth_unit_m: f64,
    /// Capture time, s, on the source's own clock.
    pub timestamp_s: f64,
    /// Frame number as the source counts it.
    pub frame_number: u64,
    /// Where the frame came from (the ``frame`` of ``exograsp detect``'s JSON).
    pub origin: String,
    /// Ground truth of a simulated frame (a dict), else ``None``.
    pub truth: Option<Py<PyAny>>,
}

#[pymethods]
impl PyFrame {
    fn __repr__(&self) -> String {
        let i = self.intrinsics.get().entry.intrinsics;
        format!(
            "Frame(origin={:?}, {}x{}, depth_unit_m={}, timestamp_s={}, frame_number={})",
            self.origin, i.width, i.height, self.depth_unit_m, self.timestamp_s, self.frame_number
        )
    }
}

/// A frame of the Rust side as a Python `Frame` (the depth buffer is moved, not copied).
pub fn py_frame(py: Python<'_>, f: Frame, truth: Option<Py<PyAny>>) -> PyResult<PyFrame> {
    let (w, h) = (f.depth.width as usize, f.depth.height as usize);
    let unit = f.depth.depth_unit_m;
    let depth = Array2::from_shape_vec((h, w), f.depth.data)
        .map_err(|e| err(Kind::Error, format!("{}: {e}", f.origin)))?
        .into_pyarray(py)
        .unbind();
    Ok(PyFrame {
        depth,
        intrinsics: Py::new(py, PyIntrinsics::of_frame(f.intrinsics, unit))?,
        depth_unit_m: unit,
        timestamp_s: f.timestamp_s,
        frame_number: f.frame_number,
        origin: f.origin,
        truth,
    })
}

/// A stream of depth frames from a ``--source`` spec (``exograsp.open``): iterate it for
/// ``Frame`` s; use it in a ``with`` block (or call ``close()``) to release the file or camera.
///
/// A frame the source cannot read raises ``exograsp.Error`` with the CLI's message; when the
/// source can go on (a bad file in a folder) the next iteration continues, otherwise the stream
/// ends.
#[pyclass(name = "Source", module = "exograsp", unsendable)]
pub struct PySource {
    spec: String,
    source: Option<Box<dyn DepthSource>>,
}

#[pymethods]
impl PySource {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<Option<PyFrame>> {
        let Some(src) = self.source.as_mut() else {
            return Ok(None);
        };
        match src.next_frame() {
            Ok(Some(f)) => py_frame(py, f, None).map(Some),
            Ok(None) => {
                self.source = None;
                Ok(None)
            }
            Err(e) => {
                if !e.recoverable {
                    self.source = None;
                }
                Err(err(Kind::Error, e.to_string()))
            }
        }
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&mut self, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.source = None;
        false
    }

    /// Releases the file or camera; iteration ends.
    fn close(&mut self) {
        self.source = None;
    }

    /// Nominal frame rate of the source, Hz, if it has one.
    #[getter]
    fn nominal_fps(&self) -> Option<f64> {
        self.source.as_ref().and_then(|s| s.nominal_fps())
    }

    /// Whether ``close()`` was called or the stream ended.
    #[getter]
    fn closed(&self) -> bool {
        self.source.is_none()
    }

    fn __repr__(&self) -> String {
        format!("exograsp.open({:?})", self.spec)
    }
}

/// The file or folder a spec names, for telling a missing path from other errors.
fn spec_path(spec: &str) -> Option<PathBuf> {
    for prefix in ["bag:", "realsense-bag:", "dir:"] {
        if let Some(rest) = spec.strip_prefix(prefix) {
            let path = rest.split_once('?').map_or(rest, |(p, _)| p);
            return Some(PathBuf::from(path));
        }
    }
    let known = ["sim:", "realsense"];
    (!known.iter().any(|k| spec.starts_with(k))).then(|| PathBuf::from(spec))
}

/// Opens a ``--source`` spec as ``exograsp detect --source`` does: ``bag:FILE`` (RealSense
/// ``.bag`` / ``.db3``), ``dir:PATH`` (a frame folder, with ``timestamps.txt`` if it has one),
/// ``sim:approach[:OBJECT][?seed=N&frames=N&fps=F&size=WxH&dwell_s=S]`` (the simulator) and,
/// in a build with RealSense support, ``realsense[:SERIAL][?OPTIONS]`` /
/// ``realsense-bag:FILE``. Returns a ``Source`` (an iterator of ``Frame``, and a context
/// manager).
///
/// Raises ``NotFoundError`` (a ``FileNotFoundError``) for a missing file or folder and
/// ``InvalidInputError`` (a ``ValueError``) for a spec it cannot read.
#[pyfunction]
pub fn open(spec: &str) -> PyResult<PySource> {
    let sim = exograsp_runtime::source::SimSpec {
        min_target_px: exograsp_sim::min_target_px(&DetectConfig::default()),
        ..Default::default()
    };
    match exograsp_runtime::source::open(spec, &sim) {
        Ok(source) => Ok(PySource {
            spec: spec.to_string(),
            source: Some(source),
        }),
        Err(e) => {
            let missing = spec_path(spec).is_some_and(|p| !p.exists());
            let kind = if missing {
                Kind::NotFound
            } else {
                Kind::InvalidInput
            };
            Err(err(kind, e.to_string()))
        }
    }
}

/// Reads one depth file (16-bit PNG or ``.npy``) as ``exograsp detect FILE`` does: intrinsics
/// from ``intrinsics`` (a JSON file) or found beside the frame (``NAME.json``,
/// ``intrinsics.json``), the depth unit from ``depth_unit``, else the intrinsics, else the
/// file's own, else 0.001 m; raw values the intrinsics list as invalid become 0. Float
/// ``.npy`` depth is quantised as the CLI does.
#[pyfunction]
#[pyo3(signature = (path, intrinsics=None, depth_unit=None))]
pub fn load_frame(
    py: Python<'_>,
    path: PathBuf,
    intrinsics: Option<PathBuf>,
    depth_unit: Option<f64>,
) -> PyResult<PyFrame> {
    if let Some(u) = depth_unit {
        if !(u.is_finite() && u > 0.0) {
            return Err(invalid(format!(
                "depth_unit: expected metres per depth unit (> 0), got {u}"
            )));
        }
    }
    let given = match &intrinsics {
        Some(p) => Some(exograsp_io::read_intrinsics(p).map_err(from_error)?),
        None => None,
    };
    if let Err(source) = std::fs::metadata(&path) {
        return Err(from_error(IoError::Read { path, source }));
    }
    let (depth, intr) =
        exograsp_runtime::detect::load_frame(given.as_ref(), &path, depth_unit).map_err(invalid)?;
    let origin = path_text(&path);
    py_frame(
        py,
        Frame {
            depth,
            intrinsics: intr,
            color: None,
            frame_number: 0,
            timestamp_s: 0.0,
            origin,
        },
        None,
    )
}

fn path_text(p: &Path) -> String {
    p.display().to_string()
}
