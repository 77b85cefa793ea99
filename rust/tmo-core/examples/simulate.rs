//! Runs simulations of a sampled mapping on a study setup and prints their counts and time.
//!
//! `cargo run --release --example simulate -- SETUP PRESET N_SIMS` (defaults: 1 paper 3). Used for profiling.
//! Besides the wall time it prints the thread's CPU time per simulation (Linux: `/proc/thread-self/schedstat`),
//! which other processes on a shared machine disturb less.

use std::time::Instant;

#[path = "../tests/common/mappings.rs"]
mod mappings;

use mappings::sampled_theta;
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::Problem;

/// Nanoseconds the calling thread has run on a CPU, if the system says (Linux).
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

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
    let opts = BatchOptions {
        n_sims: 1,
        n_threads: Some(1),
        ..Default::default()
    };
    let (mut wall, mut cpu) = (0.0, Some(0u64));
    for s in 0..n_sims {
        let (t1, c1) = (Instant::now(), thread_cpu_ns());
        // simulation s of the mapping: the stream of mapping index s, simulation 0
        let res = evaluate_batch(
            &problem,
            &theta,
            &BatchOptions {
                index_offset: s as u64,
                ..opts
            },
        )?;
        wall += t1.elapsed().as_secs_f64();
        cpu = cpu
            .zip(c1)
            .zip(thread_cpu_ns())
            .map(|((c, a), b)| c + (b - a));
        let o = &res.outcomes[0];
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
    let cpu = cpu.map_or("?".to_string(), |c| {
        format!("{:.4}", c as f64 * 1e-9 / n_sims as f64)
    });
    println!(
        "setup {setup} {preset}: tables {:.1} ms, {:.4} s per simulation, {cpu} s CPU per simulation, \
         {:.2e} robot-steps/s",
        t_tables.as_secs_f64() * 1e3,
        wall / n_sims as f64,
        steps / wall
    );
    Ok(())
}
