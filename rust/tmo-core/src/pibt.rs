//! One step of PIBT, Priority Inheritance with Backtracking.
//!
//! Okumura, Machida, Défago, Tamura: "Priority Inheritance with Backtracking for Iterative Multi-agent Path
//! Finding", Artificial Intelligence 310 (2022). No rotation: robots have no heading, cyclic moves of three or more
//! robots are allowed, swaps are not.
//!
//! Notation follows the paper: `q_from[i]` is robot i's cell now, `q_to[i]` its cell at the next step
//! ([`CellId::NO_CELL`] while unplanned), `occ_now` / `occ_next` map cells to the robot there now / reserved for
//! next step. A robot's candidates are its traversable neighbours in W, E, S, N order and staying, sorted stably
//! by distance to its goal: on a grid that is the closer neighbours (W, E, S, N), stay, the farther ones (W, E, S,
//! N). The order is read from a 256-entry table indexed by the robot's [`cand_index`], so the kernel never sorts.
//!
//! Robot ids are `u16` (at most [`crate::limits::MAX_AGENTS`] robots), and every per-robot table has 2^16 slots.
//! Cell ids are `u16` on a compact floor (at most [`crate::grid::COMPACT_CELLS`] cells, all of the study's) and
//! `u32` beyond: the kernel is generic over its cell id type ([`CellId`]), and [`Pibt`] holds the kernel of its
//! floor's type, chosen when it is made, so the compact kernel is the one the study's floors always ran. Its
//! per-cell tables have 2^16 slots, so indexing needs no bounds checks; the wide kernel's have one slot per cell.
//! A robot's fields (`q_from`, `q_to`, its candidate order, ...) share one entry (8 bytes with `u16` cells). An
//! empty cell holds the robot id `u16::MAX` (a constant, so the kernel compares with an immediate), whose `q_to`
//! slot is a sentinel that is neither a cell nor the "unplanned" marker: the kernel has no "is there a robot"
//! branches.

use std::ops::{Deref, DerefMut, Index, IndexMut};

use crate::dist::DistTables;
use crate::fleet::{key_dist, key_moved};
use crate::floor::Floor;

/// The robot id of an empty cell in `occ_now` / `occ_next` (robot ids are below it).
const EMPTY: u16 = u16::MAX;
/// Slots of every per-robot table, and of every per-cell table of the compact kernel: one per `u16` id.
const SLOTS: usize = 1 << 16;

/// Index of "stay" among the move codes (0 W, 1 E, 2 S, 3 N, 4 stay).
const STAY: u8 = 4;

/// A table with one slot per possible `u16` id.
type Table<T> = Box<[T; SLOTS]>;

fn table<T: Copy>(value: T) -> Table<T> {
    vec![value; SLOTS]
        .into_boxed_slice()
        .try_into()
        .unwrap_or_else(|_| unreachable!("the vector has SLOTS entries"))
}

/// A per-cell table of the compact kernel: one slot per `u16` cell id, so an index made from one needs no bounds
/// check.
#[derive(Debug, Clone)]
pub struct CompactCells<T>(Table<T>);

impl<T> Index<usize> for CompactCells<T> {
    type Output = T;
    #[inline(always)]
    fn index(&self, i: usize) -> &T {
        &self.0[i]
    }
}

impl<T> IndexMut<usize> for CompactCells<T> {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut T {
        &mut self.0[i]
    }
}

impl<T> Deref for CompactCells<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.0[..]
    }
}

impl<T> DerefMut for CompactCells<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.0[..]
    }
}

