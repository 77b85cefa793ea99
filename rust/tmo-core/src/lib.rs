//! # tmo-core
//!
//! The pure-Rust core of tmo, a toolkit for destination-to-chutes task mapping optimisation in robotic sortation
//! systems. It knows nothing about Python.
//!
//! The modules, in the order of the model:
//! - [`grid`], [`floor`], [`dist`], [`map_io`], [`lorr`], [`generator`]: sortation floors, their shortest-path
//!   tables from every target, their files (in tmo's letters, or the Start-Kit's read the LoRR way) and a generator
//!   of them;
//! - [`weights`], [`config`], [`rules`], [`scenario`], [`problem`], [`mapping`]: what is simulated (the volumes,
//!   the simulator's parameters, disabled and pinned chutes, volume scenarios, the problem, the mapping);
//! - [`rng`], [`pibt`], [`fleet`], [`assign`], [`tasks`], [`chute`], [`validate`], [`metrics`], [`sim`]: one
//!   simulation (seed derivation, the planner, the robots and their priority order, target assignment, the task
//!   manager, the chutes, the plan validator, the outcome, and the loop over the steps of the model);
//! - [`batch`]: parallel batch evaluation;
//! - [`repair`]: exact repair of invalid mappings; [`greedy`]: the min-dist and cluster greedy mappings;
//!   [`measures`]: the AMDW and ACD measures of the quality-diversity archive;
//! - [`limits`]: the memory budget and the bounds of counts, checked before anything is allocated;
//! - [`error`]: the error type, a leaf module.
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

// The floor: its grid, the floor itself with its targets, the distance tables, its files and the generator.
pub mod grid;

pub mod floor;

pub mod dist;

pub mod map_io;

mod files;

pub mod lorr;

pub mod generator;

// What is simulated: destination weights, simulator parameters, chute rules, volume scenarios, the problem, the
// mapping.
pub mod weights;

pub mod config;

pub mod rules;

pub mod scenario;

pub mod problem;

pub mod mapping;

// One simulation: its random stream, the planner, the robots, target assignment, the task manager, the chutes,
// the plan validator, the outcome and the simulation loop.
pub mod rng;

pub mod pibt;

pub mod fleet;

pub mod assign;

pub mod tasks;

pub mod chute;

pub mod validate;

pub mod metrics;

pub mod sim;

// One simulation traced step by step, for replays.
pub mod trace;

// Many simulations at once.
pub mod batch;

// Tools on mappings: exact repair, the greedy mappings and the archive's measures.
pub mod repair;

pub mod greedy;

pub mod measures;

// The error type (a leaf: every module above may use it, it uses none of them).
pub mod error;

pub mod limits;

pub use config::SimConfig;
pub use error::{Error, ErrorKind, Result};
pub use floor::Floor;
pub use grid::{CellKind, Grid};
pub use metrics::SimOutcome;
pub use problem::Problem;
