//! The task manager of a simulation, kept apart from the motion of the robots: it generates packages (sampled
//! destinations and the recirculation queue), assigns every robot its next task and target, and completes the
//! tasks of robots that reach their targets.
//!
//! A robot alternates between a pick-up task (go to the best workstation) and a drop task (carry a package to the
//! best endpoint of an open chute of its destination, or of a recirculation chute when all of them are closed).
//! "Best" is the greedy cost of [`crate::assign`].

use std::collections::VecDeque;

use rand::distr::weighted::WeightedIndex;
use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::assign::Assigner;
use crate::chute::Chutes;
use crate::config::SimConfig;
use crate::dist::DistTables;
use crate::fleet::{key_base, Fleet, Task};
use crate::floor::Floor;
use crate::mapping::{Candidate, MappingPlan};
use crate::pibt::Pibt;
use crate::problem::Problem;
use crate::rng::SimRng;

/// Destination sampler: fixed weights, or weights re-noised before every pass.
struct Sampler {
    base: Vec<f64>,
    fixed: WeightedIndex<f64>,
    noisy: Option<WeightedIndex<f64>>,
    noise: Option<Normal<f64>>,
    scratch: Vec<f64>,
}

impl Sampler {
    fn new(weights: &[f64], sigma: f64) -> Self {
        let n = weights.len();
        let fixed = WeightedIndex::new(&weights[..n - 1]).expect("problem weights are checked");
        let noise =
            (sigma > 0.0).then(|| Normal::new(0.0, sigma).expect("sigma is finite and > 0"));
        Sampler {
            base: weights.to_vec(),
            fixed,
            noisy: None,
            noise,
            scratch: vec![0.0; n],
        }
    }

    fn renoise(&mut self, rng: &mut SimRng) {
        let Some(noise) = self.noise else { return };
        for (s, &w) in self.scratch.iter_mut().zip(&self.base) {
            *s = (w + noise.sample(rng)).max(0.0);
        }
        let n = self.scratch.len();
        self.noisy = WeightedIndex::new(&self.scratch[..n - 1]).ok();
    }

    fn sample(&self, rng: &mut SimRng) -> u32 {
        self.noisy.as_ref().unwrap_or(&self.fixed).sample(rng) as u32
    }
}

/// Counts of finished tasks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Finished {
    /// Pick-ups.
    pub pickups: u64,
    /// Drops into non-recirculation chutes.
    pub sorted: u64,
    /// Drops into recirculation chutes.
    pub recirculated: u64,
}

/// The task manager of one simulation.
pub struct Tasks<'a> {
    floor: &'a Floor,
    tables: &'a DistTables,
    plan: &'a MappingPlan,
    cfg: &'a SimConfig,
    recirc_dest: u32,
    assigner: Assigner,
    sampler: Sampler,
    queue: VecDeque<u32>,
    /// Counts of finished tasks so far.
    pub finished: Finished,
    /// Drop tasks of each destination sent to recirculation because its chutes were all closed, if recorded.
    pub dest_recirculated: Option<Vec<u32>>,
    /// Packages dropped into each chute, if recorded.
    pub chute_drops: Option<Vec<u32>>,
}

impl<'a> Tasks<'a> {
    /// The task manager of a simulation of `plan` on `problem`; `record_usage` keeps the per-destination and
    /// per-chute counts.
    pub fn new(problem: &'a Problem, plan: &'a MappingPlan, record_usage: bool) -> Self {
        let floor = problem.floor();
        let cfg = problem.config();
        let n_dest = problem.n_destinations();
        Tasks {
            floor,
            tables: floor.tables(),
            plan,
            cfg,
            recirc_dest: (n_dest - 1) as u32,
            assigner: Assigner::new(cfg.alpha, floor.tables().n_targets()),
            sampler: Sampler::new(problem.weights(), cfg.weight_noise_sigma),
            queue: VecDeque::new(),
            finished: Finished::default(),
            dest_recirculated: record_usage.then(|| vec![0; n_dest]),
            chute_drops: record_usage.then(|| vec![0; plan.dest_of_chute.len()]),
        }
    }

    /// Starts a task-generation pass: re-noises the destination weights if they are noisy.
    pub fn start_pass(&mut self, rng: &mut SimRng) {
        self.sampler.renoise(rng);
    }

