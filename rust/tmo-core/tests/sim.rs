//! Whole simulations: agreement with the reference simulator of `common`, chute closing and reopening,
//! recirculation, the legacy switches, derived metrics, determinism across threads, chunks and seeds, the four
//! study setups, and the input errors of problems and batches. Every simulation checks its plan on every step and
//! re-checks its recorded positions (`common::run`, `common::run_batch`).

mod common;

use std::sync::Arc;

use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::generator::{small_spec, study_floor};
use tmo_core::mapping::{check, MappingPlan};
use tmo_core::rng::sim_rng;
use tmo_core::sim::{simulate, SimOptions};
use tmo_core::validate::check_positions;
use tmo_core::{Error, Floor, Problem, SimConfig, SimOutcome};

use common::mappings::round_robin;
use common::{checked, problem, ref_simulate, run, run_batch, verify};

fn small() -> Arc<Floor> {
    Arc::new(small_spec().floor().unwrap())
}

/// Closed time fixed at `s` steps.
fn fixed_closure(capacity: u32, s: f64) -> SimConfig {
    SimConfig {
        chute_capacity: capacity,
        closed_base: s,
        closed_coef: 0.0,
        closed_noise_mean: 0.0,
        ..SimConfig::default()
    }
}

/// Destination 0 on chute 0 only, destination 1 on chute 1 only, destinations 2..N round robin on the rest
/// (`n >= 3`).
fn scarce(m: usize, n: usize) -> Vec<i64> {
    (0..m)
        .map(|i| match i {
            0 => 0,
            1 => 1,
            _ => (2 + i % (n - 2)) as i64,
        })
        .collect()
}

/// Runs the kernel and the reference simulator and asserts identical outcomes (counts, positions, visits).
fn agrees(pr: &Problem, theta: &[i64], seed: u64, sim: u32) -> SimOutcome {
    let out = run(pr, theta, seed, sim);
    let reference = ref_simulate(pr, theta, sim_rng(seed, 0, sim));
    assert_eq!(
        (
            out.pickups,
            out.sorted,
            out.recirculated,
            out.closures,
            out.closed_chute_steps
        ),
        (
            reference.pickups,
            reference.sorted,
            reference.recirculated,
            reference.closures,
            reference.closed_chute_steps
        ),
        "counts differ from the reference simulator (seed {seed}, sim {sim}, config {:?})",
        pr.config()
    );
    if out.positions != reference.positions {
        let n_a = pr.n_agents();
        let (a, b) = (
            out.positions.as_ref().unwrap(),
            reference.positions.as_ref().unwrap(),
        );
        let t = a
            .chunks(n_a)
            .zip(b.chunks(n_a))
            .position(|(x, y)| x != y)
            .unwrap();
        panic!("positions differ from the reference simulator first at t = {t}");
    }
    // the reference records no usage (tests/usage.rs checks it)
    assert_eq!(
        SimOutcome {
            usage: None,
            ..out.clone()
        },
        reference
    );
    out
}

#[test]
fn kernel_agrees_with_reference_simulator() {
    let f = small();
    let m = f.n_chutes();
    let n = 6;
    let configs = [
        SimConfig::default(),
        SimConfig::preset("published").unwrap(),
        SimConfig::preset("public-simulator").unwrap(),
        SimConfig {
            reserve_on_assignment: true,
            ..fixed_closure(3, 15.0)
        },
        SimConfig {
            legacy_recirculation: true,
            alpha: 2.5,
            ..fixed_closure(2, 30.0)
        },
        SimConfig {
            alpha: 0.0,
            chute_capacity: 4,
            closed_base: 0.0,
            closed_coef: 1.0,
            closed_noise_mean: 5.0,
            weight_noise_sigma: 0.05,
            ..SimConfig::default()
        },
    ];
    let mut busy = 0;
    for (k, cfg) in configs.into_iter().enumerate() {
        let pr = problem(&f, n, 25, 250, None, cfg);
        for (theta, seed) in [
            (round_robin(m, n), k as u64),
            (scarce(m, n), 100 + k as u64),
        ] {
            let out = agrees(&pr, &theta, seed, k as u32);
            busy += (out.closures > 0 && out.recirculated > 0) as usize;
        }
    }
    assert!(
        busy >= 4,
        "the configurations exercise closing and recirculation"
    );
}

