//! `tmo._core`: the thin PyO3 layer over `tmo-core`. Functions here only convert and check inputs, release the GIL,
//! call the core and convert outputs. The public API is the `tmo` Python package.
//!
//! Every class, method, property and function that Python sees carries its Python docstring as its doc comment
//! (Google style, the same text as in the type stub `tmo/_core.pyi`; `tests/test_core_docs.py` checks that the
//! two agree), so that `help()` and `inspect` show it at run time.

mod batch;
mod config;
mod errors;
mod floor;
mod interrupt;
mod mapping_ops;
mod problem;
mod trace;

use pyo3::prelude::*;

/// The native module of tmo: the thin PyO3 layer over the Rust core ``tmo-core``.
///
/// Functions here only convert and check inputs, release the GIL, call the core and convert outputs. The public
/// API is the :mod:`tmo` package, which re-exports these classes and wraps :func:`evaluate_batch`. Every member
/// carries its docstring at run time, where ``help`` shows it, and in the type stub ``tmo/_core.pyi``, which adds
/// the types.
///
/// Cell ids are ``row * cols + col`` with row 0 the first layout string. Chute *indices* are positions in
/// :attr:`Floor.chutes` (ascending cell id). Destinations are ``0..N-1`` by descending volume, ``N-1`` being
/// recirculation.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::init(m.py())?;
    m.add_class::<floor::PyFloor>()?;
    m.add_class::<config::PySimConfig>()?;
    m.add_class::<problem::PyProblem>()?;
    m.add_function(wrap_pyfunction!(floor::load_floor, m)?)?;
    m.add_function(wrap_pyfunction!(batch::evaluate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(batch::check_positions, m)?)?;
    m.add_function(wrap_pyfunction!(batch::seven_two_one, m)?)?;
    m.add_function(wrap_pyfunction!(batch::mapping_violations, m)?)?;
    m.add_function(wrap_pyfunction!(mapping_ops::volume_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(mapping_ops::repair_batch, m)?)?;
    m.add_function(wrap_pyfunction!(
        mapping_ops::chute_workstation_distance,
        m
    )?)?;
    m.add_function(wrap_pyfunction!(mapping_ops::greedy_min_dist, m)?)?;
    m.add_function(wrap_pyfunction!(mapping_ops::greedy_cluster, m)?)?;
    m.add_function(wrap_pyfunction!(mapping_ops::measures_batch, m)?)?;
    m.add_function(wrap_pyfunction!(mapping_ops::destination_spreads, m)?)?;
    m.add_function(wrap_pyfunction!(trace::trace_simulation, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
