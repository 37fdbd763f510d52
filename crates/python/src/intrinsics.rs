//! `exograsp.Intrinsics`: the pinhole intrinsics Φ (eq. 2) of a depth image, with the depth unit
//! and invalid raw values an intrinsics file may give, from any form `exograsp detect` accepts.

use std::path::{Path, PathBuf};

use exograsp_core::Intrinsics;
use exograsp_io::intrinsics::{IntrinsicsEntry, IntrinsicsFile};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{from_error, invalid};

/// Pinhole intrinsics Φ (eq. 2) of a depth image, in pixels.
///
/// ``Intrinsics(fx, fy, cx, cy, width, height, depth_unit_m=None)``, or from the JSON forms
/// ``exograsp detect --intrinsics`` reads (RealSense ``rs2_intrinsics``, Open3D
/// ``PinholeCameraIntrinsic``, UOIS ``camera_params.json``, a plain ``cx``/``cy`` object or the
/// project's array of per-file entries): ``Intrinsics.from_file(path)``,
/// ``Intrinsics.from_json(text)``, ``Intrinsics.from_dict(d)``.
///
/// ``depth_unit_m`` (metres per raw depth unit), when given, is the unit
/// ``Detector.detect`` uses for ``uint16`` depth unless ``depth_unit=`` is passed;
/// ``invalid`` lists raw values besides 0 that mean "no depth".
#[pyclass(name = "Intrinsics", module = "exograsp", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct PyIntrinsics {
    pub entry: IntrinsicsEntry,
}

impl PyIntrinsics {
    /// Wraps a parsed entry (of a file or a source).
    pub fn from_entry(entry: IntrinsicsEntry) -> Self {
        Self { entry }
    }

    /// Intrinsics of a source's frame, with its depth unit.
    pub fn of_frame(intrinsics: Intrinsics, depth_unit_m: f64) -> Self {
        Self::from_entry(IntrinsicsEntry {
            files: None,
            intrinsics,
            depth_unit_m: Some(depth_unit_m),
            invalid: Vec::new(),
            has_distortion: false,
            camera: None,
        })
    }
}

