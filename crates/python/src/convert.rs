//! JSON values (the CLI's output objects) as Python objects, and Python values as the TOML
//! values of `--set KEY=VALUE` overrides.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;

use crate::errors::invalid;

/// A JSON value as the Python object `json.loads` would give (dicts keep the key order).
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, item) in map {
                dict.set_item(k, json_to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// A Python value as a TOML value in the syntax of `--set KEY=VALUE`: `bool`, `int`, `float`,
/// `str` (quoted, so `"1"` stays a string) and lists / tuples of these. `key` names the
/// parameter in the error for any other type.
pub fn py_to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.extract::<bool>()? {
            "true"
        } else {
            "false"
        }
        .into());
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(v.extract::<i64>()?.to_string());
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        return Ok(toml::Value::Float(x).to_string());
    }
    if v.is_instance_of::<PyString>() {
        let s: String = v.extract()?;
        return Ok(toml::Value::String(s).to_string());
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for item in v.try_iter()? {
            items.push(py_to_toml(key, &item?)?);
        }
        return Ok(format!("[{}]", items.join(", ")));
    }
    Err(invalid(format!(
        "parameter `{key}`: expected a bool, int, float, str or list, got {}",
        v.get_type().name()?
    )))
}
