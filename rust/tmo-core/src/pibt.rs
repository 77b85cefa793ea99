//! One step of PIBT, Priority Inheritance with Backtracking.
//!
//! Okumura, Machida, Défago, Tamura: "Priority Inheritance with Backtracking for Iterative Multi-agent Path
//! Finding", Artificial Intelligence 310 (2022). No rotation: robots have no heading, cyclic moves of three or more
//! robots are allowed, swaps are not.
//!
//! Notation follows the paper: `q_from[i]` is robot i's cell now, `q_to[i]` its cell at the next step
//! (`NO_CELL` while unplanned), `occ_now` / `occ_next` map cells to the robot there now / reserved for next step.
//! A robot's candidates are its traversable neighbours in W, E, S, N order and staying, sorted stably by distance
//! to its goal: on a grid that is the closer neighbours (W, E, S, N), stay, the farther ones (W, E, S, N). The order
//! is read from a 256-entry table indexed by (closer mask, traversable mask), so the kernel never sorts.

use crate::dist::DistTables;

/// No robot on a cell.
pub const NO_AGENT: u32 = u32::MAX;
/// A robot not yet planned this step.
pub const NO_CELL: u32 = u32::MAX;

/// Index of "stay" among the move codes (0 W, 1 E, 2 S, 3 N, 4 stay).
const STAY: u8 = 4;

/// The candidate order of one (closer mask, traversable mask) pair.
#[derive(Debug, Clone, Copy, Default)]
struct CandOrder {
    /// Number of candidates (1..=5).
    n: u8,
    /// Candidates `0..n_closer` are one step closer; `n_closer` is "stay"; later ones are one step farther.
    n_closer: u8,
    /// Move codes.
    moves: [u8; 5],
}

fn cand_table() -> Box<[CandOrder; 256]> {
    let mut table = Box::new([CandOrder::default(); 256]);
    for (idx, entry) in table.iter_mut().enumerate() {
        let closer = (idx & 0xF) as u8;
        let trav = (idx >> 4) as u8;
        let closer = closer & trav;
        let mut o = CandOrder::default();
        for b in 0..4u8 {
            if closer & (1 << b) != 0 {
                o.moves[o.n as usize] = b;
                o.n += 1;
            }
        }
        o.n_closer = o.n;
        o.moves[o.n as usize] = STAY;
        o.n += 1;
        for b in 0..4u8 {
            if trav & (1 << b) != 0 && closer & (1 << b) == 0 {
                o.moves[o.n as usize] = b;
                o.n += 1;
            }
        }
        *entry = o;
    }
    table
}

/// Planner state, allocated once per simulation and reset by [`Pibt::apply`] after each step.
#[derive(Debug)]
pub struct Pibt {
    offsets: [i64; 5],
    table: Box<[CandOrder; 256]>,
    occ_now: Vec<u32>,
    occ_next: Vec<u32>,
    /// Planned next cell of each robot.
    pub q_to: Vec<u32>,
    /// Change of each robot's distance to its goal under the plan (-1, 0, +1).
    pub delta: Vec<i8>,
}

impl Pibt {
    /// A planner for `n_agents` robots on a grid of `n_cells` cells with `cols` columns.
    pub fn new(n_cells: usize, cols: usize, n_agents: usize) -> Self {
        let c = cols as i64;
        Pibt {
            offsets: [-1, 1, c, -c, 0],
            table: cand_table(),
            occ_now: vec![NO_AGENT; n_cells],
            occ_next: vec![NO_AGENT; n_cells],
            q_to: vec![NO_CELL; n_agents],
            delta: vec![0; n_agents],
        }
    }

    /// Records the robots' start cells.
    pub fn place(&mut self, q_from: &[u32]) {
        self.occ_now.fill(NO_AGENT);
        for (i, &v) in q_from.iter().enumerate() {
            self.occ_now[v as usize] = i as u32;
        }
    }

    /// Plans one step: robots in `order` (highest priority first), each toward target `goal[i]`.
    pub fn plan(&mut self, q_from: &[u32], goal: &[u32], order: &[u32], tables: &DistTables) {
        for &i in order {
            if self.q_to[i as usize] == NO_CELL {
                self.func_pibt(i, q_from, goal, tables);
            }
        }
    }

    fn func_pibt(&mut self, i: u32, q_from: &[u32], goal: &[u32], tables: &DistTables) -> bool {
        let iu = i as usize;
        let v = q_from[iu];
        let closer = tables.closer_mask(goal[iu], v);
        let trav = tables.trav_mask(v);
        let order = self.table[(closer | (trav << 4)) as usize];
        for k in 0..order.n {
            let u = (v as i64 + self.offsets[order.moves[k as usize] as usize]) as u32;
            if self.occ_next[u as usize] != NO_AGENT {
                continue;
            }
            let j = self.occ_now[u as usize];
            // avoid swapping with the robot standing on u
            if j != NO_AGENT && self.q_to[j as usize] == v {
                continue;
            }
            self.occ_next[u as usize] = i;
            self.q_to[iu] = u;
            self.delta[iu] = if k < order.n_closer {
                -1
            } else if k == order.n_closer {
                0
            } else {
                1
            };
            if j != NO_AGENT
                && j != i
                && self.q_to[j as usize] == NO_CELL
                && !self.func_pibt(j, q_from, goal, tables)
            {
                continue;
            }
            return true;
        }
        self.occ_next[v as usize] = i;
        self.q_to[iu] = v;
        self.delta[iu] = 0;
        false
    }

    /// Executes the plan: moves every robot, updates its distance to goal and resets the planner for the next step.
    pub fn apply(&mut self, q_from: &mut [u32], dist: &mut [u16]) {
        for (i, v) in q_from.iter_mut().enumerate() {
            self.occ_now[*v as usize] = NO_AGENT;
            *v = self.q_to[i];
            self.q_to[i] = NO_CELL;
            dist[i] = (dist[i] as i32 + self.delta[i] as i32) as u16;
        }
        std::mem::swap(&mut self.occ_now, &mut self.occ_next);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidate_table_orders() {
        let t = cand_table();
        // closer: E and N; traversable: all
        let o = t[(0b1010 | (0b1111 << 4)) as usize];
        assert_eq!((o.n, o.n_closer), (5, 2));
        assert_eq!(o.moves, [1, 3, STAY, 0, 2]);
        // dead end with only west traversable and farther
        let o = t[(0b1 << 4) as usize];
        assert_eq!((o.n, o.n_closer), (2, 0));
        assert_eq!(&o.moves[..2], &[STAY, 0]);
    }
}