/// The integer type of the planner's cell ids: `u16` on compact floors, `u32` on the others.
pub trait CellId: Copy + Eq + std::fmt::Debug + Send + Sync + 'static {
    /// A table with one slot per cell of the floor (at least).
    type Cells<T: Copy + std::fmt::Debug>: IndexMut<usize, Output = T>
        + DerefMut<Target = [T]>
        + std::fmt::Debug;
    /// Cell 0.
    const ZERO: Self;
    /// `q_to` of a robot not yet planned this step.
    const NO_CELL: Self;
    /// `q_to` of the "no robot" slot: never equal to a cell (so no swap is detected) nor to [`CellId::NO_CELL`]
    /// (so it is never recursed into).
    const SENTINEL_TO: Self;
    /// A per-cell table of a floor of `n_cells` cells, every slot `value`.
    fn cells<T: Copy + std::fmt::Debug>(n_cells: usize, value: T) -> Self::Cells<T>;
    /// The id of cell `v` (below [`CellId::SENTINEL_TO`]; floors are checked for it).
    fn of(v: u32) -> Self;
    /// The cell id as `u32`.
    fn get(self) -> u32;
    /// The cell id as a table index.
    fn ix(self) -> usize;
    /// The id `offset` cells on, wrapping (offsets of moves west and north are negative).
    fn step(self, offset: Self) -> Self;
    /// An offset of `o` cells, wrapping.
    fn offset(o: i64) -> Self;
}

impl CellId for u16 {
    type Cells<T: Copy + std::fmt::Debug> = CompactCells<T>;
    const ZERO: Self = 0;
    const NO_CELL: Self = u16::MAX;
    const SENTINEL_TO: Self = u16::MAX - 1;
    fn cells<T: Copy + std::fmt::Debug>(_: usize, value: T) -> CompactCells<T> {
        CompactCells(table(value))
    }
    #[inline(always)]
    fn of(v: u32) -> Self {
        v as u16
    }
    #[inline(always)]
    fn get(self) -> u32 {
        self as u32
    }
    #[inline(always)]
    fn ix(self) -> usize {
        self as usize
    }
    #[inline(always)]
    fn step(self, offset: Self) -> Self {
        self.wrapping_add(offset)
    }
    fn offset(o: i64) -> Self {
        o as u16
    }
}

impl CellId for u32 {
    type Cells<T: Copy + std::fmt::Debug> = Vec<T>;
    const ZERO: Self = 0;
    const NO_CELL: Self = u32::MAX;
    const SENTINEL_TO: Self = u32::MAX - 1;
    fn cells<T: Copy + std::fmt::Debug>(n_cells: usize, value: T) -> Vec<T> {
        vec![value; n_cells]
    }
    #[inline(always)]
    fn of(v: u32) -> Self {
        v
    }
    #[inline(always)]
    fn get(self) -> u32 {
        self
    }
    #[inline(always)]
    fn ix(self) -> usize {
        self as usize
    }
    #[inline(always)]
    fn step(self, offset: Self) -> Self {
        self.wrapping_add(offset)
    }
    fn offset(o: i64) -> Self {
        o as u32
    }
}

/// The candidate order of one (closer mask, traversable mask) pair: `(move code, change of distance to goal)`.
#[derive(Debug, Clone, Copy, Default)]
struct CandOrder {
    /// Number of candidates (1..=5).
    n: u8,
    /// Moves in order; the distance change is -1 for the closer ones, 0 for "stay", +1 for the farther ones. Eight
    /// slots (the last three unused) so that a position masked to 3 bits needs no bounds check.
    cands: [(u8, i8); 8],
}

/// A [`CandOrder`] for one grid width: the cell offset of each candidate (wrapping) instead of its move code.
/// Aligned to 32 bytes so that an entry's address is a shift of its index.
#[derive(Debug, Clone, Copy)]
#[repr(align(32))]
struct CellOrder<C> {
    n: u8,
    delta: [i8; 8],
    offset: [C; 8],
}

/// The candidate orders of all 256 (closer mask, traversable mask) pairs, built at compile time.
static CAND_TABLE: [CandOrder; 256] = cand_table();

const fn cand_table() -> [CandOrder; 256] {
    let mut table = [CandOrder {
        n: 0,
        cands: [(0, 0); 8],
    }; 256];
    let mut idx = 0;
    while idx < 256 {
        let trav = (idx >> 4) as u8;
        let closer = (idx & 0xF) as u8 & trav;
        let mut o = CandOrder {
            n: 0,
            cands: [(0, 0); 8],
        };
        let mut b = 0;
        while b < 4 {
            if closer & (1 << b) != 0 {
                o.cands[o.n as usize] = (b, -1);
                o.n += 1;
            }
            b += 1;
        }
        o.cands[o.n as usize] = (STAY, 0);
        o.n += 1;
        let mut b = 0;
        while b < 4 {
            if trav & (1 << b) != 0 && closer & (1 << b) == 0 {
                o.cands[o.n as usize] = (b, 1);
                o.n += 1;
            }
            b += 1;
        }
        table[idx] = o;
        idx += 1;
    }
    table
}

