//! PIBT scenarios: single steps of `pibt::Pibt` on hand-built corridors and rooms where the right moves are known,
//! the optimised kernel against the reference PIBT of `common` on random instances, and whole simulations on tiny
//! floors (every simulation checks its plan on every step and re-checks the recorded positions).

mod common;

use std::collections::VecDeque;

use proptest::prelude::*;
use tmo_core::fleet::{key_base, key_dist};
use tmo_core::floor::NONE;
use tmo_core::generator::small_spec;
use tmo_core::pibt::Pibt;
use tmo_core::validate::PlanValidator;
use tmo_core::{CellKind, Floor, SimConfig};

use common::{bfs, floor, independent_check, problem, ref_pibt, run};

/// Target indices of goal cells.
fn targets_of(floor: &Floor, goals: &[u32]) -> Vec<u32> {
    goals
        .iter()
        .map(|&g| {
            let t = floor.target_of_cell(g);
            assert_ne!(t, NONE, "goal cell {g} is not a target of the test floor");
            t
        })
        .collect()
}

/// A planner for robots at `pos` heading to the goal cells `goals`.
fn planner(floor: &Floor, pos: &[u32], goals: &[u32]) -> Pibt {
    let tables = floor.tables();
    let mut p = Pibt::new(floor, pos);
    for (i, &t) in targets_of(floor, goals).iter().enumerate() {
        p.set_goal(i, tables, t, pos[i]);
    }
    p
}

/// Plans and applies one step with a fresh planner; checks the plan (validator, independent checker, reference
/// PIBT, distances after the move) and returns the new cells.
fn step(floor: &Floor, pos: &[u32], goals: &[u32], order: &[u32]) -> Vec<u32> {
    let mut p = planner(floor, pos, goals);
    let mut q = pos.to_vec();
    step_with(&mut p, floor, &mut q, goals, order);
    q
}

/// One checked step with an existing planner (`pos` is updated in place). The planner keeps the robots' candidate
/// orders itself from step to step (`apply`), so the goals must be those it was made with.
fn step_with(p: &mut Pibt, floor: &Floor, pos: &mut [u32], goals: &[u32], order: &[u32]) {
    let grid = floor.grid();
    let tables = floor.tables();
    let goal_t = targets_of(floor, goals);
    let n = pos.len();
    assert!((0..n).all(|i| p.planned(i).is_none()), "planner was reset");
    p.plan(order);
    let planned: Vec<u32> = (0..n)
        .map(|i| p.planned(i).expect("every robot planned"))
        .collect();
    PlanValidator::new(grid.len())
        .check_step(grid, 0, pos, &planned)
        .unwrap_or_else(|e| panic!("{e}"));
    let both: Vec<u32> = pos.iter().chain(&planned).copied().collect();
    independent_check(grid, n, &both).unwrap();
    let dists: Vec<Vec<u32>> = goals.iter().map(|&g| bfs(grid, g)).collect();
    let order_us: Vec<usize> = order.iter().map(|&i| i as usize).collect();
    let reference = ref_pibt(grid, pos, &order_us, &|i, u| dists[i][u as usize]);
    assert_eq!(planned, reference, "kernel and reference PIBT differ");
    let mut key: Vec<u64> = (0..n)
        .map(|i| key_base(0, tables.dist(goal_t[i], pos[i]), 0))
        .collect();
    p.apply(pos, &mut key, tables, &mut Vec::new());
    assert_eq!(pos, &planned[..]);
    for i in 0..n {
        assert_eq!(
            key_dist(key[i]),
            tables.dist(goal_t[i], pos[i]),
            "distance of robot {i}"
        );
    }
}

/// A 5x6 room: workstations at 0 and 29, a chute at 14 with its endpoint 15.
const ROOM: [&str; 5] = ["w.....", "......", "..@e..", "......", ".....w"];

#[test]
fn lone_robot_takes_the_first_closer_neighbour_every_step() {
    let f = floor(&ROOM);
    let walk = |from: u32, to: u32| {
        let mut pos = vec![from];
        let mut p = planner(&f, &pos, &[to]);
        let mut path = vec![from];
        while pos[0] != to {
            step_with(&mut p, &f, &mut pos, &[to], &[0]);
            path.push(pos[0]);
        }
        path
    };
    // goal south-east: east (before south) until the last column, then south
    assert_eq!(walk(0, 29), vec![0, 1, 2, 3, 4, 5, 11, 17, 23, 29]);
    // goal north-west: west (before north) until the first column, then north
    assert_eq!(walk(29, 0), vec![29, 28, 27, 26, 25, 24, 18, 12, 6, 0]);
    // around the chute: from 13 (west of the chute at 14) to its endpoint 15, going south first (S before N)
    assert_eq!(walk(13, 15), vec![13, 19, 20, 21, 15]);
}