#[test]
fn kernel_agrees_with_reference_on_hand_built_floors() {
    // few chutes with shared endpoints (dense) and a narrow floor with dead ends
    let dense = common::floor(&["w....w", ".e.e..", "e@e@e.", ".e.e..", "w....w"]);
    let narrow = common::floor(&["w.e@.T", ".Te.e@", "we..w."]);
    for (f, n_a) in [(&dense, 10), (&narrow, 5)] {
        let m = f.n_chutes();
        for cfg in [
            fixed_closure(1, 4.0),
            SimConfig::preset("published").unwrap(),
        ] {
            let pr = problem(f, 2, n_a, 200, None, cfg);
            for seed in 0..3 {
                agrees(&pr, &round_robin(m, 2), seed, 0);
            }
        }
    }
}

#[test]
fn a_shorter_horizon_is_a_prefix_of_a_longer_one() {
    let f = small();
    let pr_long = problem(&f, 5, 20, 120, None, fixed_closure(2, 10.0));
    let theta = scarce(f.n_chutes(), 5);
    let long = run(&pr_long, &theta, 3, 0);
    for t in [1, 17, 60, 119] {
        let pr = pr_long.with(20, t, pr_long.config().clone()).unwrap();
        let short = run(&pr, &theta, 3, 0);
        let n = (t as usize + 1) * 20;
        assert_eq!(
            short.positions.as_ref().unwrap()[..],
            long.positions.as_ref().unwrap()[..n]
        );
        assert!(short.pickups <= long.pickups && short.closures <= long.closures);
    }
}

#[test]
fn chutes_close_and_reopen_after_the_fixed_closed_time() {
    // N = 2: every package goes to destination 0, which has chutes 0 and 1; capacity 1 closes a chute at every
    // drop, for exactly S steps (closed_coef = 0, no noise)
    let f = small();
    let m = f.n_chutes();
    let s = 7u64;
    let theta: Vec<i64> = (0..m).map(|i| (i >= 2) as i64).collect();
    let pr = |t: u32| problem(&f, 2, 3, t, None, fixed_closure(1, s as f64));
    let horizon = 240u32;
    let full = run(&pr(horizon), &theta, 2, 0);
    assert!(
        full.closures > 2,
        "chutes 0 and 1 closed more than once: {full:?}"
    );
    assert!(
        full.recirculated > 0,
        "packages went to recirculation while both were closed"
    );
    // a run is a prefix of any longer run with the same seed, so closures(t + 1) - closures(t) is the number of
    // closures at step t; a closure at step t counts min(S, T - t) closed steps at horizon T
    let runs: Vec<SimOutcome> = (1..=horizon).map(|t| run(&pr(t), &theta, 2, 0)).collect();
    assert_eq!(runs.last().unwrap(), &full);
    let closures_at = |t: usize| runs[t].closures - if t == 0 { 0 } else { runs[t - 1].closures };
    let mut quiet_ends = 0;
    for big_t in 1..=horizon as usize {
        let expect: u64 = (0..big_t)
            .map(|t| closures_at(t) * s.min((big_t - t) as u64))
            .sum();
        let o = &runs[big_t - 1];
        assert_eq!(o.closed_chute_steps, expect, "horizon {big_t}");
        assert!(o.closed_chute_steps <= o.closures * s);
        // no closure in the last S steps: every closure counts exactly S
        if big_t > s as usize && (big_t - s as usize..big_t).all(|t| closures_at(t) == 0) {
            assert_eq!(o.closed_chute_steps, o.closures * s, "horizon {big_t}");
            quiet_ends += (o.closures > 0) as usize;
        }
    }
    assert!(
        quiet_ends > 0,
        "some horizon ends S steps after the last closure"
    );
    // no chute is ever closed longer than S in a row: between two closures of one chute at least S steps pass, so
    // at most (number of chutes of destination 0) closures fall in any window of S steps
    for t in 0..horizon as usize - s as usize {
        let window: u64 = (t..t + s as usize).map(closures_at).sum();
        assert!(
            window <= 2,
            "{window} closures in steps {t}..{}",
            t + s as usize
        );
    }
}

#[test]
fn closed_time_grows_with_the_spread_of_a_destination() {
    // closed time s(x) = coef * x^2 + base: a destination spread over distant chutes closes for longer
    let f = small();
    let m = f.n_chutes();
    // destination 0 on chutes 0 and m - 1 (opposite corners), the rest round robin over 1..N
    let theta: Vec<i64> = (0..m)
        .map(|i| {
            if i == 0 || i == m - 1 {
                0
            } else {
                (i % 4 + 1) as i64
            }
        })
        .collect();
    let base = fixed_closure(2, 5.0);
    let wide = SimConfig {
        closed_coef: 1.0,
        ..base.clone()
    };
    let a = agrees(&problem(&f, 5, 20, 200, None, base), &theta, 4, 0);
    let b = agrees(&problem(&f, 5, 20, 200, None, wide), &theta, 4, 0);
    assert!(a.closures > 0 && b.closures > 0);
    assert!(b.closed_chute_steps > a.closed_chute_steps);
}

