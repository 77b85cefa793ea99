//! Large halls: floors past 65,534 cells run the planner with `u32` cell ids. A 140 x 500 hall with 10,000 robots
//! simulates with its plan checked on every step by the plan validator (not by `common::verify`, whose
//! independent checker would take most of a minute in a debug build here); the wide kernel plans exactly as the
//! compact one on a study floor; a floor whose tables would not fit the memory budget is refused before anything
//! per cell is allocated, naming the need and the budget; a path too long for the tables is refused.

mod common;

use std::sync::Arc;

use rand::seq::SliceRandom;
use rand::RngExt;
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::fleet::{key_base, key_dist};
use tmo_core::generator::{study_floor, SortationSpec};
use tmo_core::grid::COMPACT_CELLS;
use tmo_core::pibt::Pibt;
use tmo_core::rng::sim_rng;
use tmo_core::sim::SimOptions;
use tmo_core::validate::check_positions;
use tmo_core::{limits, CellKind, Error, Floor, Grid, Problem, SimConfig};

use common::mappings::round_robin;

/// A 140 x 500 hall in the study's pattern with chutes 40 cells apart and workstations 24 apart (52 chutes, 262
/// targets): small tables, so that the test stays quick in debug builds.
fn hall() -> SortationSpec {
    SortationSpec {
        ws_spacing: 24,
        ..SortationSpec::new("hall_140_500", 140, 500, 40)
    }
}

#[test]
fn a_140_by_500_hall_with_10000_robots_runs_200_checked_steps() {
    let floor = Arc::new(hall().floor().unwrap());
    assert_eq!(floor.grid().len(), 70_000);
    assert!(!floor.is_compact());
    let (m, n) = (floor.n_chutes(), 20);
    assert_eq!((m, floor.targets().len()), (52, 262));
    let problem = Problem::new(floor.clone(), n, 10_000, 200, None, SimConfig::default()).unwrap();
    let theta = round_robin(m, n);
    // two simulations on two threads (the tables are built in the batch's pool), every step checked by the plan
    // validator, and the recorded positions checked again by it
    let sim = SimOptions {
        check_plan: true,
        record_positions: true,
        ..SimOptions::default()
    };
    let opts = BatchOptions {
        n_sims: 2,
        n_threads: Some(2),
        seed: 5,
        sim,
        ..BatchOptions::default()
    };
    let res = evaluate_batch(&problem, &theta, &opts).unwrap();
    for o in &res.outcomes {
        assert!(o.pickups > 0 && o.sorted > 0, "{:?}", o.counts());
        let pos = o.positions.as_ref().unwrap();
        assert_eq!(pos.len(), 201 * 10_000);
        check_positions(floor.grid(), 10_000, pos).unwrap();
    }
    assert_eq!(
        floor.tables().memory_bytes() as u64,
        limits::table_bytes(70_000, floor.targets().len())
    );
}

#[test]
fn the_wide_kernel_plans_as_the_compact_one() {
    let floor = study_floor(1).unwrap();
    let tables = floor.tables();
    let n_a = 600;
    let mut rng = sim_rng(11, 0, 0);
    let mut cells = floor.traversable().to_vec();
    cells.shuffle(&mut rng);
    let start: Vec<u32> = cells[..n_a].to_vec();
    let n_t = floor.targets().len() as u32;
    let mut goal: Vec<u32> = (0..n_a).map(|_| rng.random_range(0..n_t)).collect();
    let mut order: Vec<u32> = (0..n_a as u32).collect();
    let mut compact = Pibt::new(&floor, &start);
    let mut wide = Pibt::new_wide(&floor, &start);
    assert!(compact.is_compact() && !wide.is_compact());
    let mut pos = [start.clone(), start];
    let key: Vec<u64> = (0..n_a)
        .map(|i| key_base(0, tables.dist(goal[i], pos[0][i]), 0))
        .collect();
    let mut keys = [key.clone(), key];
    for i in 0..n_a {
        compact.set_goal(i, tables, goal[i], pos[0][i]);
        wide.set_goal(i, tables, goal[i], pos[0][i]);
    }
    let mut n_arrived = 0;
    for step in 0..300 {
        order.shuffle(&mut rng);
        let mut arrived = [Vec::new(), Vec::new()];
        for (k, p) in [&mut compact, &mut wide].into_iter().enumerate() {
            p.plan(&order);
            p.apply(&mut pos[k], &mut keys[k], tables, &mut arrived[k]);
        }
        assert_eq!(pos[0], pos[1], "step {step}: the kernels' moves differ");
        assert_eq!(keys[0], keys[1], "step {step}");
        assert_eq!(arrived[0], arrived[1], "step {step}");
        n_arrived += arrived[0].len();
        // robots that arrived get a new random goal, so the floor stays busy
        for &i in &arrived[0] {
            let i = i as usize;
            goal[i] = rng.random_range(0..n_t);
            let k = key_base(0, tables.dist(goal[i], pos[0][i]), 0);
            assert_eq!(key_dist(k), tables.dist(goal[i], pos[0][i]));
            keys[0][i] = k;
            keys[1][i] = k;
            compact.set_goal(i, tables, goal[i], pos[0][i]);
            wide.set_goal(i, tables, goal[i], pos[0][i]);
        }
    }
    assert!(n_arrived > 500, "{n_arrived} arrivals");
}

