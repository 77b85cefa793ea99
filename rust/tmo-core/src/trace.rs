//! A traced simulation for replays: the run of [`crate::sim::simulate`], step by step, with what the counts leave
//! out: every robot's cell, every task (who, what, where, when assigned and finished) and every chute's open or
//! closed state at every step.
//!
//! [`trace`] runs the simulator's own [`crate::sim`] steps and reads their state between the two halves of every
//! step (after the robots moved and the chutes were updated, and after the new tasks were given), so it is the
//! simulator's run by construction; a test checks its positions and counts against [`crate::sim::simulate`].
//!
//! Rows: row 0 is the start, row `t + 1` the state after step `t` (as in recorded positions). A task assigned
//! at the start has `assigned = 0`; one given after step `t` has `assigned = t + 1`; a task finished in step
//! `t` has `finished = t + 1` (the row on which its robot stands on the goal). At row `r` a robot holds the task
//! with `assigned <= r < finished`.

use crate::error::{Error, Result};
use crate::fleet::{Fleet, Task};
use crate::mapping::MappingPlan;
use crate::metrics::SimOutcome;
use crate::problem::Problem;
use crate::rng::SimRng;
use crate::sim::{Scratch, SimOptions, Simulation};

/// Robots times steps above which [`trace`] refuses (about 1.6 GB of recorded rows).
pub const MAX_TRACE_CELLS: usize = 200_000_000;

/// One task of a traced run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskRecord {
    /// The robot.
    pub robot: u32,
    /// The package's destination for a drop task, `None` for a pick-up.
    pub dest: Option<u32>,
    /// The chute a drop task carries to, `None` for a pick-up.
    pub chute: Option<u32>,
    /// The goal cell (a workstation for a pick-up, an endpoint of `chute` for a drop).
    pub goal: u32,
    /// The row at which the robot got the task.
    pub assigned: u32,
    /// The row at which the robot reached the goal, `None` if it had not by the horizon.
    pub finished: Option<u32>,
}

/// What a traced run records.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Robot cells, `(T + 1) * N_a` entries, row-major by step.
    pub positions: Vec<u32>,
    /// Whether each chute is open, `(T + 1) * M` entries, row-major by step.
    pub chute_open: Vec<bool>,
    /// Every task, in the order they were given.
    pub tasks: Vec<TaskRecord>,
    /// The counts, as [`crate::sim::simulate`] returns them (nothing else recorded).
    pub outcome: SimOutcome,
}

impl Trace {
    /// The destination each robot carries at each row (`-1`: none), `(T + 1) * N_a` entries.
    pub fn carrying(&self) -> Vec<i64> {
        let rows = self.outcome.horizon as usize + 1;
        let n_a = self.positions.len() / rows;
        let mut out = vec![-1i64; self.positions.len()];
        for t in &self.tasks {
            let Some(d) = t.dest else { continue };
            let end = t.finished.map_or(rows, |f| f as usize);
            for r in t.assigned as usize..end {
                out[r * n_a + t.robot as usize] = d as i64;
            }
        }
        out
    }
}

/// Records the goal cell of robot `i`'s new task.
fn record(problem: &Problem, fleet: &Fleet, i: usize, row: u32) -> TaskRecord {
    let (dest, chute) = match fleet.task[i] {
        Task::Pickup => (None, None),
        Task::Drop { dest, chute } => (Some(dest), Some(chute)),
    };
    TaskRecord {
        robot: i as u32,
        dest,
        chute,
        goal: problem.floor().targets()[fleet.goal[i] as usize],
        assigned: row,
        finished: None,
    }
}

