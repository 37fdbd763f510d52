//! `exograsp.Detector` and `exograsp.Detection`: Algorithm 1 on a NumPy depth array.

use std::path::PathBuf;
use std::sync::Mutex;

use exograsp_core::{
    Cluster, DepthImage, DepthView, DetectConfig, Detection, Detector, Edge, PlaneFit, Target,
};
use exograsp_io::depth::DEFAULT_DEPTH_UNIT_M;
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray2, PyArrayDescrMethods, PyReadonlyArray2, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use exograsp_runtime::detect::WallClock;

use crate::convert::{json_to_py, py_to_toml};
use crate::errors::{err, from_anyhow, from_error, invalid, resolve_detector, Kind};
use crate::intrinsics::PyIntrinsics;

/// The detector presets (the CLI's `--preset`): ``[(name, [overrides as --set KEY=VALUE])]``.
#[pyfunction]
pub fn presets() -> Vec<(String, Vec<String>)> {
    DetectConfig::PRESETS
        .iter()
        .map(|(n, _)| {
            let keys = DetectConfig::preset_overrides(n).unwrap_or(&[]);
            (n.to_string(), keys.iter().map(|s| s.to_string()).collect())
        })
        .collect()
}

/// The top-level keys of [`DetectConfig`] that are sections (`prosac`, `cloud`, …): a keyword
/// `prosac_tau_mm` means `prosac.tau_mm`.
fn sections() -> Vec<String> {
    match toml::Table::try_from(DetectConfig::default()) {
        Ok(t) => t
            .iter()
            .filter(|(_, v)| v.is_table())
            .map(|(k, _)| k.clone())
            .collect(),
        Err(_) => Vec::new(),
    }
}

/// A keyword or dict key as the dotted key of `--set`: `prosac_tau_mm` → `prosac.tau_mm`;
/// dotted keys and top-level keys (`min_valid_points`) stay as they are.
fn dotted_key(key: &str, sections: &[String]) -> String {
    if key.contains('.') {
        return key.to_string();
    }
    for s in sections {
        if let Some(rest) = key
            .strip_prefix(s.as_str())
            .and_then(|r| r.strip_prefix('_'))
        {
            return format!("{s}.{rest}");
        }
    }
    key.to_string()
}

/// Appends the overrides a (possibly nested) dict stands for: `{"prosac": {"tau_mm": 8}}`,
/// `{"prosac.tau_mm": 8}` and `{"prosac_tau_mm": 8}` all give `prosac.tau_mm=8`.
fn dict_overrides(
    prefix: &str,
    d: &Bound<'_, PyDict>,
    sections: &[String],
    out: &mut Vec<String>,
) -> PyResult<()> {
    for (k, v) in d.iter() {
        let Ok(k) = k.extract::<String>() else {
            return Err(invalid(format!(
                "config: keys must be str, got {}",
                k.repr()?
            )));
        };
        let key = if prefix.is_empty() {
            dotted_key(&k, sections)
        } else {
            format!("{prefix}.{k}")
        };
        match v.cast::<PyDict>() {
            Ok(sub) => dict_overrides(&key, sub, sections, out)?,
            Err(_) => out.push(format!("{key}={}", py_to_toml(&key, &v)?)),
        }
    }
    Ok(())
}

/// The TOML file and the `--set` overrides that `config` and keyword `overrides` stand for
/// (see [`PyDetector`]): the dict's keys, then the keywords. A `preset` is checked here and
/// applied under the file, as the CLI's `--preset` is.
pub fn config_overrides(
    config: Option<&Bound<'_, PyAny>>,
    preset: Option<&str>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Option<PathBuf>, Vec<String>)> {
    let sections = sections();
    let mut set: Vec<String> = Vec::new();
    if let Some(name) = preset {
        DetectConfig::preset_overrides(name).map_err(|e| invalid(format!("preset: {e}")))?;
    }
    let mut file: Option<PathBuf> = None;
    if let Some(c) = config {
        if let Ok(d) = c.cast::<PyDict>() {
            dict_overrides("", d, &sections, &mut set)?;
        } else if let Ok(p) = c.extract::<PathBuf>() {
            file = Some(p);
        } else {
            return Err(invalid(format!(
                "config: expected a TOML file path or a dict, got {}",
                type_name(c)
            )));
        }
    }
    if let Some(kw) = overrides {
        dict_overrides("", kw, &sections, &mut set)?;
    }
    Ok((file, set))
}

