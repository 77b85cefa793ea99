//! The grid of a sortation floor: cell kinds, cell ids and the 4-connected moves.
//!
//! Cell id = `row * cols + col`, row 0 first (the study's convention).

use crate::error::{Error, Result};

/// Marker for "no such index" in compact tables.
pub const NONE: u32 = u32::MAX;

/// Largest number of cells a floor may have: cell ids are `u32`, and the two largest values are markers ([`NONE`]
/// and the planner's). The memory budget ([`crate::limits`]) refuses much smaller floors first.
pub const MAX_CELLS: usize = u32::MAX as usize - 1;

/// Largest number of cells of a *compact* floor, whose cell ids fit in `u16` (the two largest values being
/// markers): the planner and its tables use `u16` cell ids on these floors (all of the study's), `u32` beyond
/// (see [`crate::pibt`]).
pub const COMPACT_CELLS: usize = 65_534;

/// Whether a floor of `n_cells` cells is compact (at most [`COMPACT_CELLS`] cells).
pub fn is_compact(n_cells: usize) -> bool {
    n_cells <= COMPACT_CELLS
}

/// What a cell of the floor is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellKind {
    /// `.`: free floor.
    Floor,
    /// `e`: a drop-off cell beside one or more chutes.
    Endpoint,
    /// `w`: a workstation where robots pick up packages.
    Workstation,
    /// `@`: a chute (not traversable).
    Chute,
    /// `T`: an obstacle (not traversable).
    Obstacle,
}

impl CellKind {
    /// Parses one layout character.
    pub fn from_char(ch: char) -> Option<Self> {
        Some(match ch {
            '.' => CellKind::Floor,
            'e' => CellKind::Endpoint,
            'w' => CellKind::Workstation,
            '@' => CellKind::Chute,
            'T' => CellKind::Obstacle,
            _ => return None,
        })
    }

    /// The layout character of this kind.
    pub fn to_char(self) -> char {
        match self {
            CellKind::Floor => '.',
            CellKind::Endpoint => 'e',
            CellKind::Workstation => 'w',
            CellKind::Chute => '@',
            CellKind::Obstacle => 'T',
        }
    }

    /// Whether robots may stand on this kind of cell.
    pub fn is_traversable(self) -> bool {
        matches!(
            self,
            CellKind::Floor | CellKind::Endpoint | CellKind::Workstation
        )
    }
}

/// A move direction on the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dir {
    /// col - 1
    West,
    /// col + 1
    East,
    /// row + 1
    South,
    /// row - 1
    North,
}

/// The order in which PIBT lists a robot's neighbours (the study simulator's order).
pub const PIBT_DIRS: [Dir; 4] = [Dir::West, Dir::East, Dir::South, Dir::North];
/// The order in which a chute's endpoints are listed (the study's convention).
pub const ENDPOINT_DIRS: [Dir; 4] = [Dir::East, Dir::North, Dir::West, Dir::South];

/// A rectangular grid of cells.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grid {
    rows: usize,
    cols: usize,
    cells: Vec<CellKind>,
}

impl Grid {
    /// Parses a layout given as row strings.
    ///
    /// ```
    /// let g = tmo_core::Grid::from_rows(&["w.e", ".e@"]).unwrap();
    /// assert_eq!((g.rows(), g.cols()), (2, 3));
    /// ```
    pub fn from_rows<S: AsRef<str>>(rows: &[S]) -> Result<Self> {
        let first = rows
            .first()
            .map(|r| r.as_ref().chars().count())
            .unwrap_or(0);
        if first == 0 {
            return Err(Error::EmptyFloor);
        }
        let n = rows.len().saturating_mul(first);
        if n > MAX_CELLS {
            return Err(Error::FloorTooLarge {
                rows: rows.len(),
                cols: first,
                max: MAX_CELLS,
            });
        }
        let mut cells = Vec::with_capacity(n);
        for (r, row) in rows.iter().enumerate() {
            let row = row.as_ref();
            let len = row.chars().count();
            if len != first {
                return Err(Error::RaggedRow {
                    row: r,
                    len,
                    expected: first,
                });
            }
            for (c, ch) in row.chars().enumerate() {
                let kind =
                    CellKind::from_char(ch).ok_or(Error::UnknownCell { ch, row: r, col: c })?;
                cells.push(kind);
            }
        }
        Ok(Grid {
            rows: rows.len(),
            cols: first,
            cells,
        })
    }