/// The index into the candidate-order table of a robot at `cell` heading to target `t`: its closer-neighbour mask
/// and traversable-neighbour mask in one byte.
#[inline]
pub fn cand_index(tables: &DistTables, t: u32, cell: u32) -> u8 {
    tables.closer_mask(t, cell) | (tables.trav_mask(cell) << 4)
}

/// What the planner keeps of one robot, together in one entry (8 bytes with `u16` cells): the kernel and
/// [`Pibt::apply`] read a robot's fields from one base address and one cache line.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(8))]
struct Robot<C> {
    /// `q_from`: its cell now.
    from: C,
    /// `q_to`: its cell at the next step, [`CellId::NO_CELL`] while unplanned.
    to: C,
    /// Its position in the plan loop's list of unplanned robots.
    pos: u16,
    /// Its [`cand_index`].
    cand: u8,
    /// The change of its distance to goal of the planned move.
    delta: i8,
}

impl<C: CellId> Robot<C> {
    const UNPLANNED: Self = Robot {
        from: C::ZERO,
        to: C::NO_CELL,
        pos: 0,
        cand: 0,
        delta: 0,
    };
}

/// The links of one position of the plan loop's list of unplanned robots: the previous and next positions still in
/// the list.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(4))]
struct Link {
    prev: u16,
    next: u16,
}

/// The planner's state with cell ids of type `C`, allocated once and reset by [`Kernel::apply`] after each step.
struct Kernel<C: CellId> {
    /// [`CAND_TABLE`] with the cell offsets of a grid of this width.
    orders: [CellOrder<C>; 256],
    n_agents: u16,
    /// Cells of the floor (the wide kernel's per-cell tables have this many slots).
    n_cells: usize,
    /// Per robot; the slot [`EMPTY`] is the "no robot" sentinel.
    robots: Table<Robot<C>>,
    /// Per robot: the [`DistTables::closer_row`] of its goal target.
    goal_row: Table<usize>,
    /// Per cell: the traversable-neighbour mask ([`DistTables::trav_mask`]).
    trav: C::Cells<u8>,
    occ_now: C::Cells<u16>,
    occ_next: C::Cells<u16>,
    /// `func_pibt`'s stack: robots waiting for the robot above them, with the position of their next candidate.
    stack: Table<(u16, u8)>,
    /// The plan loop's list of unplanned robots, by position in the priority order (from 1): the robot at each
    /// position and the links, which start each step as a copy of `link_init` (every position linked).
    robot_at: Table<u16>,
    links: Table<Link>,
    link_init: Vec<Link>,
}

impl<C: CellId> Kernel<C> {
    /// A kernel for robots at `q_from` on `floor`.
    fn new(floor: &Floor, q_from: &[u32]) -> Self {
        let n_cells = floor.grid().len();
        let mut k = Kernel {
            orders: [CellOrder {
                n: 0,
                delta: [0; 8],
                offset: [C::offset(0); 8],
            }; 256],
            n_agents: 0,
            n_cells,
            robots: table(Robot::UNPLANNED),
            goal_row: table(0),
            trav: C::cells(n_cells, 0),
            occ_now: C::cells(n_cells, 0),
            occ_next: C::cells(n_cells, 0),
            stack: table((0, 0)),
            robot_at: table(0),
            links: table(Link::default()),
            link_init: Vec::new(),
        };
        k.reset(floor, q_from);
        k
    }