/// The detector and the buffers of its last frame, behind one lock: calls on one `Detector`
/// from several threads take turns, detectors of their own run in parallel.
struct State {
    detector: Detector,
    /// Float depth quantised to raw units, or `uint16` depth with `invalid` values masked.
    scratch: Vec<u16>,
}

/// Algorithm 1 of the paper: depth frame → point cloud (eq. 3) → PROSAC table plane (eq. 6–9) →
/// DBSCAN objects → PCA, scene graph and target (eq. 14) → control state (eq. 15).
///
/// ``Detector(config=None, preset=None, **overrides)``: ``config`` is a TOML file (the sections
/// of ``exograsp detect --config``) or a dict (nested ``{"prosac": {"tau_mm": 8}}`` or dotted
/// ``{"prosac.tau_mm": 8}``); ``preset`` one of ``exograsp.presets()`` (``"default"``,
/// ``"paper"``: Algorithm 1 as written, ``"exact"``: no downsampling), as the CLI's
/// ``--preset``; ``overrides`` are ``--set`` keys with ``_`` after the section,
/// e.g. ``prosac_tau_mm=8``, ``target_rule="optical_axis"``, ``min_valid_points=500``. The
/// preset's keys come first, the file's over them, then the dict's, then the keywords. Bad values
/// raise ``InvalidInputError`` (a ``ValueError``) naming the key.
///
/// A detector reuses its buffers from frame to frame; use one per thread (``detect`` releases
/// the GIL, so threads run in parallel).
#[pyclass(name = "Detector", module = "exograsp", frozen)]
pub struct PyDetector {
    state: Mutex<State>,
    config: DetectConfig,
}

/// Depth given to `detect`, borrowed from its NumPy array.
enum DepthArg<'py> {
    U16(PyReadonlyArray2<'py, u16>),
    F32(PyReadonlyArray2<'py, f32>),
    F64(PyReadonlyArray2<'py, f64>),
}

const DEPTH_DTYPES: &str =
    "uint16 (raw depth units) or float32 / float64 (metres, NaN or 0 = no depth)";

/// Checks `depth` is a 2-D, C-contiguous array of a depth dtype, and borrows it without copying.
fn depth_arg<'py>(depth: &Bound<'py, PyAny>) -> PyResult<DepthArg<'py>> {
    let arr = depth.cast::<PyUntypedArray>().map_err(|_| {
        invalid(format!(
            "depth: expected a 2-D numpy.ndarray of {DEPTH_DTYPES}, got {}",
            type_name(depth)
        ))
    })?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 {
        return Err(invalid(format!(
            "depth: expected a 2-D array (height, width), got a {}-D array of shape {}",
            shape.len(),
            shape_text(&shape)
        )));
    }
    if !arr.is_c_contiguous() {
        return Err(invalid(format!(
            "depth: expected a C-contiguous array (read in place, without a copy), got one of \
             shape {} with strides {:?} bytes; pass numpy.ascontiguousarray(depth)",
            shape_text(&shape),
            arr.strides()
        )));
    }
    let py = depth.py();
    let dtype = arr.dtype();
    let arg = if dtype.is_equiv_to(&numpy::dtype::<u16>(py)) {
        DepthArg::U16(depth.extract()?)
    } else if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
        DepthArg::F32(depth.extract()?)
    } else if dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        DepthArg::F64(depth.extract()?)
    } else {
        return Err(invalid(format!(
            "depth: expected dtype {DEPTH_DTYPES}, got {} (convert with depth.astype(numpy.uint16) \
             for raw units)",
            dtype.str()?
        )));
    };
    Ok(arg)
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "an unknown type".into())
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The intrinsics argument: an `Intrinsics`, or a dict in one of its JSON forms.
fn intrinsics_arg(v: &Bound<'_, PyAny>) -> PyResult<PyIntrinsics> {
    if let Ok(i) = v.cast::<PyIntrinsics>() {
        return Ok(i.get().clone());
    }
    if v.cast::<PyDict>().is_ok() {
        let cls = v.py().get_type::<PyIntrinsics>();
        let obj = cls.call_method1("from_dict", (v,))?;
        return Ok(obj.cast::<PyIntrinsics>()?.get().clone());
    }
    Err(invalid(format!(
        "intrinsics: expected an exograsp.Intrinsics or a dict, got {}",
        type_name(v)
    )))
}

