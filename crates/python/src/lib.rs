//! # exograsp-python
//!
//! The Python module `exograsp._native`, re-exported by the package `exograsp`
//! (`python/exograsp/__init__.py`): Algorithm 1 ([`exograsp_core::Detector`]) on NumPy depth
//! arrays read in place, intrinsics in every form `exograsp detect` accepts, every `--source`
//! spec as a Python iterator, the simulator's frames with ground truth and the accuracy
//! evaluation.
//!
//! The JSON of a detection, the configuration merge and the frame-file loading are the CLI's own
//! ([`exograsp_runtime::detect`]), so `Detection.to_dict()` is the `exograsp detect` line.
//! Every frame is processed with the GIL released.
#![deny(missing_docs)]

mod convert;
mod detector;
mod errors;
mod eval;
mod intrinsics;
mod sim;
mod source;

use pyo3::prelude::*;

/// The native part of the `exograsp` package.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<detector::PyDetector>()?;
    m.add_class::<detector::PyDetection>()?;
    m.add_class::<detector::PyPlane>()?;
    m.add_class::<detector::PyCluster>()?;
    m.add_class::<detector::PyEdge>()?;
    m.add_class::<detector::PyTarget>()?;
    m.add_class::<intrinsics::PyIntrinsics>()?;
    m.add_class::<source::PyFrame>()?;
    m.add_class::<source::PySource>()?;
    m.add_function(wrap_pyfunction!(source::open, m)?)?;
    m.add_function(wrap_pyfunction!(source::load_frame, m)?)?;
    m.add_function(wrap_pyfunction!(detector::presets, m)?)?;
    sim::register(m)?;
    eval::register(m)?;
    Ok(())
}
