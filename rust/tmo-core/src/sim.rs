//! The lifelong sortation simulator: PIBT for motion, greedy target assignment, chutes that close
//! after N_p packages, recirculation.
//!
//! # Order of random draws (one ChaCha8 stream per simulation, see [`crate::rng`])
//! 1. The traversable cells are shuffled (Fisher-Yates, `rand`'s `SliceRandom::shuffle`); robot k starts on the k-th.
//! 2. Before every task-generation pass (the start's included), if `weight_noise_sigma > 0`, N normal draws, one per
//!    destination in index order.
//! 3. In a task-generation pass, robot by robot: for a drop task with an empty recirculation queue, one destination
//!    draw (`WeightedIndex`); then, for every new task, one `u32` whose top 24 bits are the PIBT tie-breaker.
//! 4. In the chute update of a step, one exponential draw per closure in ascending chute index (none when
//!    `closed_noise_mean = 0`).

use std::sync::atomic::{AtomicBool, Ordering};

use rand::seq::SliceRandom;

use crate::chute::Chutes;
use crate::error::{Error, Result};
use crate::fleet::{Fleet, Priority};
use crate::floor::Floor;
use crate::grid::CellKind;
use crate::mapping::MappingPlan;
use crate::metrics::{SimOutcome, Usage};
use crate::pibt::Pibt;
use crate::problem::Problem;
use crate::rng::SimRng;
use crate::tasks::{Assignment, Tasks};
use crate::validate::PlanValidator;

/// What a simulation records besides its counts, and whether it validates its plans.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimOptions {
    /// Count robot-steps per cell.
    pub record_visits: bool,
    /// Record every robot's cell at every step.
    pub record_positions: bool,
    /// Check every step with the plan validator (always on in debug builds).
    pub check_plan: bool,
    /// Count recirculations per destination and drops and closed steps per chute ([`Usage`]).
    pub record_usage: bool,
}

/// Working memory of a simulation that can be reused by the next one: the planner's tables are large, and
/// allocating them for every simulation costs page faults (and, with several threads, TLB shootdowns). A batch
/// keeps one per worker thread.
#[derive(Debug, Default)]
pub struct Scratch {
    planner: Option<Pibt>,
}

impl Scratch {
    /// Empty scratch: the first simulation allocates what it needs.
    pub fn new() -> Self {
        Scratch::default()
    }

    /// The planner, reset for robots on `pos` of `floor`.
    fn planner(&mut self, floor: &Floor, pos: &[u32]) -> &mut Pibt {
        match &mut self.planner {
            Some(p) => p.reset(floor, pos),
            none => *none = Some(Pibt::new(floor, pos)),
        }
        self.planner.as_mut().expect("set above")
    }
}

/// What a simulation records besides the counts: visits, positions and the plan check.
struct Recorder {
    visits: Option<Vec<u32>>,
    positions: Option<Vec<u32>>,
    validator: Option<PlanValidator>,
    prev: Vec<u32>,
}

impl Recorder {
    fn new(problem: &Problem, opts: SimOptions, start: &[u32]) -> Self {
        let n_cells = problem.floor().grid().len();
        let check = opts.check_plan || cfg!(debug_assertions);
        Recorder {
            visits: opts.record_visits.then(|| vec![0u32; n_cells]),
            positions: opts.record_positions.then(|| {
                let mut p = Vec::with_capacity((problem.horizon() as usize + 1) * start.len());
                p.extend_from_slice(start);
                p
            }),
            validator: check.then(|| PlanValidator::new(n_cells)),
            prev: if check { start.to_vec() } else { Vec::new() },
        }
    }

    /// Notes the cells before a move (for the plan check).
    fn before_move(&mut self, pos: &[u32]) {
        if self.validator.is_some() {
            self.prev.copy_from_slice(pos);
        }
    }

    /// Checks and records the move of step `t`.
    fn after_move(&mut self, problem: &Problem, t: u32, pos: &[u32]) -> Result<()> {
        if let Some(v) = self.validator.as_mut() {
            v.check_step(problem.floor().grid(), t as usize, &self.prev, pos)?;
        }
        if let Some(vis) = self.visits.as_mut() {
            for &p in pos {
                vis[p as usize] += 1;
            }
        }
        if let Some(p) = self.positions.as_mut() {
            p.extend_from_slice(pos);
        }
        Ok(())
    }
}

/// One simulation in progress: [`Simulation::start`], then [`Simulation::advance`] and [`Simulation::renew`] for
/// every timestep, then [`Simulation::finish`]. [`crate::trace`] drives it too, reading its state between the
/// phases.
pub(crate) struct Simulation<'a> {
    problem: &'a Problem,
    /// The robots.
    pub(crate) fleet: Fleet,
    priority: Priority,
    planner: &'a mut Pibt,
    tasks: Tasks<'a>,
    /// The chutes.
    pub(crate) chutes: Chutes,
    recorder: Recorder,
    /// Robots that reached their goals in the current step, in index order (set by [`Simulation::advance`];
    /// [`Simulation::renew`] gives them new tasks in that order and leaves them sorted by their new keys).
    pub(crate) arrived: Vec<u32>,
}

