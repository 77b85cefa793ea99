//! `tmo._core.Problem`: floor, destinations, robots, horizon, weights and configuration.

use std::collections::BTreeMap;

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use tmo_core::scenario::Scenario;
use tmo_core::Problem;

use crate::config::PySimConfig;
use crate::errors::{param, py_result, Int};
use crate::floor::PyFloor;

/// A task-mapping problem: a floor, N destinations, N_a robots, a horizon T, weights and a configuration.
///
/// Args:
///     floor: The floor (its chutes are the M chutes to map).
///     n_destinations: N, recirculation included (``2 <= N <= M``).
///     n_agents: Robots N_a (``1 <= N_a <=`` :attr:`Floor.n_traversable`).
///     horizon: Timesteps T of a simulation.
///     weights: ``[N]`` destination weights (any sequence of numbers), recirculation last (any scale;
///         normalised over all N entries). Default: the 7:2:1 weights, legacy if ``config.legacy_weights``.
///     config: Simulator parameters (default: ``SimConfig()``).
///     disabled: Chutes out of service (chute indices): their mapping entry is ``-1``; no robot goes there.
///     pinned: ``{chute: destination}``: chutes whose destination every valid mapping keeps.
///     scenarios: Volume scenarios ``(name, probability, weights[N])`` the problem is evaluated under (see
///         :func:`tmo.evaluate_batch`); probabilities of any positive scale, normalised to sum 1.
///
/// Raises:
///     ConfigError: For a bad N, too many or zero robots, a zero horizon, weights of the wrong length or with
///         negative, NaN or infinite entries, all-zero package weights, chute rules that do not fit the floor
///         (an unknown chute, a chute listed twice or both pinned and disabled, fewer chutes in service than
///         destinations) or bad scenarios.
#[pyclass(frozen, module = "tmo._core", name = "Problem")]
pub struct PyProblem {
    pub inner: Problem,
}