#[test]
fn recirculation_happens_only_when_chutes_close() {
    let f = small();
    let m = f.n_chutes();
    // the heaviest destination has the single chute 0
    let theta: Vec<i64> = (0..m)
        .map(|i| if i == 0 { 0 } else { (i % 5 + 1) as i64 })
        .collect();
    let tight = problem(&f, 6, 20, 200, None, fixed_closure(2, 150.0));
    let out = run(&tight, &theta, 5, 0);
    assert!(out.recirculated > 0 && out.closures > 0, "{out:?}");
    assert!(out.recirculation_rate() > 0.0 && out.recirculated_share() > 0.0);
    let roomy = problem(&f, 6, 20, 200, None, fixed_closure(1_000_000, 150.0));
    let out = run(&roomy, &theta, 5, 0);
    assert_eq!(
        (out.recirculated, out.closures, out.closed_chute_steps),
        (0, 0, 0)
    );
    assert_eq!(out.recirculation_rate(), 0.0);
    assert!(out.sorted > 0);
}

#[test]
fn switches_change_results_but_keep_counts_consistent() {
    let f = small();
    let m = f.n_chutes();
    let n = 6;
    // destinations 0, 1, 2 on one chute each: recirculated packages of destination 2 come back as 1 under
    // legacy_recirculation
    let theta: Vec<i64> = (0..m)
        .map(|i| if i < 3 { i as i64 } else { (3 + i % 3) as i64 })
        .collect();
    let base = fixed_closure(2, 60.0);
    let run_cfg = |cfg: SimConfig| agrees(&problem(&f, n, 25, 300, None, cfg), &theta, 11, 0);
    let plain = run_cfg(base.clone());
    assert!(plain.recirculated > 0);
    for cfg in [
        SimConfig {
            legacy_recirculation: true,
            ..base.clone()
        },
        SimConfig {
            reserve_on_assignment: true,
            ..base.clone()
        },
        SimConfig {
            weight_noise_sigma: 0.02,
            ..base.clone()
        },
    ] {
        let out = run_cfg(cfg.clone());
        assert_ne!(out.positions, plain.positions, "{cfg:?} changes the run");
        assert!(out.pickups + out.sorted > 0);
    }
}

#[test]
fn problem_weights_are_the_configured_seven_two_one_or_the_users() {
    let f = small();
    for legacy in [false, true] {
        let cfg = SimConfig {
            legacy_weights: legacy,
            ..SimConfig::default()
        };
        let pr = problem(&f, 20, 5, 10, None, cfg);
        assert_eq!(
            pr.weights(),
            &tmo_core::weights::seven_two_one(20, legacy).unwrap()[..]
        );
        // legacy over 20 entries (h = 2, m = 6) leaves destination 6 empty
        assert_eq!(pr.weights()[6] == 0.0, legacy);
    }
    let pr = problem(&f, 3, 5, 10, Some(&[2.0, 1.0, 1.0]), SimConfig::default());
    assert_eq!(pr.weights(), &[0.5, 0.25, 0.25]);
}

#[test]
fn throughput_is_finished_tasks_per_step() {
    let f = small();
    let pr = problem(&f, 5, 15, 150, None, SimConfig::default());
    let res = run_batch(
        &pr,
        &round_robin(f.n_chutes(), 5).repeat(2),
        BatchOptions {
            n_sims: 3,
            n_threads: Some(1),
            ..Default::default()
        },
    );
    for o in &res.outcomes {
        assert_eq!(o.throughput(), (o.pickups + o.sorted) as f64 / 150.0);
        assert!(o.throughput() > 0.0);
    }
    let means = res.mean_throughput();
    for (b, mean) in means.iter().enumerate() {
        let s: f64 = res.outcomes[b * 3..b * 3 + 3]
            .iter()
            .map(SimOutcome::throughput)
            .sum();
        assert_eq!(*mean, s / 3.0);
    }
}

/// Four different mappings of the small floor.
fn four_mappings(m: usize, n: usize) -> Vec<i64> {
    let mut v = round_robin(m, n);
    v.extend(scarce(m, n));
    v.extend((0..m).map(|i| ((i * 7 + 3) % n) as i64));
    v.extend((0..m).map(|i| (n - 1 - i % n) as i64));
    v
}

