//! Runs simulations of a sampled mapping on a study setup and prints their counts and time.
//!
//! `cargo run --release --example simulate -- SETUP PRESET N_SIMS` (defaults: 1 paper 3). Used for profiling.

use std::time::Instant;

#[path = "../tests/common/mappings.rs"]
mod mappings;

use mappings::sampled_theta;
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::Problem;

fn main() -> tmo_core::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let setup: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let preset = args.get(2).map_or("paper", String::as_str);
    let n_sims: u32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    let problem = Problem::setup(setup, preset)?;
    let theta = sampled_theta(&problem, 1);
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