    /// [`Pibt::reset`].
    fn reset(&mut self, floor: &Floor, q_from: &[u32]) {
        let n_agents = u16::try_from(q_from.len())
            .ok()
            .filter(|&n| n < u16::MAX)
            .expect("at most 65534 robots");
        let c = floor.cols() as i64;
        let offsets = [-1, 1, c, -c, 0];
        for (o, co) in self.orders.iter_mut().zip(&CAND_TABLE) {
            o.n = co.n;
            for (k, &(mv, d)) in co.cands.iter().enumerate() {
                o.delta[k] = d;
                o.offset[k] = C::offset(offsets[mv as usize]);
            }
        }
        self.n_agents = n_agents;
        // positions 0 to n_agents + 1, the two ends being sentinels
        self.link_init.clear();
        self.link_init
            .extend((0..=n_agents as usize + 1).map(|p| Link {
                prev: p.saturating_sub(1) as u16,
                next: p as u16 + 1,
            }));
        self.robots.fill(Robot::UNPLANNED);
        self.trav.fill(0);
        let n_cells = floor.grid().len();
        self.trav.deref_mut()[..n_cells].copy_from_slice(floor.tables().trav_masks());
        self.occ_now.fill(EMPTY);
        self.occ_next.fill(EMPTY);
        self.robots[EMPTY as usize].to = C::SENTINEL_TO;
        for (i, &v) in q_from.iter().enumerate() {
            assert!(
                (v as usize) < floor.grid().len(),
                "cell {v} is not on the floor"
            );
            let v = C::of(v);
            self.robots[i].from = v;
            self.occ_now[v.ix()] = i as u16;
        }
    }

    /// [`Pibt::set_goal`].
    #[inline]
    fn set_goal(&mut self, i: usize, tables: &DistTables, t: u32, cell: u32) {
        let i = i as u16 as usize;
        let row = tables.closer_row(t);
        self.goal_row[i] = row;
        self.robots[i].cand = self.cand_at(tables, row, C::of(cell));
    }

    /// [`cand_index`] of a robot at `cell` heading to the target whose closer row is `row`.
    #[inline(always)]
    fn cand_at(&self, tables: &DistTables, row: usize, cell: C) -> u8 {
        tables.closer_at(row, cell.get()) | (self.trav[cell.ix()] << 4)
    }

    /// [`Pibt::plan`].
    fn plan(&mut self, order: &[u32]) {
        // the robots not yet planned, as a doubly linked list of positions 1..=len in priority order between the
        // sentinels 0 and len + 1: a robot planned by inheritance is unlinked, so the loop never visits it
        let len = order.len().min(self.n_agents as usize);
        for (r, &i) in self.robot_at[1..=len].iter_mut().zip(&order[..len]) {
            *r = i as u16;
        }
        self.links[..len + 2].copy_from_slice(&self.link_init[..len + 2]);
        for (p, &i) in order[..len].iter().enumerate() {
            self.robots[i as u16 as usize].pos = p as u16 + 1;
        }
        let mut p = self.links[0].next;
        while p as usize <= len {
            self.func_pibt(self.robot_at[p as usize]);
            p = self.links[p as usize].next;
        }
    }