/// What one `detect` call gives back besides the detection.
struct Extras {
    labels: Option<Vec<u16>>,
    points: Option<Vec<f32>>,
}

impl State {
    /// Quantises / masks `depth` as `exograsp detect` does for a file, then runs Algorithm 1.
    fn run_sized(
        &mut self,
        depth: Borrowed<'_>,
        width: usize,
        height: usize,
        intrinsics: &PyIntrinsics,
        depth_unit: Option<f64>,
        want: (bool, bool),
    ) -> anyhow::Result<(Detection, Extras)> {
        let (width, height) = (width as u32, height as u32);
        let unit = depth_unit.or(intrinsics.entry.depth_unit_m);
        let invalid = intrinsics.entry.invalid.iter().any(|&v| v != 0);
        let mut scratch = std::mem::take(&mut self.scratch);
        let view_unit = match depth {
            Borrowed::U16(data) => {
                let unit = unit.unwrap_or(DEFAULT_DEPTH_UNIT_M);
                if invalid {
                    scratch.clear();
                    scratch.extend_from_slice(data);
                }
                unit
            }
            Borrowed::F32(data) => {
                let q =
                    exograsp_io::npy::quantise_depth_m(data.iter().map(|&z| f64::from(z)), unit)
                        .map_err(|e| anyhow::anyhow!("depth: {e}"))?;
                scratch = q.data;
                q.depth_unit_m
            }
            Borrowed::F64(data) => {
                let q = exograsp_io::npy::quantise_depth_m(data.iter().copied(), unit)
                    .map_err(|e| anyhow::anyhow!("depth: {e}"))?;
                scratch = q.data;
                q.depth_unit_m
            }
        };
        let owned = !matches!(depth, Borrowed::U16(_)) || invalid;
        if owned && invalid {
            let mut image = DepthImage {
                width,
                height,
                depth_unit_m: view_unit,
                data: scratch,
            };
            intrinsics.entry.mask_invalid(&mut image);
            scratch = image.data;
        }
        let data: &[u16] = match depth {
            Borrowed::U16(data) if !owned => data,
            _ => &scratch,
        };
        let result = (|| {
            let view = DepthView::new(width, height, view_unit, data)?;
            let mut clock = WallClock::start();
            let d = self
                .detector
                .detect(view, &intrinsics.entry.intrinsics, &mut clock)?;
            let labels = want.0.then(|| {
                let mut out = Vec::new();
                self.detector.label_image(view, &mut out);
                out
            });
            let points = want.1.then(|| {
                let c = self.detector.cloud();
                let mut out = Vec::with_capacity(3 * c.x.len());
                for i in 0..c.x.len() {
                    out.extend_from_slice(&[c.x[i], c.y[i], c.z[i]]);
                }
                out
            });
            Ok::<_, exograsp_core::CoreError>((d, Extras { labels, points }))
        })();
        self.scratch = scratch;
        Ok(result?)
    }
}

