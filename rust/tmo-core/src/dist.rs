//! Shortest-path tables from every target cell, built once per floor by breadth-first search.
//!
//! Two layouts serve the two hot loops of the simulator:
//! - `by_cell[cell * n_targets + t]`: the path length L(cell, target t) (`u16`, [`INF`] for non-traversable cells),
//!   so target assignment reads one contiguous row per robot;
//! - `closer`: for each target t and cell, a 4-bit mask of which neighbours of the cell (bit 0 west, 1 east,
//!   2 south, 3 north) are one step closer to t, two cells per byte (`t * half + cell / 2`, low nibble for even
//!   cells), so a PIBT step reads half a byte per robot and the table stays small enough for the L2 cache.
//!
//! On a 4-connected grid every neighbour is exactly one step closer or one step farther, so the mask and the
//! traversable-neighbour mask together give the whole candidate order of PIBT.

use std::collections::VecDeque;

use crate::grid::{Grid, PIBT_DIRS};

/// Distance of an unreachable or non-traversable cell.
pub const INF: u16 = u16::MAX;

/// Distance tables of one floor (see the module docs for the layouts).
#[derive(Debug)]
pub struct DistTables {
    n_cells: usize,
    half: usize,
    n_targets: usize,
    by_cell: Vec<u16>,
    closer: Vec<u8>,
    /// Indexed by the `u16` cell id, so no bounds checks.
    trav_mask: Box<[u8; 1 << 16]>,
}

/// Breadth-first distances from `source` over the traversable cells of `grid`.
pub fn bfs(grid: &Grid, source: u32, out: &mut [u16]) {
    out.fill(INF);
    let mut queue = VecDeque::with_capacity(grid.len());
    out[source as usize] = 0;
    queue.push_back(source);
    while let Some(v) = queue.pop_front() {
        let d = out[v as usize] + 1;
        for n in grid.neighbors(v) {
            if out[n as usize] == INF {
                out[n as usize] = d;
                queue.push_back(n);
            }
        }
    }
}

impl DistTables {
    /// Builds all tables of a floor's `grid` and `targets` (one BFS per target; see
    /// [`crate::floor::Floor::targets`]).
    pub fn build(grid: &Grid, targets: &[u32]) -> Self {
        let n_cells = grid.len();
        let n_targets = targets.len();
        let mut trav_mask: Box<[u8; 1 << 16]> = vec![0u8; 1 << 16]
            .into_boxed_slice()
            .try_into()
            .unwrap_or_else(|_| unreachable!("the vector has 2^16 entries"));
        for (v, m) in trav_mask[..n_cells].iter_mut().enumerate() {
            for (bit, &d) in PIBT_DIRS.iter().enumerate() {
                if grid
                    .step(v as u32, d)
                    .is_some_and(|n| grid.is_traversable(n))
                {
                    *m |= 1 << bit;
                }
            }
        }
        let mut by_cell = vec![INF; n_cells * n_targets];
        let half = n_cells.div_ceil(2);
        let mut closer = vec![0u8; half * n_targets];
        let mut row = vec![INF; n_cells];
        for (t, &target) in targets.iter().enumerate() {
            bfs(grid, target, &mut row);
            for (v, &d) in row.iter().enumerate() {
                by_cell[v * n_targets + t] = d;
                if d == INF {
                    continue;
                }
                let mut m = 0u8;
                for (bit, &dir) in PIBT_DIRS.iter().enumerate() {
                    if let Some(n) = grid.step(v as u32, dir) {
                        if row[n as usize] < d {
                            m |= 1 << bit;
                        }
                    }
                }
                closer[t * half + v / 2] |= m << ((v & 1) * 4);
            }
        }
        DistTables {
            n_cells,
            half,
            n_targets,
            by_cell,
            closer,
            trav_mask,
        }
    }

    /// Number of cells of the floor.
    pub fn n_cells(&self) -> usize {
        self.n_cells
    }

    /// Number of targets.
    pub fn n_targets(&self) -> usize {
        self.n_targets
    }

    /// Path length from `cell` to target `t` ([`INF`] if `cell` is not traversable).
    #[inline]
    pub fn dist(&self, t: u32, cell: u32) -> u16 {
        self.by_cell[cell as usize * self.n_targets + t as usize]
    }

    /// Distances from `cell` to every target, indexed by target.
    #[inline]
    pub fn row(&self, cell: u32) -> &[u16] {
        let a = cell as usize * self.n_targets;
        &self.by_cell[a..a + self.n_targets]
    }

    /// Mask of the neighbours of `cell` one step closer to target `t` (bit 0 W, 1 E, 2 S, 3 N).
    #[inline]
    pub fn closer_mask(&self, t: u32, cell: u32) -> u8 {
        self.closer_at(self.closer_row(t), cell)
    }

    /// Where target `t`'s half-byte masks start in the closer-mask table (for [`DistTables::closer_at`]).
    #[inline]
    pub fn closer_row(&self, t: u32) -> usize {
        t as usize * self.half
    }

    /// [`DistTables::closer_mask`] of `cell` and the target whose [`DistTables::closer_row`] is `row`.
    #[inline]
    pub fn closer_at(&self, row: usize, cell: u32) -> u8 {
        (self.closer[row + cell as usize / 2] >> ((cell & 1) * 4)) & 0xF
    }

    /// Mask of the traversable neighbours of `cell` (same bit order).
    #[inline]
    pub fn trav_mask(&self, cell: u32) -> u8 {
        self.trav_mask[cell as u16 as usize]
    }

    /// Bytes held by the tables (the traversable masks counted at one byte per cell).
    pub fn memory_bytes(&self) -> usize {
        self.by_cell.len() * 2 + self.closer.len() + self.n_cells
    }
}

#[cfg(test)]
mod tests {
    use crate::floor::Floor;

    #[test]
    fn distances_and_masks() {
        let f = Floor::from_rows("t", &["w....", ".e.e.", "e@e@e", ".e.e.", "....w"]).unwrap();
        let t = f.tables();
        // target 0 is the workstation at cell 0
        assert_eq!(t.dist(0, 0), 0);
        assert_eq!(t.dist(0, 24), 8);
        assert_eq!(t.dist(0, 11), super::INF); // a chute
                                               // from cell 6 (1,1): west 5 and north 1 are closer to cell 0
        assert_eq!(t.closer_mask(0, 6), 0b1001);
        assert_eq!(t.trav_mask(6), 0b1011); // west, east, north; south is the chute
        assert_eq!(t.row(24)[1], 0);
    }
}