/// The entry of `file` for `frame` (a file name matched against the entries' `files` globs); with
/// no frame, the only entry.
fn select(file: IntrinsicsFile, frame: Option<&str>) -> PyResult<PyIntrinsics> {
    if let Some(f) = frame {
        return file
            .entry_for(Path::new(f))
            .map(|e| PyIntrinsics::from_entry(e.clone()))
            .map_err(from_error);
    }
    let n = file.entries.len();
    let mut entries = file.entries;
    match entries.pop() {
        Some(e) if n == 1 => Ok(PyIntrinsics::from_entry(e)),
        _ => Err(invalid(format!(
            "{}: {n} intrinsics entries (files {}); pass frame=NAME to choose the one for a frame",
            file.path.display(),
            entries
                .iter()
                .map(|e| format!("\"{}\"", e.files.as_deref().unwrap_or("*")))
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

#[pymethods]
impl PyIntrinsics {
    #[new]
    #[pyo3(signature = (fx, fy, cx, cy, width, height, depth_unit_m=None))]
    fn new(
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        width: u32,
        height: u32,
        depth_unit_m: Option<f64>,
    ) -> PyResult<Self> {
        let intrinsics = Intrinsics {
            width,
            height,
            fx,
            fy,
            cx,
            cy,
        };
        intrinsics.validate().map_err(from_error)?;
        if let Some(u) = depth_unit_m {
            if !(u.is_finite() && u > 0.0) {
                return Err(invalid(format!(
                    "depth_unit_m: expected metres per depth unit (> 0), got {u}"
                )));
            }
        }
        Ok(Self::from_entry(IntrinsicsEntry {
            files: None,
            intrinsics,
            depth_unit_m,
            invalid: Vec::new(),
            has_distortion: false,
            camera: None,
        }))
    }

    /// Reads an intrinsics JSON file in any form ``exograsp detect --intrinsics`` accepts; for
    /// the project's array of per-file entries, ``frame`` (a depth file name) picks the entry.
    #[staticmethod]
    #[pyo3(signature = (path, frame=None))]
    fn from_file(path: PathBuf, frame: Option<&str>) -> PyResult<Self> {
        let file = exograsp_io::read_intrinsics(&path).map_err(from_error)?;
        select(file, frame)
    }

    /// Parses intrinsics JSON text (see ``from_file``).
    #[staticmethod]
    #[pyo3(signature = (text, frame=None))]
    fn from_json(text: &str, frame: Option<&str>) -> PyResult<Self> {
        let file = IntrinsicsFile::parse("<json>", text).map_err(from_error)?;
        select(file, frame)
    }

    /// Intrinsics from a dict (or list of dicts) in one of the JSON forms (see ``from_file``),
    /// e.g. ``{"width": 640, "height": 480, "fx": 615.0, "fy": 615.0, "cx": 320.0, "cy": 240.0}``.
    #[staticmethod]
    #[pyo3(signature = (d, frame=None))]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>, frame: Option<&str>) -> PyResult<Self> {
        let text: String = py
            .import("json")?
            .call_method1("dumps", (d,))
            .map_err(|e| invalid(format!("intrinsics dict: not JSON-serialisable: {e}")))?
            .extract()?;
        let file = IntrinsicsFile::parse("<dict>", &text).map_err(from_error)?;
        select(file, frame)
    }

    /// Image width, px.
    #[getter]
    fn width(&self) -> u32 {
        self.entry.intrinsics.width
    }
    /// Image height, px.
    #[getter]
    fn height(&self) -> u32 {
        self.entry.intrinsics.height
    }
    /// Focal length along u, px.
    #[getter]
    fn fx(&self) -> f64 {
        self.entry.intrinsics.fx
    }
    /// Focal length along v, px.
    #[getter]
    fn fy(&self) -> f64 {
        self.entry.intrinsics.fy
    }
    /// Principal point u (RealSense ``ppx``), px.
    #[getter]
    fn cx(&self) -> f64 {
        self.entry.intrinsics.cx
    }
    /// Principal point v (RealSense ``ppy``), px.
    #[getter]
    fn cy(&self) -> f64 {
        self.entry.intrinsics.cy
    }
    /// Metres per raw depth unit, if the intrinsics give one.
    #[getter]
    fn depth_unit_m(&self) -> Option<f64> {
        self.entry.depth_unit_m
    }
    /// Raw depth values besides 0 that mean "no depth".
    #[getter]
    fn invalid(&self) -> Vec<u16> {
        self.entry.invalid.clone()
    }

    /// The same camera at another image size (intrinsics scaled with the size).
    fn scaled_to(&self, width: u32, height: u32) -> PyResult<Self> {
        if width == 0 || height == 0 {
            return Err(invalid(format!(
                "scaled_to: expected a size > 0, got {width}x{height}"
            )));
        }
        let mut entry = self.entry.clone();
        entry.intrinsics = entry.intrinsics.scaled_to(width, height);
        Ok(Self::from_entry(entry))
    }

    /// ``{"width", "height", "fx", "fy", "cx", "cy", "depth_unit_m", "invalid"}`` (the plain
    /// form ``from_dict`` reads back).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let i = &self.entry.intrinsics;
        let d = PyDict::new(py);
        d.set_item("width", i.width)?;
        d.set_item("height", i.height)?;
        d.set_item("fx", i.fx)?;
        d.set_item("fy", i.fy)?;
        d.set_item("cx", i.cx)?;
        d.set_item("cy", i.cy)?;
        if let Some(u) = self.entry.depth_unit_m {
            d.set_item("depth_unit_m", u)?;
        }
        if !self.entry.invalid.is_empty() {
            d.set_item("invalid", self.entry.invalid.clone())?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let i = &self.entry.intrinsics;
        let unit = self
            .entry
            .depth_unit_m
            .map(|u| format!(", depth_unit_m={u}"))
            .unwrap_or_default();
        format!(
            "Intrinsics(fx={}, fy={}, cx={}, cy={}, width={}, height={}{unit})",
            i.fx, i.fy, i.cx, i.cy, i.width, i.height
        )
    }
}