#[test]
fn robot_on_its_goal_stays() {
    let f = floor(&ROOM);
    assert_eq!(step(&f, &[15, 0], &[15, 0], &[0, 1]), vec![15, 0]);
}

/// A one-cell-wide corridor: workstations 7 and 13 at its ends, endpoint 8 of the chute at 1.
const CORRIDOR: [&str; 2] = ["T@TTTTT", "we....w"];

#[test]
fn facing_robots_in_a_corridor_never_swap() {
    let f = floor(&CORRIDOR);
    // robot 0 at 9 heads east, robot 1 at 10 heads west; robot 0 first: robot 1 is pushed back east
    assert_eq!(step(&f, &[9, 10], &[13, 7], &[0, 1]), vec![10, 11]);
    // robot 1 first: robot 0 is pushed back west
    assert_eq!(step(&f, &[9, 10], &[13, 7], &[1, 0]), vec![8, 9]);
    // over several steps the lower-priority robot is pushed to the dead end, then both wait: never a swap
    let mut pos = vec![9, 10];
    let mut p = planner(&f, &pos, &[13, 7]);
    let mut hist = vec![pos.clone()];
    for _ in 0..6 {
        step_with(&mut p, &f, &mut pos, &[13, 7], &[0, 1]);
        hist.push(pos.clone());
    }
    assert_eq!(
        hist,
        vec![
            vec![9, 10],
            vec![10, 11],
            vec![11, 12],
            vec![12, 13],
            vec![12, 13],
            vec![12, 13],
            vec![12, 13]
        ]
    );
}

#[test]
fn robots_wanting_to_exchange_cells_never_swap() {
    // a two-cell corridor: no room to step aside, so neither moves whatever the order
    let f = floor(&["T@", "we"]);
    assert_eq!(step(&f, &[2, 3], &[3, 2], &[0, 1]), vec![2, 3]);
    assert_eq!(step(&f, &[2, 3], &[3, 2], &[1, 0]), vec![2, 3]);
    // three cells: the robot with room behind it is pushed back when the other one has priority
    let f = floor(&["T@T", "wew"]);
    assert_eq!(step(&f, &[3, 4], &[4, 3], &[0, 1]), vec![4, 5]);
    // robot 0 at the dead end cannot make room, so robot 1 waits
    assert_eq!(step(&f, &[3, 4], &[4, 3], &[1, 0]), vec![3, 4]);
}

/// A corridor (row 1, cells 6..=11) with a side pocket at 14 below cell 8.
const POCKET: [&str; 3] = ["T@TTTT", "we...w", "TT.TTT"];

#[test]
fn priority_inheritance_with_backtracking_uses_the_side_pocket() {
    let f = floor(&POCKET);
    // H (robot 0) at 7 heads east to 11; L (1) at 8 and Z, Y, X (2, 3, 4) at 9, 10, 11 all head west to 6.
    // H pushes L; L's first choice east (9) fails because Z, Y, X cannot make room (the corridor ends at 11);
    // L backtracks and steps into the pocket; H moves on; Z, Y, X stay.
    let pos = [7, 8, 9, 10, 11];
    let goals = [11, 6, 6, 6, 6];
    assert_eq!(
        step(&f, &pos, &goals, &[0, 1, 2, 3, 4]),
        vec![8, 14, 9, 10, 11]
    );
    // priority inheritance without backtracking: with the east free, L is pushed east (E before S)
    assert_eq!(step(&f, &[7, 8], &[11, 6], &[0, 1]), vec![8, 9]);
    // with L first it walks west and pushes H back
    assert_eq!(step(&f, &[7, 8], &[11, 6], &[1, 0]), vec![6, 7]);
}

/// A closed 2x2 room: endpoint 5, workstations 6, 9, 10.
const ROOM2: [&str; 4] = ["T@TT", "TewT", "TwwT", "TTTT"];

