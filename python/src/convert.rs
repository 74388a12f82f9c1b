//! Values between Rust and Python: JSON records as Python objects, a scene dict as TOML.

use crate::errors::value_error;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// `json.loads(text)`: the records the command line prints (statistics, runs) as Python
/// objects, with the numbers the command prints.
pub fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The TOML text of a scene given as a dict (tables as dicts, arrays as lists or tuples,
/// numbers, strings, booleans), for the scene loader to read as it reads a file.
pub fn toml_text(scene: &Bound<'_, PyAny>) -> PyResult<String> {
    let toml::Value::Table(table) = toml_value(scene, "scene")? else {
        return Err(value_error("scene: a dict of tables expected"));
    };
    toml::to_string(&table).map_err(|e| value_error(format!("scene: {e}")))
}

/// `v` as a TOML value; `at` names it in errors (`camera.fov`, `objects[2]`).
fn toml_value(v: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    // bool before int: a Python bool is an int.
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        let n: i64 = v
            .extract()
            .map_err(|_| value_error(format!("{at}: {v} does not fit a 64-bit integer")))?;
        return Ok(toml::Value::Integer(n));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, item) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| value_error(format!("{at}: the key {k} is not a str")))?;
            let value = toml_value(&item, &format!("{at}.{key}"))?;
            table.insert(key, value);
        }
        return Ok(toml::Value::Table(table));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items = v
            .try_iter()?
            .enumerate()
            .map(|(i, item)| toml_value(&item?, &format!("{at}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    // numpy scalars and other numbers: what converts to a float exactly as Python does.
    if v.hasattr("__float__")? && !v.hasattr("__len__")? {
        if v.hasattr("__index__")? {
            return Ok(toml::Value::Integer(
                v.call_method0("__index__")?.extract()?,
            ));
        }
        return Ok(toml::Value::Float(v.call_method0("__float__")?.extract()?));
    }
    Err(value_error(format!(
        "{at}: {} is not a TOML value (dict, list, str, int, float or bool)",
        v.get_type().name()?
    )))
}