    /// Builds a grid from kinds in row-major order (`cells.len() == rows * cols`).
    pub fn from_cells(rows: usize, cols: usize, cells: Vec<CellKind>) -> Result<Self> {
        if rows == 0 || cols == 0 {
            return Err(Error::EmptyFloor);
        }
        if rows.checked_mul(cols).is_none_or(|n| n > MAX_CELLS) {
            return Err(Error::FloorTooLarge {
                rows,
                cols,
                max: MAX_CELLS,
            });
        }
        if cells.len() != rows * cols {
            return Err(Error::Internal(format!(
                "{} cells for a {rows}x{cols} grid",
                cells.len()
            )));
        }
        Ok(Grid { rows, cols, cells })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of cells (`rows * cols`).
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The kind of cell `id`.
    pub fn kind(&self, id: u32) -> CellKind {
        self.cells[id as usize]
    }

    /// All kinds in row-major order.
    pub fn cells(&self) -> &[CellKind] {
        &self.cells
    }

    /// `(row, col)` of a cell id.
    pub fn coords(&self, id: u32) -> (usize, usize) {
        (id as usize / self.cols, id as usize % self.cols)
    }

    /// Whether a robot may stand on `id`.
    pub fn is_traversable(&self, id: u32) -> bool {
        self.cells[id as usize].is_traversable()
    }

    /// The neighbour of `id` in direction `d`, if it is inside the grid.
    pub fn step(&self, id: u32, d: Dir) -> Option<u32> {
        let (r, c) = self.coords(id);
        let cols = self.cols as u32;
        match d {
            Dir::West if c > 0 => Some(id - 1),
            Dir::East if c + 1 < self.cols => Some(id + 1),
            Dir::South if r + 1 < self.rows => Some(id + cols),
            Dir::North if r > 0 => Some(id - cols),
            _ => None,
        }
    }

    /// Traversable neighbours of `id` in PIBT order (west, east, south, north).
    pub fn neighbors(&self, id: u32) -> impl Iterator<Item = u32> + '_ {
        PIBT_DIRS
            .iter()
            .filter_map(move |&d| self.step(id, d))
            .filter(|&n| self.is_traversable(n))
    }

    /// Whether `a` and `b` are equal or 4-adjacent.
    pub fn adjacent_or_same(&self, a: u32, b: u32) -> bool {
        let (ra, ca) = self.coords(a);
        let (rb, cb) = self.coords(b);
        ra.abs_diff(rb) + ca.abs_diff(cb) <= 1
    }

    /// The layout as row strings.
    pub fn to_rows(&self) -> Vec<String> {
        self.cells
            .chunks(self.cols)
            .map(|row| row.iter().map(|k| k.to_char()).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_render_roundtrip() {
        let rows = ["w.e@", "T..e"];
        let g = Grid::from_rows(&rows).unwrap();
        assert_eq!(g.to_rows(), rows);
        assert_eq!(g.kind(3), CellKind::Chute);
        assert_eq!(g.coords(6), (1, 2));
    }

    #[test]
    fn errors_name_the_cell() {
        let e = Grid::from_rows(&["..", ".x"]).unwrap_err();
        assert!(
            matches!(
                e,
                Error::UnknownCell {
                    ch: 'x',
                    row: 1,
                    col: 1
                }
            ),
            "{e}"
        );
        let e = Grid::from_rows(&["...", ".."]).unwrap_err();
        assert!(matches!(
            e,
            Error::RaggedRow {
                row: 1,
                len: 2,
                expected: 3
            }
        ));
        assert!(matches!(
            Grid::from_rows::<&str>(&[]),
            Err(Error::EmptyFloor)
        ));
    }

    #[test]
    fn neighbours_in_pibt_order_and_inside_grid() {
        let g = Grid::from_rows(&["...", "...", "..."]).unwrap();
        assert_eq!(g.neighbors(4).collect::<Vec<_>>(), vec![3, 5, 7, 1]);
        assert_eq!(g.neighbors(0).collect::<Vec<_>>(), vec![1, 3]);
        assert_eq!(g.step(2, Dir::East), None);
        assert!(g.adjacent_or_same(2, 5) && !g.adjacent_or_same(2, 3));
    }
}