#[test]
fn full_two_by_two_room_rotates() {
    let f = floor(&ROOM2);
    // clockwise 5 -> 6 -> 10 -> 9 -> 5: a cycle of four, allowed (no swap)
    let pos = [5, 6, 10, 9];
    let goals = [6, 10, 9, 5];
    let cw = vec![6, 10, 9, 5];
    assert_eq!(step(&f, &pos, &goals, &[0, 1, 2, 3]), cw);
    assert_eq!(step(&f, &pos, &goals, &[2, 0, 3, 1]), cw);
    // three robots and a hole: all three shift on
    assert_eq!(
        step(&f, &[5, 6, 10], &[6, 10, 9], &[0, 1, 2]),
        vec![6, 10, 9]
    );
    assert_eq!(
        step(&f, &[5, 6, 10], &[6, 10, 9], &[2, 1, 0]),
        vec![6, 10, 9]
    );
    // two robots that want to exchange: the lower-priority one steps aside instead of swapping
    assert_eq!(step(&f, &[5, 6], &[6, 5], &[0, 1]), vec![6, 10]);
    assert_eq!(step(&f, &[5, 6], &[6, 5], &[1, 0]), vec![9, 5]);
    // diagonal exchange: both move, neither collides
    assert_eq!(step(&f, &[5, 10], &[10, 5], &[0, 1]), vec![6, 9]);
}

#[test]
fn full_ring_rotates_as_one_cycle_of_eight() {
    let f = floor(&["wew", "e@e", "wew"]);
    let ring = [0u32, 1, 2, 5, 8, 7, 6, 3];
    let goals: Vec<u32> = (0..8).map(|k| ring[(k + 1) % 8]).collect();
    for order in [[0u32, 1, 2, 3, 4, 5, 6, 7], [5, 3, 7, 1, 0, 2, 6, 4]] {
        assert_eq!(step(&f, &ring, &goals, &order), goals);
    }
}

/// Whether the traversable cells other than `v` are connected (`v` is not a cut vertex).
fn connected_without(f: &Floor, v: u32) -> bool {
    let g = f.grid();
    let free: Vec<u32> = f
        .traversable()
        .iter()
        .copied()
        .filter(|&c| c != v)
        .collect();
    let Some(&s) = free.first() else { return true };
    let mut seen = vec![false; g.len()];
    seen[v as usize] = true;
    seen[s as usize] = true;
    let mut q = VecDeque::from([s]);
    let mut n = 1;
    while let Some(c) = q.pop_front() {
        for x in common::neighbours(g, c) {
            if !seen[x as usize] {
                seen[x as usize] = true;
                n += 1;
                q.push_back(x);
            }
        }
    }
    n == free.len()
}

/// The small floor, the room and the pocket corridor as property-test floors.
fn test_floors() -> Vec<Floor> {
    vec![
        small_spec().floor().unwrap(),
        Floor::from_rows("room", &ROOM).unwrap(),
        Floor::from_rows("pocket", &POCKET).unwrap(),
        Floor::from_rows("room2", &ROOM2).unwrap(),
    ]
}

