//! Runs simulations of a sampled mapping on a study setup and prints their counts and time.
//!
//! `cargo run --release --example simulate -- SETUP PRESET N_SIMS` (defaults: 1 paper 3). Used for profiling.

use std::time::Instant;

use rand::RngExt;
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::Problem;

fn main() -> tmo_core::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let setup: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let preset = args.get(2).map_or("paper", String::as_str);
    let n_sims: u32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    let problem = Problem::setup(setup, preset)?;
    let m = problem.floor().n_chutes();
    let n = problem.n_destinations();
    // a sampled mapping: destination i % N for the first N chutes, then drawn from the weights
    let mut rng = tmo_core::rng::sim_rng(1, 0, 0);
    let cum: Vec<f64> = problem
        .weights()
        .iter()
        .scan(0.0, |s, w| {
            *s += w;
            Some(*s)
        })
        .collect();
    let theta: Vec<i64> = (0..m)
        .map(|i| {
            if i < n {
                i as i64
            } else {
                let u: f64 = rng.random();
                cum.iter().position(|&c| u < c).unwrap_or(n - 1) as i64
            }
        })
        .collect();
    let t0 = Instant::now();
    problem.floor().tables();
    let t_tables = t0.elapsed();
    let t1 = Instant::now();
    let res = evaluate_batch(
        &problem,
        &theta,
        &BatchOptions {
            n_sims,
            n_threads: Some(1),
            ..Default::default()
        },
    )?;
    let el = t1.elapsed().as_secs_f64();
    for o in &res.outcomes {
        println!(
            "throughput {:.3}  recirc {:.4}  pickups {} sorted {} recirculated {} closures {}",
            o.throughput(),
            o.recirculation_rate(),
            o.pickups,
            o.sorted,
            o.recirculated,
            o.closures
        );
    }
    let steps = problem.n_agents() as f64 * problem.horizon() as f64 * n_sims as f64;
    println!(
        "setup {setup} {preset}: tables {:.1} ms, {:.4} s per simulation, {:.2e} robot-steps/s",
        t_tables.as_secs_f64() * 1e3,
        el / n_sims as f64,
        steps / el
    );
    Ok(())
}
