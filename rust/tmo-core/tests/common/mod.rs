//! Shared helpers of the integration tests: the simulation wrapper every simulation test goes through (plan check
//! on every step, recorded positions re-checked by `validate::check_positions` and by an independent checker), and
//! straightforward reference implementations of PIBT and of the study's simulator, written for clarity
//! rather than speed, that the optimised kernels are compared with.
//!
//! Each test file includes this module and uses part of it.
#![allow(dead_code)]

pub mod mappings;

use std::collections::VecDeque;
use std::sync::Arc;

use rand::distr::weighted::WeightedIndex;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_distr::{Distribution, Exp, Normal};
use tmo_core::batch::{evaluate_batch, BatchOptions, BatchResult};
use tmo_core::mapping::{check, MappingPlan};
use tmo_core::rng::{sim_rng, SimRng};
use tmo_core::sim::{simulate, SimOptions};
use tmo_core::validate::check_positions;
use tmo_core::{CellKind, Floor, Grid, Problem, SimConfig, SimOutcome};

/// The options of every test simulation: plan checked on every step, positions and visits recorded.
pub fn checked() -> SimOptions {
    SimOptions {
        check_plan: true,
        record_positions: true,
        record_visits: true,
        record_usage: true,
    }
}

/// A floor from row strings (panics on an invalid test floor).
pub fn floor(rows: &[&str]) -> Arc<Floor> {
    Arc::new(Floor::from_rows("test", rows).expect("test floor is valid"))
}

/// A problem on `floor` (panics on bad test parameters).
pub fn problem(
    floor: &Arc<Floor>,
    n_dest: usize,
    n_agents: usize,
    horizon: u32,
    weights: Option<&[f64]>,
    config: SimConfig,
) -> Problem {
    Problem::new(floor.clone(), n_dest, n_agents, horizon, weights, config)
        .expect("test problem is valid")
}

/// Runs simulation `sim` of `theta` under `seed` (mapping index 0) with [`checked`] options and verifies it.
pub fn run(problem: &Problem, theta: &[i64], seed: u64, sim: u32) -> SimOutcome {
    let t = check(theta, problem, None).expect("test mapping is valid");
    let plan = MappingPlan::new(problem.floor(), &t, problem.n_destinations());
    let out = simulate(problem, &plan, sim_rng(seed, 0, sim), checked()).expect("simulation runs");
    verify(problem, &out);
    out
}

/// Runs a batch with [`checked`] simulation options and verifies every outcome.
pub fn run_batch(problem: &Problem, thetas: &[i64], opts: BatchOptions) -> BatchResult {
    let opts = BatchOptions {
        sim: checked(),
        ..opts
    };
    let res = evaluate_batch(problem, thetas, &opts).expect("batch runs");
    assert_eq!(res.outcomes.len(), res.n_mappings * res.n_sims);
    for o in &res.outcomes {
        verify(problem, o);
    }
    res
}