    /// Gives robot `i` its next task at assignment step `t_assign`: a drop task if `needs_package` (it stands on
    /// a workstation), a pick-up task otherwise. Draws the package's destination (unless one waits in the
    /// recirculation queue) and the robot's priority tie-breaker, in that order.
    pub fn assign(
        &mut self,
        i: usize,
        needs_package: bool,
        t_assign: u32,
        ctx: &mut Assignment<'_>,
    ) {
        let v = ctx.fleet.pos[i];
        if needs_package {
            let d = match self.queue.pop_front() {
                Some(d) => d,
                None => self.sampler.sample(ctx.rng),
            };
            let c = self.drop_target(d, v, ctx.chutes);
            if self.cfg.reserve_on_assignment {
                ctx.chutes.add_package(c.chute);
            }
            ctx.fleet.set_drop(i, d, c);
        } else {
            ctx.fleet.task[i] = Task::Pickup;
            let n_ws = self.floor.workstations().len();
            ctx.fleet.goal[i] = self.assigner.workstation(self.tables, v, n_ws);
        }
        let g = ctx.fleet.goal[i];
        let dist = self.tables.dist(g, v);
        ctx.planner.set_goal(i, self.tables, g, v);
        let tb = ctx.rng.next_u32() >> 8;
        ctx.fleet.key[i] = key_base(t_assign, dist, tb);
    }

    /// The endpoint a package of `d` picked up at cell `v` (a workstation) is carried to: the best among the open
    /// chutes of `d`, else the best among the recirculation chutes.
    fn drop_target(&mut self, d: u32, v: u32, chutes: &Chutes) -> Candidate {
        let ws = self.floor.target_of_cell(v) as usize;
        debug_assert!(
            ws < self.floor.workstations().len(),
            "drop assigned away from a workstation"
        );
        let (cands, by_dist) = self.plan.candidates_from_workstation(d as usize, ws);
        if let Some(c) = self
            .assigner
            .drop_sorted(self.tables, v, cands, by_dist, |c| chutes.is_open(c))
        {
            return c;
        }
        if let Some(r) = self.dest_recirculated.as_mut() {
            r[d as usize] += 1;
        }
        let (cands, by_dist) = self
            .plan
            .candidates_from_workstation(self.recirc_dest as usize, ws);
        self.assigner
            .drop_sorted(self.tables, v, cands, by_dist, |_| true)
            .expect("a valid mapping gives recirculation a chute")
    }

    /// Completes the tasks of the robots in `arrived` (on their goals): counts them, counts drops into their
    /// chutes and queues recirculated packages again.
    pub fn complete(&mut self, arrived: &[u32], fleet: &Fleet, chutes: &mut Chutes) {
        for &i in arrived {
            let i = i as usize;
            self.assigner.arrived(fleet.goal[i]);
            let Task::Drop { dest, chute } = fleet.task[i] else {
                self.finished.pickups += 1;
                continue;
            };
            if let Some(u) = self.chute_drops.as_mut() {
                u[chute as usize] += 1;
            }
            if !self.cfg.reserve_on_assignment {
                chutes.add_package(chute);
            }
            if self.plan.dest_of_chute[chute as usize] == self.recirc_dest {
                self.finished.recirculated += 1;
                let back = if self.cfg.legacy_recirculation && dest >= 1 {
                    1
                } else {
                    dest
                };
                self.queue.push_back(back);
            } else {
                self.finished.sorted += 1;
            }
        }
    }

    /// Gives every robot of `arrived` its next task at assignment step `t_assign` (one generation pass).
    pub fn renew(&mut self, arrived: &[u32], t_assign: u32, ctx: &mut Assignment<'_>) {
        self.start_pass(ctx.rng);
        for &i in arrived {
            let i = i as usize;
            let needs_package = ctx.fleet.task[i] == Task::Pickup;
            self.assign(i, needs_package, t_assign, ctx);
        }
    }
}

/// What an assignment changes besides the task manager: the robots, the chutes (when packages are counted at
/// assignment), the planner's candidate orders and the random stream.
pub struct Assignment<'s> {
    /// The robots.
    pub fleet: &'s mut Fleet,
    /// The chutes.
    pub chutes: &'s mut Chutes,
    /// The planner.
    pub planner: &'s mut Pibt,
    /// The simulation's random stream.
    pub rng: &'s mut SimRng,
}