    /// `func_pibt(i)` of the paper, with an explicit stack instead of recursion (same choices in the same order).
    ///
    /// A robot that reserves the cell of an unplanned robot j pushes itself (with the position of its next
    /// candidate) and plans j. When a robot succeeds, every robot on the stack succeeds with it (the recursive
    /// version returns `true` all the way up), so the stack is dropped; when it fails it stays, and the robot below
    /// it on the stack goes on with its next candidate.
    fn func_pibt(&mut self, i: u16) {
        let mut depth: u16 = 0;
        let mut cur = i;
        let mut k: usize = 0;
        'robot: loop {
            let cu = cur as usize;
            let v = self.robots[cu].from;
            let order = &self.orders[self.robots[cu].cand as usize];
            // n <= 5, so masking keeps it and the indexing below needs no bounds checks
            let n = (order.n & 7) as usize;
            while k < n {
                let c = k;
                k += 1;
                let u = v.step(order.offset[c]);
                if self.occ_next[u.ix()] != EMPTY {
                    continue;
                }
                let j = self.occ_now[u.ix()];
                // avoid swapping with the robot standing on u (the empty slot's sentinel never matches a cell)
                if self.robots[j as usize].to == v {
                    continue;
                }
                self.occ_next[u.ix()] = cur;
                self.robots[cu].to = u;
                self.robots[cu].delta = order.delta[c];
                // q_to[cur] is set now, so staying (j == cur) never descends; the empty slot is never NO_CELL
                if self.robots[j as usize].to == C::NO_CELL {
                    let p = self.robots[j as usize].pos;
                    let Link { prev: a, next: b } = self.links[p as usize];
                    self.links[a as usize].next = b;
                    self.links[b as usize].prev = a;
                    self.stack[depth as usize] = (cur, k as u8);
                    depth += 1;
                    cur = j;
                    k = 0;
                    continue 'robot;
                }
                return;
            }
            self.occ_next[v.ix()] = cur;
            self.robots[cu].to = v;
            self.robots[cu].delta = 0;
            if depth == 0 {
                return;
            }
            depth -= 1;
            let (below, next_k) = self.stack[depth as usize];
            (cur, k) = (below, next_k as usize);
        }
    }

    /// [`Pibt::position`].
    fn position(&self, i: usize) -> usize {
        (self.robots[i as u16 as usize].pos as usize).wrapping_sub(1)
    }

    /// [`Pibt::planned`].
    fn planned(&self, i: usize) -> Option<u32> {
        let u = self.robots[i as u16 as usize].to;
        (u != C::NO_CELL).then_some(u.get())
    }

    /// [`Pibt::apply`].
    fn apply(
        &mut self,
        pos: &mut [u32],
        key: &mut [u64],
        tables: &DistTables,
        arrived: &mut Vec<u32>,
    ) {
        // the tables as locals: the stores below cannot move them, so their addresses stay in registers
        let Kernel {
            robots,
            goal_row,
            trav,
            occ_now,
            ..
        } = self;
        let trav = &*trav;
        for ((i, p), k) in (0..self.n_agents).zip(pos.iter_mut()).zip(key.iter_mut()) {
            let row = goal_row[i as usize];
            let r = &mut robots[i as usize];
            let (v, u) = (r.from, r.to);
            // branch-free: a robot that stays has delta 0 and keeps its candidate order
            r.from = u;
            r.to = C::NO_CELL;
            r.cand = tables.closer_at(row, u.get()) | (trav[u.ix()] << 4);
            *k = key_moved(*k, r.delta);
            *p = u.get();
            occ_now[v.ix()] = EMPTY;
            if key_dist(*k) == 0 {
                arrived.push(i as u32);
            }
        }
        std::mem::swap(&mut self.occ_now, &mut self.occ_next);
    }
}

/// The kernel of a floor: compact (`u16` cell ids) or wide (`u32`).
enum Planner {
    Compact(Box<Kernel<u16>>),
    Wide(Box<Kernel<u32>>),
}

/// Calls `$body` with `$k` bound to the planner's kernel, whichever its cell id type.
macro_rules! with_kernel {
    ($planner:expr, $k:ident => $body:expr) => {
        match $planner {
            Planner::Compact($k) => $body,
            Planner::Wide($k) => $body,
        }
    };
}

/// The PIBT planner of one simulation: its state, allocated once and reset after each step, in the kernel of
/// its floor's cell id type (see the module docs).
pub struct Pibt {
    planner: Planner,
}

impl std::fmt::Debug for Pibt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        with_kernel!(&self.planner, k => f
            .debug_struct("Pibt")
            .field("n_agents", &k.n_agents)
            .field("compact", &self.is_compact())
            .finish_non_exhaustive())
    }
}

impl Pibt {
    /// A planner for robots at `q_from` (cell ids) on `floor` (its distance tables are built if they are not).
    ///
    /// # Panics
    /// If there are 2^16 - 1 robots or more, or a cell id is not on the floor (problems are checked for both).
    pub fn new(floor: &Floor, q_from: &[u32]) -> Self {
        let planner = if floor.is_compact() {
            Planner::Compact(Box::new(Kernel::new(floor, q_from)))
        } else {
            Planner::Wide(Box::new(Kernel::new(floor, q_from)))
        };
        Pibt { planner }
    }

    /// A planner with `u32` cell ids whatever the size of `floor`: the kernel of large floors, on any floor (to
    /// compare the two kernels; a simulation uses [`Pibt::new`]).
    ///
    /// # Panics
    /// As [`Pibt::new`].
    pub fn new_wide(floor: &Floor, q_from: &[u32]) -> Self {
        Pibt {
            planner: Planner::Wide(Box::new(Kernel::new(floor, q_from))),
        }
    }

