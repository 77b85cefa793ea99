//! `Floor::from_rows` on arbitrary text split into rows: never a panic; an accepted floor's tables agree with its
//! layout, and a short simulation on it passes the plan validator.
#![no_main]

use std::sync::Arc;

use libfuzzer_sys::fuzz_target;
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::sim::SimOptions;
use tmo_core::{Floor, Problem, SimConfig};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let rows: Vec<&str> = text.split('\n').collect();
    let Ok(f) = Floor::from_rows("fuzz", &rows) else {
        return;
    };
    assert_eq!(f.grid().to_rows(), rows);
    for i in 0..f.n_chutes() {
        assert!(!f.endpoints_of(i).is_empty());
    }
    // a few robots for a few steps on any accepted floor with at least two chutes
    let f = Arc::new(f);
    let m = f.n_chutes();
    if m < 2 || f.grid().len() > 400 {
        return;
    }
    let n_a = f.traversable().len().min(6);
    let problem = Problem::new(f, 2, n_a, 20, None, SimConfig::default()).expect("valid problem");
    let theta: Vec<i64> = (0..m as i64).map(|i| i % 2).collect();
    let opts = BatchOptions {
        n_sims: 1,
        n_threads: Some(1),
        sim: SimOptions {
            check_plan: true,
            record_positions: true,
            record_visits: false,
            record_usage: false,
        },
        ..Default::default()
    };
    let res = evaluate_batch(&problem, &theta, &opts).expect("simulation runs");
    let pos = res.outcomes[0].positions.as_ref().expect("recorded");
    tmo_core::validate::check_positions(problem.floor().grid(), n_a, pos).expect("valid plan");
});
