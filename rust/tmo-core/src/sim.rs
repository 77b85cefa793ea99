//! The lifelong sortation simulator (SPEC section 4): PIBT for motion, greedy target assignment, chutes that close
//! after N_p packages, recirculation.
//!
//! # Order of random draws (one ChaCha8 stream per simulation, see [`crate::rng`])
//! 1. The traversable cells are shuffled (Fisher-Yates, `rand`'s `SliceRandom::shuffle`); robot k starts on the k-th.
//! 2. Before every task-generation pass (the start's included), if `weight_noise_sigma > 0`, N normal draws, one per
//!    destination in index order.
//! 3. In a task-generation pass, robot by robot: for a drop task with an empty recirculation queue, one destination
//!    draw (`WeightedIndex`); then, for every new task, one `u32` whose top 24 bits are the PIBT tie-breaker.
//! 4. In the chute update of a step, one exponential draw per closure in ascending chute index (none when
//!    `closed_noise_mean = 0`).

use std::collections::VecDeque;

use rand::distr::weighted::WeightedIndex;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::assign::Assigner;
use crate::chute::Chutes;
use crate::error::Result;
use crate::grid::CellKind;
use crate::mapping::MappingPlan;
use crate::metrics::{SimOutcome, Usage};
use crate::pibt::{cand_index, Pibt};
use crate::problem::Problem;
use crate::rng::SimRng;
use crate::validate::PlanValidator;

thread_local! {
    /// The planner of the last simulation that finished on this thread.
    static PLANNER: std::cell::RefCell<Option<Pibt>> = const { std::cell::RefCell::new(None) };
}

/// What a simulation records besides its counts, and whether it validates its plans.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimOptions {
    /// Count robot-steps per cell.
    pub record_visits: bool,
    /// Record every robot's cell at every step.
    pub record_positions: bool,
    /// Check every step with the plan validator (always on in debug builds).
    pub check_plan: bool,
    /// Count recirculations per destination and drops and closed steps per chute ([`Usage`]).
    pub record_usage: bool,
}

/// What a robot is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Task {
    /// Heading to a workstation to pick up a package.
    Pickup,
    /// Carrying a package of `dest` to an endpoint of `chute`.
    Drop { dest: u32, chute: u32 },
}

/// Packs the fixed part of a PIBT priority key: assignment step (earlier first) and inverted tie-breaker (larger
/// first). The distance to goal goes in bits 24..40 at sort time.
#[inline]
fn key_base(t_assign: u32, tiebreak24: u32) -> u64 {
    ((t_assign as u64) << 40) | (0xFF_FFFF - tiebreak24) as u64
}

/// Sorts `order` by `keys` (`keys[p]` is the key of robot `order[p]`) with insertion sort, stably: robots whose
/// goal changed were moved to the end already, so the order changes only locally from step to step.
fn insertion_sort(order: &mut [u32], keys: &mut [u64]) {
    for i in 1..order.len() {
        let (a, ka) = (order[i], keys[i]);
        if keys[i - 1] <= ka {
            continue;
        }
        let mut j = i;
        while j > 0 && keys[j - 1] > ka {
            order[j] = order[j - 1];
            keys[j] = keys[j - 1];
            j -= 1;
        }
        order[j] = a;
        keys[j] = ka;
    }
}

/// Destination sampler: fixed weights, or weights re-noised before every pass.
struct Sampler {
    base: Vec<f64>,
    fixed: WeightedIndex<f64>,
    noisy: Option<WeightedIndex<f64>>,
    noise: Option<Normal<f64>>,
    scratch: Vec<f64>,
}

impl Sampler {
    fn new(weights: &[f64], sigma: f64) -> Self {
        let n = weights.len();
        let fixed = WeightedIndex::new(&weights[..n - 1]).expect("problem weights are checked");
        let noise =
            (sigma > 0.0).then(|| Normal::new(0.0, sigma).expect("sigma is finite and > 0"));
        Sampler {
            base: weights.to_vec(),
            fixed,
            noisy: None,
            noise,
            scratch: vec![0.0; n],
        }
    }

    fn renoise(&mut self, rng: &mut SimRng) {
        let Some(noise) = self.noise else { return };
        for (s, &w) in self.scratch.iter_mut().zip(&self.base) {
            *s = (w + noise.sample(rng)).max(0.0);
        }
        let n = self.scratch.len();
        self.noisy = WeightedIndex::new(&self.scratch[..n - 1]).ok();
    }