/// Runs one simulation of `plan` on `problem` with stream `rng` and records its [`Trace`].
///
/// # Errors
/// [`Error::BadParameter`] if `(T + 1) * N_a` exceeds [`MAX_TRACE_CELLS`].
pub fn trace(problem: &Problem, plan: &MappingPlan, mut rng: SimRng) -> Result<Trace> {
    let horizon = problem.horizon();
    let n_a = problem.n_agents();
    let m = problem.floor().n_chutes();
    let rows = horizon as usize + 1;
    if rows.saturating_mul(n_a.max(m)) > MAX_TRACE_CELLS {
        return Err(Error::BadParameter {
            name: "horizon",
            value: horizon.to_string(),
            fix: format!(
                "a trace keeps (T + 1) x max(N_a, M) <= {MAX_TRACE_CELLS} entries; use a shorter horizon"
            ),
        });
    }
    let opts = SimOptions {
        record_positions: true,
        ..SimOptions::default()
    };
    let mut scratch = Scratch::new();
    let mut sim = Simulation::start(problem, plan, &mut rng, opts, &mut scratch);
    let mut chute_open = Vec::with_capacity(rows * m);
    chute_open.extend((0..m as u32).map(|c| sim.chutes.is_open(c)));
    let mut records: Vec<TaskRecord> = (0..n_a)
        .map(|i| record(problem, &sim.fleet, i, 0))
        .collect();
    // each robot's current task: its index in `records`
    let mut current: Vec<usize> = (0..n_a).collect();
    let mut renewed = Vec::new();
    for t in 0..horizon {
        sim.advance(t, &mut rng)?;
        chute_open.extend((0..m as u32).map(|c| sim.chutes.is_open(c)));
        renewed.clone_from(&sim.arrived); // in index order, the order the new tasks are given in
        for &i in &renewed {
            records[current[i as usize]].finished = Some(t + 1);
        }
        sim.renew(t, &mut rng);
        for &i in &renewed {
            current[i as usize] = records.len();
            records.push(record(problem, &sim.fleet, i as usize, t + 1));
        }
    }
    let mut outcome = sim.finish();
    let positions = outcome.positions.take().unwrap_or_default();
    Ok(Trace {
        positions,
        chute_open,
        tasks: records,
        outcome,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SimConfig;
    use crate::generator::small_spec;
    use crate::grid::CellKind;
    use crate::rng::sim_rng;
    use crate::sim::{simulate, SimOptions};
    use std::sync::Arc;

    fn problem(cfg: SimConfig, n_a: usize, horizon: u32) -> (Problem, MappingPlan) {
        let floor = Arc::new(small_spec().floor().unwrap());
        let m = floor.n_chutes();
        let n = 6;
        let p = Problem::new(floor.clone(), n, n_a, horizon, None, cfg).unwrap();
        let theta: Vec<u32> = (0..m as u32).map(|c| c % n as u32).collect();
        let plan = MappingPlan::new(&floor, &theta, n);
        (p, plan)
    }

    #[test]
    fn trace_is_the_simulators_run() {
        let small_cap = SimConfig {
            chute_capacity: 3,
            ..SimConfig::default()
        };
        for (cfg, n_a, horizon) in [(SimConfig::default(), 40, 300), (small_cap, 60, 400)] {
            let (p, plan) = problem(cfg, n_a, horizon);
            for s in 0..3 {
                let opts = SimOptions {
                    record_positions: true,
                    ..SimOptions::default()
                };
                let sim = simulate(&p, &plan, sim_rng(7, 0, s), opts).unwrap();
                let tr = trace(&p, &plan, sim_rng(7, 0, s)).unwrap();
                assert_eq!(Some(&tr.positions), sim.positions.as_ref());
                assert_eq!(tr.outcome.counts(), sim.counts());
                // every finished task is counted, and pick-ups go to workstations
                let done = tr.tasks.iter().filter(|t| t.finished.is_some()).count() as u64;
                assert_eq!(done, sim.pickups + sim.sorted + sim.recirculated);
                for t in &tr.tasks {
                    if let Some(f) = t.finished {
                        assert_eq!(tr.positions[f as usize * n_a + t.robot as usize], t.goal);
                    }
                    let kind = p.floor().grid().kind(t.goal);
                    let want = if t.dest.is_some() {
                        CellKind::Endpoint
                    } else {
                        CellKind::Workstation
                    };
                    assert_eq!(kind, want);
                }
                assert_eq!(
                    tr.chute_open.len(),
                    (horizon as usize + 1) * p.floor().n_chutes()
                );
                let closed_rows = tr.chute_open.iter().filter(|&&o| !o).count() as u64;
                assert!(sim.closures == 0 || closed_rows > 0);
                let carrying = tr.carrying();
                assert_eq!(carrying.len(), tr.positions.len());
            }
        }
    }
}
