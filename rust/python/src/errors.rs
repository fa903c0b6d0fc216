//! The one conversion from the core's error enum to the package's exception tree
//! (`underwater_arm.errors`). Each exception carries the structured fields as attributes.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use uwarm_core::Error;

/// Convert a core error to the matching `underwater_arm.errors` exception.
pub fn to_py(e: Error) -> PyErr {
    Python::attach(|py| {
        let msg = e.to_string();
        let attrs = PyDict::new(py);
        let cls = match &e {
            Error::SizeMismatch { name, expected, got } => {
                let _ = attrs.set_item("name", name);
                let _ = attrs.set_item("expected", expected);
                let _ = attrs.set_item("got", got);
                "ShapeError"
            }
            Error::NonFinite { name, index, value } => {
                let _ = attrs.set_item("name", name);
                let _ = attrs.set_item("index", index);
                let _ = attrs.set_item("value", value);
                "NonFiniteError"
            }
            Error::InvalidParameter { name, value, expected } => {
                let _ = attrs.set_item("name", name);
                let _ = attrs.set_item("value", value);
                let _ = attrs.set_item("expected", expected);
                "InvalidParameterError"
            }
            Error::Config { file, field, value, expected } => {
                let _ = attrs.set_item("file", file);
                let _ = attrs.set_item("field", field);
                let _ = attrs.set_item("value", value);
                let _ = attrs.set_item("expected", expected);
                "ConfigError"
            }
            Error::Urdf { file, field, value, expected } => {
                let _ = attrs.set_item("file", file);
                let _ = attrs.set_item("field", field);
                let _ = attrs.set_item("value", value);
                let _ = attrs.set_item("expected", expected);
                "UrdfError"
            }
            Error::NonFiniteResult { what, index, value } => {
                let _ = attrs.set_item("name", what);
                let _ = attrs.set_item("index", index);
                let _ = attrs.set_item("value", value);
                "NonFiniteError"
            }
            Error::Io { path, .. } => {
                let _ = attrs.set_item("path", path);
                "ArmFileError"
            }
            Error::Divergence { time, .. } => {
                let _ = attrs.set_item("time", time);
                "DivergenceError"
            }
            Error::NotPositiveDefinite { .. } => "NumericalError",
            Error::State(_) => "StateError",
            _ => "UnderwaterArmError",
        };
        match build(py, cls, &msg, &attrs) {
            Ok(err) => err,
            Err(import_failure) => import_failure,
        }
    })
}

fn build(py: Python<'_>, cls: &str, msg: &str, attrs: &Bound<'_, PyDict>) -> PyResult<PyErr> {
    let module = py.import("underwater_arm.errors")?;
    let exc = module.getattr(cls)?.call1((msg,))?;
    for (k, v) in attrs.iter() {
        exc.setattr(k.extract::<String>()?.as_str(), v)?;
    }
    Ok(PyErr::from_value(exc))
}

/// An `InvalidParameterError` raised from the bindings' own checks.
pub fn invalid(name: &str, value: String, expected: &str) -> PyErr {
    to_py(Error::InvalidParameter { name: name.into(), value, expected: expected.into() })
}

/// An argument error whose argument name is not known here: `name` is None until PyO3's
/// "while processing 'x'" note arrives (`InputError.add_note` in errors.py fills it in and
/// prefixes the message). Message: "expected {expected}, got {got}".
pub fn unnamed(cls: &str, expected: &str, got: String) -> PyErr {
    Python::attach(|py| {
        let attrs = PyDict::new(py);
        let _ = attrs.set_item("name", py.None());
        let _ = attrs.set_item("expected", expected);
        let _ = attrs.set_item("got", &got);
        match build(py, cls, &format!("expected {expected}, got {got}"), &attrs) {
            Ok(e) | Err(e) => e,
        }
    })
}

/// The same with a known argument name: "{name}: expected {expected}, got {got}".
pub fn named(cls: &str, name: &str, expected: &str, got: String) -> PyErr {
    Python::attach(|py| {
        let attrs = PyDict::new(py);
        let _ = attrs.set_item("name", name);
        let _ = attrs.set_item("expected", expected);
        let _ = attrs.set_item("got", &got);
        match build(py, cls, &format!("{name}: expected {expected}, got {got}"), &attrs) {
            Ok(e) | Err(e) => e,
        }
    })
}
