//! A sortation floor: a [`Grid`] plus its chutes, their endpoints, the workstations and the targets robots head to.
//!
//! Chutes are the `@` cells in ascending id order (chute index i = position in that list); the endpoints of a chute
//! are its `e` 4-neighbours in east, north, west, south order; workstations are the `w` cells in ascending id order.
//! *Targets* are the cells robots are sent to: all workstations (target indices `0..W`), then every endpoint of some
//! chute in ascending cell id. Distance tables are built on first use and shared read-only afterwards.

use crate::limits;
use std::collections::VecDeque;
use std::sync::OnceLock;

use crate::dist::{DistTables, MAX_DIST};
use crate::error::{Error, Result};
pub use crate::grid::NONE;
use crate::grid::{CellKind, Grid, ENDPOINT_DIRS};

/// A validated sortation floor.
#[derive(Debug)]
pub struct Floor {
    name: String,
    grid: Grid,
    chutes: Vec<u32>,
    chute_endpoint_start: Vec<u32>,
    chute_endpoints: Vec<u32>,
    workstations: Vec<u32>,
    targets: Vec<u32>,
    target_of_cell: Vec<u32>,
    traversable: Vec<u32>,
    tables: OnceLock<DistTables>,
}

impl Floor {
    /// Validates a grid as a sortation floor.
    ///
    /// Errors: no workstation, no chute, a chute without endpoint, traversable cells that cannot all reach each
    /// other (then some target would be unreachable from some cell), a path from a target longer than
    /// [`MAX_DIST`] steps, or tables past the memory budget ([`limits::memory_budget`]; the need is computed from
    /// the numbers of cells and targets before anything per cell is allocated).
    pub fn new(name: impl Into<String>, grid: Grid) -> Result<Self> {
        Floor::new_within(name, grid, limits::memory_budget()?)
    }

    /// [`Floor::new`] with the memory budget `budget` (bytes) instead of the process's.
    pub fn new_within(name: impl Into<String>, grid: Grid, budget: u64) -> Result<Self> {
        let mut chutes = Vec::new();
        let mut workstations = Vec::new();
        for (id, &k) in grid.cells().iter().enumerate() {
            match k {
                CellKind::Chute => chutes.push(id as u32),
                CellKind::Workstation => workstations.push(id as u32),
                _ => {}
            }
        }
        if workstations.is_empty() {
            return Err(Error::NoWorkstations);
        }
        if chutes.is_empty() {
            return Err(Error::NoChutes);
        }
        let (chute_endpoint_start, chute_endpoints) = endpoints_of_chutes(&grid, &chutes)?;
        let is_endpoint = |id: u32| {
            grid.kind(id) == CellKind::Endpoint
                && ENDPOINT_DIRS.iter().any(|&d| {
                    grid.step(id, d)
                        .is_some_and(|n| grid.kind(n) == CellKind::Chute)
                })
        };
        let n_endpoints = (0..grid.len() as u32).filter(|&id| is_endpoint(id)).count();
        let n_targets = workstations.len() + n_endpoints;
        let threads = limits::resolve_threads(None);
        limits::check_memory_within(
            "the distance tables of this floor",
            limits::floor_bytes(grid.len()).saturating_add(limits::table_build_bytes(
                grid.len(),
                n_targets,
                threads,
            )),
            budget,
            "use a smaller floor, or fewer chutes and workstations",
        )?;
        let mut targets = workstations.clone();
        targets.extend((0..grid.len() as u32).filter(|&id| is_endpoint(id)));
        let mut target_of_cell = vec![NONE; grid.len()];
        for (t, &cell) in targets.iter().enumerate() {
            target_of_cell[cell as usize] = t as u32;
        }
        let traversable: Vec<u32> = (0..grid.len() as u32)
            .filter(|&id| grid.is_traversable(id))
            .collect();
        check_connected_and_short(&grid, &traversable, &targets)?;
        Ok(Floor {
            name: name.into(),
            grid,
            chutes,
            chute_endpoint_start,
            chute_endpoints,
            workstations,
            targets,
            target_of_cell,
            traversable,
            tables: OnceLock::new(),
        })
    }