/// Depth values borrowed for the time the GIL is released.
#[derive(Clone, Copy)]
enum Borrowed<'a> {
    U16(&'a [u16]),
    F32(&'a [f32]),
    F64(&'a [f64]),
}

#[pymethods]
impl PyDetector {
    #[new]
    #[pyo3(signature = (config=None, preset=None, **overrides))]
    fn new(
        config: Option<&Bound<'_, PyAny>>,
        preset: Option<&str>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let (file, set) = config_overrides(config, preset, overrides)?;
        let cfg = resolve_detector(file, preset, set)?;
        let detector = Detector::new(cfg.clone()).map_err(from_error)?;
        Ok(Self {
            state: Mutex::new(State {
                detector,
                scratch: Vec::new(),
            }),
            config: cfg,
        })
    }

    /// Runs Algorithm 1 on one depth frame.
    ///
    /// ``depth``: a 2-D ``(height, width)`` C-contiguous NumPy array, ``uint16`` raw units or
    /// ``float32`` / ``float64`` metres (NaN, ±inf and values ≤ 0 = no depth; quantised as
    /// ``exograsp detect`` quantises a float ``.npy``), read in place. ``intrinsics``: an
    /// ``Intrinsics`` (or a dict in one of its forms) for an image of that size.
    /// ``depth_unit``: metres per raw unit, overriding ``intrinsics.depth_unit_m`` (default
    /// 0.001); for float depth, the quantisation unit. ``frame`` names the frame in
    /// ``Detection.to_dict()``. ``labels=True`` / ``points=True`` keep the label image and the
    /// point cloud for ``Detection.labels()`` / ``Detection.points()``.
    ///
    /// Raises ``InvalidInputError`` (a ``ValueError``) for a wrong dtype, a non-2-D or
    /// non-contiguous array, intrinsics of another size, or a bad depth unit.
    #[pyo3(signature = (depth, intrinsics, depth_unit=None, *, frame=None, labels=false, points=false))]
    // One argument per parameter of the Python signature.
    #[allow(clippy::too_many_arguments)]
    fn detect(
        &self,
        py: Python<'_>,
        depth: &Bound<'_, PyAny>,
        intrinsics: &Bound<'_, PyAny>,
        depth_unit: Option<f64>,
        frame: Option<String>,
        labels: bool,
        points: bool,
    ) -> PyResult<PyDetection> {
        if let Some(u) = depth_unit {
            if !(u.is_finite() && u > 0.0) {
                return Err(invalid(format!(
                    "depth_unit: expected metres per depth unit (> 0), got {u}"
                )));
            }
        }
        let intr = intrinsics_arg(intrinsics)?;
        let arg = depth_arg(depth)?;
        let (height, width, borrowed) = match &arg {
            DepthArg::U16(a) => dims(a.shape(), Borrowed::U16(a.as_slice()?)),
            DepthArg::F32(a) => dims(a.shape(), Borrowed::F32(a.as_slice()?)),
            DepthArg::F64(a) => dims(a.shape(), Borrowed::F64(a.as_slice()?)),
        }?;
        let result = py.detach(|| {
            let mut state = self
                .state
                .lock()
                .map_err(|_| anyhow::anyhow!("the detector failed in an earlier call"))?;
            state.run_sized(borrowed, width, height, &intr, depth_unit, (labels, points))
        });
        let (detection, extras) = result.map_err(|e| from_anyhow(&e))?;
        let labels = match extras.labels {
            Some(l) => Some(array2(py, height, width, l)?.into_any().unbind()),
            None => None,
        };
        let points = match extras.points {
            Some(p) => {
                let n = p.len() / 3;
                Some(array2(py, n, 3, p)?.into_any().unbind())
            }
            None => None,
        };
        Ok(PyDetection {
            detection,
            frame,
            labels,
            points,
        })
    }

    /// The configuration in use, as the nested dict of its TOML sections.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.config)
            .map_err(|e| err(Kind::Error, format!("config: {e}")))?;
        json_to_py(py, &v)
    }

    /// The configuration as a TOML document (loadable with ``Detector(config=PATH)``).
    fn config_toml(&self) -> PyResult<String> {
        toml::to_string(&self.config).map_err(|e| err(Kind::Error, format!("config: {e}")))
    }

    fn __repr__(&self) -> String {
        "Detector(...)".into()
    }
}

fn dims<'a>(shape: &[usize], b: Borrowed<'a>) -> PyResult<(usize, usize, Borrowed<'a>)> {
    let (h, w) = (shape[0], shape[1]);
    if h > u32::MAX as usize || w > u32::MAX as usize {
        return Err(invalid(format!("depth: a {h}x{w} array is too large")));
    }
    Ok((h, w, b))
}

fn array2<'py, T: numpy::Element>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    data: Vec<T>,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    Array2::from_shape_vec((rows, cols), data)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| err(Kind::Error, format!("array of {rows}x{cols}: {e}")))
}

/// Everything Algorithm 1 says about one frame (``Detector.detect``).
///
/// ``status``: ``"ok"``, ``"no_plane"``, ``"no_objects"`` or ``"invalid_frame"``; ``reason``
/// says why it is not ``"ok"``. ``to_dict()`` is the JSON object ``exograsp detect`` prints for
/// the frame.
#[pyclass(name = "Detection", module = "exograsp", frozen)]
pub struct PyDetection {
    detection: Detection,
    frame: Option<String>,
    labels: Option<Py<PyAny>>,
    points: Option<Py<PyAny>>,
}

/// The table plane π* found by PROSAC (step 3): n·p + d = 0, mm, camera frame.
#[pyclass(name = "Plane", module = "exograsp", frozen, get_all)]
pub struct PyPlane {
    /// Unit normal (eq. 7), pointing to the camera side.
    normal: (f64, f64, f64),
    /// Offset D/‖(A, B, C)‖, mm (≥ 0: the camera's distance to the plane).
    d_mm: f64,
    /// Support I: points within ``prosac.tau_mm``.
    inliers: usize,
    /// Hypotheses drawn.
    iterations: usize,
}

