//! Python values to and from TOML values: override values in, case values out.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// The TOML value of a Python value: bool, int, float, str, a list or tuple of these, a dict
/// with str keys (an inline table), or a NumPy scalar or array (through `tolist()`).
pub(crate) fn to_toml(value: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    // bool before int: Python's bool is a subclass of int.
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if value.is_instance_of::<PyInt>() {
        return value.extract::<i64>().map(toml::Value::Integer).map_err(|e| e.to_string());
    }
    if value.is_instance_of::<PyFloat>() {
        return value.extract::<f64>().map(toml::Value::Float).map_err(|e| e.to_string());
    }
    if value.is_instance_of::<PyString>() {
        return value.extract::<String>().map(toml::Value::String).map_err(|e| e.to_string());
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let k: String = k.extract().map_err(|_| format!("dict keys must be str, got {}", type_name(&k)))?;
            table.insert(k, to_toml(&v)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items = value.try_iter().map_err(|e| e.to_string())?;
        return items
            .map(|item| item.map_err(|e| e.to_string()).and_then(|item| to_toml(&item)))
            .collect::<Result<Vec<_>, _>>()
            .map(toml::Value::Array);
    }
    // NumPy scalars and arrays become Python numbers and lists.
    if value.hasattr("tolist").unwrap_or(false)
        && let Ok(plain) = value.call_method0("tolist")
        && !plain.hasattr("tolist").unwrap_or(false)
    {
        return to_toml(&plain);
    }
    Err(format!("cannot use a value of type {} (use bool, int, float, str, list or dict)", type_name(value)))
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".to_string())
}

/// The Python value of a TOML value: tables become dicts, arrays lists, datetimes strings.
pub(crate) fn to_python<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => PyString::new(py, s).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => PyFloat::new(py, *f).into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        toml::Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, to_python(py, v)?)?;
            }
            dict.into_any()
        }
    })
}
