//! `tmo._core.trace_simulation`: one simulation traced for a replay (convert, release the GIL, call the core,
//! convert).

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tmo_core::mapping::{check, MappingPlan};
use tmo_core::metrics::COUNT_NAMES;
use tmo_core::rng::sim_rng;
use tmo_core::trace::trace;

use crate::errors::{mapping_length_error, param, py_result};
use crate::problem::PyProblem;

/// Runs one simulation traced step by step for a replay (the core's ``trace.rs``).
///
/// It is the run of simulation ``sim_index`` of mapping ``mapping_index`` of :func:`evaluate_batch` under
/// ``seed``: the same positions and counts (a test checks it), plus every task and every chute's state. Row 0
/// is the start, row ``t + 1`` the state after step ``t``.
///
/// Args:
///     problem: The problem.
///     theta: ``[M]`` int64 destinations per chute (a valid mapping).
///     seed: Master seed.
///     mapping_index: Index of the mapping in the seed derivation.
///     sim_index: Index of the simulation in the seed derivation.
///
/// Returns:
///     ``"positions"`` uint32 ``[T+1, N_a]`` cells; ``"chute_open"`` bool ``[T+1, M]``; ``"carrying"``
///     int64 ``[T+1, N_a]`` (the destination a robot carries, -1 none); per task, in the order given, int64
///     arrays ``"task_robot"``, ``"task_dest"`` and ``"task_chute"`` (-1 for a pick-up), ``"task_goal"``
///     (cell), ``"task_assigned"`` and ``"task_finished"`` (rows; -1 if unfinished at T); the counts
///     ``"pickups"``, ``"sorted"``, ``"recirculated"``, ``"closures"``, ``"closed_chute_steps"`` (int) and
///     ``"throughput"`` (float).
///
/// Raises:
///     MappingError: If the mapping is invalid.
///     ConfigError: If an index is negative or the trace would be too large.
#[pyfunction]
#[pyo3(signature = (problem, theta, *, seed = 0, mapping_index = 0, sim_index = 0))]
pub fn trace_simulation<'py>(
    py: Python<'py>,
    problem: &PyProblem,
    theta: PyReadonlyArray1<'py, i64>,
    seed: u64,
    mapping_index: i64,
    sim_index: i64,
) -> PyResult<Bound<'py, PyDict>> {
    let theta: Vec<i64> = theta.as_array().iter().copied().collect();
    let p = problem.inner.clone();
    let mapping: u64 = param("mapping_index", mapping_index)?;
    let sim: u32 = param("sim_index", sim_index)?;
    let chutes = p.floor().n_chutes();
    if theta.len() != chutes {
        return Err(mapping_length_error("theta", theta.len(), chutes));
    }
    let (tr, carrying) = py_result(py.detach(move || {
        let t = check(&theta, &p, None)?;
        let plan = MappingPlan::new(p.floor(), &t, p.n_destinations());
        let tr = trace(&p, &plan, sim_rng(seed, mapping, sim))?;
        let carrying = tr.carrying();
        Ok((tr, carrying))
    }))?;
    let rows = tr.outcome.horizon as usize + 1;
    let n_a = tr.positions.len() / rows;
    let m = tr.chute_open.len() / rows;
    let out = PyDict::new(py);
    let pos = Array2::from_shape_vec((rows, n_a), tr.positions).expect("rows x N_a");
    out.set_item("positions", pos.into_pyarray(py))?;
    let open = Array2::from_shape_vec((rows, m), tr.chute_open).expect("rows x M");
    out.set_item("chute_open", open.into_pyarray(py))?;
    let carry = Array2::from_shape_vec((rows, n_a), carrying).expect("rows x N_a");
    out.set_item("carrying", carry.into_pyarray(py))?;
    let col = |f: &dyn Fn(&tmo_core::trace::TaskRecord) -> i64| -> Vec<i64> {
        tr.tasks.iter().map(f).collect()
    };
    let opt = |v: Option<u32>| v.map_or(-1, i64::from);
    for (name, v) in [
        ("task_robot", col(&|t| i64::from(t.robot))),
        ("task_dest", col(&|t| opt(t.dest))),
        ("task_chute", col(&|t| opt(t.chute))),
        ("task_goal", col(&|t| i64::from(t.goal))),
        ("task_assigned", col(&|t| i64::from(t.assigned))),
        ("task_finished", col(&|t| opt(t.finished))),
    ] {
        out.set_item(name, v.into_pyarray(py))?;
    }
    for (k, name) in COUNT_NAMES.iter().enumerate() {
        out.set_item(name, tr.outcome.counts()[k] as i64)?;
    }
    out.set_item("throughput", tr.outcome.throughput())?;
    Ok(out)
}
