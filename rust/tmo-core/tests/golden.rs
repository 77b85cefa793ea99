//! The golden corpus: counts, usage and position hashes of simulations on the four study floors and the small
//! floor, for every preset, a few seeds and mappings and some configurations that exercise closures, recirculation,
//! reservation and fractional alpha. The expected values in `tests/data/golden.txt` were recorded from the
//! simulator before any of its optimisations were changed; every build must reproduce them exactly (same random
//! draw order, same tie-breaks).
//!
//! To re-record (only when the simulation's semantics are meant to change):
//! `TMO_BLESS_GOLDEN=1 cargo test -p tmo-core --release --test golden`.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

mod common;

use common::mappings::{round_robin, sampled_theta};
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::generator::{small_spec, study_floor};
use tmo_core::mapping::{check, MappingPlan};
use tmo_core::problem::{SETUPS, STUDY_HORIZON};
use tmo_core::rng::sim_rng;
use tmo_core::sim::{simulate, SimOptions};
use tmo_core::{Floor, Problem, SimConfig, SimOutcome};

/// FNV-1a over 64-bit words.
fn fnv(words: impl IntoIterator<Item = u64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for w in words {
        for b in w.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// One line of the corpus: the counts, the usage and the hash of the positions (or `-` when not recorded).
fn line(name: &str, o: &SimOutcome) -> String {
    let mut s = name.to_string();
    for c in o.counts() {
        write!(s, " {c}").unwrap();
    }
    match &o.usage {
        Some(u) => {
            let h = fnv(u
                .dest_recirculated
                .iter()
                .chain(&u.chute_drops)
                .chain(&u.chute_closed_steps)
                .map(|&x| x as u64)
                .chain(
                    u.chute_noise_excess
                        .iter()
                        .chain(&u.chute_noise_excess_late)
                        .map(|x| x.to_bits()),
                ));
            write!(s, " u{h:016x}").unwrap();
        }
        None => s.push_str(" u-"),
    }
    match &o.positions {
        Some(p) => write!(s, " p{:016x}", fnv(p.iter().map(|&x| x as u64))).unwrap(),
        None => s.push_str(" p-"),
    }
    match &o.visits {
        Some(v) => write!(s, " v{:016x}", fnv(v.iter().map(|&x| x as u64))).unwrap(),
        None => s.push_str(" v-"),
    }
    s
}

fn floors() -> Vec<(String, Arc<Floor>, usize, usize)> {
    let mut out: Vec<(String, Arc<Floor>, usize, usize)> = SETUPS
        .iter()
        .map(|s| {
            (
                format!("setup{}", s.number),
                Arc::new(study_floor(s.number).unwrap()),
                s.n_destinations,
                s.n_agents,
            )
        })
        .collect();
    out.push((
        "small".into(),
        Arc::new(small_spec().floor().unwrap()),
        10,
        60,
    ));
    out
}

/// Configurations beyond the presets: few-package chutes (many closures and recirculations), reservation at
/// assignment, fractional alpha, weight noise with exponential closure noise.
fn extra_configs() -> Vec<(&'static str, SimConfig)> {
    vec![
        (
            "tight",
            SimConfig {
                chute_capacity: 3,
                ..SimConfig::default()
            },
        ),
        (
            "reserve-frac",
            SimConfig {
                chute_capacity: 4,
                alpha: 2.5,
                reserve_on_assignment: true,
                ..SimConfig::preset("published").unwrap()
            },
        ),
        (
            "noisy",
            SimConfig {
                chute_capacity: 5,
                weight_noise_sigma: 0.02,
                alpha: 0.0,
                ..SimConfig::default()
            },
        ),
    ]
}

fn sim(pr: &Problem, theta: &[i64], seed: u64, k: u32, opts: SimOptions) -> SimOutcome {
    let th = check(theta, pr, None).unwrap();
    let plan = MappingPlan::new(pr.floor(), &th, pr.n_destinations());
    simulate(pr, &plan, sim_rng(seed, 0, k), opts).unwrap()
}

/// Every entry of the corpus, in file order.
fn corpus() -> Vec<String> {
    let recorded = SimOptions {
        record_positions: true,
        record_usage: true,
        record_visits: true,
        check_plan: false,
    };
    let mut lines = Vec::new();
    let mut configs: Vec<(&str, SimConfig)> = tmo_core::config::PRESETS
        .iter()
        .map(|&p| (p, SimConfig::preset(p).unwrap()))
        .collect();
    configs.extend(extra_configs());
    for (fname, floor, n, n_a) in floors() {
        let short = if fname == "small" { 400 } else { 150 };
        for (cname, cfg) in &configs {
            let pr = Problem::new(floor.clone(), n, n_a, short, None, cfg.clone()).unwrap();
            let m = floor.n_chutes();
            let mappings = [
                ("rr", round_robin(m, n)),
                ("s1", sampled_theta(&pr, 1)),
                ("s2", sampled_theta(&pr, 2)),
            ];
            for (mname, theta) in &mappings {
                for seed in [0u64, 7] {
                    let k = seed as u32 % 3;
                    let o = sim(&pr, theta, seed, k, recorded);
                    lines.push(line(
                        &format!("{fname}/{cname}/{mname}/seed{seed}/sim{k}/T{short}"),
                        &o,
                    ));
                }
            }
        }
    }
    // full horizon: a few simulations of the study's length
    for (setup, preset, seed) in [
        (1, "paper", 0u64),
        (2, "published", 3),
        (1, "public-simulator", 5),
    ] {
        let pr = Problem::setup(setup, preset).unwrap();
        assert_eq!(pr.horizon(), STUDY_HORIZON);
        let theta = sampled_theta(&pr, 1);
        let o = sim(
            &pr,
            &theta,
            seed,
            1,
            SimOptions {
                record_usage: true,
                ..Default::default()
            },
        );
        lines.push(line(
            &format!("setup{setup}/{preset}/s1/seed{seed}/sim1/T5000"),
            &o,
        ));
    }
    {
        let floor = Arc::new(small_spec().floor().unwrap());
        let pr = Problem::new(
            floor.clone(),
            10,
            60,
            5000,
            None,
            extra_configs()[0].1.clone(),
        )
        .unwrap();
        let o = sim(&pr, &round_robin(floor.n_chutes(), 10), 11, 2, recorded);
        lines.push(line("small/tight/rr/seed11/sim2/T5000", &o));
    }
    // a batch on two threads: the same outcomes as one thread, in mapping-major order
    {
        let floor = Arc::new(study_floor(1).unwrap());
        let pr = Problem::new(floor, 100, 600, 120, None, SimConfig::default()).unwrap();
        let thetas: Vec<i64> = (1..=3).flat_map(|s| sampled_theta(&pr, s)).collect();
        let opts = BatchOptions {
            n_sims: 3,
            seed: 42,
            n_threads: Some(2),
            index_offset: 5,
            sim: SimOptions {
                record_positions: true,
                ..Default::default()
            },
        };
        let res = evaluate_batch(&pr, &thetas, &opts).unwrap();
        for (k, o) in res.outcomes.iter().enumerate() {
            lines.push(line(
                &format!("batch/setup1/paper/b{}/s{}/T120", k / 3, k % 3),
                o,
            ));
        }
    }
    lines
}

fn data_file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/golden.txt")
}

#[test]
fn simulations_reproduce_the_golden_corpus() {
    let got = corpus();
    let path = data_file();
    if std::env::var_os("TMO_BLESS_GOLDEN").is_some() {
        let mut text = String::from(
            "# name pickups sorted recirculated closures closed_chute_steps u<usage hash> p<positions hash> v<visits hash>\n",
        );
        for l in &got {
            text.push_str(l);
            text.push('\n');
        }
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
        return;
    }
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read the golden corpus {}: {e}", path.display()));
    let want: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(
        got.len(),
        want.len(),
        "the corpus has a different number of entries"
    );
    let bad: Vec<String> = got
        .iter()
        .zip(&want)
        .filter(|(g, w)| g.as_str() != **w)
        .map(|(g, w)| format!("  want {w}\n  got  {g}"))
        .collect();
    assert!(
        bad.is_empty(),
        "{} of {} golden simulations differ:\n{}",
        bad.len(),
        want.len(),
        bad.join("\n")
    );
}
