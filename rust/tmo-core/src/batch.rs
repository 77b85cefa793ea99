//! Batch evaluation: B mappings x n_sims simulations on a local rayon pool.
//!
//! Simulation s of mapping b uses the stream `sim_rng(seed, index_offset + b, s)`, so results are bit-identical
//! whatever the number of threads, and a batch split into chunks (with matching offsets) gives the same results as
//! the whole batch.

use crate::limits;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mapping::{check, MappingPlan};
use crate::metrics::SimOutcome;
use crate::problem::Problem;
use crate::rng::sim_rng;
use crate::sim::{simulate_until, Scratch, SimOptions};

/// How to run a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BatchOptions {
    /// Simulations per mapping (N_e).
    pub n_sims: u32,
    /// Master seed.
    pub seed: u64,
    /// Worker threads (`None`: all cores; 1: run in the calling thread).
    pub n_threads: Option<usize>,
    /// Index of the batch's first mapping in the seed derivation (for chunked batches).
    pub index_offset: u64,
    /// What each simulation records.
    pub sim: SimOptions,
}

impl Default for BatchOptions {
    fn default() -> Self {
        BatchOptions {
            n_sims: 5,
            seed: 0,
            n_threads: None,
            index_offset: 0,
            sim: SimOptions::default(),
        }
    }
}

/// Outcomes of a batch, mapping-major: `outcomes[b * n_sims + s]`.
#[derive(Debug, Clone)]
pub struct BatchResult {
    /// Number of mappings B.
    pub n_mappings: usize,
    /// Simulations per mapping.
    pub n_sims: usize,
    /// One outcome per (mapping, simulation).
    pub outcomes: Vec<SimOutcome>,
}

impl BatchResult {
    /// Mean throughput of each mapping.
    pub fn mean_throughput(&self) -> Vec<f64> {
        self.outcomes
            .chunks(self.n_sims.max(1))
            .map(|c| c.iter().map(SimOutcome::throughput).sum::<f64>() / c.len() as f64)
            .collect()
    }
}

pub use crate::limits::resolve_threads;

/// Evaluates `thetas`, a row-major `[B, M]` array of destinations, with `opts.n_sims` simulations each.
///
/// Every mapping is checked first (the error names the first invalid one). The floor's distance tables are built
/// once, on the batch's threads, and shared by all simulations.
pub fn evaluate_batch(
    problem: &Problem,
    thetas: &[i64],
    opts: &BatchOptions,
) -> Result<BatchResult> {
    evaluate_batch_until(problem, thetas, opts, &AtomicBool::new(false))
}

/// [`evaluate_batch`], stopped early when `cancel` is set: every simulation checks it before it starts and every
/// [`crate::sim::CANCEL_EVERY`] timesteps ([`simulate_until`]), so a cancelled batch returns [`Error::Cancelled`]
/// within a fraction of a second, however long its simulations (its results are dropped).
pub fn evaluate_batch_until(
    problem: &Problem,
    thetas: &[i64],
    opts: &BatchOptions,
    cancel: &AtomicBool,
) -> Result<BatchResult> {
    let m = problem.floor().n_chutes();
    if opts.n_sims == 0 {
        return Err(Error::BadParameter {
            name: "n_sims",
            value: "0".into(),
            fix: "use at least 1 simulation".into(),
        });
    }
    limits::check_threads(opts.n_threads)?;
    if thetas.len() % m != 0 {
        return Err(Error::BatchShape {
            len: thetas.len(),
            chutes: m,
        });
    }
    let b = thetas.len() / m;
    if opts.index_offset.saturating_add(b as u64) > limits::MAX_MAPPING_INDEX {
        return Err(Error::BadParameter {
            name: "index_offset",
            value: opts.index_offset.to_string(),
            fix: format!(
                "index_offset + mappings must be at most 2**32 ({} + {b} is not): the random streams of \
                 larger indices would repeat those of smaller ones",
                opts.index_offset
            ),
        });
    }
    let outcomes_bytes = (b as u64)
        .saturating_mul(opts.n_sims as u64)
        .saturating_mul(std::mem::size_of::<SimOutcome>() as u64);
    limits::check_memory(
        "the outcomes of this batch",
        outcomes_bytes,
        "run fewer mappings or simulations per call",
    )?;
    if opts.sim.record_positions {
        let sims = b as u64 * opts.n_sims as u64;
        let need = limits::positions_bytes(sims, problem.horizon(), problem.n_agents());
        limits::check_memory(
            "the recorded positions of this batch",
            need,
            "record fewer simulations, robots or steps",
        )?;
    }
    let checked: Vec<Vec<u32>> = thetas
        .chunks(m)
        .enumerate()
        .map(|(i, th)| check(th, problem, (b > 1).then_some(i)))
        .collect::<Result<_>>()?;
    let threads = resolve_threads(opts.n_threads);
    let pool = (threads > 1)
        .then(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .thread_name(|i| format!("tmo-sim-{i}"))
                .build()
                .map_err(|e| Error::Internal(format!("cannot start {threads} threads: {e}")))
        })
        .transpose()?;
    // the floor's tables, built on the batch's threads if they are not yet, before the plans that read them
    let floor = problem.floor();
    match &pool {
        Some(pool) => pool.install(|| floor.tables_with(Some(threads))),
        None => floor.tables_with(Some(1)),
    };
    let plans: Vec<MappingPlan> = checked
        .iter()
        .map(|t| MappingPlan::new(floor, t, problem.n_destinations()))
        .collect();
    let n_sims = opts.n_sims as usize;
    let run = |scratch: &mut Scratch, k: usize| {
        if cancel.load(Ordering::Relaxed) {
            return Err(Error::Cancelled);
        }
        let (bi, s) = (k / n_sims, k % n_sims);
        let rng = sim_rng(opts.seed, opts.index_offset + bi as u64, s as u32);
        simulate_until(problem, &plans[bi], rng, opts.sim, scratch, Some(cancel))
    };
    let outcomes: Vec<SimOutcome> = match &pool {
        None => {
            let mut scratch = Scratch::new();
            (0..b * n_sims)
                .map(|k| run(&mut scratch, k))
                .collect::<Result<_>>()?
        }
        Some(pool) => {
            // one scratch per worker thread, lent to each simulation the thread runs (`map_init` calls its init
            // once per job, and every simulation is a job of its own here)
            let scratches: Vec<Mutex<Scratch>> = (0..threads).map(|_| Mutex::default()).collect();
            let lend = || {
                let w = rayon::current_thread_index().unwrap_or(0) % threads;
                scratches[w].lock().unwrap_or_else(|e| e.into_inner())
            };
            pool.install(|| {
                (0..b * n_sims)
                    .into_par_iter()
                    .with_max_len(1)
                    .map_init(lend, |scratch, k| run(scratch, k))
                    .collect::<Result<_>>()
            })?
        }
    };
    Ok(BatchResult {
        n_mappings: b,
        n_sims,
        outcomes,
    })
}