#[pymethods]
impl PyProblem {
    #[new]
    #[pyo3(signature = (floor, n_destinations, n_agents, horizon = Int(5000), weights = None, config = None,
                        disabled = None, pinned = None, scenarios = None),
           text_signature = "(floor, n_destinations, n_agents, horizon=5000, weights=None, config=None, \
                             disabled=None, pinned=None, scenarios=None)")]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        floor: &PyFloor,
        n_destinations: Int,
        n_agents: Int,
        horizon: Int,
        weights: Option<Vec<f64>>,
        config: Option<&PySimConfig>,
        disabled: Option<Vec<Int>>,
        pinned: Option<BTreeMap<Int, Int>>,
        scenarios: Option<Vec<(String, f64, Vec<f64>)>>,
    ) -> PyResult<Self> {
        let n_destinations = param("n_destinations", n_destinations)?;
        let n_agents = param("n_agents", n_agents)?;
        let horizon = param("horizon", horizon)?;
        let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
        let f = floor.inner.clone();
        let inner = py_result(py.detach(move || {
            Problem::new(
                f,
                n_destinations,
                n_agents,
                horizon,
                weights.as_deref(),
                cfg,
            )
        }))?;
        with_extras(py, inner, disabled, pinned, scenarios).map(|inner| PyProblem { inner })
    }

    /// The study's setup ``k``: its floor, N, N_a, the 7:2:1 weights and T = 5000.
    ///
    /// Args:
    ///     k: Setup 1 (N = 100, N_a = 600), 2 (42, 600), 3 (300, 1200) or 4 (139, 1200).
    ///     preset: A :meth:`SimConfig.preset` name; ``"published"`` and ``"public-simulator"`` use the legacy
    ///         weights.
    ///
    /// Returns:
    ///     The problem.
    ///
    /// Raises:
    ///     ConfigError: For an unknown setup or preset.
    #[staticmethod]
    #[pyo3(signature = (k, preset = "paper"))]
    fn setup(py: Python<'_>, k: Int, preset: &str) -> PyResult<Self> {
        let k = crate::floor::setup_number(k)?;
        py_result(py.detach(|| Problem::setup(k, preset))).map(|inner| PyProblem { inner })
    }

    /// The floor.
    #[getter]
    fn floor(&self) -> PyFloor {
        PyFloor {
            inner: self.inner.floor().clone(),
        }
    }

    /// N, recirculation (destination ``N-1``) included.
    #[getter]
    fn n_destinations(&self) -> usize {
        self.inner.n_destinations()
    }

    /// M, the floor's number of chutes.
    #[getter]
    fn n_chutes(&self) -> usize {
        self.inner.floor().n_chutes()
    }

    /// Robots N_a.
    #[getter]
    fn n_agents(&self) -> usize {
        self.inner.n_agents()
    }

    /// Timesteps T of a simulation.
    #[getter]
    fn horizon(&self) -> u32 {
        self.inner.horizon()
    }

    /// ``[N]`` destination weights normalised over all N entries (the volume).
    ///
    /// Packages are drawn from entries ``0..N-2`` (renormalised); entry ``N-1`` is recirculation.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.weights().to_vec().into_pyarray(py)
    }

    /// The simulator configuration.
    #[getter]
    fn config(&self) -> PySimConfig {
        PySimConfig {
            inner: self.inner.config().clone(),
        }
    }

    /// The chutes out of service, ascending (empty by default).
    #[getter]
    fn disabled(&self) -> Vec<usize> {
        self.inner.rules().disabled_chutes()
    }

    /// ``{chute: destination}`` of the pinned chutes (empty by default).
    #[getter]
    fn pinned(&self) -> BTreeMap<usize, u32> {
        self.inner.rules().pinned_chutes().into_iter().collect()
    }

    /// The chutes in service: M less the disabled ones. The volume bounds ``U_j`` use this count.
    #[getter]
    fn n_enabled_chutes(&self) -> usize {
        self.inner.n_enabled_chutes()
    }

    /// The volume scenarios ``(name, probability, weights[N])``, probabilities summing to 1.
    ///
    /// Empty by default.
    #[getter]
    fn scenarios<'py>(&self, py: Python<'py>) -> Vec<(String, f64, Bound<'py, PyArray1<f64>>)> {
        self.inner
            .scenarios()
            .iter()
            .map(|s| {
                (
                    s.name.clone(),
                    s.probability,
                    s.weights.clone().into_pyarray(py),
                )
            })
            .collect()
    }

    /// The problem of scenario ``k``: this one with the scenario's weights and no scenarios.
    ///
    /// Raises:
    ///     ConfigError: If there is no scenario ``k``.
    fn scenario_problem(&self, py: Python<'_>, k: Int) -> PyResult<Self> {
        let k: usize = param("scenario", k)?;
        py_result(py.detach(|| self.inner.scenario_problem(k))).map(|inner| PyProblem { inner })
    }

    /// A copy with some parts replaced; the floor and N are kept, and so is every part not given.
    ///
    /// Args:
    ///     n_agents: New N_a.
    ///     horizon: New T.
    ///     config: New configuration (its ``legacy_weights`` does not change the kept weights).
    ///     weights: New destination weights.
    ///     disabled: New disabled chutes (give ``[]`` to clear them; the pins are kept unless given too).
    ///     pinned: New pinned chutes (give ``{}`` to clear them; the disabled chutes are kept unless given).
    ///     scenarios: New volume scenarios (``[]`` removes them).
    ///
    /// Returns:
    ///     The new problem.
    ///
    /// Raises:
    ///     ConfigError: If a new value is invalid.
    #[pyo3(signature = (*, n_agents = None, horizon = None, config = None, weights = None, disabled = None,
                        pinned = None, scenarios = None))]
    #[allow(clippy::too_many_arguments)]
    fn replace(
        &self,
        py: Python<'_>,
        n_agents: Option<Int>,
        horizon: Option<Int>,
        config: Option<&PySimConfig>,
        weights: Option<Vec<f64>>,
        disabled: Option<Vec<Int>>,
        pinned: Option<BTreeMap<Int, Int>>,
        scenarios: Option<Vec<(String, f64, Vec<f64>)>>,
    ) -> PyResult<Self> {
        let p = &self.inner;
        let n_agents: Option<usize> = n_agents.map(|n| param("n_agents", n)).transpose()?;
        let horizon: Option<u32> = horizon.map(|h| param("horizon", h)).transpose()?;
        let cfg = config.map_or_else(|| p.config().clone(), |c| c.inner.clone());
        let (n_agents, horizon) = (
            n_agents.unwrap_or(p.n_agents()),
            horizon.unwrap_or(p.horizon()),
        );
        let mut inner = py_result(py.detach(|| p.with(n_agents, horizon, cfg)))?;
        if let Some(w) = weights {
            inner = py_result(inner.with_weights(&w))?;
        }
        let (disabled, pinned) = match (disabled, pinned) {
            (None, None) => (None, None),
            (d, q) => (
                Some(d.unwrap_or_else(|| ints(p.rules().disabled_chutes()))),
                Some(q.unwrap_or_else(|| {
                    p.rules()
                        .pinned_chutes()
                        .into_iter()
                        .map(|(c, d)| (Int::from(c as i64), Int::from(i64::from(d))))
                        .collect()
                })),
            ),
        };
        with_extras(py, inner, disabled, pinned, scenarios).map(|inner| PyProblem { inner })
    }

    /// The problem as self-contained JSON data (:func:`tmo.problem.problem_to_dict`).
    fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        problem_file(slf.py(), "problem_to_dict")?.call1((slf,))
    }

    /// A problem from a problem file's data (:func:`tmo.problem.problem_from_dict`).
    ///
    /// Raises:
    ///     ConfigError: On unknown or missing fields, bad volumes or settings.
    #[staticmethod]
    #[pyo3(signature = (data, base = None))]
    fn from_dict<'py>(
        py: Python<'py>,
        data: &Bound<'py, PyAny>,
        base: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        problem_file(py, "problem_from_dict")?.call1((data, base))
    }

    /// Writes a self-contained problem file (:func:`tmo.problem.save_problem`).
    ///
    /// Raises:
    ///     TmoIOError: If the file cannot be written.
    fn save<'py>(slf: &Bound<'py, Self>, path: &Bound<'py, PyAny>) -> PyResult<()> {
        problem_file(slf.py(), "save_problem")?.call1((slf, path))?;
        Ok(())
    }

    /// Reads a problem file (:func:`tmo.problem.load_problem`).
    ///
    /// Raises:
    ///     TmoIOError: If the file cannot be read.
    ///     ConfigError: If it is not a valid problem.
    #[staticmethod]
    fn load<'py>(py: Python<'py>, path: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        problem_file(py, "load_problem")?.call1((path,))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let p = &slf.get().inner;
        let args = (
            PyFloor {
                inner: p.floor().clone(),
            },
            p.n_destinations(),
            p.n_agents(),
            p.horizon(),
            p.weights().to_vec().into_pyarray(py),
            PySimConfig {
                inner: p.config().clone(),
            },
            p.rules().disabled_chutes(),
            p.rules()
                .pinned_chutes()
                .into_iter()
                .collect::<BTreeMap<usize, u32>>(),
            p.scenarios()
                .iter()
                .map(|s| (s.name.clone(), s.probability, s.weights.clone()))
                .collect::<Vec<_>>(),
        );
        (slf.get_type(), args)
            .into_pyobject(py)
            .map(|t| t.into_any())
    }

    fn __repr__(&self) -> String {
        let p = &self.inner;
        let mut extra = String::new();
        let (off, pins) = (
            p.rules().disabled_chutes().len(),
            p.rules().pinned_chutes().len(),
        );
        if off > 0 {
            extra += &format!(", disabled={off} chutes");
        }
        if pins > 0 {
            extra += &format!(", pinned={pins} chutes");
        }
        if !p.scenarios().is_empty() {
            extra += &format!(", scenarios={}", p.scenarios().len());
        }
        format!(
            "Problem(floor={:?}, n_destinations={}, n_agents={}, horizon={}{extra})",
            p.floor().name(),
            p.n_destinations(),
            p.n_agents(),
            p.horizon()
        )
    }
}

