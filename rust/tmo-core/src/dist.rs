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
//!
//! The tables are built block by block: the searches of [`TABLE_BLOCK`] targets run in parallel (one target
//! per job, each writing its own rows of distances and closer masks), then the block's distances are written
//! into `by_cell` in parallel by chunks of cells. Every entry is computed by one search of one target, so the
//! tables are the same on any number of threads. [`crate::limits::table_bytes`] is what they hold.

use rayon::prelude::*;

use crate::grid::{Grid, PIBT_DIRS};
use crate::limits::{self, TABLE_BLOCK};

/// Distance of an unreachable or non-traversable cell.
pub const INF: u16 = u16::MAX;

/// The longest path the tables hold: every finite distance is at most this ([`crate::floor::Floor::new`]
/// refuses floors with longer paths from a target).
pub const MAX_DIST: u16 = u16::MAX - 1;

/// Tables of fewer entries (cells times targets) are built on one thread: a pool would cost more than it saves.
const PARALLEL_FROM: usize = 1 << 20;

/// Cells per job when a block of distances is written into `by_cell`.
const CELL_CHUNK: usize = 256;

/// Distance tables of one floor (see the module docs for the layouts).
#[derive(Debug)]
pub struct DistTables {
    n_cells: usize,
    half: usize,
    n_targets: usize,
    by_cell: Vec<u16>,
    closer: Vec<u8>,
    /// The traversable-neighbour mask of every cell.
    trav_mask: Vec<u8>,
}

