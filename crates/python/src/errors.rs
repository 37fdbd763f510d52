//! Rust errors as the package's Python exceptions (`python/exograsp/_errors.py`): every one
//! derives from `exograsp.Error`; bad input is also a `ValueError`, a missing file also a
//! `FileNotFoundError`. The message is the CLI's.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

/// Which exception class of `exograsp._errors` an error becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `exograsp.Error`: a failure that is not the caller's input (a damaged recording, a camera).
    Error,
    /// `exograsp.InvalidInputError` (also `ValueError`): an argument, array, file or parameter
    /// that is not what was expected.
    InvalidInput,
    /// `exograsp.NotFoundError` (also `FileNotFoundError`): a path that does not exist.
    NotFound,
}

static CLASSES: [PyOnceLock<Py<PyType>>; 3] =
    [PyOnceLock::new(), PyOnceLock::new(), PyOnceLock::new()];

fn class(py: Python<'_>, kind: Kind) -> PyResult<&Bound<'_, PyType>> {
    let (slot, name) = match kind {
        Kind::Error => (&CLASSES[0], "Error"),
        Kind::InvalidInput => (&CLASSES[1], "InvalidInputError"),
        Kind::NotFound => (&CLASSES[2], "NotFoundError"),
    };
    slot.import(py, "exograsp._errors", name)
}

/// A Python exception of `kind` with `message`.
pub fn err(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match class(py, kind) {
        Ok(cls) => PyErr::from_type(cls.clone(), message),
        Err(e) => e,
    })
}

/// An `exograsp.InvalidInputError` (a `ValueError`).
pub fn invalid(message: impl Into<String>) -> PyErr {
    err(Kind::InvalidInput, message)
}

/// An anyhow error (the CLI's chain, printed as `render_error` does: `a: b: c`) as the
/// exception its cause calls for: a missing file is `NotFoundError`, everything else
/// `InvalidInputError`.
pub fn from_anyhow(e: &anyhow::Error) -> PyErr {
    let not_found = e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::NotFound)
    });
    let kind = if not_found {
        Kind::NotFound
    } else {
        Kind::InvalidInput
    };
    err(kind, exograsp_runtime::detect::render_error(e))
}

/// [`from_anyhow`] for a single error value.
pub fn from_error<E: std::error::Error + Send + Sync + 'static>(e: E) -> PyErr {
    from_anyhow(&anyhow::Error::new(e))
}

/// The detector configuration from a file and keyword overrides: the runtime's resolution (the
/// CLI's `--preset` / `--config` / `--set`), its errors worded for the Python arguments (`preset`,
/// `config`, the overrides).
pub fn resolve_detector(
    file: Option<std::path::PathBuf>,
    preset: Option<&str>,
    overrides: Vec<String>,
) -> PyResult<exograsp_core::DetectConfig> {
    use exograsp_runtime::config::ConfigError;
    let sources = exograsp_runtime::DetectorSources {
        preset: preset.map(str::to_string),
        file,
        settings: overrides,
    };
    sources.resolve().map(|r| r.config).map_err(|e| match e {
        ConfigError::Setting {
            setting, message, ..
        } => invalid(format!("override {setting}: {message}")),
        ConfigError::UnknownPreset { name, expected } => invalid(format!(
            "preset: unknown preset `{name}`; expected one of: {expected}"
        )),
        ConfigError::PresetSetting {
            preset,
            setting,
            message,
        } => invalid(format!("preset {preset} ({setting}): {message}")),
        other => from_error(other),
    })
}