/// Every check that holds for any simulation outcome recorded with [`checked`] options.
pub fn verify(problem: &Problem, out: &SimOutcome) {
    let grid = problem.floor().grid();
    let n_a = problem.n_agents();
    let t = problem.horizon() as usize;
    assert_eq!(out.horizon, problem.horizon());
    let pos = out.positions.as_ref().expect("positions recorded");
    assert_eq!(pos.len(), (t + 1) * n_a, "positions: (T + 1) * N_a cells");
    if let Err(e) = check_positions(grid, n_a, pos) {
        panic!("validate::check_positions rejects the run: {e}");
    }
    if let Err(e) = independent_check(grid, n_a, pos) {
        panic!("independent check rejects the run: {e}");
    }
    // the visits are the histogram of the positions after each move
    let visits = out.visits.as_ref().expect("visits recorded");
    let mut hist = vec![0u32; grid.len()];
    for &p in &pos[n_a..] {
        hist[p as usize] += 1;
    }
    assert_eq!(visits, &hist, "visits = histogram of recorded positions");
    // throughput and the other derived metrics are the documented ratios
    let tf = t as f64;
    assert_eq!(out.throughput(), (out.pickups + out.sorted) as f64 / tf);
    assert_eq!(out.sorted_per_step(), out.sorted as f64 / tf);
    let finished = out.pickups + out.sorted + out.recirculated;
    if finished > 0 {
        assert_eq!(
            out.recirculation_rate(),
            out.recirculated as f64 / finished as f64
        );
    }
    // tasks alternate per robot: a robot starting on a workstation drops first, any other picks up first
    let drops = out.sorted + out.recirculated;
    let on_ws = pos[..n_a]
        .iter()
        .filter(|&&c| grid.kind(c) == CellKind::Workstation)
        .count() as u64;
    assert!(
        out.pickups + on_ws >= drops && drops + (n_a as u64 - on_ws) >= out.pickups,
        "pickups {} and drops {drops} do not alternate ({on_ws} of {n_a} robots start on workstations)",
        out.pickups
    );
    // a closure lasts at least one step within the horizon and never more than T steps
    assert!(out.closed_chute_steps >= out.closures);
    assert!(out.closed_chute_steps <= out.closures * t as u64);
}