    fn sample(&self, rng: &mut SimRng) -> u32 {
        self.noisy.as_ref().unwrap_or(&self.fixed).sample(rng) as u32
    }
}

/// Runs one simulation of `plan` on `problem` with random stream `rng`.
pub fn simulate(
    problem: &Problem,
    plan: &MappingPlan,
    mut rng: SimRng,
    opts: SimOptions,
) -> Result<SimOutcome> {
    let floor = problem.floor();
    let grid = floor.grid();
    let tables = floor.tables();
    let cfg = problem.config();
    let n_a = problem.n_agents();
    let n_dest = problem.n_destinations();
    let horizon = problem.horizon();
    let n_ws = floor.workstations().len();
    let recirc_dest = (n_dest - 1) as u32;
    let check = opts.check_plan || cfg!(debug_assertions);

    // chutes: closed time base per chute from its destination's spread
    let recirc: Vec<bool> = plan
        .dest_of_chute
        .iter()
        .map(|&d| d == recirc_dest)
        .collect();
    let base_time: Vec<f64> = plan
        .dest_of_chute
        .iter()
        .map(|&d| cfg.closed_coef * plan.spread[d as usize].powi(2) + cfg.closed_base)
        .collect();
    let mut chutes = Chutes::new(recirc, base_time, cfg.chute_capacity, cfg.closed_noise_mean);
    let mut assigner = Assigner::new(cfg.alpha, tables.n_targets());
    let mut sampler = Sampler::new(problem.weights(), cfg.weight_noise_sigma);
    let mut queue: VecDeque<u32> = VecDeque::new();

    // start
    let mut cells = floor.traversable().to_vec();
    cells.shuffle(&mut rng);
    let mut pos: Vec<u32> = cells[..n_a].to_vec();
    drop(cells);
    let mut goal = vec![0u32; n_a];
    let mut dist = vec![0u16; n_a];
    let mut task = vec![Task::Pickup; n_a];
    let mut key_fixed = vec![0u64; n_a];
    let mut keys = vec![0u64; n_a];
    let mut out = SimOutcome {
        horizon,
        ..Default::default()
    };
    let mut visits = opts.record_visits.then(|| vec![0u32; grid.len()]);
    let mut positions = opts.record_positions.then(|| {
        let mut p = Vec::with_capacity((horizon as usize + 1) * n_a);
        p.extend_from_slice(&pos);
        p
    });
    let mut usage = opts.record_usage.then(|| Usage {
        dest_recirculated: vec![0; n_dest],
        chute_drops: vec![0; plan.dest_of_chute.len()],
        chute_closed_steps: Vec::new(), // taken from the chutes at the end
        chute_noise_excess: Vec::new(),
        chute_noise_excess_late: Vec::new(),
    });
    let mut validator = check.then(|| PlanValidator::new(grid.len()));
    let mut prev = if check { pos.clone() } else { Vec::new() };

    // one planner per thread, reused by the thread's simulations (its tables are large: allocating them per
    // simulation costs page faults and, with several threads, TLB shootdowns)
    let mut pibt = PLANNER.with(|p| p.borrow_mut().take()).map_or_else(
        || Pibt::new(grid.cols(), &pos),
        |mut p| {
            p.reset(grid.cols(), &pos);
            p
        },
    );

    // assigns a new task to robot i (standing on pos[i]) at assignment step t_assign
    macro_rules! new_task {
        ($i:expr, $needs_package:expr, $t_assign:expr) => {{
            let i = $i;
            let v = pos[i];
            if $needs_package {
                let d = match queue.pop_front() {
                    Some(d) => d,
                    None => sampler.sample(&mut rng),
                };
                // drops are assigned at a workstation (after a pick-up, or at the start on a 'w' cell)
                let ws = floor.target_of_cell(v) as usize;
                debug_assert!(ws < n_ws, "drop assigned away from a workstation");
                let is_open = |c: u32| chutes.is_open(c);
                let (cands, by_dist) = plan.candidates_from_workstation(d as usize, ws);
                let c = match assigner.drop_sorted(tables, v, cands, by_dist, is_open) {
                    Some(c) => c,
                    None => {
                        if let Some(u) = usage.as_mut() {
                            u.dest_recirculated[d as usize] += 1;
                        }
                        let (cands, by_dist) = plan.candidates_from_workstation(n_dest - 1, ws);
                        assigner
                            .drop_sorted(tables, v, cands, by_dist, |_| true)
                            .expect("a valid mapping gives recirculation a chute")
                    }
                };
                if cfg.reserve_on_assignment {
                    chutes.add_package(c.chute);
                }
                task[i] = Task::Drop {
                    dest: d,
                    chute: c.chute,
                };
                goal[i] = c.target;
            } else {
                task[i] = Task::Pickup;
                goal[i] = assigner.workstation(tables, v, n_ws);
            }
            dist[i] = tables.dist(goal[i], v);
            pibt.set_cand(i, cand_index(tables, goal[i], v));
            let tb = rng.next_u32() >> 8;
            key_fixed[i] = key_base($t_assign, tb);
        }};
    }

    sampler.renoise(&mut rng);
    for i in 0..n_a {
        let on_ws = grid.kind(pos[i]) == CellKind::Workstation;
        new_task!(i, on_ws, 0);
    }
    let mut order: Vec<u32> = (0..n_a as u32).collect();
    let mut finished: Vec<u32> = Vec::new();
    let mut reassigned = vec![false; n_a];
    order.sort_by_key(|&i| key_fixed[i as usize] | ((dist[i as usize] as u64) << 24));

    for t in 0..horizon {
        // 1. plan
        for (k, &i) in keys.iter_mut().zip(&order) {
            *k = key_fixed[i as usize] | ((dist[i as usize] as u64) << 24);
        }
        insertion_sort(&mut order, &mut keys);
        pibt.plan(&order);
        // 2. move
        if check {
            prev.copy_from_slice(&pos);
        }
        finished.clear();
        pibt.apply(&mut pos, &mut dist, &goal, tables, &mut finished);
        if let Some(v) = validator.as_mut() {
            v.check_step(grid, t as usize, &prev, &pos)?;
        }
        if let Some(vis) = visits.as_mut() {
            for &p in &pos {
                vis[p as usize] += 1;
            }
        }
        if let Some(p) = positions.as_mut() {
            p.extend_from_slice(&pos);
        }
        // 3. finish tasks
        for &i in &finished {
            let i = i as usize;
            assigner.arrived(goal[i]);
            match task[i] {
                Task::Pickup => out.pickups += 1,
                Task::Drop { dest, chute } => {
                    if let Some(u) = usage.as_mut() {
                        u.chute_drops[chute as usize] += 1;
                    }
                    if !cfg.reserve_on_assignment {
                        chutes.add_package(chute);
                    }
                    if plan.dest_of_chute[chute as usize] == recirc_dest {
                        out.recirculated += 1;
                        let back = if cfg.legacy_recirculation && dest >= 1 {
                            1
                        } else {
                            dest
                        };
                        queue.push_back(back);
                    } else {
                        out.sorted += 1;
                    }
                }
            }
        }
        // 4. chutes
        chutes.update(t, horizon, &mut rng);
        // 5. new tasks
        sampler.renoise(&mut rng);
        for &i in &finished {
            let i = i as usize;
            let needs_package = task[i] == Task::Pickup;
            new_task!(i, needs_package, t + 1);
            reassigned[i] = true;
        }
        // robots with new goals have the latest assignment step: move them to the end of the priority order
        if !finished.is_empty() {
            order.retain(|&i| !reassigned[i as usize]);
            for &i in &finished {
                reassigned[i as usize] = false;
            }
            finished.sort_by_key(|&i| key_fixed[i as usize] | ((dist[i as usize] as u64) << 24));
            order.extend_from_slice(&finished);
        }
    }
    PLANNER.with(|p| *p.borrow_mut() = Some(pibt));
    if let Some(u) = usage.as_mut() {
        u.chute_closed_steps = chutes.closed_steps_by_chute().to_vec();
        let (ex, late) = chutes.noise_excess_by_chute();
        u.chute_noise_excess = ex.to_vec();
        u.chute_noise_excess_late = late.to_vec();
    }
    out.usage = usage;
    out.closures = chutes.closures;
    out.closed_chute_steps = chutes.closed_steps;
    out.visits = visits;
    out.positions = positions;
    Ok(out)
}