fn ints(v: Vec<usize>) -> Vec<Int> {
    v.into_iter().map(|c| Int::from(c as i64)).collect()
}

/// `inner` with the given chute rules and scenarios (None keeps the current ones).
fn with_extras(
    py: Python<'_>,
    mut inner: Problem,
    disabled: Option<Vec<Int>>,
    pinned: Option<BTreeMap<Int, Int>>,
    scenarios: Option<Vec<(String, f64, Vec<f64>)>>,
) -> PyResult<Problem> {
    if disabled.is_some() || pinned.is_some() {
        let disabled: Vec<usize> = disabled
            .unwrap_or_default()
            .into_iter()
            .map(|c| param("disabled chute", c))
            .collect::<PyResult<_>>()?;
        let pinned: Vec<(usize, usize)> = pinned
            .unwrap_or_default()
            .into_iter()
            .map(|(c, d)| Ok((param("pinned chute", c)?, param("pinned destination", d)?)))
            .collect::<PyResult<_>>()?;
        inner = py_result(py.detach(|| inner.with_rules(&disabled, &pinned)))?;
    }
    if let Some(sc) = scenarios {
        let sc = sc
            .into_iter()
            .map(|(name, probability, weights)| Scenario {
                name,
                probability,
                weights,
            })
            .collect();
        inner = py_result(inner.with_scenarios(sc))?;
    }
    Ok(inner)
}

/// A function of `tmo.problem.record`, where the problem's JSON form and its files are handled.
fn problem_file<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("tmo.problem.record")?.getattr(name)
}
