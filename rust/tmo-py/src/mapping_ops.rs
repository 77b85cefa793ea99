//! Mapping operations of `tmo._core`: volume bounds, exact repair, greedy mappings and the QD measures.
//! Convert, release the GIL, call the core, convert.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use tmo_core::{greedy, mapping, measures, repair, Problem};

use crate::errors::{param, py_result, CoreError, Int};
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
        return py_result(Err(tmo_core::Error::MappingLength {
            at: "s".into(),
            got: m,
            expected,
        }));
    }
    Ok((b, a.iter().copied().collect()))
}

/// The volume bounds U_j of a problem's destinations for `delta` (documented in `tmo/_core.pyi`).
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

/// Exact repair of a `[B, M]` batch of mappings with the GIL released (documented in `tmo/_core.pyi`).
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

/// Path length from each chute to the nearest workstation (documented in `tmo/_core.pyi`).
#[pyfunction]
pub fn chute_workstation_distance<'py>(
    py: Python<'py>,
    floor: &PyFloor,
) -> Bound<'py, PyArray1<i64>> {
    let f = floor.inner.clone();
    let d = py.detach(move || greedy::chute_workstation_distance(&f));
    to_i64(py, &d)
}

/// The min-dist greedy mapping (documented in `tmo/_core.pyi`).
#[pyfunction]
pub fn greedy_min_dist<'py>(py: Python<'py>, problem: &PyProblem) -> Bound<'py, PyArray1<i64>> {
    let p = problem.inner.clone();
    let theta = py.detach(move || greedy::min_dist(&p));
    to_i64(py, &theta)
}

/// The cluster greedy mapping (documented in `tmo/_core.pyi`).
#[pyfunction]
pub fn greedy_cluster<'py>(py: Python<'py>, problem: &PyProblem) -> Bound<'py, PyArray1<i64>> {
    let p = problem.inner.clone();
    let theta = py.detach(move || greedy::cluster(&p));
    to_i64(py, &theta)
}

/// AMDW and ACD of a `[B, M]` batch of valid mappings with the GIL released (documented in `tmo/_core.pyi`).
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

/// Each destination's chute spread for a `[B, M]` batch of valid mappings (documented in `tmo/_core.pyi`).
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
