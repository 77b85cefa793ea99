//! `tmo._core.evaluate_batch` and the other batch entry points: convert, release the GIL, call the core, convert.

use numpy::ndarray::{Array2, Array3, Array4};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tmo_core::batch::{evaluate_batch_until, BatchOptions};
use tmo_core::metrics::{COUNT_NAMES, METRIC_NAMES};
use tmo_core::sim::SimOptions;

use crate::errors::{batch_width_error, param, py_result, Int};
use crate::floor::PyFloor;
use crate::interrupt::run_interruptible;
use crate::problem::PyProblem;

/// Runs ``B x n_sims`` simulations with the GIL released and returns their results as numpy arrays.
///
/// Simulation ``s`` of mapping ``b`` uses the ChaCha8 stream keyed by ``seed`` with stream id
/// ``(index_offset + b) << 32 | s``: results are identical for any ``n_threads``, and chunks of a batch with
/// matching ``index_offset`` give the same results as the whole batch. Prefer :func:`tmo.evaluate_batch`.
///
/// Args:
///     problem: The problem.
///     thetas: ``[B, M]`` int64 destinations per chute.
///     n_sims: Simulations per mapping (at least 1).
///     seed: Master seed.
///     n_threads: Threads of the local pool (None = all cores; 1 runs in the calling thread).
///     index_offset: Index of the first mapping in the seed derivation.
///     record_visits: Also return ``"visits"``, ``[B, n_sims, rows*cols]`` uint32 robot-steps per cell.
///     record_positions: Also return ``"positions"``, ``[B, n_sims, T+1, N_a]`` uint32 robot cells at
///         ``t = 0`` and after every step.
///     check_plan: Check every step with the plan validator.
///     record_usage: Also return uint32 ``"dest_recirculated"`` ``[B, n_sims, N]`` (drops of each
///         destination sent to recirculation because all its chutes were closed), ``"chute_drops"``
///         ``[B, n_sims, M]`` (packages dropped into each chute) and ``"chute_closed_steps"``
///         ``[B, n_sims, M]`` (closed steps of each chute, cut at T), and float64 ``"chute_noise_excess"``
///         and ``"chute_noise_excess_late"`` ``[B, n_sims, M]`` (per chute, the sum over its closures of the
///         drawn closed-time noise minus its mean, and the same weighted by ``(T - t) / T``).
///
/// Returns:
///     ``[B, n_sims]`` arrays: int64 ``"pickups"``, ``"sorted"``, ``"recirculated"``, ``"closures"``,
///     ``"closed_chute_steps"`` and float64 ``"throughput"``, ``"recirculation_rate"``,
///     ``"sorted_per_step"``, ``"recirculated_share"``, plus the recorded arrays asked for.
///
/// Raises:
///     MappingError: If ``M`` is wrong or a mapping is invalid (the message names the first invalid one).
///     ConfigError: If ``n_sims`` or ``n_threads`` is 0.
///     InternalError: If ``check_plan`` finds a broken plan (a bug in tmo).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (problem, thetas, *, n_sims = Int(5), seed = Int(0), n_threads = None, index_offset = Int(0),
                    record_visits = false, record_positions = false, check_plan = false,
                    record_usage = false),
       text_signature = "(problem, thetas, *, n_sims=5, seed=0, n_threads=None, index_offset=0, \
                          record_visits=False, record_positions=False, check_plan=False, record_usage=False)")]