/// One DBSCAN cluster with its PCA (step 6): a node of the scene graph G_t.
#[pyclass(name = "Cluster", module = "exograsp", frozen, get_all)]
pub struct PyCluster {
    /// Cluster id k (label 3 + k in ``Detection.labels()``).
    id: u32,
    /// Number of points.
    points: usize,
    /// PCA centroid, mm, camera frame.
    centroid_mm: (f64, f64, f64),
    /// Principal axes (unit vectors), largest variance first.
    axes: Vec<(f64, f64, f64)>,
    /// Covariance eigenvalues, mm², matching ``axes``.
    eigenvalues_mm2: (f64, f64, f64),
    /// Extent along each principal axis, mm.
    extent_mm: (f64, f64, f64),
    /// Pixel bounding box ``(u_min, v_min, u_max, v_max)``, inclusive.
    bbox_px: (u32, u32, u32, u32),
}

/// An edge of the scene graph G_t: the distance between two cluster centroids.
#[pyclass(name = "Edge", module = "exograsp", frozen, get_all)]
pub struct PyEdge {
    /// Cluster id of one end.
    a: u32,
    /// Cluster id of the other end (``b > a``).
    b: u32,
    /// Centroid distance, mm.
    distance_mm: f64,
}

/// The target of eq. 14.
#[pyclass(name = "Target", module = "exograsp", frozen, get_all)]
pub struct PyTarget {
    /// Cluster id.
    id: u32,
    /// Its centroid, mm.
    centroid_mm: (f64, f64, f64),
    /// Distance to the camera, mm.
    distance_mm: f64,
    /// z of the centroid, mm (eq. 15).
    z_mm: f64,
    /// Distance to the optical axis, mm.
    axis_distance_mm: f64,
}

fn t3(v: [f64; 3]) -> (f64, f64, f64) {
    (v[0], v[1], v[2])
}

fn plane(p: &PlaneFit) -> PyPlane {
    PyPlane {
        normal: t3(p.plane.normal),
        d_mm: p.plane.d_mm,
        inliers: p.inliers,
        iterations: p.iterations,
    }
}

fn cluster(c: &Cluster) -> PyCluster {
    PyCluster {
        id: c.id,
        points: c.points,
        centroid_mm: t3(c.centroid_mm),
        axes: c.axes.iter().map(|a| t3(*a)).collect(),
        eigenvalues_mm2: t3(c.eigenvalues_mm2),
        extent_mm: t3(c.extent_mm),
        bbox_px: (c.bbox_px[0], c.bbox_px[1], c.bbox_px[2], c.bbox_px[3]),
    }
}

fn edge(e: &Edge) -> PyEdge {
    PyEdge {
        a: e.a,
        b: e.b,
        distance_mm: e.distance_mm,
    }
}

fn target(t: &Target) -> PyTarget {
    PyTarget {
        id: t.id,
        centroid_mm: t3(t.centroid_mm),
        distance_mm: t.distance_mm,
        z_mm: t.z_mm,
        axis_distance_mm: t.axis_distance_mm,
    }
}

#[pymethods]
impl PyPlane {
    fn __repr__(&self) -> String {
        format!(
            "Plane(normal={:?}, d_mm={}, inliers={})",
            self.normal, self.d_mm, self.inliers
        )
    }
}

#[pymethods]
impl PyCluster {
    fn __repr__(&self) -> String {
        format!(
            "Cluster(id={}, points={}, centroid_mm={:?})",
            self.id, self.points, self.centroid_mm
        )
    }
}

#[pymethods]
impl PyEdge {
    fn __repr__(&self) -> String {
        format!(
            "Edge(a={}, b={}, distance_mm={})",
            self.a, self.b, self.distance_mm
        )
    }
}

#[pymethods]
impl PyTarget {
    fn __repr__(&self) -> String {
        format!(
            "Target(id={}, centroid_mm={:?}, distance_mm={})",
            self.id, self.centroid_mm, self.distance_mm
        )
    }
}

impl PyDetection {
    /// The CLI's JSON object of this frame.
    fn json(&self) -> serde_json::Value {
        let mut v = exograsp_runtime::detect::detection_json(
            self.frame.as_deref().unwrap_or(""),
            &self.detection,
        );
        if self.frame.is_none() {
            v["frame"] = serde_json::Value::Null;
        }
        v
    }

