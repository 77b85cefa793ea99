//! `tmo._core.Problem`: floor, destinations, robots, horizon, weights and configuration.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyInt, PySequence, PyString, PyTuple, PyType};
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
///     destination_codes: The names a floor team gives the destinations (``LON``, ``Leeds 2``): N strings in
///         destination order, recirculation last, or None (an empty list too) for none. A code is non-empty,
///         without leading or trailing spaces, unique (case-sensitive) and never a whole number (``7`` reads
///         as destination index 7: write ``D7``). They only name destinations (:attr:`destination_codes`).
///
/// Raises:
///     ConfigError: For a bad N, too many or zero robots, a zero horizon, weights of the wrong length or with
///         negative, NaN or infinite entries, all-zero package weights, chute rules that do not fit the floor
///         (an unknown chute, a chute listed twice or both pinned and disabled, fewer chutes in service than
///         destinations), bad scenarios or destination codes that break the rules or are not N.
#[pyclass(frozen, module = "tmo._core", name = "Problem")]
pub struct PyProblem {
    /// The core problem: everything a simulation uses.
    pub inner: Problem,
    /// The destinations' codes (N, in destination order), or None: names, which change no simulation.
    pub codes: Option<Arc<[String]>>,
}

#[pymethods]
impl PyProblem {
    #[new]
    #[pyo3(signature = (floor, n_destinations, n_agents, horizon = Int(5000), weights = None, config = None,
                        disabled = None, pinned = None, scenarios = None, *, destination_codes = None),
           text_signature = "(floor, n_destinations, n_agents, horizon=5000, weights=None, config=None, \
                             disabled=None, pinned=None, scenarios=None, *, destination_codes=None)")]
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
        destination_codes: Option<&Bound<'_, PyAny>>,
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
        let inner = with_extras(py, inner, disabled, pinned, scenarios)?;
        let codes = match destination_codes {
            Some(given) => read_codes(given, inner.n_destinations())?,
            None => None,
        };
        Ok(PyProblem { inner, codes })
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
        py_result(py.detach(|| Problem::setup(k, preset)))
            .map(|inner| PyProblem { inner, codes: None })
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

    /// The destinations' codes (``("LON", "MAN", ..., "REC")``), N in destination order, or None.
    ///
    /// Codes name destinations in the files people write and the outputs they read; they change no
    /// simulation. ``Problem`` compares by identity; :func:`tmo.evaluate_batch` simulates the mappings of two
    /// problems that differ only in their codes as one problem, and :meth:`replace`,
    /// :meth:`scenario_problem`, pickling and the problem record (:meth:`to_dict`) keep them.
    #[getter]
    fn destination_codes<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyTuple>>> {
        self.codes
            .as_deref()
            .map(|codes| PyTuple::new(py, codes))
            .transpose()
    }

    /// The problem of scenario ``k``: this one with the scenario's weights and no scenarios.
    ///
    /// Its destination codes are kept.
    ///
    /// Raises:
    ///     ConfigError: If there is no scenario ``k``.
    fn scenario_problem(&self, py: Python<'_>, k: Int) -> PyResult<Self> {
        let k: usize = param("scenario", k)?;
        py_result(py.detach(|| self.inner.scenario_problem(k))).map(|inner| PyProblem {
            inner,
            codes: self.codes.clone(),
        })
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
    ///     destination_codes: New destination codes (N strings, as for the constructor; ``[]`` removes them).
    ///
    /// Returns:
    ///     The new problem.
    ///
    /// Raises:
    ///     ConfigError: If a new value is invalid.
    #[pyo3(signature = (*, n_agents = None, horizon = None, config = None, weights = None, disabled = None,
                        pinned = None, scenarios = None, destination_codes = None))]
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
        destination_codes: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let p = &self.inner;
        let codes = match destination_codes {
            Some(given) => read_codes(given, p.n_destinations())?,
            None => self.codes.clone(),
        };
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
        with_extras(py, inner, disabled, pinned, scenarios).map(|inner| PyProblem { inner, codes })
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
        let Some(codes) = slf.get().codes.as_deref() else {
            return (slf.get_type(), args)
                .into_pyobject(py)
                .map(|t| t.into_any());
        };
        // The codes are keyword-only: `copyreg.__newobj_ex__(cls, args, kwargs)` calls `cls(*args, **kwargs)`.
        let kwargs = PyDict::new(py);
        kwargs.set_item("destination_codes", PyTuple::new(py, codes)?)?;
        let rebuild = py.import("copyreg")?.getattr("__newobj_ex__")?;
        (rebuild, (slf.get_type(), args, kwargs))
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

/// Where [`read_codes`] finds a fault, for messages.
const CODES: &str = "a problem's destination_codes";

/// A `tmo.ConfigError` with the message `msg`.
fn config_error(py: Python<'_>, msg: String) -> PyErr {
    match py
        .import("tmo.errors")
        .and_then(|m| m.getattr("ConfigError"))
        .and_then(|c| Ok(c.cast_into::<PyType>()?))
    {
        Ok(class) => PyErr::from_type(class, msg),
        Err(e) => e,
    }
}

/// `given` as N destination codes, or None for an empty sequence (no codes).
///
/// A code is a non-empty string without leading or trailing spaces (as Python's `str.strip` sees them), given
/// to one destination only, and never a whole number (what Python's `int` reads: it would be taken for a
/// destination index). The rules and messages are those of the files that name destinations
/// (`tmo.problem.codes`).
fn read_codes(given: &Bound<'_, PyAny>, n: usize) -> PyResult<Option<Arc<[String]>>> {
    let py = given.py();
    let fault = |msg: String| Err(config_error(py, msg));
    let seq = match given.cast::<PySequence>() {
        Ok(seq) if !given.is_instance_of::<PyString>() => seq,
        _ => {
            return fault(format!(
                "{CODES} must be a list of N strings, got {}",
                given.repr()?
            ))
        }
    };
    let int = py.get_type::<PyInt>();
    let mut codes = Vec::with_capacity(n);
    let mut seen: HashMap<String, usize> = HashMap::new();
    for (k, item) in seq.try_iter()?.enumerate() {
        let item = item?;
        let Ok(text) = item.cast::<PyString>() else {
            return fault(format!(
                "{CODES}: code {k} is {}, not a string",
                item.repr()?
            ));
        };
        let code = text.to_str()?.to_owned();
        if code.is_empty() || text.call_method0("strip")?.ne(text)? {
            return fault(format!(
                "{CODES}: code {k} is {}; a code is a non-empty string without leading or trailing spaces",
                item.repr()?
            ));
        }
        if int.call1((text,)).is_ok() {
            return fault(format!(
                "{CODES}: code {k} is {}, a whole number, which reads as a destination index; give codes \
                 that are not numbers (e.g. 'D{code}')",
                item.repr()?
            ));
        }
        if let Some(first) = seen.insert(code.clone(), k) {
            return fault(format!(
                "{CODES}: destinations {first} and {k} both have the code {}",
                item.repr()?
            ));
        }
        codes.push(code);
    }
    if codes.is_empty() {
        return Ok(None);
    }
    if codes.len() != n {
        return fault(format!(
            "{CODES}: {} codes for N = {n} destinations; give one code per destination, recirculation last",
            codes.len()
        ));
    }
    Ok(Some(codes.into()))
}

/// A function of `tmo.problem.record`, where the problem's JSON form and its files are handled.
fn problem_file<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("tmo.problem.record")?.getattr(name)
}