#[test]
fn results_are_identical_for_any_number_of_threads() {
    let f = small();
    let pr = problem(&f, 5, 15, 120, None, SimConfig::default());
    let thetas = four_mappings(f.n_chutes(), 5);
    let opts = |t| BatchOptions {
        n_sims: 3,
        seed: 42,
        n_threads: Some(t),
        ..Default::default()
    };
    let one = run_batch(&pr, &thetas, opts(1));
    for t in [2, 3] {
        let many = run_batch(&pr, &thetas, opts(t));
        assert_eq!(one.outcomes, many.outcomes, "{t} threads");
    }
    // simulation s of mapping b is the stream (seed, b, s), whatever ran it
    let m = f.n_chutes();
    for b in 0..4 {
        let th = check(&thetas[b * m..(b + 1) * m], &pr, None).unwrap();
        let plan = MappingPlan::new(&f, &th, 5);
        for s in 0..3 {
            let o = simulate(&pr, &plan, sim_rng(42, b as u64, s), checked()).unwrap();
            assert_eq!(o, one.outcomes[b * 3 + s as usize]);
        }
    }
}

#[test]
fn chunked_batches_with_offsets_equal_the_whole_batch() {
    let f = small();
    let m = f.n_chutes();
    let pr = problem(&f, 5, 15, 100, None, SimConfig::default());
    let thetas = four_mappings(m, 5);
    let opts = BatchOptions {
        n_sims: 2,
        seed: 7,
        n_threads: Some(2),
        ..Default::default()
    };
    let whole = run_batch(&pr, &thetas, opts);
    let mut chunks = Vec::new();
    for (lo, hi) in [(0, 1), (1, 3), (3, 4)] {
        let part = run_batch(
            &pr,
            &thetas[lo * m..hi * m],
            BatchOptions {
                index_offset: lo as u64,
                ..opts
            },
        );
        assert_eq!(part.n_mappings, hi - lo);
        chunks.extend(part.outcomes);
    }
    assert_eq!(whole.outcomes, chunks);
    // without the offset, a chunk's mappings get the streams of the batch's first mappings instead
    let wrong = run_batch(&pr, &thetas[m..2 * m], opts);
    assert_ne!(wrong.outcomes[..], whole.outcomes[2..4]);
}

#[test]
fn same_seed_repeats_other_seeds_differ() {
    let f = small();
    let pr = problem(
        &f,
        5,
        15,
        100,
        None,
        SimConfig::preset("public-simulator").unwrap(),
    );
    let thetas = round_robin(f.n_chutes(), 5).repeat(2);
    let go = |seed| {
        run_batch(
            &pr,
            &thetas,
            BatchOptions {
                n_sims: 2,
                seed,
                n_threads: Some(2),
                ..Default::default()
            },
        )
        .outcomes
    };
    let a = go(1);
    assert_eq!(a, go(1));
    let b = go(2);
    for k in 0..4 {
        assert_ne!(a[k].positions, b[k].positions, "seed 1 vs 2, outcome {k}");
    }
    // the two mappings are equal but their streams differ, and so do the simulations of one mapping
    assert_ne!(a[0].positions, a[2].positions);
    assert_ne!(a[0].positions, a[1].positions);
}

#[test]
fn study_setups_run_without_plan_violations() {
    for (k, preset, n_a) in [
        (1, "paper", 120),
        (2, "published", 120),
        (3, "public-simulator", 150),
        (4, "paper", 150),
    ] {
        let full = Problem::setup(k, preset).unwrap();
        let pr = full.with(n_a, 60, full.config().clone()).unwrap();
        let theta = round_robin(pr.floor().n_chutes(), pr.n_destinations());
        let res = run_batch(
            &pr,
            &theta,
            BatchOptions {
                n_sims: 1,
                n_threads: Some(1),
                ..Default::default()
            },
        );
        let o = &res.outcomes[0];
        assert!(o.pickups > 0, "setup {k}: {o:?}");
    }
    // and the kernel agrees with the reference on a study floor with the full robot count
    let full = Problem::setup(1, "public-simulator").unwrap();
    let pr = full.with(600, 40, full.config().clone()).unwrap();
    let theta = round_robin(pr.floor().n_chutes(), pr.n_destinations());
    agrees(&pr, &theta, 0, 0);
}