impl<'a> Simulation<'a> {
    /// Places the robots (draw 1 of the module docs) and gives each its first task (draws 2 and 3).
    pub(crate) fn start(
        problem: &'a Problem,
        plan: &'a MappingPlan,
        rng: &mut SimRng,
        opts: SimOptions,
        scratch: &'a mut Scratch,
    ) -> Self {
        let floor = problem.floor();
        let mut cells = floor.traversable().to_vec();
        cells.shuffle(rng);
        cells.truncate(problem.n_agents());
        let mut fleet = Fleet::new(cells);
        let planner = scratch.planner(floor, &fleet.pos);
        let mut chutes = chutes_of(problem, plan);
        let mut tasks = Tasks::new(problem, plan, opts.record_usage);
        let recorder = Recorder::new(problem, opts, &fleet.pos);
        tasks.start_pass(rng);
        let mut ctx = Assignment {
            fleet: &mut fleet,
            chutes: &mut chutes,
            planner: &mut *planner,
            rng,
        };
        for i in 0..ctx.fleet.len() {
            let on_ws = floor.grid().kind(ctx.fleet.pos[i]) == CellKind::Workstation;
            tasks.assign(i, on_ws, 0, &mut ctx);
        }
        Simulation {
            problem,
            priority: Priority::new(&fleet),
            fleet,
            planner,
            tasks,
            chutes,
            recorder,
            arrived: Vec::new(),
        }
    }

    /// Timestep `t`: [`Simulation::advance`], then [`Simulation::renew`].
    fn step(&mut self, t: u32, rng: &mut SimRng) -> Result<()> {
        self.advance(t, rng)?;
        self.renew(t, rng);
        Ok(())
    }

    /// The first half of timestep `t`: plan, move, finish the tasks of the robots that arrived (now in
    /// [`Simulation::arrived`]) and update the chutes.
    pub(crate) fn advance(&mut self, t: u32, rng: &mut SimRng) -> Result<()> {
        self.priority.sort(&self.fleet);
        self.planner.plan(self.priority.order());
        self.recorder.before_move(&self.fleet.pos);
        self.arrived.clear();
        let f = &mut self.fleet;
        let tables = self.problem.floor().tables();
        self.planner
            .apply(&mut f.pos, &mut f.key[..], tables, &mut self.arrived);
        self.recorder.after_move(self.problem, t, &self.fleet.pos)?;
        self.tasks
            .complete(&self.arrived, &self.fleet, &mut self.chutes);
        self.chutes.update(t, self.problem.horizon(), rng);
        Ok(())
    }

    /// The second half of timestep `t`: new tasks for the robots that arrived, and their places in the priority
    /// order.
    pub(crate) fn renew(&mut self, t: u32, rng: &mut SimRng) {
        let mut ctx = Assignment {
            fleet: &mut self.fleet,
            chutes: &mut self.chutes,
            planner: &mut *self.planner,
            rng,
        };
        self.tasks.renew(&self.arrived, t + 1, &mut ctx);
        let planner = &*self.planner;
        self.priority.requeue(&mut self.arrived, &self.fleet, |i| {
            planner.position(i as usize)
        });
    }

    /// The outcome.
    pub(crate) fn finish(self) -> SimOutcome {
        let finished = self.tasks.finished;
        let chutes = self.chutes;
        let usage = match (self.tasks.dest_recirculated, self.tasks.chute_drops) {
            (Some(dest_recirculated), Some(chute_drops)) => {
                let (ex, late) = chutes.noise_excess_by_chute();
                Some(Usage {
                    dest_recirculated,
                    chute_drops,
                    chute_closed_steps: chutes.closed_steps_by_chute().to_vec(),
                    chute_noise_excess: ex.to_vec(),
                    chute_noise_excess_late: late.to_vec(),
                })
            }
            _ => None,
        };
        SimOutcome {
            horizon: self.problem.horizon(),
            pickups: finished.pickups,
            sorted: finished.sorted,
            recirculated: finished.recirculated,
            closures: chutes.closures,
            closed_chute_steps: chutes.closed_steps,
            visits: self.recorder.visits,
            positions: self.recorder.positions,
            usage,
        }
    }
}

/// The chutes of a simulation of `plan`: recirculation flags and base closed times from the destinations' spreads.
fn chutes_of(problem: &Problem, plan: &MappingPlan) -> Chutes {
    let cfg = problem.config();
    let recirc_dest = (problem.n_destinations() - 1) as u32;
    let recirc = plan
        .dest_of_chute
        .iter()
        .map(|&d| d == recirc_dest)
        .collect();
    let base_time = crate::mapping::base_closed_times(plan, cfg.closed_coef, cfg.closed_base);
    Chutes::new(recirc, base_time, cfg.chute_capacity, cfg.closed_noise_mean)
}

