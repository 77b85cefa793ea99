//! A parametric generator of sortation floors, which reproduces the study's four floors cell for cell.
//!
//! The pattern: `corner x corner` obstacle blocks in the four corners; workstations every
//! `ws_spacing` cells along the bottom row and the left column starting at `ws_offset`, and at the 180-degree
//! rotations of those positions on the top row and the right column; a rectangular block of chutes whose first chute
//! is at (`margin`, `margin`), spaced `pitch` cells apart (2 = dense, 3 = sparse) and filling the floor up to
//! `margin` cells from the far edges unless counts are given; every 4-neighbour of a chute is an endpoint.

use crate::error::{Error, Result};
use crate::floor::Floor;
use crate::grid::{CellKind, Grid, ENDPOINT_DIRS, MAX_CELLS};
use crate::limits;

/// Parameters of a generated sortation floor. [`SortationSpec::new`] gives the study's conventions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SortationSpec {
    /// Floor name.
    pub name: String,
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// Distance between neighbouring chutes (>= 2).
    pub pitch: usize,
    /// Row and column of the first chute, and the free margin kept at the far edges.
    pub margin: usize,
    /// Rows of chutes (`None`: as many as fit).
    pub chute_rows: Option<usize>,
    /// Columns of chutes (`None`: as many as fit).
    pub chute_cols: Option<usize>,
    /// Side of the obstacle blocks in the corners (0 = none).
    pub corner: usize,
    /// Position of the first workstation along the bottom row and the left column.
    pub ws_offset: usize,
    /// Spacing of workstations along the sides.
    pub ws_spacing: usize,
}

impl SortationSpec {
    /// The study's conventions (margin 6, corner 4, workstations from 5 every 6) for a `rows x cols` floor.
    pub fn new(name: impl Into<String>, rows: usize, cols: usize, pitch: usize) -> Self {
        SortationSpec {
            name: name.into(),
            rows,
            cols,
            pitch,
            margin: 6,
            chute_rows: None,
            chute_cols: None,
            corner: 4,
            ws_offset: 5,
            ws_spacing: 6,
        }
    }

    fn bad(&self, name: &'static str, value: usize, fix: &str) -> Error {
        Error::BadParameter {
            name,
            value: value.to_string(),
            fix: format!("{fix} (floor {})", self.name),
        }
    }

    /// Generates the floor's grid.
    pub fn grid(&self) -> Result<Grid> {
        let (n_r, n_c) = self.check()?;
        let mut cells = vec![CellKind::Floor; self.rows * self.cols];
        self.place_corners(&mut cells);
        self.place_workstations(&mut cells);
        let chutes = self.place_chutes(&mut cells, n_r, n_c);
        place_endpoints(&mut cells, self.rows, self.cols, &chutes)?;
        Grid::from_cells(self.rows, self.cols, cells)
    }

    /// Checks the parameters; returns the numbers of chute rows and columns.
    fn check(&self) -> Result<(usize, usize)> {
        let (rows, cols) = (self.rows, self.cols);
        // the size first: every later bound is then small, and nothing is allocated for absurd sizes
        if rows == 0 || cols == 0 {
            return Err(self.bad(
                if rows == 0 { "rows" } else { "cols" },
                0,
                "a floor needs at least 1 row and 1 column",
            ));
        }
        if rows.checked_mul(cols).is_none_or(|n| n > MAX_CELLS) {
            return Err(Error::FloorTooLarge {
                rows,
                cols,
                max: MAX_CELLS,
            });
        }
        limits::check_memory(
            "the cells of this floor",
            limits::floor_bytes(rows * cols),
            "generate a smaller floor",
        )?;
        let short = rows.min(cols);
        if self.pitch < 2 {
            return Err(self.bad("pitch", self.pitch, "chutes need a pitch of at least 2"));
        }
        if self.ws_spacing == 0 {
            return Err(self.bad("ws_spacing", 0, "use a workstation spacing of at least 1"));
        }
        if self.margin == 0 || self.margin > (short - 1) / 2 {
            return Err(self.bad(
                "margin",
                self.margin,
                "need 1 <= margin and 2 * margin + 1 <= rows, cols",
            ));
        }
        if self.corner >= short.div_ceil(2) {
            return Err(self.bad(
                "corner",
                self.corner,
                "corner blocks must leave the sides free",
            ));
        }
        if self.ws_offset < self.corner {
            let fix = format!(
                "workstations would fall inside the {0}x{0} corner blocks; use ws_offset >= corner",
                self.corner
            );
            return Err(self.bad("ws_offset", self.ws_offset, &fix));
        }
        self.check_chute_block()
    }

    /// Checks that the block of chutes fits; returns its numbers of rows and columns.
    fn check_chute_block(&self) -> Result<(usize, usize)> {
        let fit = |n: usize| (n - 1 - 2 * self.margin) / self.pitch + 1;
        // row (or column) just after the last chute, if it exists without overflow
        let after_last = |count: usize| {
            count
                .checked_sub(1)
                .and_then(|k| k.checked_mul(self.pitch))
                .and_then(|x| x.checked_add(self.margin + 1))
        };
        let n_r = self.chute_rows.unwrap_or_else(|| fit(self.rows));
        let n_c = self.chute_cols.unwrap_or_else(|| fit(self.cols));
        if after_last(n_r).is_none_or(|r| r >= self.rows) {
            return Err(self.bad(
                "chute_rows",
                n_r,
                "the chute rows must fit inside the floor with a free row after them",
            ));
        }
        if after_last(n_c).is_none_or(|c| c >= self.cols) {
            return Err(self.bad(
                "chute_cols",
                n_c,
                "the chute columns must fit inside the floor with a free column after them",
            ));
        }
        Ok((n_r, n_c))
    }

