//! The one conversion from core errors to Python exceptions.
//!
//! The exception classes live in `tmo/errors.py` (so input errors can subclass both `tmo.TmoError` and
//! `ValueError`); this module looks the class up by the error's kind.

use pyo3::prelude::*;
use pyo3::types::PyType;
use tmo_core::ErrorKind;

/// A core error on its way to Python.
pub struct CoreError(pub tmo_core::Error);

impl From<tmo_core::Error> for CoreError {
    fn from(e: tmo_core::Error) -> Self {
        CoreError(e)
    }
}

/// Name of the `tmo.errors` class for an error kind.
fn class_name(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::Floor => "FloorError",
        ErrorKind::Mapping => "MappingError",
        ErrorKind::Config => "ConfigError",
        ErrorKind::Io => "TmoIOError",
        ErrorKind::Internal => "InternalError",
    }
}

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        let name = class_name(e.0.kind());
        let msg = e.0.to_string();
        Python::attach(|py| {
            let cls = py
                .import("tmo.errors")
                .and_then(|m| m.getattr(name))
                .and_then(|c| Ok(c.cast_into::<PyType>()?));
            match cls {
                Ok(cls) => PyErr::from_type(cls, msg),
                Err(err) => err,
            }
        })
    }
}

/// Converts a core result for returning to Python.
pub fn py_result<T>(r: tmo_core::Result<T>) -> PyResult<T> {
    r.map_err(|e| PyErr::from(CoreError(e)))
}

/// Converts a Python integer parameter to the core's unsigned type, with a clear [`tmo_core::Error::BadParameter`]
/// (a `tmo.ConfigError`) instead of an `OverflowError` for negative or too large values.
pub fn param<T: TryFrom<i64>>(name: &'static str, value: i64) -> PyResult<T> {
    T::try_from(value).map_err(|_| {
        PyErr::from(CoreError(tmo_core::Error::BadParameter {
            name,
            value: value.to_string(),
            fix: "use a non-negative integer in range".into(),
        }))
    })
}