#[test]
fn recording_visits_does_not_change_the_run() {
    let f = small();
    let pr = problem(&f, 5, 20, 150, None, SimConfig::default());
    let th = check(&round_robin(f.n_chutes(), 5), &pr, None).unwrap();
    let plan = MappingPlan::new(&f, &th, 5);
    let all = simulate(&pr, &plan, sim_rng(3, 0, 0), checked()).unwrap();
    verify(&pr, &all);
    let opts = SimOptions {
        record_visits: false,
        ..checked()
    };
    let some = simulate(&pr, &plan, sim_rng(3, 0, 0), opts).unwrap();
    assert!(some.visits.is_none());
    check_positions(f.grid(), 20, some.positions.as_ref().unwrap()).unwrap();
    assert_eq!(
        SimOutcome {
            visits: None,
            ..all
        },
        some
    );
}

#[test]
fn bad_problems_and_batches_are_typed_errors() {
    let f = small();
    let m = f.n_chutes();
    let free = f.traversable().len();
    let cfg = SimConfig::default;
    let new = |n, a, t| Problem::new(f.clone(), n, a, t, None, cfg());
    assert!(matches!(
        new(5, free + 1, 10),
        Err(Error::TooManyAgents { .. })
    ));
    assert!(new(5, free, 10).is_ok());
    assert!(matches!(
        new(5, 0, 10),
        Err(Error::BadParameter {
            name: "n_agents",
            ..
        })
    ));
    assert!(matches!(
        new(5, 5, 0),
        Err(Error::BadParameter {
            name: "horizon",
            ..
        })
    ));
    assert!(matches!(
        new(1, 5, 10),
        Err(Error::BadDestinationCount { .. })
    ));
    assert!(matches!(
        new(m + 1, 5, 10),
        Err(Error::BadDestinationCount { .. })
    ));
    assert!(new(m, 5, 10).is_ok());
    let bad_w = Problem::new(f.clone(), 3, 5, 10, Some(&[1.0, f64::NAN, 1.0]), cfg());
    assert!(matches!(bad_w, Err(Error::BadWeights(_))));
    let bad_cfg = Problem::new(
        f.clone(),
        3,
        5,
        10,
        None,
        SimConfig {
            closed_base: -1.0,
            ..cfg()
        },
    );
    assert!(matches!(
        bad_cfg,
        Err(Error::BadParameter {
            name: "closed_base",
            ..
        })
    ));

    let pr = new(5, 5, 10).unwrap();
    let ok = round_robin(m, 5);
    let eval = |th: &[i64], o: BatchOptions| evaluate_batch(&pr, th, &o);
    let o = BatchOptions::default();
    assert!(matches!(
        eval(&ok[1..], o),
        Err(Error::BatchShape { len, chutes }) if len == m - 1 && chutes == m
    ));
    let mut out_of_range = ok.clone();
    out_of_range[3] = 5;
    let e = eval(&[ok.clone(), out_of_range].concat(), o).unwrap_err();
    assert!(matches!(e, Error::DestinationOutOfRange { .. }));
    assert!(e.to_string().contains("mapping 1"), "{e}");
    let e = eval(&vec![0; m], o).unwrap_err();
    assert!(matches!(e, Error::DestinationWithoutChute { .. }), "{e}");
    assert!(matches!(
        eval(&ok, BatchOptions { n_sims: 0, ..o }),
        Err(Error::BadParameter { name: "n_sims", .. })
    ));
    assert!(matches!(
        eval(
            &ok,
            BatchOptions {
                n_threads: Some(0),
                ..o
            }
        ),
        Err(Error::BadParameter {
            name: "n_threads",
            ..
        })
    ));
    // an empty batch is a batch of no mappings
    let empty = eval(&[], o).unwrap();
    assert_eq!((empty.n_mappings, empty.outcomes.len()), (0, 0));
}

#[test]
fn study_floor_problem_sizes() {
    for k in 1..=4 {
        let p = Problem::setup(k, "paper").unwrap();
        assert_eq!(p.horizon(), 5000);
        assert_eq!(p.floor().grid(), study_floor(k).unwrap().grid());
    }
}

#[test]

fn a_too_long_mapping_is_reported_with_its_length() {
    let f = small();
    let m = f.n_chutes();
    let pr = problem(&f, 5, 5, 10, None, SimConfig::default());
    let e = evaluate_batch(&pr, &vec![0; m + 1], &BatchOptions::default()).unwrap_err();
    assert!(e.to_string().contains(&format!("{}", m + 1)), "{e}");
}
