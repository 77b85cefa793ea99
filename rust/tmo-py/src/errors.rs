//! The one conversion from core errors to Python exceptions.
//!
//! The exception classes live in `tmo/errors.py` (so input errors can subclass both `tmo.TmoError` and
//! `ValueError`). They are imported once, when the native module is initialised ([`init`]), and each error picks
//! its class by kind from that cache.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyType};
use tmo_core::ErrorKind;

/// A core error on its way to Python.
pub struct CoreError(pub tmo_core::Error);

impl From<tmo_core::Error> for CoreError {
    fn from(e: tmo_core::Error) -> Self {
        CoreError(e)
    }
}

/// The error kinds, in the order of [`CLASSES`].
const KINDS: [ErrorKind; 5] = [
    ErrorKind::Floor,
    ErrorKind::Mapping,
    ErrorKind::Config,
    ErrorKind::Io,
    ErrorKind::Internal,
];

/// Name of the `tmo.errors` class for each of [`KINDS`].
const CLASS_NAMES: [&str; 5] = [
    "FloorError",
    "MappingError",
    "ConfigError",
    "TmoIOError",
    "InternalError",
];

/// The `tmo.errors` classes of [`KINDS`], imported once.
static CLASSES: PyOnceLock<[Py<PyType>; 5]> = PyOnceLock::new();

/// The cached exception classes, imported on first use.
fn classes(py: Python<'_>) -> PyResult<&[Py<PyType>; 5]> {
    CLASSES.get_or_try_init(py, || {
        let module = py.import("tmo.errors")?;
        let load = |name: &str| -> PyResult<Py<PyType>> {
            Ok(module.getattr(name)?.cast_into::<PyType>()?.unbind())
        };
        Ok([
            load(CLASS_NAMES[0])?,
            load(CLASS_NAMES[1])?,
            load(CLASS_NAMES[2])?,
            load(CLASS_NAMES[3])?,
            load(CLASS_NAMES[4])?,
        ])
    })
}

/// Imports the exception classes of `tmo.errors` into the cache; called when the native module is initialised.
pub fn init(py: Python<'_>) -> PyResult<()> {
    classes(py).map(|_| ())
}

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        error_of_kind(e.0.kind(), e.0.to_string())
    }
}

/// The `tmo.errors` exception of `kind` with the message `msg`.
fn error_of_kind(kind: ErrorKind, msg: String) -> PyErr {
    Python::attach(|py| match classes(py) {
        Ok(cls) => {
            let k = KINDS.iter().position(|&x| x == kind).unwrap_or(4);
            PyErr::from_type(cls[k].bind(py).clone(), msg)
        }
        Err(err) => err,
    })
}

/// The `tmo.MappingError` for a `[B, M]` batch argument `arg` whose M is not the floor's number of chutes.
pub fn batch_width_error(arg: &str, (b, m): (usize, usize), chutes: usize) -> PyErr {
    error_of_kind(
        ErrorKind::Mapping,
        format!(
            "{arg} (a [{b}, {m}] batch of mappings): each mapping has {m} entries but the floor has {chutes} \
             chutes; give a [B, {chutes}] array, one destination per chute"
        ),
    )
}

/// The `tmo.MappingError` for a mapping argument `arg` whose length is not the floor's number of chutes.
pub fn mapping_length_error(arg: &str, got: usize, chutes: usize) -> PyErr {
    error_of_kind(
        ErrorKind::Mapping,
        format!(
            "{arg} has {got} entries but the floor has {chutes} chutes; give one destination per chute"
        ),
    )
}

/// Converts a core result for returning to Python.
pub fn py_result<T>(r: tmo_core::Result<T>) -> PyResult<T> {
    r.map_err(|e| PyErr::from(CoreError(e)))
}

/// A Python integer argument (a count, a size, a seed), refused when it is a `bool` (`True` is an `int` in
/// Python, never a count) or does not fit into 128 bits, as a `tmo.ConfigError` rather than a `TypeError` or
/// `OverflowError`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Int(pub i128);

impl<'a, 'py> FromPyObject<'a, 'py> for Int {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let bad = |value: String, fix: &str| {
            PyErr::from(CoreError(tmo_core::Error::BadParameter {
                name: "an integer argument",
                value,
                fix: fix.into(),
            }))
        };
        if obj.is_instance_of::<PyBool>() {
            return Err(bad(obj.to_string(), "give an integer, not a bool"));
        }
        match obj.extract::<i128>() {
            Ok(v) => Ok(Int(v)),
            Err(e) if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(obj.py()) => {
                Err(bad(obj.to_string(), "use an integer in range"))
            }
            Err(e) => Err(e),
        }
    }
}

impl From<i64> for Int {
    fn from(v: i64) -> Self {
        Int(i128::from(v))
    }
}

/// Converts a Python integer parameter to the core's unsigned type, with a clear [`tmo_core::Error::BadParameter`]
/// (a `tmo.ConfigError`) instead of an `OverflowError` for negative or too large values.
pub fn param<T: TryFrom<i128>>(name: &'static str, value: impl Into<Int>) -> PyResult<T> {
    let value = value.into().0;
    T::try_from(value).map_err(|_| {
        PyErr::from(CoreError(tmo_core::Error::BadParameter {
            name,
            value: value.to_string(),
            fix: "use a non-negative integer in range".into(),
        }))
    })
}
