//! Per-destination and per-chute usage counts (`SimOptions::record_usage`): they add up to the run's totals, they
//! name the right chutes and destinations, and recording them changes nothing else.

mod common;

use std::sync::Arc;

use tmo_core::generator::small_spec;
use tmo_core::mapping::{check, MappingPlan};
use tmo_core::rng::sim_rng;
use tmo_core::sim::{simulate, SimOptions};
use tmo_core::{Floor, SimConfig, SimOutcome};

use common::{checked, problem};

/// Destination 0 on chute 0 only, the recirculation destination `n - 1` on the last chute only, destinations
/// 1..n-1 round robin on the others.
fn mapping(m: usize, n: usize) -> Vec<i64> {
    (0..m)
        .map(|i| match i {
            0 => 0,
            _ if i == m - 1 => (n - 1) as i64,
            _ => (1 + i % (n - 2)) as i64,
        })
        .collect()
}

#[test]
fn usage_adds_up_to_the_totals_and_changes_nothing_else() {
    let f: Arc<Floor> = Arc::new(small_spec().floor().unwrap());
    let (m, n) = (f.n_chutes(), 6);
    let configs = [
        SimConfig {
            chute_capacity: 3,
            closed_base: 40.0,
            closed_coef: 0.0,
            closed_noise_mean: 10.0,
            ..SimConfig::default()
        },
        SimConfig {
            reserve_on_assignment: true,
            legacy_recirculation: true,
            chute_capacity: 2,
            ..SimConfig::default()
        },
    ];
    for cfg in configs {
        let pr = problem(&f, n, 20, 300, None, cfg);
        let th = check(&mapping(m, n), &pr, None).unwrap();
        let plan = MappingPlan::new(&f, &th, n);
        for sim in 0..3 {
            let out = simulate(&pr, &plan, sim_rng(5, 0, sim), checked()).unwrap();
            let u = out.usage.clone().expect("usage recorded");
            assert_eq!((u.dest_recirculated.len(), u.chute_drops.len()), (n, m));
            assert_eq!(u.chute_closed_steps.len(), m);
            let on = |recirc: bool| -> u64 {
                (0..m)
                    .filter(|&c| (th[c] as usize == n - 1) == recirc)
                    .map(|c| u.chute_drops[c] as u64)
                    .sum()
            };
            assert_eq!(
                on(false),
                out.sorted,
                "drops into sorting chutes are the sorted packages"
            );
            assert_eq!(on(true), out.recirculated);
            let closed: u64 = u.chute_closed_steps.iter().map(|&x| x as u64).sum();
            assert_eq!(closed, out.closed_chute_steps);
            assert_eq!(
                u.chute_closed_steps[m - 1],
                0,
                "recirculation chutes never close"
            );
            // a recirculation is counted when the drop is assigned: the finished ones plus those in flight
            let sent: u64 = u.dest_recirculated.iter().map(|&x| x as u64).sum();
            assert!(
                sent >= out.recirculated && sent <= out.recirculated + 20,
                "{sent} vs {}",
                out.recirculated
            );
            assert_eq!(
                u.dest_recirculated[n - 1],
                0,
                "no package is of the recirculation destination"
            );
            assert!(
                out.recirculated > 0 && out.closures > 0,
                "the test must close chutes and recirculate"
            );
            // destination 0 has a single chute: it recirculates whenever that chute is closed
            assert!(u.dest_recirculated[0] > 0);
            let plain = simulate(
                &pr,
                &plan,
                sim_rng(5, 0, sim),
                SimOptions {
                    record_usage: false,
                    ..checked()
                },
            )
            .unwrap();
            assert!(plain.usage.is_none());
            assert_eq!(SimOutcome { usage: None, ..out }, plain);
        }
    }
}

#[test]
fn noise_excess_bounds_the_closed_steps_and_is_zero_without_noise() {
    let f: Arc<Floor> = Arc::new(small_spec().floor().unwrap());
    let (m, n) = (f.n_chutes(), 6);
    for noise in [0.0, 25.0] {
        let cfg = SimConfig {
            chute_capacity: 3,
            closed_base: 30.0,
            closed_coef: 0.0,
            closed_noise_mean: noise,
            ..SimConfig::default()
        };
        let pr = problem(&f, n, 20, 300, None, cfg);
        let th = check(&mapping(m, n), &pr, None).unwrap();
        let plan = MappingPlan::new(&f, &th, n);
        let (mut total, mut sq) = (0.0f64, 0.0f64);
        let sims = 100;
        for sim in 0..sims {
            let out = simulate(&pr, &plan, sim_rng(9, 0, sim), checked()).unwrap();
            let u = out.usage.expect("usage recorded");
            assert_eq!(u.chute_noise_excess.len(), m);
            assert_eq!(u.chute_noise_excess_late.len(), m);
            let ex: f64 = u.chute_noise_excess.iter().sum();
            if noise == 0.0 {
                assert!(u.chute_noise_excess.iter().all(|&x| x == 0.0));
                assert!(u.chute_noise_excess_late.iter().all(|&x| x == 0.0));
            }
            assert_eq!(
                u.chute_noise_excess[m - 1],
                0.0,
                "recirculation chutes never close"
            );
            // every closure lasts floor(30 + eps) <= 30 + eps steps, fewer when cut at T
            let upper = out.closures as f64 * (30.0 + noise) + ex;
            assert!(out.closed_chute_steps as f64 <= upper + 1e-9);
            total += ex;
            sq += ex * ex;
        }
        if noise > 0.0 {
            let mean = total / sims as f64;
            let sd = (sq / sims as f64 - mean * mean).sqrt();
            assert!(sd > 0.0);
            assert!(
                mean.abs() < 4.0 * sd / (sims as f64).sqrt(),
                "mean {mean}, sd {sd}"
            );
        }
    }
}
