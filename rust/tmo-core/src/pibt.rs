//! One step of PIBT, Priority Inheritance with Backtracking.
//!
//! Okumura, Machida, Défago, Tamura: "Priority Inheritance with Backtracking for Iterative Multi-agent Path
//! Finding", Artificial Intelligence 310 (2022). No rotation: robots have no heading, cyclic moves of three or more
//! robots are allowed, swaps are not.
//!
//! Notation follows the paper: `q_from[i]` is robot i's cell now, `q_to[i]` its cell at the next step
//! ([`NO_CELL`] while unplanned), `occ_now` / `occ_next` map cells to the robot there now / reserved for next step.
//! A robot's candidates are its traversable neighbours in W, E, S, N order and staying, sorted stably by distance
//! to its goal: on a grid that is the closer neighbours (W, E, S, N), stay, the farther ones (W, E, S, N). The order
//! is read from a 256-entry table indexed by the robot's [`cand_index`], so the kernel never sorts.
//!
//! Cell and robot ids are `u16` and every per-cell or per-robot table has 2^16 slots, so indexing needs no bounds
//! checks (the floor has at most [`crate::grid::MAX_CELLS`] cells). A robot's fields (`q_from`, `q_to`, its
//! candidate order, ...) share one 8-byte entry. An empty cell holds the robot id `u16::MAX` (a constant, so the
//! kernel compares with an immediate), whose `q_to` slot is a sentinel that is neither a cell nor [`NO_CELL`]: the
//! kernel has no "is there a robot" branches.

use crate::dist::DistTables;
use crate::fleet::{key_dist, key_moved};

/// A robot not yet planned this step.
pub const NO_CELL: u16 = u16::MAX;
/// `q_to` of the "no robot" slot: never equal to a cell (so no swap is detected) nor to [`NO_CELL`] (so it is never
/// recursed into).
const SENTINEL_TO: u16 = u16::MAX - 1;
/// The robot id of an empty cell in `occ_now` / `occ_next` (robot ids are below it).
const EMPTY: u16 = u16::MAX;
/// Slots of every table: one per possible `u16` id.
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

/// The candidate order of one (closer mask, traversable mask) pair: `(move code, change of distance to goal)`.
#[derive(Debug, Clone, Copy, Default)]
struct CandOrder {
    /// Number of candidates (1..=5).
    n: u8,
    /// Moves in order; the distance change is -1 for the closer ones, 0 for "stay", +1 for the farther ones. Eight
    /// slots (the last three unused) so that a position masked to 3 bits needs no bounds check.
    cands: [(u8, i8); 8],
}

/// A [`CandOrder`] for one grid width: the cell offset of each candidate (wrapping `u16`) instead of its move code.
/// Aligned to 32 bytes so that an entry's address is a shift of its index.
#[derive(Debug, Clone, Copy, Default)]
#[repr(align(32))]
struct CellOrder {
    n: u8,
    delta: [i8; 8],
    offset: [u16; 8],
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
    cand_index_at(tables, tables.closer_row(t), cell)
}

/// [`cand_index`] of the target whose [`DistTables::closer_row`] is `row`.
#[inline]
fn cand_index_at(tables: &DistTables, row: usize, cell: u32) -> u8 {
    tables.closer_at(row, cell) | (tables.trav_mask(cell) << 4)
}

/// What the planner keeps of one robot, together in 8 bytes: the kernel and [`Pibt::apply`] read a robot's fields
/// from one base address and one cache line.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(8))]
struct Robot {
    /// `q_from`: its cell now.
    from: u16,
    /// `q_to`: its cell at the next step, [`NO_CELL`] while unplanned.
    to: u16,
    /// Its position in the plan loop's list of unplanned robots.
    pos: u16,
    /// Its [`cand_index`].
    cand: u8,
    /// The change of its distance to goal of the planned move.
    delta: i8,
}

const UNPLANNED: Robot = Robot {
    from: 0,
    to: NO_CELL,
    pos: 0,
    cand: 0,
    delta: 0,
};

/// The links of one position of the plan loop's list of unplanned robots: the previous and next positions still in
/// the list.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(4))]
struct Link {
    prev: u16,
    next: u16,
}

/// Planner state, allocated once per simulation and reset by [`Pibt::apply`] after each step.
pub struct Pibt {
    /// [`CAND_TABLE`] with the cell offsets of a grid of this width.
    orders: [CellOrder; 256],
    n_agents: u16,
    /// Per robot; the slot [`EMPTY`] is the "no robot" sentinel.
    robots: Table<Robot>,
    /// Per robot: the [`DistTables::closer_row`] of its goal target.
    goal_row: Table<usize>,
    occ_now: Table<u16>,
    occ_next: Table<u16>,
    /// `func_pibt`'s stack: robots waiting for the robot above them, with the position of their next candidate.
    stack: Table<(u16, u8)>,
    /// The plan loop's list of unplanned robots, by position in the priority order (from 1): the robot at each
    /// position and the links, which start each step as a copy of `link_init` (every position linked).
    robot_at: Table<u16>,
    links: Table<Link>,
    link_init: Vec<Link>,
}