    /// Reuses this planner for a new simulation: the same effect as [`Pibt::new`] (so the kernel of `floor`),
    /// without allocating when the floor is compact like the last one or wide with as many cells, so simulations
    /// that run one after another on a thread share one planner's tables.
    ///
    /// # Panics
    /// As [`Pibt::new`].
    pub fn reset(&mut self, floor: &Floor, q_from: &[u32]) {
        match &mut self.planner {
            Planner::Compact(k) if floor.is_compact() => k.reset(floor, q_from),
            Planner::Wide(k) if !floor.is_compact() && k.n_cells == floor.grid().len() => {
                k.reset(floor, q_from)
            }
            _ => *self = Pibt::new(floor, q_from),
        }
    }

    /// Whether the planner uses `u16` cell ids (its floor is compact).
    pub fn is_compact(&self) -> bool {
        matches!(self.planner, Planner::Compact(_))
    }

    /// Sets robot `i`'s goal target `t` (it stands on `cell`): its candidate order ([`cand_index`]) now and after
    /// its moves.
    #[inline]
    pub fn set_goal(&mut self, i: usize, tables: &DistTables, t: u32, cell: u32) {
        with_kernel!(&mut self.planner, k => k.set_goal(i, tables, t, cell))
    }

    /// Plans one step: robots in `order` (highest priority first); each robot not yet planned (by priority
    /// inheritance from an earlier one) goes through `func_pibt`.
    pub fn plan(&mut self, order: &[u32]) {
        with_kernel!(&mut self.planner, k => k.plan(order))
    }

    /// Robot `i`'s position (from 0) in the order of the last [`Pibt::plan`] (meaningless, possibly `usize::MAX`,
    /// for a robot not in it).
    pub fn position(&self, i: usize) -> usize {
        with_kernel!(&self.planner, k => k.position(i))
    }

    /// Robot `i`'s planned next cell, if it has been planned this step.
    pub fn planned(&self, i: usize) -> Option<u32> {
        with_kernel!(&self.planner, k => k.planned(i))
    }

    /// Executes the plan: moves every robot (also in `pos`), updates its distance to its goal (set by
    /// [`Pibt::set_goal`]) in its priority key `key[i]` (see [`crate::fleet::key_base`]) and its candidate order,
    /// appends the robots now on their goal to `arrived` (in index order), and resets the planner for the next step.
    pub fn apply(
        &mut self,
        pos: &mut [u32],
        key: &mut [u64],
        tables: &DistTables,
        arrived: &mut Vec<u32>,
    ) {
        with_kernel!(&mut self.planner, k => k.apply(pos, key, tables, arrived))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidate_table_orders() {
        let t = &CAND_TABLE;
        // closer: E and N; traversable: all
        let o = t[(0b1010 | (0b1111 << 4)) as usize];
        assert_eq!(o.n, 5);
        assert_eq!(
            &o.cands[..5],
            &[(1, -1), (3, -1), (STAY, 0), (0, 1), (2, 1)]
        );
        // dead end with only west traversable and farther
        let o = t[(0b1 << 4) as usize];
        assert_eq!(o.n, 2);
        assert_eq!(&o.cands[..2], &[(STAY, 0), (0, 1)]);
    }

    #[test]
    fn two_robots_in_a_corridor_never_swap() {
        use crate::fleet::key_base;
        use crate::floor::Floor;
        let f = Floor::from_rows("c", &["w....e@"]).unwrap();
        let tables = f.tables();
        // robot 0 at cell 1 heading east to the endpoint (cell 5), robot 1 at cell 2 heading west to the workstation
        let mut pos = vec![1u32, 2];
        let mut key = vec![
            key_base(0, tables.dist(1, 1), 0),
            key_base(0, tables.dist(0, 2), 0),
        ];
        let mut p = Pibt::new(&f, &pos);
        p.set_goal(0, tables, 1, 1);
        p.set_goal(1, tables, 0, 2);
        p.plan(&[0, 1]);
        assert_eq!(
            (p.planned(0), p.planned(1)),
            (Some(2), Some(3)),
            "robot 1 is pushed back east"
        );
        let mut arrived = Vec::new();
        p.apply(&mut pos, &mut key, tables, &mut arrived);
        assert!(arrived.is_empty());
        assert_eq!(pos, vec![2, 3]);
        assert_eq!(key.iter().map(|&k| key_dist(k)).collect::<Vec<_>>(), [3, 3]);
    }
}