/// Runs one simulation of `plan` on `problem` with random stream `rng`.
pub fn simulate(
    problem: &Problem,
    plan: &MappingPlan,
    rng: SimRng,
    opts: SimOptions,
) -> Result<SimOutcome> {
    simulate_with(problem, plan, rng, opts, &mut Scratch::new())
}

/// [`simulate`] with working memory reused from earlier simulations (same result).
pub fn simulate_with(
    problem: &Problem,
    plan: &MappingPlan,
    rng: SimRng,
    opts: SimOptions,
    scratch: &mut Scratch,
) -> Result<SimOutcome> {
    simulate_until(problem, plan, rng, opts, scratch, None)
}

/// Timesteps between two reads of the cancel flag of [`simulate_until`]: a read costs about a nanosecond, a
/// step a microsecond on a small floor and a few milliseconds on the largest halls, so a cancelled simulation
/// stops within a fraction of a second and an uncancelled one does not notice.
pub const CANCEL_EVERY: u32 = 128;

/// [`simulate_with`], stopped early when `cancel` is set: the flag is read before the first step and every
/// [`CANCEL_EVERY`] steps after it, and a cancelled simulation returns [`Error::Cancelled`] (its outcome is
/// dropped). Not cancelled, the outcome is [`simulate_with`]'s, bit for bit (the flag draws nothing).
pub fn simulate_until(
    problem: &Problem,
    plan: &MappingPlan,
    mut rng: SimRng,
    opts: SimOptions,
    scratch: &mut Scratch,
    cancel: Option<&AtomicBool>,
) -> Result<SimOutcome> {
    let mut sim = Simulation::start(problem, plan, &mut rng, opts, scratch);
    for t in 0..problem.horizon() {
        if t % CANCEL_EVERY == 0 && cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(Error::Cancelled);
        }
        sim.step(t, &mut rng)?;
    }
    Ok(sim.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SimConfig;
    use crate::problem::MAX_HORIZON;
    use crate::rng::sim_rng;
    use std::sync::Arc;

    fn small(horizon: u32) -> (Problem, MappingPlan) {
        let floor = Arc::new(crate::generator::small_spec().floor().unwrap());
        let theta: Vec<u32> = (0..floor.n_chutes() as u32).map(|i| i % 5).collect();
        let problem = Problem::new(floor, 5, 20, horizon, None, SimConfig::default()).unwrap();
        let plan = MappingPlan::new(problem.floor(), &theta, 5);
        (problem, plan)
    }

    #[test]
    fn an_unset_flag_changes_nothing() {
        // horizons below, at and past a multiple of CANCEL_EVERY
        for horizon in [1, CANCEL_EVERY - 1, CANCEL_EVERY, 3 * CANCEL_EVERY + 5] {
            let (problem, plan) = small(horizon);
            let opts = SimOptions {
                record_visits: true,
                ..SimOptions::default()
            };
            let flag = AtomicBool::new(false);
            let plain = simulate(&problem, &plan, sim_rng(4, 0, 1), opts).unwrap();
            let mut scratch = Scratch::new();
            let until = simulate_until(
                &problem,
                &plan,
                sim_rng(4, 0, 1),
                opts,
                &mut scratch,
                Some(&flag),
            )
            .unwrap();
            assert_eq!(plain, until, "horizon {horizon}");
        }
    }

    #[test]
    fn a_set_flag_stops_before_the_first_step() {
        let (problem, plan) = small(100);
        let flag = AtomicBool::new(true);
        let got = simulate_until(
            &problem,
            &plan,
            sim_rng(0, 0, 0),
            SimOptions::default(),
            &mut Scratch::new(),
            Some(&flag),
        );
        assert!(matches!(got, Err(Error::Cancelled)));
    }

    /// The longest simulation there is (minutes), cancelled from another thread once it runs: it stops with
    /// `Cancelled` instead of running to its end.
    #[test]
    fn a_long_simulation_stops_when_cancelled() {
        let (problem, plan) = small(MAX_HORIZON);
        let flag = AtomicBool::new(false);
        let got = std::thread::scope(|s| {
            let run = s.spawn(|| {
                simulate_until(
                    &problem,
                    &plan,
                    sim_rng(0, 0, 0),
                    SimOptions::default(),
                    &mut Scratch::new(),
                    Some(&flag),
                )
            });
            std::thread::sleep(std::time::Duration::from_millis(200));
            flag.store(true, Ordering::Relaxed);
            run.join().unwrap()
        });
        assert!(matches!(got, Err(Error::Cancelled)), "{got:?}");
    }
}
