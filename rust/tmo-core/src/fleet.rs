//! The robots of one simulation: where each stands, what it is doing and where it is heading, and the priority
//! order in which PIBT plans them.

use crate::mapping::Candidate;

/// What a robot is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// Heading to a workstation to pick up a package.
    Pickup,
    /// Carrying a package of `dest` to an endpoint of `chute`.
    Drop {
        /// The package's destination.
        dest: u32,
        /// The chute it is carried to.
        chute: u32,
    },
}

/// Per-robot state, indexed by robot.
#[derive(Debug, Clone)]
pub struct Fleet {
    /// Cell of each robot.
    pub pos: Vec<u32>,
    /// Goal target of each robot.
    pub goal: Vec<u32>,
    /// Task of each robot.
    pub task: Vec<Task>,
    /// Each robot's priority key: [`key_base`] with the path length from its cell to its goal in bits 24..40 (see
    /// [`Fleet::dist`]), kept up to date as it moves. 2^16 slots indexed by the `u16` robot id (so the priority sort
    /// needs no bounds checks); the first [`Fleet::len`] are the robots'.
    pub key: Box<[u64; 1 << 16]>,
}

impl Fleet {
    /// Robots standing on `pos`, all with a pick-up task toward target 0 until they are given their first task.
    pub fn new(pos: Vec<u32>) -> Self {
        let n = pos.len();
        Fleet {
            pos,
            goal: vec![0; n],
            task: vec![Task::Pickup; n],
            key: vec![0; 1 << 16]
                .into_boxed_slice()
                .try_into()
                .unwrap_or_else(|_| unreachable!("the vector has 2^16 entries")),
        }
    }

    /// Number of robots.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no robots.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Path length from robot `i`'s cell to its goal (bits 24..40 of its key).
    #[inline]
    pub fn dist(&self, i: usize) -> u16 {
        key_dist(self.key[i])
    }

    /// Gives robot `i` a drop task toward candidate `c` for a package of `dest`.
    #[inline]
    pub fn set_drop(&mut self, i: usize, dest: u32, c: Candidate) {
        self.task[i] = Task::Drop {
            dest,
            chute: c.chute,
        };
        self.goal[i] = c.target;
    }
}

/// Packs a PIBT priority key: assignment step (earlier first), then path length to goal (shorter first), then
/// inverted tie-breaker (larger first); smaller keys are planned first.
#[inline]
pub fn key_base(t_assign: u32, dist: u16, tiebreak24: u32) -> u64 {
    ((t_assign as u64) << 40) | ((dist as u64) << 24) | (0xFF_FFFF - tiebreak24) as u64
}

/// The path length to goal held in a key of [`key_base`].
#[inline]
pub fn key_dist(key: u64) -> u16 {
    (key >> 24) as u16
}

/// A key of [`key_base`] after a move that changed the path length to goal by `delta` (-1, 0 or +1).
#[inline]
pub fn key_moved(key: u64, delta: i8) -> u64 {
    key.wrapping_add(((delta as i64) << 24) as u64)
}

/// The priority order of the robots, kept from step to step.
///
/// Robots that get a new task have the latest assignment step, so they move to the end of the order; the rest
/// keep their order except for the small changes that one step's distance changes make, which an insertion sort
/// fixes. The sort is stable, so robots with equal keys keep their previous relative order.
#[derive(Debug, Clone)]
pub struct Priority {
    order: Vec<u32>,
    reassigned: Vec<bool>,
    /// [`Priority::requeue`]'s positions of the renewed robots.
    at: Vec<usize>,
}

impl Priority {
    /// Every robot of `fleet` in ascending key order (ties in index order).
    pub fn new(fleet: &Fleet) -> Self {
        let n = fleet.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by_key(|&i| fleet.key[i as usize]);
        Priority {
            order,
            reassigned: vec![false; n],
            at: Vec::new(),
        }
    }

