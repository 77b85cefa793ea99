//! Mapping operations of `tmo._core`: volume bounds, exact repair, greedy mappings and the QD measures.
//! Convert, release the GIL, call the core, convert.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use tmo_core::{greedy, mapping, measures, repair, Problem};

use crate::errors::{batch_width_error, param, py_result, CoreError, Int};
use crate::floor::PyFloor;
use crate::problem::PyProblem;

fn to_i64<'py>(py: Python<'py>, v: &[u32]) -> Bound<'py, PyArray1<i64>> {
    v.iter()
        .map(|&x| i64::from(x))
        .collect::<Vec<_>>()
        .into_pyarray(py)
}

/// A shape mismatch between the core's output and the array it fills: a bug in tmo.
fn internal(e: impl std::fmt::Display) -> PyErr {
    PyErr::from(CoreError(tmo_core::Error::Internal(e.to_string())))
}

/// The `[B, M]` batch as a flat row-major vector, after checking that M is the floor's number of chutes.
fn flat_batch(
    problem: &Problem,
    thetas: &PyReadonlyArray2<'_, i64>,
) -> PyResult<(usize, Vec<i64>)> {
    let a = thetas.as_array();
    let (b, m) = a.dim();
    let expected = problem.floor().n_chutes();
    if m != expected {
        return Err(batch_width_error("thetas", (b, m), expected));
    }
    Ok((b, a.iter().copied().collect()))
}

/// The volume bound of each destination: ``U_j = ceil(max(1, delta * M * v_j))``.
///
/// ``v`` is the problem's weight vector normalised over all N entries (recirculation included) and ``M`` the
/// floor's number of chutes. A valid mapping in the sense of :func:`repair_batch` gives destination ``j``
/// between 1 and ``U_j`` chutes.
///
/// Args:
///     problem: The problem.
///     delta: The slack factor (the study uses 1.5); a finite number > 0.
///
/// Returns:
///     ``[N]`` int64 bounds.
///
/// Raises:
///     ConfigError: If ``delta`` is not a finite number > 0.
#[pyfunction]
#[pyo3(signature = (problem, delta = 1.5))]
pub fn volume_bounds<'py>(
    py: Python<'py>,
    problem: &PyProblem,
    delta: f64,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    py_result(repair::check_delta(delta))?;
    let p = &problem.inner;
    let u = py.detach(|| repair::volume_bounds(p.weights(), p.n_enabled_chutes(), delta));
    Ok(to_i64(py, &u))
}

/// Repairs each mapping of a batch to the valid mapping with the fewest changed chutes, GIL released.
///
/// Exact: with ``c_j`` the in-range entries equal to ``j``, ``E`` the out-of-range entries
/// plus ``sum_j max(0, c_j - U_j)`` and ``D`` the number of destinations with ``c_j = 0``, exactly
/// ``max(E, D)`` chutes change, which is the optimum of the MILP. Deterministic: the chutes freed are the
/// highest-index ones of over-full destinations (then, if needed, of the fullest destinations); freed chutes,
/// in ascending index, go first to the empty destinations (ascending), then to the destination with the most
/// spare capacity ``U_j - n_j`` (ties: lowest index). A valid mapping comes back unchanged. Results are
/// identical for any ``n_threads``.
///
/// Args:
///     problem: The problem.
///     thetas: ``[B, M]`` int64 destinations per chute; any values (entries outside ``0..N`` always change).
///     delta: The slack factor of the volume bounds (see :func:`volume_bounds`).
///     n_threads: Threads of the local pool (None = all cores; 1 runs in the calling thread).
///
/// Returns:
///     ``[B, M]`` int64 valid mappings: every destination has ``1..=U_j`` chutes.
///
/// Raises:
///     MappingError: If ``thetas`` does not have ``M`` columns.
///     ConfigError: If the problem is infeasible (fewer chutes than destinations, or more chutes than
///         ``sum_j U_j``: raise ``delta``), checked before any work; if ``delta`` is not a finite number > 0;
///         if ``n_threads`` is 0 or negative.
#[pyfunction]
#[pyo3(signature = (problem, thetas, *, delta = 1.5, n_threads = None))]
pub fn repair_batch<'py>(
    py: Python<'py>,
    problem: &PyProblem,
    thetas: PyReadonlyArray2<'py, i64>,
    delta: f64,
    n_threads: Option<Int>,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    py_result(repair::check_delta(delta))?;
    let n_threads = n_threads.map(|n| param("n_threads", n)).transpose()?;
    let p = problem.inner.clone();
    if !p.rules().is_empty() {
        return py_result(Err(tmo_core::Error::BadParameter {
            name: "problem",
            value: "a problem with disabled or pinned chutes".into(),
            fix: "the closed-form repair does not keep chute rules; use tmo.repair, which does"
                .into(),
        }));
    }
    let (b, flat) = flat_batch(&p, &thetas)?;
    let m = p.floor().n_chutes();
    let out = py_result(py.detach(move || {
        let bounds = repair::volume_bounds(p.weights(), m, delta);
        repair::repair_batch(&flat, m, p.n_destinations(), &bounds, n_threads)
    }))?;
    let v: Vec<i64> = out.into_iter().map(i64::from).collect();
    let a = Array2::from_shape_vec((b, m), v).map_err(internal)?;
    Ok(a.into_pyarray(py))
}