pub fn evaluate_batch<'py>(
    py: Python<'py>,
    problem: &PyProblem,
    thetas: PyReadonlyArray2<'py, i64>,
    n_sims: Int,
    seed: Int,
    n_threads: Option<Int>,
    index_offset: Int,
    record_visits: bool,
    record_positions: bool,
    check_plan: bool,
    record_usage: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let flat: Vec<i64> = thetas.as_array().iter().copied().collect();
    let (b, m) = thetas.as_array().dim();
    let p = problem.inner.clone();
    if m != p.floor().n_chutes() {
        return Err(batch_width_error("thetas", (b, m), p.floor().n_chutes()));
    }
    let opts = BatchOptions {
        n_sims: param("n_sims", n_sims)?,
        seed: param("seed", seed)?,
        n_threads: n_threads.map(|n| param("n_threads", n)).transpose()?,
        index_offset: param("index_offset", index_offset)?,
        sim: SimOptions {
            record_visits,
            record_positions,
            check_plan,
            record_usage,
        },
    };
    // the simulations and the flattening of the recorded arrays run with the GIL released, on a thread of their
    // own that Ctrl-C stops within a few hundred timesteps of a simulation
    let (res, visits, positions) = py_result(run_interruptible(py, move |cancel| {
        let res = evaluate_batch_until(&p, &flat, &opts, cancel)?;
        let flatten = |pick: fn(&tmo_core::SimOutcome) -> Option<&Vec<u32>>| -> Vec<u32> {
            res.outcomes
                .iter()
                .flat_map(|o| pick(o).map_or(&[][..], Vec::as_slice))
                .copied()
                .collect()
        };
        let visits = flatten(|o| o.visits.as_ref());
        let positions = flatten(|o| o.positions.as_ref());
        Ok((res, visits, positions))
    })?)?;
    let s = res.n_sims;
    let out = PyDict::new(py);
    for (k, name) in COUNT_NAMES.iter().enumerate() {
        let v: Vec<i64> = res.outcomes.iter().map(|o| o.counts()[k] as i64).collect();
        let a = Array2::from_shape_vec((b, s), v).expect("B x S values");
        out.set_item(name, a.into_pyarray(py))?;
    }
    for (k, name) in METRIC_NAMES.iter().enumerate() {
        let v: Vec<f64> = res.outcomes.iter().map(|o| o.metrics()[k]).collect();
        let a = Array2::from_shape_vec((b, s), v).expect("B x S values");
        out.set_item(name, a.into_pyarray(py))?;
    }
    let recorded = Recorded {
        visits,
        positions,
        visits_on: record_visits,
        usage_on: record_usage,
        positions_on: record_positions,
    };
    add_recorded(py, &out, &problem.inner, &res, recorded, (b, s, m))?;
    Ok(out)
}

/// What a batch recorded besides its counts, flattened with the GIL released.
struct Recorded {
    visits: Vec<u32>,
    positions: Vec<u32>,
    visits_on: bool,
    usage_on: bool,
    positions_on: bool,
}

/// Adds the recorded arrays (visits, usage, positions) of a batch to its result dict.
fn add_recorded<'py>(
    py: Python<'py>,
    out: &Bound<'py, PyDict>,
    problem: &tmo_core::Problem,
    res: &tmo_core::batch::BatchResult,
    rec: Recorded,
    (b, s, m): (usize, usize, usize),
) -> PyResult<()> {
    let Recorded {
        visits, positions, ..
    } = rec;
    let n_cells = problem.floor().grid().len();
    if rec.visits_on {
        out.set_item(
            "visits",
            Array3::from_shape_vec((b, s, n_cells), visits)
                .expect("visits")
                .into_pyarray(py),
        )?;
    }
    if rec.usage_on {
        let n_dest = problem.n_destinations();
        let outs = &res.outcomes;
        let recirc = usage_array(outs, |u| &u.dest_recirculated, (b, s, n_dest));
        out.set_item("dest_recirculated", recirc.into_pyarray(py))?;
        let drops = usage_array(outs, |u| &u.chute_drops, (b, s, m));
        out.set_item("chute_drops", drops.into_pyarray(py))?;
        let closed = usage_array(outs, |u| &u.chute_closed_steps, (b, s, m));
        out.set_item("chute_closed_steps", closed.into_pyarray(py))?;
        let excess = usage_array(outs, |u| &u.chute_noise_excess, (b, s, m));
        out.set_item("chute_noise_excess", excess.into_pyarray(py))?;
        let late = usage_array(outs, |u| &u.chute_noise_excess_late, (b, s, m));
        out.set_item("chute_noise_excess_late", late.into_pyarray(py))?;
    }
    if rec.positions_on {
        let (t, a) = (problem.horizon() as usize + 1, problem.n_agents());
        out.set_item(
            "positions",
            Array4::from_shape_vec((b, s, t, a), positions)
                .expect("positions")
                .into_pyarray(py),
        )?;
    }
    Ok(())
}

