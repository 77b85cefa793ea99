//! Criterion benchmarks: one PIBT step, whole study simulations, distance-table construction, mapping repair.
//!
//! `cargo bench -p tmo-core` (figures in `benches/README.md`). Throughput is reported in robot-steps.

use std::hint::black_box;
use std::sync::Arc;

#[path = "../tests/common/mappings.rs"]
mod mappings;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use mappings::sampled_theta;
use rand::seq::SliceRandom;
use rand::RngExt;
use tmo_core::batch::{evaluate_batch, BatchOptions};
use tmo_core::fleet::{key_base, key_dist};
use tmo_core::mapping::MappingPlan;
use tmo_core::pibt::Pibt;
use tmo_core::repair::{repair, repair_batch, volume_bounds};
use tmo_core::rng::sim_rng;
use tmo_core::sim::{simulate, SimOptions};
use tmo_core::{generator, Problem};

fn bench_pibt_step(c: &mut Criterion) {
    let floor = Arc::new(generator::study_floor(1).unwrap());
    let tables = floor.tables();
    let n_a = 600;
    let mut rng = sim_rng(3, 0, 0);
    let mut cells = floor.traversable().to_vec();
    cells.shuffle(&mut rng);
    let mut pos: Vec<u32> = cells[..n_a].to_vec();
    let n_t = floor.targets().len() as u32;
    let mut goal: Vec<u32> = (0..n_a).map(|_| rng.random_range(0..n_t)).collect();
    let mut key: Vec<u64> = (0..n_a)
        .map(|i| key_base(0, tables.dist(goal[i], pos[i]), 0))
        .collect();
    let mut order: Vec<u32> = (0..n_a as u32).collect();
    order.shuffle(&mut rng);
    let mut pibt = Pibt::new(&floor, &pos);
    for i in 0..n_a {
        pibt.set_goal(i, tables, goal[i], pos[i]);
    }
    let mut arrived = Vec::new();
    let mut g = c.benchmark_group("pibt");
    g.throughput(Throughput::Elements(n_a as u64));
    g.bench_function("step_setup1_600_robots", |b| {
        b.iter(|| {
            pibt.plan(black_box(&order));
            pibt.apply(&mut pos, &mut key, tables, &mut arrived);
            arrived.clear();
            // robots that arrived get a new random goal, so the floor stays busy
            for i in 0..n_a {
                if key_dist(key[i]) == 0 {
                    goal[i] = rng.random_range(0..n_t);
                    key[i] = key_base(0, tables.dist(goal[i], pos[i]), 0);
                    pibt.set_goal(i, tables, goal[i], pos[i]);
                }
            }
        })
    });
    g.finish();
}

fn bench_simulation(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulation");
    g.sample_size(10);
    for setup in [1, 3] {
        let problem = Problem::setup(setup, "paper").unwrap();
        let theta: Vec<u32> = sampled_theta(&problem, 1)
            .iter()
            .map(|&d| d as u32)
            .collect();
        let plan = MappingPlan::new(problem.floor(), &theta, problem.n_destinations());
        problem.floor().tables();
        g.throughput(Throughput::Elements(
            problem.n_agents() as u64 * problem.horizon() as u64,
        ));
        g.bench_function(
            format!("setup{setup}_{}_robots_5000_steps", problem.n_agents()),
            |b| {
                let mut k = 0u32;
                b.iter(|| {
                    k += 1;
                    simulate(&problem, &plan, sim_rng(0, 0, k), SimOptions::default()).unwrap()
                })
            },
        );
    }
    g.finish();
}

fn bench_batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    let problem = Problem::setup(1, "paper").unwrap();
    let thetas: Vec<i64> = (0..4).flat_map(|s| sampled_theta(&problem, s)).collect();
    problem.floor().tables();
    g.throughput(Throughput::Elements(20));
    for threads in [1, 2] {
        let opts = BatchOptions {
            n_sims: 5,
            n_threads: Some(threads),
            ..Default::default()
        };
        g.bench_function(
            format!("setup1_4_mappings_x_5_sims_{threads}_threads"),
            |b| b.iter(|| evaluate_batch(&problem, &thetas, &opts).unwrap()),
        );
    }
    g.finish();
}

fn bench_tables(c: &mut Criterion) {
    let mut g = c.benchmark_group("tables");
    g.sample_size(10);
    g.bench_function("build_setup1", |b| {
        b.iter_batched(
            || generator::study_floor(1).unwrap(),
            |f| tmo_core::dist::DistTables::build(f.grid(), f.targets()),
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

/// `b` random invalid mappings: each chute's destination uniform in `0..N`, so many destinations are over- or
/// under-full.
fn uniform_thetas(problem: &Problem, b: usize, seed: u64) -> Vec<i64> {
    let (m, n) = (problem.floor().n_chutes(), problem.n_destinations() as i64);
    let mut rng = sim_rng(seed, 0, 0);
    (0..b * m).map(|_| rng.random_range(0..n)).collect()
}

fn bench_repair(c: &mut Criterion) {
    let mut g = c.benchmark_group("repair");
    let p3 = Problem::setup(3, "paper").unwrap();
    let (m3, n3) = (p3.floor().n_chutes(), p3.n_destinations());
    let bounds3 = volume_bounds(p3.weights(), m3, 1.5);
    let theta3 = uniform_thetas(&p3, 1, 7);
    g.throughput(Throughput::Elements(1));
    g.bench_function("setup3_random_invalid_mapping", |b| {
        b.iter(|| repair(black_box(&theta3), n3, &bounds3).unwrap())
    });
    let p1 = Problem::setup(1, "paper").unwrap();
    let (m1, n1) = (p1.floor().n_chutes(), p1.n_destinations());
    let bounds1 = volume_bounds(p1.weights(), m1, 1.5);
    let thetas1 = uniform_thetas(&p1, 100, 8);
    g.throughput(Throughput::Elements(100));
    for threads in [1, 2] {
        g.bench_function(format!("setup1_batch_100_{threads}_threads"), |b| {
            b.iter(|| repair_batch(black_box(&thetas1), m1, n1, &bounds1, Some(threads)).unwrap())
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_pibt_step,
    bench_simulation,
    bench_batch,
    bench_tables,
    bench_repair
);
criterion_main!(benches);
