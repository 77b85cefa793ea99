//! # tmo-core
//!
//! The pure-Rust core of tmo, a toolkit for destination-to-chutes task mapping optimisation in robotic sortation
//! systems. It knows nothing about Python.
//!
//! - [`grid`], [`floor`], [`map_io`], [`generator`]: sortation floors, their files and a generator of them;
//! - [`dist`]: shortest-path tables from every target;
//! - [`weights`], [`config`], [`problem`], [`mapping`]: what is simulated;
//! - [`pibt`], [`assign`], [`chute`], [`sim`], [`metrics`]: the simulator;
//! - [`validate`]: the plan validator; [`rng`]: seed derivation; [`batch`]: parallel batch evaluation;
//! - [`repair`]: exact repair of invalid mappings; [`greedy`]: the min-dist and cluster greedy mappings;
//!   [`measures`]: the AMDW and ACD measures of the quality-diversity archive.
//!
//! ```
//! use tmo_core::{generator, Problem, SimConfig, batch::{evaluate_batch, BatchOptions}};
//! use std::sync::Arc;
//! let floor = Arc::new(generator::small_spec().floor().unwrap());
//! let m = floor.n_chutes();
//! let problem = Problem::new(floor, 5, 20, 200, None, SimConfig::default()).unwrap();
//! let theta: Vec<i64> = (0..m as i64).map(|i| i % 5).collect();
//! let res = evaluate_batch(&problem, &theta, &BatchOptions { n_sims: 2, ..Default::default() }).unwrap();
//! assert!(res.outcomes[0].throughput() > 0.0);
//! ```

pub mod assign;
pub mod batch;
pub mod chute;
pub mod config;
pub mod dist;
pub mod error;
pub mod floor;
pub mod generator;
pub mod greedy;
pub mod grid;
pub mod map_io;
pub mod mapping;
pub mod measures;
pub mod metrics;
pub mod pibt;
pub mod problem;
pub mod repair;
pub mod rng;
pub mod sim;
pub mod validate;
pub mod weights;

pub use config::SimConfig;
pub use error::{Error, ErrorKind, Result};
pub use floor::Floor;
pub use grid::{CellKind, Grid};
pub use metrics::SimOutcome;
pub use problem::Problem;