    /// Parses and validates a floor from row strings.
    pub fn from_rows<S: AsRef<str>>(name: impl Into<String>, rows: &[S]) -> Result<Self> {
        Floor::new(name, Grid::from_rows(rows)?)
    }

    /// The floor's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Rows of the grid.
    pub fn rows(&self) -> usize {
        self.grid.rows()
    }

    /// Columns of the grid.
    pub fn cols(&self) -> usize {
        self.grid.cols()
    }

    /// Chute cell ids in chute-index order.
    pub fn chutes(&self) -> &[u32] {
        &self.chutes
    }

    /// Number of chutes M.
    pub fn n_chutes(&self) -> usize {
        self.chutes.len()
    }

    /// Endpoint cell ids of chute `i` (east, north, west, south order).
    pub fn endpoints_of(&self, chute: usize) -> &[u32] {
        let a = self.chute_endpoint_start[chute] as usize;
        let b = self.chute_endpoint_start[chute + 1] as usize;
        &self.chute_endpoints[a..b]
    }

    /// Chute index of a cell id, if it is a chute.
    pub fn chute_index(&self, cell: u32) -> Option<usize> {
        self.chutes.binary_search(&cell).ok()
    }

    /// Workstation cell ids in ascending order.
    pub fn workstations(&self) -> &[u32] {
        &self.workstations
    }

    /// Target cells: workstations first, then chute endpoints in ascending id.
    pub fn targets(&self) -> &[u32] {
        &self.targets
    }

    /// Target index of a cell, or [`NONE`].
    pub fn target_of_cell(&self, cell: u32) -> u32 {
        self.target_of_cell[cell as usize]
    }

    /// Traversable cell ids in ascending order.
    pub fn traversable(&self) -> &[u32] {
        &self.traversable
    }

    /// Whether the floor is compact (at most [`crate::grid::COMPACT_CELLS`] cells): its planner uses `u16` cell
    /// ids.
    pub fn is_compact(&self) -> bool {
        crate::grid::is_compact(self.grid.len())
    }

    /// Distance tables from every target, built on first call (thread-safe) on every core and shared afterwards
    /// ([`Floor::tables_with`] with `None`).
    pub fn tables(&self) -> &DistTables {
        self.tables_with(None)
    }

    /// Distance tables from every target, built on first call with `n_threads` threads (`None`: all cores; 1: in
    /// the calling thread; called from a worker of a rayon pool, in that pool) and shared afterwards. The tables
    /// are the same whatever the number of threads.
    pub fn tables_with(&self, n_threads: Option<usize>) -> &DistTables {
        self.tables
            .get_or_init(|| DistTables::build_with(&self.grid, &self.targets, n_threads))
    }

    /// Bytes the distance tables hold once built ([`limits::table_bytes`]; nothing is built).
    pub fn table_bytes(&self) -> u64 {
        limits::table_bytes(self.grid.len(), self.targets.len())
    }

    /// Euclidean `(row, col)` coordinates of a cell as floats.
    pub fn position(&self, cell: u32) -> (f64, f64) {
        let (r, c) = self.grid.coords(cell);
        (r as f64, c as f64)
    }
}

/// The endpoints of every chute (east, north, west, south), as start offsets and one list.
fn endpoints_of_chutes(grid: &Grid, chutes: &[u32]) -> Result<(Vec<u32>, Vec<u32>)> {
    let mut start = Vec::with_capacity(chutes.len() + 1);
    let mut endpoints = Vec::new();
    for (i, &c) in chutes.iter().enumerate() {
        start.push(endpoints.len() as u32);
        let before = endpoints.len();
        for d in ENDPOINT_DIRS {
            if let Some(n) = grid.step(c, d) {
                if grid.kind(n) == CellKind::Endpoint {
                    endpoints.push(n);
                }
            }
        }
        if endpoints.len() == before {
            let (row, col) = grid.coords(c);
            return Err(Error::ChuteWithoutEndpoint {
                chute: i,
                cell: c,
                row,
                col,
            });
        }
    }
    start.push(endpoints.len() as u32);
    Ok((start, endpoints))
}