    /// The order, highest priority first.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Re-sorts the order by the robots' current keys.
    pub fn sort(&mut self, fleet: &Fleet) {
        gather_sort(&mut self.order, &fleet.key);
    }

    /// Moves the robots of `renewed` (which just got new tasks, in index order) to the end of the order, sorted by
    /// their keys. `position(i)` is where robot i is expected in the order (the planner's
    /// [`crate::pibt::Pibt::position`], since the order has not changed since it planned); each is checked, and if
    /// one is wrong the robots are found by a scan instead.
    pub fn requeue(&mut self, renewed: &mut [u32], fleet: &Fleet, position: impl Fn(u32) -> usize) {
        if renewed.is_empty() {
            return;
        }
        if !self.remove_at(renewed, position) {
            self.remove_by_scan(renewed);
        }
        renewed.sort_by_key(|&i| fleet.key[i as usize]);
        self.order.extend_from_slice(renewed);
    }

    /// Removes the robots of `renewed` from the order at their positions `position(i)`, keeping the order of the
    /// rest (the runs between them move down in one copy each); false, changing nothing, if a position is wrong.
    fn remove_at(&mut self, renewed: &[u32], position: impl Fn(u32) -> usize) -> bool {
        self.at.clear();
        for &i in renewed {
            let p = position(i);
            if self.order.get(p) != Some(&i) {
                return false;
            }
            self.at.push(p);
        }
        // distinct robots at checked positions: distinct positions
        self.at.sort_unstable();
        let n = self.order.len();
        let mut w = self.at[0];
        for (k, &p) in self.at.iter().enumerate() {
            let end = self.at.get(k + 1).copied().unwrap_or(n);
            self.order.copy_within(p + 1..end, w);
            w += end - p - 1;
        }
        self.order.truncate(w);
        true
    }

    /// Removes the robots of `renewed` from the order by a scan of the whole order.
    fn remove_by_scan(&mut self, renewed: &[u32]) {
        for &i in renewed.iter() {
            self.reassigned[i as usize] = true;
        }
        let flags = &self.reassigned;
        self.order.retain(|&i| !flags[i as usize]);
        for &i in renewed.iter() {
            self.reassigned[i as usize] = false;
        }
    }
}

/// Sorts `order` by the robots' keys `key` with insertion sort, stably, reading the keys from `key` (robot ids are
/// `u16`, so no bounds checks).
fn gather_sort(order: &mut [u32], key: &[u64; 1 << 16]) {
    let k = |i: u32| key[i as u16 as usize];
    // the largest key of the sorted prefix (the key of its last robot)
    let mut last = 0;
    for i in 0..order.len() {
        let a = order[i];
        let ka = k(a);
        if last <= ka {
            last = ka;
            continue;
        }
        let mut j = i;
        while j > 0 && k(order[j - 1]) > ka {
            order[j] = order[j - 1];
            j -= 1;
        }
        order[j] = a;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requeue_at_positions_or_by_scan_gives_the_same_order() {
        let mut fleet = Fleet::new(vec![0; 8]);
        for (i, k) in fleet.key[..8].iter_mut().enumerate() {
            *k = key_base(0, (8 - i) as u16, 0);
        }
        let base = Priority::new(&fleet);
        assert_eq!(base.order(), [7, 6, 5, 4, 3, 2, 1, 0]);
        // robots 1, 4 and 6 get new tasks, robot 4 with the earliest key among them
        for (i, d) in [(1, 9), (4, 2), (6, 5)] {
            fleet.key[i] = key_base(1, d, 0);
        }
        let at = |i: u32| 7 - i as usize;
        let mut by_position = base.clone();
        by_position.requeue(&mut [1, 4, 6], &fleet, at);
        let mut by_scan = base.clone();
        by_scan.requeue(&mut [1, 4, 6], &fleet, |i| at(i) ^ 1);
        assert_eq!(by_position.order(), [7, 5, 3, 2, 0, 4, 6, 1]);
        assert_eq!(by_scan.order(), by_position.order());
    }
}