/// Checks a recorded run with the plan validator.
///
/// The first row must be conflict-free; each later row must follow from the previous one by moves to equal or
/// 4-adjacent traversable cells with no two robots on one cell and no two robots swapping cells.
///
/// Args:
///     floor: The floor of the run.
///     positions: ``[T+1, N_a]`` int64 cell ids (use :func:`tmo.check_positions` for other integer dtypes).
///
/// Returns:
///     None if the run is valid, else a description of the first violation (step, robots and cells).
#[pyfunction]
pub fn check_positions(
    py: Python<'_>,
    floor: &PyFloor,
    positions: PyReadonlyArray2<'_, i64>,
) -> PyResult<Option<String>> {
    let (_, a) = positions.as_array().dim();
    let n = floor.inner.grid().len() as i64;
    let flat: Vec<u32> = positions
        .as_array()
        .iter()
        .map(|&x| {
            if (0..n).contains(&x) {
                x as u32
            } else {
                u32::MAX
            }
        })
        .collect();
    let f = floor.inner.clone();
    Ok(py.detach(move || {
        tmo_core::validate::check_positions(f.grid(), a, &flat)
            .err()
            .map(|e| e.to_string())
    }))
}

/// The study's 7:2:1 destination weights over ``n`` entries, normalised to sum 1.
///
/// 10% of the entries carry 70% of the volume, the next 20% carry 20% and the rest 10%, with ``1/(i+1)``
/// weighting inside each tier.
///
/// Args:
///     n: Number of entries (N, recirculation included).
///     legacy: Reproduce the study code, which leaves entry ``floor(0.3 n)`` at zero (e.g. 30 for n = 100).
///
/// Returns:
///     ``[n]`` weights.
///
/// Raises:
///     ConfigError: If ``n`` is 0.
#[pyfunction]
#[pyo3(signature = (n, *, legacy = false))]
pub fn seven_two_one<'py>(
    py: Python<'py>,
    n: usize,
    legacy: bool,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    py_result(py.detach(|| tmo_core::weights::seven_two_one(n, legacy))).map(|w| w.into_pyarray(py))
}

/// Every way in which ``theta`` is not a valid mapping for ``problem``.
///
/// Args:
///     problem: The problem.
///     theta: ``[M]`` int64 destinations per chute.
///
/// Returns:
///     An empty list for a valid mapping, else tuples ``("length", got, expected)`` (reported alone),
///     ``("out_of_range", chute, destination)`` and ``("no_chute", -1, destination)``.
#[pyfunction]
pub fn mapping_violations(
    py: Python<'_>,
    problem: &PyProblem,
    theta: PyReadonlyArray1<'_, i64>,
) -> Vec<(String, i64, i64)> {
    let th: Vec<i64> = theta.as_array().to_vec();
    let p = &problem.inner;
    let (m, n) = (p.floor().n_chutes(), p.n_destinations());
    py.detach(move || tmo_core::mapping::violations_with(&th, m, n, p.rules()))
        .into_iter()
        .map(|v| match v {
            tmo_core::mapping::Violation::Length { got, expected } => {
                ("length".into(), got as i64, expected as i64)
            }
            tmo_core::mapping::Violation::OutOfRange { chute, dest } => {
                ("out_of_range".into(), chute as i64, dest)
            }
            tmo_core::mapping::Violation::NoChute { dest } => ("no_chute".into(), -1, dest as i64),
            tmo_core::mapping::Violation::DisabledAssigned { chute, dest } => {
                ("disabled_assigned".into(), chute as i64, dest)
            }
            tmo_core::mapping::Violation::PinMoved { chute, dest, .. } => {
                ("pin_moved".into(), chute as i64, dest)
            }
        })
        .collect()
}

/// One recorded usage array of every simulation, stacked into a `[B, S, len]` array.
fn usage_array<T: Clone>(
    outcomes: &[tmo_core::SimOutcome],
    pick: fn(&tmo_core::metrics::Usage) -> &Vec<T>,
    shape: (usize, usize, usize),
) -> Array3<T> {
    let v: Vec<T> = outcomes
        .iter()
        .flat_map(|o| {
            o.usage
                .as_ref()
                .map(|u| pick(u).clone())
                .unwrap_or_default()
        })
        .collect();
    Array3::from_shape_vec(shape, v).expect("every simulation recorded its usage")
}
