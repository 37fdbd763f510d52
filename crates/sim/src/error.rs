//! Errors of the simulator.

use std::path::PathBuf;

/// Everything that can go wrong while building or writing synthetic scenes.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// An object name that is not in the catalogue.
    #[error("unknown object {name:?}; known objects: {known}")]
    UnknownObject {
        /// The name given.
        name: String,
        /// Comma-separated list of the catalogue's names.
        known: String,
    },
    /// An object-set name other than `seen`, `unseen` or `all`.
    #[error("unknown object set {name:?}; expected one of: seen, unseen, all")]
    UnknownSet {
        /// The name given.
        name: String,
    },
    /// A parameter outside its valid range.
    #[error("invalid {field}: expected {expected}, got {value}")]
    InvalidParameter {
        /// Parameter name (as in the config struct / CLI flag).
        field: &'static str,
        /// What was expected.
        expected: &'static str,
        /// The value given.
        value: String,
    },
    /// Objects could not be placed without overlap on the table.
    #[error("could not place {objects} objects without overlap on a {table_x_m:.2} m x {table_y_m:.2} m table after {attempts} attempts per object")]
    Placement {
        /// Number of objects requested.
        objects: usize,
        /// Table size along x, m.
        table_x_m: f64,
        /// Table size along y, m.
        table_y_m: f64,
        /// Attempts made per object.
        attempts: usize,
    },
    /// The output directory exists and is not empty.
    #[error("output directory {path} is not empty (pass --overwrite to write into it anyway)")]
    OutputNotEmpty {
        /// The directory.
        path: PathBuf,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file could not be encoded or written (depth / label PNG, JSON).
    #[error(transparent)]
    File(#[from] exograsp_io::IoError),
    /// An error of the core types (e.g. invalid intrinsics).
    #[error(transparent)]
    Core(#[from] exograsp_core::CoreError),
    /// A real capture that cannot be used (a label image of another size, no table, …).
    #[error("{path}: {message}")]
    Capture {
        /// The capture's depth file (or the file at fault).
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
}

/// Shorthand for an [`SimError::InvalidParameter`].
pub(crate) fn invalid(
    field: &'static str,
    expected: &'static str,
    value: impl ToString,
) -> SimError {
    SimError::InvalidParameter {
        field,
        expected,
        value: value.to_string(),
    }
}
