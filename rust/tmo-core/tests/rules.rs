//! Chute rules end to end in the simulator: a disabled chute is never sent a robot (no drop, no closure), a
//! mapping that breaks a rule is refused, and a problem without rules simulates exactly as before.

use std::sync::Arc;

mod common;

use common::mappings::round_robin;
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::generator::small_spec;
use tmo_core::mapping::NO_DESTINATION;
use tmo_core::sim::SimOptions;
use tmo_core::{ErrorKind, Floor, Problem, SimConfig};

fn base() -> Problem {
    let f: Arc<Floor> = Arc::new(small_spec().floor().unwrap());
    let cfg = SimConfig {
        chute_capacity: 3,
        ..SimConfig::default()
    };
    Problem::new(f, 4, 10, 300, None, cfg).unwrap()
}

#[test]
fn a_disabled_chute_never_receives_a_package_and_never_closes() {
    let p = base().with_rules(&[0, 5], &[(1, 2)]).unwrap();
    let m = p.floor().n_chutes();
    let mut theta = round_robin(m, 4);
    theta[0] = NO_DESTINATION;
    theta[5] = NO_DESTINATION;
    theta[1] = 2;
    let opts = BatchOptions {
        n_sims: 3,
        sim: SimOptions {
            record_usage: true,
            ..SimOptions::default()
        },
        ..BatchOptions::default()
    };
    let res = evaluate_batch(&p, &theta, &opts).unwrap();
    for o in &res.outcomes {
        let u = o.usage.as_ref().unwrap();
        assert!(
            o.sorted > 0 && o.closures > 0,
            "the run must exercise drops and closures"
        );
        for c in [0, 5] {
            assert_eq!(u.chute_drops[c], 0, "chute {c}");
            assert_eq!(u.chute_closed_steps[c], 0, "chute {c}");
        }
    }
}

#[test]
fn mappings_that_break_a_rule_are_refused() {
    let p = base().with_rules(&[0], &[(1, 2)]).unwrap();
    let m = p.floor().n_chutes();
    let mut theta = round_robin(m, 4);
    theta[1] = 2;
    let e = evaluate_batch(&p, &theta, &BatchOptions::default()).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Mapping);
    assert!(e.to_string().contains("disabled chute 0 -> 0"), "{e}");
    theta[0] = NO_DESTINATION;
    theta[1] = 3;
    let e = evaluate_batch(&p, &theta, &BatchOptions::default()).unwrap_err();
    assert!(e.to_string().contains("chute 1 pinned to 2 -> 3"), "{e}");
    // -1 on a chute in service is out of range
    let mut t2 = round_robin(m, 4);
    t2[3] = NO_DESTINATION;
    let e = evaluate_batch(&base(), &t2, &BatchOptions::default()).unwrap_err();
    assert!(e.to_string().contains("out of range"), "{e}");
}

#[test]
fn copies_keep_rules_and_problems_without_rules_are_unchanged() {
    let plain = base();
    let p = plain.with_rules(&[], &[]).unwrap();
    let theta = round_robin(plain.floor().n_chutes(), 4);
    let opts = BatchOptions {
        n_sims: 2,
        ..BatchOptions::default()
    };
    let a = evaluate_batch(&plain, &theta, &opts).unwrap();
    let b = evaluate_batch(&p, &theta, &opts).unwrap();
    assert_eq!(a.outcomes, b.outcomes);
    let r = plain.with_rules(&[2], &[]).unwrap();
    let r2 = r.with(10, 200, SimConfig::default()).unwrap();
    assert_eq!(r2.rules(), r.rules());
    assert_eq!(r2.n_enabled_chutes(), plain.floor().n_chutes() - 1);
}