    fn status_str(&self) -> &'static str {
        match self.detection.status {
            exograsp_core::Status::Ok => "ok",
            exograsp_core::Status::NoPlane => "no_plane",
            exograsp_core::Status::NoObjects => "no_objects",
            exograsp_core::Status::InvalidFrame => "invalid_frame",
        }
    }
}

#[pymethods]
impl PyDetection {
    /// ``"ok"``, ``"no_plane"``, ``"no_objects"`` or ``"invalid_frame"``.
    #[getter]
    fn status(&self) -> &'static str {
        self.status_str()
    }
    /// Why the status is not ``"ok"``, in words (``None`` when it is).
    #[getter]
    fn reason(&self) -> Option<String> {
        self.detection.reason.clone()
    }
    /// The frame's name given to ``detect(frame=...)``, if any.
    #[getter]
    fn frame(&self) -> Option<String> {
        self.frame.clone()
    }
    /// Points after step 1 (N): the JSON's ``points``.
    #[getter]
    fn n_points(&self) -> usize {
        self.detection.points
    }
    /// The table plane π*, or ``None``.
    #[getter]
    fn plane(&self) -> Option<PyPlane> {
        self.detection.plane.as_ref().map(plane)
    }
    /// The clusters (nodes of G_t), by id.
    #[getter]
    fn clusters(&self) -> Vec<PyCluster> {
        self.detection.clusters.iter().map(cluster).collect()
    }
    /// What one point of this frame counts for against ``target.min_cluster_points``:
    /// (d / ``cloud.decimation``)² for a frame sampled at decimation d with
    /// ``target.min_cluster_measure = "pixels"`` (the default), else 1.
    #[getter]
    fn point_weight(&self) -> f64 {
        self.detection.point_weight
    }
    /// The edges of G_t.
    #[getter]
    fn edges(&self) -> Vec<PyEdge> {
        self.detection.edges.iter().map(edge).collect()
    }
    /// The target of eq. 14, or ``None``.
    #[getter]
    fn target(&self) -> Option<PyTarget> {
        self.detection.target.as_ref().map(target)
    }
    /// S_{t+1} of eq. 15 (90 = stop, or the speed v).
    #[getter]
    fn control_state(&self) -> u8 {
        self.detection.control_state
    }
    /// Wall time of each stage, ms: ``cloud``, ``density``, ``prosac``, ``residual``,
    /// ``dbscan``, ``scene``, ``total``.
    #[getter]
    fn timing_ms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(self.detection.timing_ms)
            .map_err(|e| err(Kind::Error, format!("timing_ms: {e}")))?;
        json_to_py(py, &v)
    }

    /// The label image, ``uint16`` (height, width): 0 no point, 1 plane, 2 DBSCAN noise,
    /// 3 + k cluster k, as ``exograsp detect --labels-out`` writes it. Needs
    /// ``detect(..., labels=True)``.
    fn labels(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.labels
            .as_ref()
            .map(|l| l.clone_ref(py))
            .ok_or_else(|| {
                err(
                    Kind::Error,
                    "labels(): this detection kept no label image; pass labels=True to \
                 Detector.detect",
                )
            })
    }

    /// The point cloud of step 1 (eq. 3) as an ``(N, 3)`` ``float32`` array of (x, y, z), mm,
    /// camera frame. Needs ``detect(..., points=True)``.
    fn points(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.points
            .as_ref()
            .map(|p| p.clone_ref(py))
            .ok_or_else(|| {
                err(
                    Kind::Error,
                    "points(): this detection kept no point cloud; pass points=True to \
                 Detector.detect",
                )
            })
    }

    /// The JSON object ``exograsp detect`` prints for this frame (key order kept; ``frame`` is
    /// the name given to ``detect``, or ``None``).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.json())
    }

    /// ``to_dict()`` as one JSON line, byte for byte what ``exograsp detect`` prints.
    fn to_json(&self) -> String {
        self.json().to_string()
    }

    fn __repr__(&self) -> String {
        let target = match &self.detection.target {
            Some(t) => format!(", target={}", t.id),
            None => String::new(),
        };
        format!(
            "Detection(status={:?}, points={}, clusters={}{target})",
            self.status_str(),
            self.detection.points,
            self.detection.clusters.len()
        )
    }
}
