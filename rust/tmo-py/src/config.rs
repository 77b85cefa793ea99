//! `tmo._core.SimConfig`: the simulator parameters, keyword-only, with the study's presets.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use tmo_core::SimConfig;

use crate::errors::{param, py_result, Int};

/// Parameters of the simulator; the defaults are the preset ``"paper"`` (the study's values).
///
/// All fields are keyword-only and validated; a config is immutable (use :meth:`replace`), compares by value
/// and pickles.
///
/// Args:
///     alpha: Congestion weight of target assignment: a robot picks the target minimising
///         ``L(v, g) + alpha * N_r(g)``.
///     chute_capacity: N_p, the package count at which a chute closes (at least 1).
///     closed_base: Closed time ``s(x) = closed_coef * x**2 + closed_base`` (plus noise), ``x`` the spread of
///         the chute's destination (mean distance of its chutes from their centroid).
///     closed_coef: See ``closed_base``.
///     closed_noise_mean: Mean of the exponential noise added to each drawn closed time (0 = none).
///     legacy_weights: Use the study code's legacy 7:2:1 weights when a problem is given no weights.
///     legacy_recirculation: A recirculated package of destination ``d >= 1`` comes back as destination 1.
///     weight_noise_sigma: Standard deviation of the Gaussian noise added to the weights before every
///         task-generation pass (0 = none).
///     reserve_on_assignment: Count a package toward its chute's capacity when the drop is assigned, not when
///         it happens.
///
/// Raises:
///     ConfigError: If a float is negative or not finite, or ``chute_capacity`` is 0.
#[pyclass(frozen, eq, module = "tmo._core", name = "SimConfig")]
#[derive(Clone, PartialEq)]
pub struct PySimConfig {
    pub inner: SimConfig,
}

/// Field names, in the order of the constructor.
const FIELDS: [&str; 9] = [
    "alpha",
    "chute_capacity",
    "closed_base",
    "closed_coef",
    "closed_noise_mean",
    "legacy_weights",
    "legacy_recirculation",
    "weight_noise_sigma",
    "reserve_on_assignment",
];

#[pymethods]
impl PySimConfig {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (*, alpha = 8.0, chute_capacity = Int(50), closed_base = 50.0, closed_coef = 2.0,
                        closed_noise_mean = 100.0, legacy_weights = false, legacy_recirculation = false,
                        weight_noise_sigma = 0.0, reserve_on_assignment = false),
           text_signature = "(*, alpha=8.0, chute_capacity=50, closed_base=50.0, closed_coef=2.0, \
                              closed_noise_mean=100.0, legacy_weights=False, legacy_recirculation=False, \
                              weight_noise_sigma=0.0, reserve_on_assignment=False)")]
    fn new(
        alpha: f64,
        chute_capacity: Int,
        closed_base: f64,
        closed_coef: f64,
        closed_noise_mean: f64,
        legacy_weights: bool,
        legacy_recirculation: bool,
        weight_noise_sigma: f64,
        reserve_on_assignment: bool,
    ) -> PyResult<Self> {
        let inner = SimConfig {
            alpha,
            chute_capacity: param("chute_capacity", chute_capacity)?,
            closed_base,
            closed_coef,
            closed_noise_mean,
            legacy_weights,
            legacy_recirculation,
            weight_noise_sigma,
            reserve_on_assignment,
        };
        py_result(inner.validate())?;
        Ok(PySimConfig { inner })
    }

    /// A named preset.
    ///
    /// Args:
    ///     name: ``"paper"`` (the defaults), ``"published"`` (legacy weights and legacy recirculation) or
    ///         ``"public-simulator"`` (also a fixed 50-step closure and weight noise 0.01).
    ///
    /// Returns:
    ///     The configuration.
    ///
    /// Raises:
    ///     ConfigError: If the name is unknown.
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        py_result(SimConfig::preset(name)).map(|inner| PySimConfig { inner })
    }

    /// Names accepted by :meth:`preset`.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        tmo_core::config::PRESETS.to_vec()
    }

    /// Congestion weight of target assignment.
    #[getter]
    fn alpha(&self) -> f64 {
        self.inner.alpha
    }
    /// N_p: packages after which a chute closes.
    #[getter]
    fn chute_capacity(&self) -> u32 {
        self.inner.chute_capacity
    }
    /// Constant term of the closed time.
    #[getter]
    fn closed_base(&self) -> f64 {
        self.inner.closed_base
    }
    /// Coefficient of the squared destination spread in the closed time.
    #[getter]
    fn closed_coef(&self) -> f64 {
        self.inner.closed_coef
    }
    /// Mean of the exponential closed-time noise.
    #[getter]
    fn closed_noise_mean(&self) -> f64 {
        self.inner.closed_noise_mean
    }
    /// Whether problems built without weights use the legacy 7:2:1 weights.
    #[getter]
    fn legacy_weights(&self) -> bool {
        self.inner.legacy_weights
    }
    /// Whether recirculated packages of destinations ``>= 1`` come back as destination 1.
    #[getter]
    fn legacy_recirculation(&self) -> bool {
        self.inner.legacy_recirculation
    }
    /// Standard deviation of the weight noise.
    #[getter]
    fn weight_noise_sigma(&self) -> f64 {
        self.inner.weight_noise_sigma
    }
    /// Whether packages count toward chute capacity at assignment.
    #[getter]
    fn reserve_on_assignment(&self) -> bool {
        self.inner.reserve_on_assignment
    }

    /// Every field by name (the keyword arguments that rebuild this config).
    fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(slf.py());
        for f in FIELDS {
            d.set_item(f, slf.getattr(f)?)?;
        }
        Ok(d)
    }

    /// A copy with some fields changed.
    ///
    /// Args:
    ///     **changes: New field values by name.
    ///
    /// Returns:
    ///     The new, validated configuration.
    ///
    /// Raises:
    ///     TypeError: If a name is not a field.
    ///     ConfigError: If a new value is invalid.
    #[pyo3(signature = (**changes))]
    fn replace<'py>(
        slf: &Bound<'py, Self>,
        changes: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let d = Self::to_dict(slf)?;
        if let Some(c) = changes {
            for (k, v) in c.iter() {
                let key: String = k.extract()?;
                if !FIELDS.contains(&key.as_str()) {
                    return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                        "SimConfig has no field {key:?}; fields are {}",
                        FIELDS.join(", ")
                    )));
                }
                d.set_item(k, v)?;
            }
        }
        slf.get_type().call((), Some(&d))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let rebuild = py.import("tmo._pickle")?.getattr("rebuild_config")?;
        (rebuild, (Self::to_dict(slf)?,))
            .into_pyobject(py)
            .map(|t| t.into_any())
    }

    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        let parts: PyResult<Vec<String>> = FIELDS
            .iter()
            .map(|f| Ok(format!("{f}={}", slf.getattr(*f)?.repr()?)))
            .collect();
        Ok(format!("SimConfig({})", parts?.join(", ")))
    }
}
