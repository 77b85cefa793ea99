//! The fixed mappings that tests, benchmarks and the profiling example simulate.
//!
//! Included by `tests/common/mod.rs`, and by path by `benches/sim.rs` and `examples/simulate.rs`.
#![allow(dead_code)]

use rand::RngExt;
use tmo_core::rng::sim_rng;
use tmo_core::Problem;

/// `theta[i] = i % n`: every destination gets a chute when `M >= n`.
pub fn round_robin(m: usize, n: usize) -> Vec<i64> {
    (0..m as i64).map(|i| i % n as i64).collect()
}

/// A valid mapping: destination i for chute i < N, then destinations drawn from the weights with `seed`.
pub fn sampled_theta(problem: &Problem, seed: u64) -> Vec<i64> {
    let (m, n) = (problem.floor().n_chutes(), problem.n_destinations());
    let mut rng = sim_rng(seed, 0, 0);
    let cum: Vec<f64> = problem
        .weights()
        .iter()
        .scan(0.0, |s, w| Some(*s + w).inspect(|x| *s = *x))
        .collect();
    (0..m)
        .map(|i| {
            if i < n {
                i as i64
            } else {
                let u: f64 = rng.random();
                cum.iter().position(|&c| u < c).unwrap_or(n - 1) as i64
            }
        })
        .collect()
}