    /// The `corner x corner` obstacle blocks in the four corners.
    fn place_corners(&self, cells: &mut [CellKind]) {
        let (rows, cols) = (self.rows, self.cols);
        for r in 0..self.corner {
            for c in 0..self.corner {
                for (rr, cc) in [
                    (r, c),
                    (r, cols - 1 - c),
                    (rows - 1 - r, c),
                    (rows - 1 - r, cols - 1 - c),
                ] {
                    cells[rr * cols + cc] = CellKind::Obstacle;
                }
            }
        }
    }

    /// Workstations along the bottom row and the left column, and at their 180-degree rotations.
    fn place_workstations(&self, cells: &mut [CellKind]) {
        let (rows, cols) = (self.rows, self.cols);
        let at = |r: usize, c: usize| r * cols + c;
        for c in (self.ws_offset..cols.saturating_sub(self.corner)).step_by(self.ws_spacing) {
            cells[at(rows - 1, c)] = CellKind::Workstation;
            cells[at(0, cols - 1 - c)] = CellKind::Workstation;
        }
        for r in (self.ws_offset..rows.saturating_sub(self.corner)).step_by(self.ws_spacing) {
            cells[at(r, 0)] = CellKind::Workstation;
            cells[at(rows - 1 - r, cols - 1)] = CellKind::Workstation;
        }
    }

    /// The `n_r x n_c` block of chutes; returns their cell ids.
    fn place_chutes(&self, cells: &mut [CellKind], n_r: usize, n_c: usize) -> Vec<u32> {
        let mut chutes = Vec::with_capacity(n_r * n_c);
        for i in 0..n_r {
            for j in 0..n_c {
                let (r, c) = (self.margin + i * self.pitch, self.margin + j * self.pitch);
                cells[r * self.cols + c] = CellKind::Chute;
                chutes.push((r * self.cols + c) as u32);
            }
        }
        chutes
    }

    /// Generates and validates the floor.
    pub fn floor(&self) -> Result<Floor> {
        Floor::new(self.name.clone(), self.grid()?)
    }
}

/// Makes every free 4-neighbour of a chute an endpoint.
fn place_endpoints(cells: &mut [CellKind], rows: usize, cols: usize, chutes: &[u32]) -> Result<()> {
    let grid = Grid::from_cells(rows, cols, cells.to_vec())?;
    for &ch in chutes {
        for d in ENDPOINT_DIRS {
            if let Some(n) = grid.step(ch, d) {
                if cells[n as usize] == CellKind::Floor {
                    cells[n as usize] = CellKind::Endpoint;
                }
            }
        }
    }
    Ok(())
}

/// The spec of the study's floor for setup `k` (1..=4).
pub fn study_spec(k: usize) -> Result<SortationSpec> {
    Ok(match k {
        1 => SortationSpec::new("sortation_33_57", 33, 57, 2),
        2 => SortationSpec::new("sortation_33_57_105-chutes", 33, 57, 3),
        3 => SortationSpec::new("sortation_50_86", 50, 86, 2),
        4 => SortationSpec::new("sortation_50_86-325-chutes", 50, 86, 3),
        _ => return Err(Error::UnknownSetup(k)),
    })
}

/// The study's floor for setup `k` (1..=4).
pub fn study_floor(k: usize) -> Result<Floor> {
    study_spec(k)?.floor()
}

/// A small dense floor for fast tests and demos: 17 x 23 cells, 40 chutes, 14 workstations.
pub fn small_spec() -> SortationSpec {
    SortationSpec {
        name: "sortation_small".into(),
        rows: 17,
        cols: 23,
        pitch: 2,
        margin: 4,
        chute_rows: None,
        chute_cols: None,
        corner: 2,
        ws_offset: 3,
        ws_spacing: 5,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn study_floors_have_the_published_counts() {
        let expect = [
            (253, 540, 24),
            (105, 420, 24),
            (703, 1462, 40),
            (325, 1300, 40),
        ];
        for (k, (m, e, w)) in (1..=4).zip(expect) {
            let f = study_floor(k).unwrap();
            let n_e = f
                .grid()
                .cells()
                .iter()
                .filter(|&&c| c == CellKind::Endpoint)
                .count();
            assert_eq!(
                (f.n_chutes(), n_e, f.workstations().len()),
                (m, e, w),
                "setup {k}"
            );
        }
    }

    #[test]
    fn small_floor_is_valid() {
        let f = small_spec().floor().unwrap();
        assert_eq!(
            (f.rows(), f.cols(), f.n_chutes(), f.workstations().len()),
            (17, 23, 40, 14)
        );
    }

    #[test]
    fn bad_specs_are_errors() {
        let mut s = small_spec();
        s.pitch = 1;
        assert!(s.floor().is_err());
        let mut s = small_spec();
        s.chute_rows = Some(50);
        assert!(s.floor().is_err());
        let s = SortationSpec::new("tiny", 5, 5, 2);
        assert!(s.floor().is_err());
        let mut s = small_spec();
        s.ws_offset = 0;
        assert!(matches!(
            s.floor(),
            Err(Error::BadParameter {
                name: "ws_offset",
                ..
            })
        ));
    }
}