/// A from-scratch plan checker (no shared code with `validate`): every robot stays or moves to a 4-adjacent
/// traversable cell, no two robots share a cell, no two robots exchange cells.
pub fn independent_check(grid: &Grid, n_a: usize, pos: &[u32]) -> Result<(), String> {
    let cols = grid.cols() as i64;
    let steps: Vec<&[u32]> = pos.chunks(n_a).collect();
    for (t, s) in steps.iter().enumerate() {
        let mut seen = std::collections::HashMap::new();
        for (k, &c) in s.iter().enumerate() {
            if c as usize >= grid.len() || !grid.cells()[c as usize].is_traversable() {
                return Err(format!("t={t}: robot {k} on non-traversable cell {c}"));
            }
            if let Some(j) = seen.insert(c, k) {
                return Err(format!("t={t}: robots {j} and {k} share cell {c}"));
            }
        }
    }
    for (t, w) in steps.windows(2).enumerate() {
        let (from, to) = (w[0], w[1]);
        let at_from: std::collections::HashMap<u32, usize> =
            from.iter().enumerate().map(|(k, &c)| (c, k)).collect();
        for k in 0..n_a {
            let (f, g) = (from[k] as i64, to[k] as i64);
            let (dr, dc) = ((f / cols - g / cols).abs(), (f % cols - g % cols).abs());
            if dr + dc > 1 {
                return Err(format!("step {t}: robot {k} jumps {f} -> {g}"));
            }
            if f != g {
                if let Some(&j) = at_from.get(&to[k]) {
                    if to[j] == from[k] {
                        return Err(format!("step {t}: robots {k} and {j} swap {f} <-> {g}"));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Unreachable in [`bfs`].
pub const UNREACHABLE: u32 = u32::MAX;

/// Breadth-first path lengths from `src` over the traversable cells (4-connected).
pub fn bfs(grid: &Grid, src: u32) -> Vec<u32> {
    let mut d = vec![UNREACHABLE; grid.len()];
    let mut q = VecDeque::from([src]);
    d[src as usize] = 0;
    while let Some(v) = q.pop_front() {
        for n in neighbours(grid, v) {
            if d[n as usize] == UNREACHABLE {
                d[n as usize] = d[v as usize] + 1;
                q.push_back(n);
            }
        }
    }
    d
}

/// Traversable 4-neighbours of `v` in PIBT order: west, east, south, north.
pub fn neighbours(grid: &Grid, v: u32) -> Vec<u32> {
    let (rows, cols) = (grid.rows() as i64, grid.cols() as i64);
    let (r, c) = (v as i64 / cols, v as i64 % cols);
    [(0, -1), (0, 1), (1, 0), (-1, 0)]
        .iter()
        .map(|&(dr, dc)| (r + dr, c + dc))
        .filter(|&(r, c)| r >= 0 && r < rows && c >= 0 && c < cols)
        .map(|(r, c)| (r * cols + c) as u32)
        .filter(|&n| grid.cells()[n as usize].is_traversable())
        .collect()
}

/// Reference PIBT step, written directly from the description: robots in `order`; candidates are
/// the neighbours (W, E, S, N) and staying, sorted stably by distance to the goal; skip reserved cells and swaps;
/// recurse into unplanned robots; a robot whose candidates all fail stays. `dist(i, cell)` is robot i's distance
/// from `cell` to its goal. Returns every robot's next cell.
pub fn ref_pibt(
    grid: &Grid,
    pos: &[u32],
    order: &[usize],
    dist: &dyn Fn(usize, u32) -> u32,
) -> Vec<u32> {
    struct St<'a> {
        grid: &'a Grid,
        pos: &'a [u32],
        dist: &'a dyn Fn(usize, u32) -> u32,
        occ_now: Vec<Option<usize>>,
        occ_next: Vec<Option<usize>>,
        q_to: Vec<Option<u32>>,
    }
    fn func(s: &mut St, i: usize) -> bool {
        let v = s.pos[i];
        let mut cands = neighbours(s.grid, v);
        cands.push(v);
        cands.sort_by_key(|&u| (s.dist)(i, u)); // stable
        for u in cands {
            if s.occ_next[u as usize].is_some() {
                continue;
            }
            let j = s.occ_now[u as usize].filter(|&j| j != i);
            if let Some(j) = j {
                if s.q_to[j] == Some(v) {
                    continue; // would swap
                }
            }
            s.occ_next[u as usize] = Some(i);
            s.q_to[i] = Some(u);
            if let Some(j) = j {
                if s.q_to[j].is_none() && !func(s, j) {
                    continue;
                }
            }
            return true;
        }
        s.occ_next[v as usize] = Some(i);
        s.q_to[i] = Some(v);
        false
    }
    let mut s = St {
        grid,
        pos,
        dist,
        occ_now: vec![None; grid.len()],
        occ_next: vec![None; grid.len()],
        q_to: vec![None; pos.len()],
    };
    for (i, &v) in pos.iter().enumerate() {
        s.occ_now[v as usize] = Some(i);
    }
    for &i in order {
        if s.q_to[i].is_none() {
            func(&mut s, i);
        }
    }
    s.q_to.into_iter().map(|q| q.expect("planned")).collect()
}

#[derive(Clone, Copy, PartialEq)]
enum RefTask {
    Pickup,
    Drop { dest: usize, chute: usize },
}

/// Reference simulator: the study's simulation model written out naively, with the order of random draws documented in
/// `tmo_core::sim` (shuffle; per pass N weight-noise draws when sigma > 0; per new task a destination draw when the
/// queue is empty, then one `u32` whose top 24 bits are the tie-breaker; one exponential draw per closure in
/// ascending chute index when the noise mean is > 0). Chutes, endpoints, workstations, distances and spreads are
/// all recomputed here from the layout.
pub fn ref_simulate(problem: &Problem, theta: &[i64], mut rng: SimRng) -> SimOutcome {
    let floor = problem.floor();
    let grid = floor.grid();
    let cfg = problem.config().clone();
    let (n_a, n, horizon) = (
        problem.n_agents(),
        problem.n_destinations(),
        problem.horizon(),
    );
    let cols = grid.cols() as i64;
    let kinds = grid.cells();
    let cells_of = |k: CellKind| -> Vec<u32> {
        (0..grid.len() as u32)
            .filter(|&c| kinds[c as usize] == k)
            .collect()
    };
    let chutes = cells_of(CellKind::Chute);
    let workstations = cells_of(CellKind::Workstation);
    let m = chutes.len();
    let endpoints: Vec<Vec<u32>> = chutes
        .iter()
        .map(|&c| {
            let (r, cc) = (c as i64 / cols, c as i64 % cols);
            [(0, 1), (-1, 0), (0, -1), (1, 0)] // E, N, W, S
                .iter()
                .map(|&(dr, dc)| (r + dr, cc + dc))
                .filter(|&(r, c)| r >= 0 && r < grid.rows() as i64 && c >= 0 && c < cols)
                .map(|(r, c)| (r * cols + c) as u32)
                .filter(|&e| kinds[e as usize] == CellKind::Endpoint)
                .collect()
        })
        .collect();
    let mut dist: Vec<Option<Vec<u32>>> = vec![None; grid.len()];
    for &w in &workstations {
        dist[w as usize] = Some(bfs(grid, w));
    }
    for es in &endpoints {
        for &e in es {
            if dist[e as usize].is_none() {
                dist[e as usize] = Some(bfs(grid, e));
            }
        }
    }
    let l = |goal: u32, v: u32| dist[goal as usize].as_ref().expect("a target")[v as usize];
    // destinations: chutes, drop candidates (endpoint, chute), spread
    let chutes_of: Vec<Vec<usize>> = (0..n)
        .map(|d| (0..m).filter(|&c| theta[c] as usize == d).collect())
        .collect();
    let cands_of: Vec<Vec<(u32, usize)>> = chutes_of
        .iter()
        .map(|cs| {
            cs.iter()
                .flat_map(|&c| endpoints[c].iter().map(move |&e| (e, c)))
                .collect()
        })
        .collect();
    let spread: Vec<f64> = chutes_of
        .iter()
        .map(|cs| {
            let pts: Vec<(f64, f64)> = cs
                .iter()
                .map(|&c| {
                    (
                        (chutes[c] as i64 / cols) as f64,
                        (chutes[c] as i64 % cols) as f64,
                    )
                })
                .collect();
            let k = pts.len() as f64;
            let (cr, cc) = (
                pts.iter().map(|p| p.0).sum::<f64>() / k,
                pts.iter().map(|p| p.1).sum::<f64>() / k,
            );
            pts.iter()
                .map(|p| ((p.0 - cr).powi(2) + (p.1 - cc).powi(2)).sqrt())
                .sum::<f64>()
                / k
        })
        .collect();
    let recirc: Vec<bool> = (0..m).map(|c| theta[c] as usize == n - 1).collect();
    let base: Vec<f64> = (0..m)
        .map(|c| cfg.closed_coef * spread[theta[c] as usize].powi(2) + cfg.closed_base)
        .collect();
    let noise_exp =
        (cfg.closed_noise_mean > 0.0).then(|| Exp::new(1.0 / cfg.closed_noise_mean).unwrap());
    let w0 = problem.weights().to_vec();
    let fixed = WeightedIndex::new(&w0[..n - 1]).unwrap();
    let w_noise =
        (cfg.weight_noise_sigma > 0.0).then(|| Normal::new(0.0, cfg.weight_noise_sigma).unwrap());

    // state
    let mut free: Vec<u32> = (0..grid.len() as u32)
        .filter(|&c| kinds[c as usize].is_traversable())
        .collect();
    free.shuffle(&mut rng);
    let mut pos: Vec<u32> = free[..n_a].to_vec();
    let mut goal = vec![0u32; n_a];
    let mut task = vec![RefTask::Pickup; n_a];
    let mut t_assign = vec![0u32; n_a];
    let mut tb = vec![0u32; n_a];
    let mut n_r = vec![0u32; grid.len()];
    let mut count = vec![0u32; m];
    let mut closed = vec![false; m];
    let mut closed_for = vec![0u32; m];
    let mut closed_len = vec![0u32; m];
    let mut queue: VecDeque<usize> = VecDeque::new();
    let mut out = SimOutcome {
        horizon,
        ..Default::default()
    };
    let mut positions = pos.clone();
    let mut visits = vec![0u32; grid.len()];

    let alpha = cfg.alpha;
    let best = |cands: &mut dyn Iterator<Item = (u32, usize)>, v: u32, n_r: &[u32]| {
        let mut best: Option<(u32, usize)> = None;
        let mut best_cost = f64::INFINITY;
        for (g, p) in cands {
            let cost = l(g, v) as f64 + alpha * n_r[g as usize] as f64;
            if cost < best_cost {
                best_cost = cost;
                best = Some((g, p));
            }
        }
        best
    };
    let mut noisy: Option<WeightedIndex<f64>> = None;
    let renoise = |rng: &mut SimRng, noisy: &mut Option<WeightedIndex<f64>>| {
        if let Some(nz) = w_noise {
            let w: Vec<f64> = w0.iter().map(|&w| (w + nz.sample(rng)).max(0.0)).collect();
            *noisy = WeightedIndex::new(&w[..n - 1]).ok();
        }
    };
    macro_rules! new_task {
        ($i:expr, $needs_package:expr, $t:expr) => {{
            let i = $i;
            let v = pos[i];
            if $needs_package {
                let d = match queue.pop_front() {
                    Some(d) => d,
                    None => noisy.as_ref().unwrap_or(&fixed).sample(&mut rng),
                };
                let open = cands_of[d].iter().copied().filter(|&(_, c)| !closed[c]);
                let (g, c) = best(&mut open.into_iter(), v, &n_r)
                    .or_else(|| best(&mut cands_of[n - 1].iter().copied(), v, &n_r))
                    .expect("recirculation has a chute");
                n_r[g as usize] += 1;
                if cfg.reserve_on_assignment {
                    count[c] += 1;
                }
                task[i] = RefTask::Drop { dest: d, chute: c };
                goal[i] = g;
            } else {
                let (g, _) = best(&mut workstations.iter().map(|&w| (w, 0)), v, &n_r).unwrap();
                n_r[g as usize] += 1;
                task[i] = RefTask::Pickup;
                goal[i] = g;
            }
            tb[i] = rng.next_u32() >> 8;
            t_assign[i] = $t;
        }};
    }

    renoise(&mut rng, &mut noisy);
    for i in 0..n_a {
        new_task!(i, kinds[pos[i] as usize] == CellKind::Workstation, 0);
    }
    for t in 0..horizon {
        let mut order: Vec<usize> = (0..n_a).collect();
        order.sort_by_key(|&i| (t_assign[i], l(goal[i], pos[i]), std::cmp::Reverse(tb[i])));
        let goal_now = goal.clone();
        pos = ref_pibt(grid, &pos, &order, &|i, u| l(goal_now[i], u));
        for &p in &pos {
            visits[p as usize] += 1;
        }
        positions.extend_from_slice(&pos);
        let finished: Vec<usize> = (0..n_a).filter(|&i| pos[i] == goal[i]).collect();
        for &i in &finished {
            n_r[goal[i] as usize] -= 1;
            match task[i] {
                RefTask::Pickup => out.pickups += 1,
                RefTask::Drop { dest, chute } => {
                    if !cfg.reserve_on_assignment {
                        count[chute] += 1;
                    }
                    if recirc[chute] {
                        out.recirculated += 1;
                        queue.push_back(if cfg.legacy_recirculation && dest >= 1 {
                            1
                        } else {
                            dest
                        });
                    } else {
                        out.sorted += 1;
                    }
                }
            }
        }
        for c in 0..m {
            if closed[c] {
                closed_for[c] += 1;
                if closed_for[c] >= closed_len[c] {
                    closed[c] = false;
                    count[c] = 0;
                }
            } else if !recirc[c] && count[c] >= cfg.chute_capacity {
                let eps = noise_exp.map_or(0.0, |e| e.sample(&mut rng));
                let s = (base[c] + eps).floor().max(0.0) as u32;
                out.closures += 1;
                out.closed_chute_steps += s.min(horizon - t) as u64;
                if s == 0 {
                    count[c] = 0;
                } else {
                    closed[c] = true;
                    closed_for[c] = 0;
                    closed_len[c] = s;
                }
            }
        }
        renoise(&mut rng, &mut noisy);
        for &i in &finished {
            new_task!(i, task[i] == RefTask::Pickup, t + 1);
        }
    }
    out.positions = Some(positions);
    out.visits = Some(visits);
    out
}