impl std::fmt::Debug for Pibt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pibt")
            .field("n_agents", &self.n_agents)
            .finish_non_exhaustive()
    }
}

impl Pibt {
    /// A planner for robots at `q_from` (cell ids) on a grid with `cols` columns.
    ///
    /// # Panics
    /// If there are 2^16 - 1 robots or more, or a cell id does not fit in `u16` (floors are checked for both).
    pub fn new(cols: usize, q_from: &[u32]) -> Self {
        let mut p = Pibt {
            orders: [CellOrder::default(); 256],
            n_agents: 0,
            robots: table(UNPLANNED),
            goal_row: table(0),
            occ_now: table(0),
            occ_next: table(0),
            stack: table((0, 0)),
            robot_at: table(0),
            links: table(Link::default()),
            link_init: Vec::new(),
        };
        p.reset(cols, q_from);
        p
    }

    /// Reuses this planner for a new simulation (same effect as [`Pibt::new`], without allocating: simulations
    /// that run one after another on a thread share one planner's tables).
    ///
    /// # Panics
    /// As [`Pibt::new`].
    pub fn reset(&mut self, cols: usize, q_from: &[u32]) {
        let n_agents = u16::try_from(q_from.len())
            .ok()
            .filter(|&n| n < u16::MAX)
            .expect("at most 65534 robots");
        let c = cols as i32;
        let offsets = [-1, 1, c, -c, 0];
        for (o, co) in self.orders.iter_mut().zip(&CAND_TABLE) {
            o.n = co.n;
            for (k, &(mv, d)) in co.cands.iter().enumerate() {
                o.delta[k] = d;
                o.offset[k] = offsets[mv as usize] as u16;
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
        self.robots.fill(UNPLANNED);
        self.occ_now.fill(EMPTY);
        self.occ_next.fill(EMPTY);
        self.robots[EMPTY as usize].to = SENTINEL_TO;
        for (i, &v) in q_from.iter().enumerate() {
            let v = u16::try_from(v)
                .ok()
                .filter(|&v| v < SENTINEL_TO)
                .expect("cell ids fit in u16");
            self.robots[i].from = v;
            self.occ_now[v as usize] = i as u16;
        }
    }

    /// Sets robot `i`'s goal target `t` (it stands on `cell`): its candidate order ([`cand_index`]) now and after
    /// its moves.
    #[inline]
    pub fn set_goal(&mut self, i: usize, tables: &DistTables, t: u32, cell: u32) {
        let i = i as u16 as usize;
        self.goal_row[i] = tables.closer_row(t);
        self.robots[i].cand = cand_index(tables, t, cell);
    }

    /// Plans one step: robots in `order` (highest priority first); each robot not yet planned (by priority
    /// inheritance from an earlier one) goes through `func_pibt`.
    pub fn plan(&mut self, order: &[u32]) {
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
                let u = v.wrapping_add(order.offset[c]);
                if self.occ_next[u as usize] != EMPTY {
                    continue;
                }
                let j = self.occ_now[u as usize];
                // avoid swapping with the robot standing on u (the empty slot's sentinel never matches a cell)
                if self.robots[j as usize].to == v {
                    continue;
                }
                self.occ_next[u as usize] = cur;
                self.robots[cu].to = u;
                self.robots[cu].delta = order.delta[c];
                // q_to[cur] is set now, so staying (j == cur) never descends; the empty slot is never NO_CELL
                if self.robots[j as usize].to == NO_CELL {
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
            self.occ_next[v as usize] = cur;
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

    /// Robot `i`'s position (from 0) in the order of the last [`Pibt::plan`] (meaningless, possibly `usize::MAX`,
    /// for a robot not in it).
    pub fn position(&self, i: usize) -> usize {
        (self.robots[i as u16 as usize].pos as usize).wrapping_sub(1)
    }

    /// Robot `i`'s planned next cell, if it has been planned this step.
    pub fn planned(&self, i: usize) -> Option<u32> {
        let u = self.robots[i as u16 as usize].to;
        (u != NO_CELL).then_some(u as u32)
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
        for ((i, p), k) in (0..self.n_agents).zip(pos.iter_mut()).zip(key.iter_mut()) {
            let row = self.goal_row[i as usize];
            let r = &mut self.robots[i as usize];
            let (v, u) = (r.from, r.to);
            // branch-free: a robot that stays has delta 0 and keeps its candidate order
            r.from = u;
            r.to = NO_CELL;
            r.cand = cand_index_at(tables, row, u as u32);
            *k = key_moved(*k, r.delta);
            *p = u as u32;
            self.occ_now[v as usize] = EMPTY;
            if key_dist(*k) == 0 {
                arrived.push(i as u32);
            }
        }
        std::mem::swap(&mut self.occ_now, &mut self.occ_next);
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
        let mut p = Pibt::new(f.cols(), &pos);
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