#[test]
fn a_floor_past_the_memory_budget_is_refused_up_front() {
    // the hall's tables need 70,000 x 262 x 2.5 bytes (44 MiB) and more while they are built: refused under 16 MiB
    let grid = hall().grid().unwrap();
    let err = Floor::new_within("hall", grid.clone(), 16 << 20).unwrap_err();
    let Error::TooMuchMemory {
        need_mib,
        budget_mib,
        ..
    } = err
    else {
        panic!("{err}");
    };
    assert_eq!(budget_mib, 16);
    assert!(need_mib >= 44, "{need_mib}");
    let msg = err.to_string();
    assert!(
        msg.contains("the distance tables of this floor would need")
            && msg.contains("more than tmo's budget of 16 MiB")
            && msg.contains("TMO_MEMORY_BUDGET_MB"),
        "{msg}"
    );
    // the same floor under the need itself is accepted
    Floor::new_within("hall", grid, (need_mib + 1) << 20).unwrap();
}

#[test]
fn a_robot_count_past_the_planner_ids_is_refused() {
    let floor = Arc::new(SortationSpec::new("hall", 300, 300, 40).floor().unwrap());
    assert!(floor.traversable().len() > limits::MAX_AGENTS);
    let err = Problem::new(floor, 10, 65_535, 10, None, SimConfig::default()).unwrap_err();
    assert!(
        err.to_string().contains("use at most 65534 robots"),
        "{err}"
    );
}

/// A serpentine: one corridor winding through `bends` rows of `cols` cells, walls of obstacles between them, a
/// workstation at one end and a chute at the other.
fn serpentine(bends: usize, cols: usize) -> Grid {
    let rows = 2 * bends - 1;
    let mut cells = vec![CellKind::Floor; rows * cols];
    for r in (1..rows).step_by(2) {
        let gap = if r % 4 == 1 { cols - 1 } else { 0 };
        for c in (0..cols).filter(|&c| c != gap) {
            cells[r * cols + c] = CellKind::Obstacle;
        }
    }
    cells[0] = CellKind::Workstation;
    let last = (rows - 1) * cols;
    let end = if bends % 2 == 1 {
        last + cols - 1
    } else {
        last
    };
    let (endpoint, chute) = if bends % 2 == 1 {
        (end - 1, end)
    } else {
        (end + 1, end)
    };
    cells[endpoint] = CellKind::Endpoint;
    cells[chute] = CellKind::Chute;
    Grid::from_cells(rows, cols, cells).unwrap()
}

#[test]
fn paths_longer_than_the_tables_hold_are_refused() {
    // the corridor from the workstation to the endpoint has (bends - 1) * (cols + 1) + cols - 2 steps
    let steps = |bends: usize, cols: usize| (bends - 1) * (cols + 1) + cols - 2;
    // 66 bends of 1,001 cells: 66,129 steps
    let grid = serpentine(66, 1001);
    assert!(grid.len() > COMPACT_CELLS);
    match Floor::new("serpentine", grid) {
        Err(Error::PathsTooLong { steps: s, max, .. }) => {
            assert_eq!((s, max), (steps(66, 1001), 65_534));
        }
        other => panic!("{other:?}"),
    }
    // 34 bends: 34,065 steps, more than half the most, so every target is searched, and the floor is accepted
    let f = Floor::new("serpentine", serpentine(34, 1001)).unwrap();
    assert!(!f.is_compact());
    let (ws, endpoint) = (f.workstations()[0], *f.targets().last().unwrap());
    assert!(2 * steps(34, 1001) > 65_534);
    assert_eq!(f.tables().dist(0, endpoint) as usize, steps(34, 1001));
    assert_eq!(
        f.tables().dist(f.target_of_cell(endpoint), ws) as usize,
        steps(34, 1001)
    );
}