/// Breadth-first distances from `source` over the traversable cells of `grid`.
pub fn bfs(grid: &Grid, source: u32, out: &mut [u16]) {
    out.fill(INF);
    let mut queue = std::collections::VecDeque::with_capacity(grid.len());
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

/// The cell offsets of the moves in [`PIBT_DIRS`] order, wrapping (west -1, east +1, south +cols, north -cols).
fn move_offsets(grid: &Grid) -> [u32; 4] {
    let cols = grid.cols() as u32;
    [u32::MAX, 1, cols, cols.wrapping_neg()]
}

/// The traversable-neighbour mask of every cell of `grid` (bits in [`PIBT_DIRS`] order).
fn trav_masks(grid: &Grid) -> Vec<u8> {
    (0..grid.len() as u32)
        .map(|v| {
            PIBT_DIRS.iter().enumerate().fold(0u8, |m, (bit, &d)| {
                let open = grid.step(v, d).is_some_and(|n| grid.is_traversable(n));
                m | (u8::from(open) << bit)
            })
        })
        .collect()
}

/// The distances from `source` (a traversable cell) into `row`, by breadth-first search over the traversable
/// neighbours of `trav`; `queue` is scratch.
fn search(trav: &[u8], offsets: &[u32; 4], source: u32, row: &mut [u16], queue: &mut Vec<u32>) {
    row.fill(INF);
    queue.clear();
    row[source as usize] = 0;
    queue.push(source);
    let mut head = 0;
    while let Some(&v) = queue.get(head) {
        head += 1;
        let d = row[v as usize] + 1;
        let mut m = trav[v as usize];
        while m != 0 {
            let n = v.wrapping_add(offsets[m.trailing_zeros() as usize]);
            m &= m - 1;
            if row[n as usize] == INF {
                row[n as usize] = d;
                queue.push(n);
            }
        }
    }
}

/// The closer-neighbour masks of one target, from its distances `row`, into its half-byte row `out` (zeroed).
fn closer_masks(trav: &[u8], offsets: &[u32; 4], row: &[u16], out: &mut [u8]) {
    for (v, &d) in row.iter().enumerate() {
        if d == INF {
            continue;
        }
        let mut m = 0u8;
        for (bit, &o) in offsets.iter().enumerate() {
            // a non-traversable or off-grid neighbour is never closer
            if trav[v] & (1 << bit) != 0 && row[(v as u32).wrapping_add(o) as usize] < d {
                m |= 1 << bit;
            }
        }
        out[v / 2] |= m << ((v & 1) * 4);
    }
}

/// Writes the distances of a block of targets (`rows`: `n_targets_block` rows of `n_cells`, for targets `t0..`)
/// into the `by_cell` rows of the cells from `v0` on (`chunk`, whole rows of `n_targets`).
fn transpose(
    rows: &[u16],
    n_cells: usize,
    t0: usize,
    v0: usize,
    chunk: &mut [u16],
    n_targets: usize,
) {
    let n_block = rows.len() / n_cells;
    for (k, cell_row) in chunk.chunks_exact_mut(n_targets).enumerate() {
        let v = v0 + k;
        for (j, d) in cell_row[t0..t0 + n_block].iter_mut().enumerate() {
            *d = rows[j * n_cells + v];
        }
    }
}

impl DistTables {
    /// Builds all tables of a floor's `grid` and `targets` in the calling thread (one BFS per target; see
    /// [`crate::floor::Floor::targets`]). No path from a target may be longer than [`MAX_DIST`].
    pub fn build(grid: &Grid, targets: &[u32]) -> Self {
        Self::build_on(grid, targets, false)
    }

    /// [`DistTables::build`] with `n_threads` threads (`None`: all cores): in the calling thread for 1 thread or
    /// small tables, in the current rayon pool when called from one of its workers, else in a local pool. The
    /// same tables whatever the threads.
    pub fn build_with(grid: &Grid, targets: &[u32], n_threads: Option<usize>) -> Self {
        let threads = limits::resolve_threads(n_threads);
        if threads == 1 || grid.len().saturating_mul(targets.len()) < PARALLEL_FROM {
            return Self::build_on(grid, targets, false);
        }
        if rayon::current_thread_index().is_some() {
            return Self::build_on(grid, targets, true);
        }
        match rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("tmo-tables-{i}"))
            .build()
        {
            Ok(pool) => pool.install(|| Self::build_on(grid, targets, true)),
            // no threads to be had: the same tables on this one
            Err(_) => Self::build_on(grid, targets, false),
        }
    }

    /// The build, with rayon's parallel iterators of the current pool if `par`.
    fn build_on(grid: &Grid, targets: &[u32], par: bool) -> Self {
        let n_cells = grid.len();
        let n_targets = targets.len();
        let half = n_cells.div_ceil(2);
        let trav_mask = trav_masks(grid);
        let offsets = move_offsets(grid);
        // every entry is written below, so zeroed memory (fresh pages) will do
        let mut by_cell = vec![0u16; n_cells * n_targets];
        let mut closer = vec![0u8; half * n_targets];
        let mut block = vec![INF; n_cells * TABLE_BLOCK.min(n_targets)];
        let trav = &trav_mask[..];
        let search_one =
            |queue: &mut Vec<u32>, ((row, out), &t): ((&mut [u16], &mut [u8]), &u32)| {
                search(trav, &offsets, t, row, queue);
                closer_masks(trav, &offsets, row, out);
            };
        for (b, closer_block) in closer.chunks_mut(TABLE_BLOCK * half).enumerate() {
            let t0 = b * TABLE_BLOCK;
            let ts = &targets[t0..(t0 + TABLE_BLOCK).min(n_targets)];
            let rows = &mut block[..ts.len() * n_cells];
            if par {
                rows.par_chunks_mut(n_cells)
                    .zip(closer_block.par_chunks_mut(half))
                    .zip(ts.par_iter())
                    .for_each_init(Vec::new, search_one);
                let rows = &*rows;
                by_cell
                    .par_chunks_mut(CELL_CHUNK * n_targets)
                    .enumerate()
                    .for_each(|(c, chunk)| {
                        transpose(rows, n_cells, t0, c * CELL_CHUNK, chunk, n_targets)
                    });
            } else {
                let mut queue = Vec::new();
                for job in rows
                    .chunks_mut(n_cells)
                    .zip(closer_block.chunks_mut(half))
                    .zip(ts)
                {
                    search_one(&mut queue, job);
                }
                for (c, chunk) in by_cell.chunks_mut(CELL_CHUNK * n_targets).enumerate() {
                    transpose(rows, n_cells, t0, c * CELL_CHUNK, chunk, n_targets);
                }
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
        self.trav_mask[cell as usize]
    }

    /// The traversable-neighbour masks of all cells, indexed by cell.
    pub fn trav_masks(&self) -> &[u8] {
        &self.trav_mask
    }

    /// Bytes held by the tables ([`crate::limits::table_bytes`] of the floor's cells and targets).
    pub fn memory_bytes(&self) -> usize {
        self.by_cell.len() * 2 + self.closer.len() + self.trav_mask.len()
    }
}

#[cfg(test)]
mod tests {
    use crate::floor::Floor;
    use crate::generator::study_floor;

    use super::*;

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

    /// The tables as the first version of tmo built them: one `bfs` per target, cell by cell.
    fn reference(grid: &Grid, targets: &[u32]) -> (Vec<u16>, Vec<u8>) {
        let (n, nt) = (grid.len(), targets.len());
        let half = n.div_ceil(2);
        let mut by_cell = vec![INF; n * nt];
        let mut closer = vec![0u8; half * nt];
        let mut row = vec![INF; n];
        for (t, &target) in targets.iter().enumerate() {
            bfs(grid, target, &mut row);
            for (v, &d) in row.iter().enumerate() {
                by_cell[v * nt + t] = d;
                if d == INF {
                    continue;
                }
                let mut m = 0u8;
                for (bit, &dir) in PIBT_DIRS.iter().enumerate() {
                    if grid
                        .step(v as u32, dir)
                        .is_some_and(|n| row[n as usize] < d)
                    {
                        m |= 1 << bit;
                    }
                }
                closer[t * half + v / 2] |= m << ((v & 1) * 4);
            }
        }
        (by_cell, closer)
    }

    #[test]
    fn every_build_gives_the_reference_tables() {
        // setup 1's floor is past PARALLEL_FROM entries, so the threaded builds run in parallel
        let f = study_floor(1).unwrap();
        let (grid, targets) = (f.grid(), f.targets());
        assert!(grid.len() * targets.len() >= PARALLEL_FROM);
        let (by_cell, closer) = reference(grid, targets);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        for t in [
            DistTables::build(grid, targets),
            DistTables::build_with(grid, targets, Some(4)),
            DistTables::build_with(grid, targets, None),
            pool.install(|| DistTables::build_with(grid, targets, Some(3))),
        ] {
            assert!(t.by_cell == by_cell, "distances differ");
            assert!(t.closer == closer, "closer masks differ");
            assert_eq!(
                t.memory_bytes() as u64,
                limits::table_bytes(grid.len(), targets.len())
            );
        }
    }
}