/// Breadth-first path lengths from `source` over the traversable cells (`u32::MAX` where unreached); returns
/// them and the largest.
fn bfs_lengths(grid: &Grid, source: u32) -> (Vec<u32>, u32) {
    let mut dist = vec![u32::MAX; grid.len()];
    let mut queue = VecDeque::from([source]);
    dist[source as usize] = 0;
    let mut far = 0;
    while let Some(v) = queue.pop_front() {
        let d = dist[v as usize] + 1;
        for n in grid.neighbors(v) {
            if dist[n as usize] == u32::MAX {
                dist[n as usize] = d;
                far = d;
                queue.push_back(n);
            }
        }
    }
    (dist, far)
}

/// Checks that every traversable cell reaches every other, and that no path from a target is longer than
/// [`MAX_DIST`] steps (the distance tables hold `u16`). Every path length is at most twice the largest from the
/// first traversable cell, so only floors where that bound is past [`MAX_DIST`] search from every target.
fn check_connected_and_short(grid: &Grid, traversable: &[u32], targets: &[u32]) -> Result<()> {
    let Some(&start) = traversable.first() else {
        return Ok(());
    };
    let (dist, far) = bfs_lengths(grid, start);
    if let Some(&cell) = traversable.iter().find(|&&c| dist[c as usize] == u32::MAX) {
        let (row, col) = grid.coords(cell);
        return Err(Error::Disconnected {
            cell,
            row,
            col,
            other: start,
        });
    }
    drop(dist);
    if far.saturating_mul(2) <= MAX_DIST as u32 {
        return Ok(());
    }
    for &t in targets {
        let (_, steps) = bfs_lengths(grid, t);
        if steps > MAX_DIST as u32 {
            let (row, col) = grid.coords(t);
            return Err(Error::PathsTooLong {
                cell: t,
                row,
                col,
                steps: steps as usize,
                max: MAX_DIST as usize,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: [&str; 5] = ["w....", ".e.e.", "e@e@e", ".e.e.", "....w"];

    #[test]
    fn chutes_endpoints_targets() {
        let f = Floor::from_rows("small", &SMALL).unwrap();
        assert_eq!(f.chutes(), &[11, 13]);
        // chute 11 at (2,1): east 12, north 6, west 10, south 16
        assert_eq!(f.endpoints_of(0), &[12, 6, 10, 16]);
        assert_eq!(f.endpoints_of(1), &[14, 8, 12, 18]);
        assert_eq!(f.workstations(), &[0, 24]);
        assert_eq!(f.targets(), &[0, 24, 6, 8, 10, 12, 14, 16, 18]);
        assert_eq!(f.target_of_cell(12), 5);
        assert_eq!(f.chute_index(13), Some(1));
    }

    #[test]
    fn invalid_floors() {
        assert!(matches!(
            Floor::from_rows("x", &["..@e", "...."]),
            Err(Error::NoWorkstations)
        ));
        assert!(matches!(
            Floor::from_rows("x", &["w..e", "...."]),
            Err(Error::NoChutes)
        ));
        assert!(matches!(
            Floor::from_rows("x", &["w.@.", "...e"]),
            Err(Error::ChuteWithoutEndpoint {
                chute: 0,
                cell: 2,
                ..
            })
        ));
        assert!(matches!(
            Floor::from_rows("x", &["w.T.", "eTT.", "@..."]),
            Err(Error::Disconnected { .. })
        ));
    }
}