/// Random instance: floor index, robot cells (distinct), goals (target cells), priority order.
fn instance() -> impl Strategy<Value = (usize, Vec<u32>, Vec<u32>, Vec<u32>)> {
    (0usize..4).prop_flat_map(|fi| {
        let f = &test_floors()[fi];
        let free = f.traversable().to_vec();
        let targets = f.targets().to_vec();
        (1..=free.len()).prop_flat_map(move |n_a| {
            (
                Just(fi),
                Just(free.clone())
                    .prop_shuffle()
                    .prop_map(move |c| c[..n_a].to_vec()),
                proptest::collection::vec(proptest::sample::select(targets.clone()), n_a),
                Just((0..n_a as u32).collect::<Vec<_>>()).prop_shuffle(),
            )
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// The kernel plans exactly what the reference PIBT plans, every plan is valid, and the planner resets
    /// correctly between steps (five steps with one planner, goals fixed, order rotated).
    #[test]
    fn kernel_matches_reference_pibt((fi, pos, goals, order) in instance()) {
        let floors = test_floors();
        let f = &floors[fi];
        let mut p = planner(f, &pos, &goals);
        let mut q = pos.clone();
        let mut order = order;
        for _ in 0..5 {
            step_with(&mut p, f, &mut q, &goals, &order);
            order.rotate_left(1);
        }
    }

    /// PIBT's Lemma 1 (Okumura et al. 2022): with a free cell somewhere and the top robot not on a cut vertex, the
    /// highest-priority robot reaches its first candidate (its first closer neighbour in W, E, S, N order).
    #[test]
    fn top_robot_moves_to_its_first_choice((fi, pos, goals, order) in instance()) {
        let floors = test_floors();
        let f = &floors[fi];
        let top = order[0] as usize;
        let v = pos[top];
        prop_assume!(pos.len() < f.traversable().len());
        prop_assume!(v != goals[top]);
        prop_assume!(connected_without(f, v));
        let d = bfs(f.grid(), goals[top]);
        let first = common::neighbours(f.grid(), v)
            .into_iter()
            .find(|&u| d[u as usize] < d[v as usize])
            .unwrap();
        let next = step(f, &pos, &goals, &order);
        prop_assert_eq!(next[top], first);
    }
}

#[test]
fn lone_robot_simulation_follows_shortest_paths() {
    // one robot, one package destination (weights [1, 0, 1] never sample destination 1), chutes that never close:
    // the whole run is predictable from the start cell
    let f = std::sync::Arc::new(small_spec().floor().unwrap());
    let grid = f.grid();
    let m = f.n_chutes();
    let cfg = SimConfig {
        chute_capacity: 1_000_000,
        ..SimConfig::default()
    };
    let pr = problem(&f, 3, 1, 300, Some(&[1.0, 0.0, 1.0]), cfg);
    let theta: Vec<i64> = (0..m as i64)
        .map(|i| match i {
            5 => 0,
            0 => 1,
            _ => 2,
        })
        .collect();
    for seed in 0..3 {
        let out = run(&pr, &theta, seed, 0);
        let pos = out.positions.as_ref().unwrap();
        // prediction
        let ws = f.workstations();
        let drop_cells = f.endpoints_of(5);
        let nearest = |v: u32, cands: &[u32]| -> u32 {
            let mut best = (u32::MAX, 0);
            for &g in cands {
                let d = bfs(grid, g)[v as usize];
                if d < best.0 {
                    best = (d, g);
                }
            }
            best.1
        };
        let mut v = pos[0];
        let mut carrying = grid.kind(v) == CellKind::Workstation;
        let mut goal = if carrying {
            nearest(v, drop_cells)
        } else {
            nearest(v, ws)
        };
        let (mut pickups, mut sorted) = (0, 0);
        let mut expect = vec![v];
        for _ in 0..300 {
            let d = bfs(grid, goal);
            v = common::neighbours(grid, v)
                .into_iter()
                .find(|&u| d[u as usize] < d[v as usize])
                .unwrap();
            expect.push(v);
            if v == goal {
                if carrying {
                    sorted += 1;
                    goal = nearest(v, ws);
                } else {
                    pickups += 1;
                    goal = nearest(v, drop_cells);
                }
                carrying = !carrying;
            }
        }
        assert_eq!(pos, &expect, "seed {seed}");
        assert_eq!(
            (out.pickups, out.sorted, out.recirculated),
            (pickups, sorted, 0)
        );
        assert!(pickups > 5 && sorted > 5);
    }
}

#[test]
fn corridor_simulations_never_swap() {
    // a one-cell-wide corridor between two workstations with two chutes (endpoints 9 and 11)
    let f = floor(&["TT@T@TT", "w.e.e.w"]);
    let mut moved = 0;
    for n_a in 1..=5 {
        let pr = problem(&f, 2, n_a, 200, None, SimConfig::default());
        for seed in 0..4 {
            let out = run(&pr, &[0, 1], seed, 0);
            let pos = out.positions.unwrap();
            moved += pos
                .chunks(n_a)
                .zip(pos.chunks(n_a).skip(1))
                .filter(|(a, b)| a != b)
                .count();
        }
    }
    assert!(moved > 0);
}

#[test]
fn full_cycles_rotate_every_step() {
    // the 3x3 ring around a chute (a second chute below it) and the 2x2 room, completely full: the only valid
    // moves are whole rotations, and the top robot always wants to move, so every robot moves at every step
    let floors = [
        floor(&["wew", "e@e", "wew", "T@T"]),
        floor(&["T@TT", "TewT", "TweT", "TT@T"]),
    ];
    for f in &floors {
        let n_a = f.traversable().len();
        let pr = problem(f, 2, n_a, 100, None, SimConfig::default());
        for seed in 0..3 {
            let out = run(&pr, &[0, 1], seed, 0);
            let pos = out.positions.as_ref().unwrap();
            for (t, w) in pos.chunks(n_a).collect::<Vec<_>>().windows(2).enumerate() {
                assert!(
                    w[0].iter().zip(w[1]).all(|(a, b)| a != b),
                    "step {t}: not every robot moved: {:?} -> {:?}",
                    w[0],
                    w[1]
                );
            }
            assert!(out.pickups + out.sorted > 10);
        }
    }
}
