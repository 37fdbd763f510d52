//! Errors of the control layer.

use thiserror::Error;

/// Everything that can go wrong when configuring the controller or reading a script.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// A configuration field is out of its accepted range.
    #[error("invalid configuration: {field}: expected {expected}, got {value}")]
    InvalidConfig {
        /// Dotted path of the field, e.g. `servo.kp`.
        field: String,
        /// What is accepted, e.g. `0.05..=2 s`.
        expected: String,
        /// The offending value.
        value: String,
    },
    /// The TOML text could not be parsed.
    #[error("invalid configuration TOML: {0}")]
    Toml(String),
    /// A user force calibration table is unusable.
    #[error("invalid FSR calibration table: row {row}: {message}")]
    Calibration {
        /// 0-based row of the table.
        row: usize,
        /// What is wrong with it.
        message: String,
    },
    /// A line of a scripted-input file is malformed.
    #[error("script line {line}: {message}")]
    Script {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it and what was expected.
        message: String,
    },
}

/// Returns `Ok(())` if `ok`, else an [`ControlError::InvalidConfig`] naming `field`.
pub(crate) fn check(
    ok: bool,
    field: &str,
    expected: &'static str,
    value: impl ToString,
) -> Result<(), ControlError> {
    if ok {
        Ok(())
    } else {
        Err(ControlError::InvalidConfig {
            field: field.to_string(),
            expected: expected.to_string(),
            value: value.to_string(),
        })
    }
}

/// `value` is finite and in `lo..=hi` (its safe range), else an error naming `field` and the
/// range with its unit, e.g. `supervisor.stale_depth_timeout_s: expected 0.05..=2 s, got 1e9`.
pub(crate) fn check_range(
    field: &str,
    value: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), ControlError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        return Ok(());
    }
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Err(ControlError::InvalidConfig {
        field: field.to_string(),
        expected: format!("{lo}..={hi}{unit}"),
        value: shortest(value),
    })
}

/// `value` is in `lo..=hi`, else an error naming `field` and the range.
pub(crate) fn check_range_u32(
    field: &str,
    value: u32,
    lo: u32,
    hi: u32,
) -> Result<(), ControlError> {
    if (lo..=hi).contains(&value) {
        return Ok(());
    }
    Err(ControlError::InvalidConfig {
        field: field.to_string(),
        expected: format!("an integer in {lo}..={hi}"),
        value: value.to_string(),
    })
}

/// The shorter of the plain and the exponent notation (`1e9` rather than `1000000000`).
fn shortest(x: f64) -> String {
    let plain = x.to_string();
    let exp = format!("{x:e}");
    if exp.len() < plain.len() {
        exp
    } else {
        plain
    }
}

/// `x` is finite and > 0.
pub(crate) fn finite_pos(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// `x` is finite and ≥ 0.
pub(crate) fn finite_nonneg(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}