/// Path length from each chute to the nearest workstation.
///
/// The breadth-first-search distance from the chute with that chute made passable and every other chute and
/// obstacle blocked: 1 plus the smallest distance to a workstation among the chute's traversable
/// 4-neighbours. Min-dist greedy sorts chutes by it and the AMDW measure averages it.
///
/// Args:
///     floor: The floor.
///
/// Returns:
///     ``[M]`` int64 distances, in chute-index order.
#[pyfunction]
pub fn chute_workstation_distance<'py>(
    py: Python<'py>,
    floor: &PyFloor,
) -> Bound<'py, PyArray1<i64>> {
    let f = floor.inner.clone();
    let d = py.detach(move || greedy::chute_workstation_distance(&f));
    to_i64(py, &d)
}

/// The min-dist greedy mapping of the study.
///
/// Chutes are taken in ascending :func:`chute_workstation_distance` (ties by chute index); destinations in
/// descending weight (stable in index), destination ``k`` wanting ``m_k = floor(v_k * M) + 1`` chutes. Each
/// destination in turn takes the next chutes while it has fewer than ``m_k`` and more chutes remain than
/// destinations after it. Always valid (every destination gets a chute); chutes left over after the loop
/// (only possible through rounding) go one each to the destinations in order, cycling.
///
/// Args:
///     problem: The problem.
///
/// Returns:
///     ``[M]`` int64 destination per chute.
#[pyfunction]
pub fn greedy_min_dist<'py>(py: Python<'py>, problem: &PyProblem) -> Bound<'py, PyArray1<i64>> {
    let p = problem.inner.clone();
    let theta = py.detach(move || greedy::min_dist(&p));
    to_i64(py, &theta)
}

/// The cluster greedy mapping of the study.
///
/// Destinations in descending weight (stable in index); the destination at 0-based position ``k`` takes
/// ``min(m_k, max(remaining - (N - k - 1), 0))`` chutes: first the lowest-index chute (``k = 0``) or the
/// unassigned chute with the largest mean Euclidean distance to the centroids of the destinations already
/// placed, then repeatedly the unassigned chute with the smallest mean Euclidean distance to its chosen
/// chutes; then its centroid is recorded. Distances are between chute cells in ``(row, col)`` coordinates;
/// ties (within a relative 1e-9) go to the lowest chute index. Always valid; leftovers as in
/// :func:`greedy_min_dist`.
///
/// Args:
///     problem: The problem.
///
/// Returns:
///     ``[M]`` int64 destination per chute.
#[pyfunction]
pub fn greedy_cluster<'py>(py: Python<'py>, problem: &PyProblem) -> Bound<'py, PyArray1<i64>> {
    let p = problem.inner.clone();
    let theta = py.detach(move || greedy::cluster(&p));
    to_i64(py, &theta)
}

/// The two QD measures, AMDW and ACD, of each mapping of a batch, with the GIL released.
///
/// Both are taken over the chutes of the high-volume destinations: the top ``top_share`` of the ``N - 1``
/// package destinations by weight (recirculation excluded; ``round(top_share * (N - 1))``, at least 1; ties
/// by index). AMDW is the mean :func:`chute_workstation_distance` of those chutes; ACD the mean Euclidean
/// distance, in ``(row, col)`` cells, of each of those chutes to the centroid of its own destination's
/// chutes.
///
/// Args:
///     problem: The problem.
///     thetas: ``[B, M]`` int64 valid mappings.
///     top_share: Share of the package destinations measured, in ``(0, 1]``.
///
/// Returns:
///     ``[B, 2]`` float64: column 0 AMDW, column 1 ACD.
///
/// Raises:
///     MappingError: If ``thetas`` does not have ``M`` columns or a mapping is invalid (the message names the
///         first invalid one).
///     ConfigError: If ``top_share`` is not in ``(0, 1]``.
#[pyfunction]
#[pyo3(signature = (problem, thetas, *, top_share = 0.05))]
pub fn measures_batch<'py>(
    py: Python<'py>,
    problem: &PyProblem,
    thetas: PyReadonlyArray2<'py, i64>,
    top_share: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = problem.inner.clone();
    let (b, flat) = flat_batch(&p, &thetas)?;
    let rows = py_result(py.detach(move || measures::measures_batch(&p, &flat, top_share)))?;
    let v: Vec<f64> = rows.into_iter().flatten().collect();
    let a = Array2::from_shape_vec((b, 2), v).map_err(internal)?;
    Ok(a.into_pyarray(py))
}

/// Each destination's chute spread ``x_d`` for a batch of valid mappings.
///
/// ``x_d`` is the mean Euclidean distance, in ``(row, col)`` cells, of the destination's chutes from their
/// centroid (0 for a single chute): the value the simulator puts into the closed time
/// ``closed_coef * x_d**2 + closed_base`` of each of the destination's chutes.
///
/// Args:
///     problem: The problem.
///     thetas: ``[B, M]`` int64 valid mappings.
///
/// Returns:
///     ``[B, N]`` float64 spreads (the recirculation destination's included).
///
/// Raises:
///     MappingError: If ``thetas`` does not have ``M`` columns or a mapping is invalid (the message names the
///         first invalid one).
#[pyfunction]
pub fn destination_spreads<'py>(
    py: Python<'py>,
    problem: &PyProblem,
    thetas: PyReadonlyArray2<'py, i64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = problem.inner.clone();
    let (b, flat) = flat_batch(&p, &thetas)?;
    let n = p.n_destinations();
    let v = py_result(py.detach(move || {
        let m = p.floor().n_chutes();
        let mut v = Vec::with_capacity(b * n);
        for (i, row) in flat.chunks(m.max(1)).enumerate() {
            let theta = mapping::check(row, &p, (b > 1).then_some(i))?;
            v.extend(mapping::spreads(p.floor(), &theta, n));
        }
        Ok(v)
    }))?;
    let a = Array2::from_shape_vec((b, n), v).map_err(internal)?;
    Ok(a.into_pyarray(py))
}
