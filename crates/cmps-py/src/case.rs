//! `cmps.Case`: a validated case file (`cmps_core::setup::case::Case`).

use std::path::PathBuf;

use cmps_core::setup::case::Case;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Serialize;

use crate::{case_error, convert, guarded, input_error, to_py_err};

/// A validated case: what to simulate and how. Build one with `Case.from_toml(path)` or
/// `Case.from_str(text)`; a Case is immutable, `with_overrides` returns a new one.
#[pyclass(module = "cmps", name = "Case", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyCase {
    pub(crate) inner: Case,
}

#[pymethods]
impl PyCase {
    /// Reads and validates a case file (TOML). Raises CaseError if the file cannot be read,
    /// does not parse, has an unknown key or an invalid value.
    #[staticmethod]
    fn from_toml(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        match guarded(|| Case::from_path(&path))? {
            Ok(inner) => Ok(Self { inner }),
            // A case file that cannot be read is bad input, not an output failure.
            Err(cmps_core::Error::Io { path, source }) => Err(input_error(py, format!("cannot read the case file {path}: {source}"))),
            Err(e) => Err(to_py_err(py, e)),
        }
    }

    /// Parses and validates case text (TOML). Raises CaseError like `from_toml`.
    #[staticmethod]
    fn from_str(py: Python<'_>, text: &str) -> PyResult<Self> {
        guarded(|| Case::from_toml_str(text))?.map(|inner| Self { inner }).map_err(|e| to_py_err(py, e))
    }

    /// A new case with values replaced: `{"particles.spacing": 0.005, "time.end": 0.2}`.
    /// Keys are dotted paths as in the case file (integers index arrays:
    /// "fluid.region.0.max"); values are bool, int, float, str, lists of these or dicts. The
    /// result is validated like a case file; raises CaseError naming the key otherwise.
    fn with_overrides(&self, py: Python<'_>, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut pairs = Vec::with_capacity(overrides.len());
        for (key, value) in overrides.iter() {
            let key: String = key.extract().map_err(|_| input_error(py, "override keys must be str"))?;
            let text = convert::to_toml(&value)
                .and_then(|v| toml_text(&v))
                .map_err(|message| case_error(py, &key, message))?;
            pairs.push((key, text));
        }
        guarded(|| self.inner.with_overrides(&pairs))?.map(|inner| Self { inner }).map_err(|e| to_py_err(py, e))
    }

    /// The case as TOML text, every default written out (what `case.toml` of a CLI run holds).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The case as nested dicts and lists, every default filled in.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_python(py, &self.table(py)?)
    }

    /// The value at a dotted key path, e.g. `case.get("particles.spacing")` or
    /// `case.get("fluid.region.0.max")`. Raises CaseError if there is no such key.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let mut node = self.table(py)?;
        for segment in key.split('.') {
            let child = match &node {
                toml::Value::Table(t) => t.get(segment),
                toml::Value::Array(a) => segment.parse::<usize>().ok().and_then(|i| a.get(i)),
                _ => None,
            };
            node = child.cloned().ok_or_else(|| case_error(py, key, format!("no such key (at `{segment}`)")))?;
        }
        convert::to_python(py, &node)
    }

    /// `meta.name`.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.meta.name
    }

    /// `domain.dimension`: 2 or 3.
    #[getter]
    fn dimension(&self) -> usize {
        self.inner.domain.dimension
    }

    fn __repr__(&self) -> String {
        format!(
            "Case(name={:?}, dimension={}, spacing={}, end={})",
            self.inner.meta.name, self.inner.domain.dimension, self.inner.particles.spacing, self.inner.time.end
        )
    }
}

impl PyCase {
    fn table(&self, py: Python<'_>) -> PyResult<toml::Value> {
        toml::Value::try_from(&self.inner).map_err(|e| input_error(py, format!("cannot represent the case: {e}")))
    }
}

/// TOML text of one value, as `Case::with_overrides` reads it.
fn toml_text(value: &toml::Value) -> Result<String, String> {
    let mut text = String::new();
    value
        .serialize(toml::ser::ValueSerializer::new(&mut text))
        .map_err(|e| format!("cannot write the value as TOML: {e}"))?;
    Ok(text)
}
