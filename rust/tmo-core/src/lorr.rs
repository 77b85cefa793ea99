//! The LoRR reading of a map: the letters of the League of Robot Runners' Start-Kit and its viewer PlanViz, whose
//! chutes are named explicitly because no letter of theirs marks one.
//!
//! | letter | Start-Kit / PlanViz | read as |
//! |---|---|---|
//! | `.` | free space | floor |
//! | `@`, `T` | hard obstacle | an obstacle, or a chute where the chutes name it |
//! | `S` | service point (a "pick up" goal) | a workstation ([`WorkstationLetter::S`], the default) or an endpoint |
//! | `E` | emitter (a "delivery" goal) | an endpoint, or a workstation ([`WorkstationLetter::E`]) |
//!
//! The chutes ([`Chutes`]) are a list of cells (cell id `row * cols + col`, or row and column), or the rule
//! "every obstacle next to an endpoint". Chute indices follow tmo's convention whatever the order of the list:
//! ascending cell id. An obstacle that is not a chute stays an obstacle; an endpoint letter beside no chute is
//! plain traversable floor, as an `e` beside no `@` is in tmo's reading.
//!
//! A map without workstation or endpoint letters (a MovingAI benchmark map, a warehouse without service points)
//! is not a sortation floor: it is refused with a message that says so, rather than read with workstations or
//! endpoints placed by guess. Every error speaks the map's letters (`@`, `T`, `S`, `E`), never tmo's.
//!
//! ```
//! use tmo_core::lorr::{self, Chutes, LorrReading};
//! let rows = ["S....", ".E.E.", "E@E@E", ".E.E.", "....S"];
//! let reading = LorrReading { chutes: Chutes::ObstaclesNextToEndpoints, ..Default::default() };
//! let floor = lorr::from_rows("tiny", &rows, &reading, "tiny").unwrap();
//! assert_eq!(floor.chutes(), &[11, 13]);
//! assert_eq!(floor.grid().to_rows()[2], "e@e@e");
//! ```

use std::path::Path;

use crate::error::{Error, Result};
use crate::floor::Floor;
use crate::grid::{CellKind, Grid, ENDPOINT_DIRS, MAX_CELLS};
use crate::map_io;

/// The name of the chute rule "every obstacle next to an endpoint", as problem files and the command line give it.
pub const OBSTACLES_NEXT_TO_ENDPOINTS: &str = "obstacles-next-to-endpoints";

/// Which of the Start-Kit's two goal letters marks the workstations (the other marks the endpoints).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WorkstationLetter {
    /// `S` cells are workstations and `E` cells endpoints: the Start-Kit's documented roles (a service point is a
    /// pick-up goal, an emitter a delivery goal).
    #[default]
    S,
    /// `E` cells are workstations and `S` cells endpoints: the layout of the Start-Kit's sortation and warehouse
    /// maps, whose emitters line the walls and whose service points surround the obstacles.
    E,
}

impl WorkstationLetter {
    /// The letter of the workstations.
    pub fn workstation(self) -> char {
        match self {
            WorkstationLetter::S => 'S',
            WorkstationLetter::E => 'E',
        }
    }

    /// The letter of the endpoints.
    pub fn endpoint(self) -> char {
        match self {
            WorkstationLetter::S => 'E',
            WorkstationLetter::E => 'S',
        }
    }
}

/// One named chute cell, as a user gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChuteCell {
    /// A cell id, `row * cols + col` (the Start-Kit's linearised location).
    Id(u64),
    /// A row and a column, counted from 0.
    RowCol(u64, u64),
}

/// Which obstacles of a LoRR map are chutes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Chutes {
    /// These cells, each an `@` or `T` beside an endpoint; the order does not matter.
    Listed(Vec<ChuteCell>),
    /// Every `@` or `T` cell with an endpoint among its 4-neighbours ([`OBSTACLES_NEXT_TO_ENDPOINTS`]).
    ObstaclesNextToEndpoints,
}

/// How a map is read the LoRR way: its chutes and the letter of its workstations.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LorrReading {
    /// The chutes.
    pub chutes: Chutes,
    /// The letter of the workstations.
    pub workstations: WorkstationLetter,
}

impl Default for LorrReading {
    /// The rule [`Chutes::ObstaclesNextToEndpoints`] and the workstation letter `S`.
    fn default() -> Self {
        LorrReading {
            chutes: Chutes::ObstaclesNextToEndpoints,
            workstations: WorkstationLetter::S,
        }
    }
}

/// An error about a map read the LoRR way: the source named with its reading.
fn lorr_err(source_name: &str, message: impl Into<String>) -> Error {
    Error::FloorFormat {
        source_name: format!("{source_name} (LoRR reading)"),
        message: message.into(),
    }
}

/// The cell kind of a Start-Kit letter before the chutes are placed, or `None` for a letter it does not know.
fn kind_of(ch: char, letters: WorkstationLetter) -> Option<CellKind> {
    Some(match ch {
        '.' => CellKind::Floor,
        '@' | 'T' => CellKind::Obstacle,
        c if c == letters.workstation() => CellKind::Workstation,
        c if c == letters.endpoint() => CellKind::Endpoint,
        _ => return None,
    })
}

/// The cells of `rows` in the Start-Kit's letters, row-major, and the grid's shape.
fn cells_of<S: AsRef<str>>(
    rows: &[S],
    letters: WorkstationLetter,
    source_name: &str,
) -> Result<(usize, usize, Vec<CellKind>)> {
    let cols = rows.first().map_or(0, |r| r.as_ref().chars().count());
    if cols == 0 {
        return Err(Error::EmptyFloor);
    }
    if rows.len().saturating_mul(cols) > MAX_CELLS {
        return Err(Error::FloorTooLarge {
            rows: rows.len(),
            cols,
            max: MAX_CELLS,
        });
    }
    let mut cells = Vec::with_capacity(rows.len() * cols);
    for (r, row) in rows.iter().enumerate() {
        let row = row.as_ref();
        let len = row.chars().count();
        if len != cols {
            return Err(Error::RaggedRow {
                row: r,
                len,
                expected: cols,
            });
        }
        for (c, ch) in row.chars().enumerate() {
            let kind = kind_of(ch, letters).ok_or_else(|| {
                lorr_err(
                    source_name,
                    format!(
                        "unknown letter {ch:?} at row {r}, column {c}: a map read the LoRR way uses '.' (free), \
                         '@' and 'T' (obstacles), 'S' and 'E'; a map in tmo's letters is read with tmo's reading"
                    ),
                )
            })?;
            cells.push(kind);
        }
    }
    Ok((rows.len(), cols, cells))
}

/// Checks that the map marks workstations and endpoints, in its own letters.
fn check_goal_letters(
    cells: &[CellKind],
    letters: WorkstationLetter,
    source_name: &str,
) -> Result<()> {
    let (ws, ep) = (letters.workstation(), letters.endpoint());
    let n_ws = cells
        .iter()
        .filter(|&&k| k == CellKind::Workstation)
        .count();
    let n_ep = cells.iter().filter(|&&k| k == CellKind::Endpoint).count();
    if n_ws == 0 && n_ep == 0 {
        return Err(lorr_err(
            source_name,
            format!(
                "the map has no 'S' and no 'E' cells, so it marks neither workstations nor endpoints and is not a \
                 sortation floor: mark the workstations (where robots pick up packages) '{ws}' and the endpoints \
                 beside the chutes (where they drop them) '{ep}'"
            ),
        ));
    }
    if n_ws == 0 {
        let swap = match letters {
            WorkstationLetter::S => {
                "; a map whose 'E' cells are its workstations and whose 'S' cells surround its chutes (as in the \
                 Start-Kit's sortation maps) is read with workstation letter E"
            }
            WorkstationLetter::E => "",
        };
        return Err(lorr_err(
            source_name,
            format!(
                "the map has no workstation: mark at least one cell '{ws}' (where robots pick up packages){swap}"
            ),
        ));
    }
    if n_ep == 0 {
        return Err(lorr_err(
            source_name,
            format!("the map has no endpoint: mark the cells beside the chutes, where robots drop packages, '{ep}'"),
        ));
    }
    Ok(())
}

/// The letter of a cell of the map as written.
fn letter(kind: CellKind, letters: WorkstationLetter) -> char {
    match kind {
        CellKind::Floor => '.',
        CellKind::Workstation => letters.workstation(),
        CellKind::Endpoint => letters.endpoint(),
        // an obstacle's own letter ('@' or 'T') is not kept; messages name both
        CellKind::Obstacle | CellKind::Chute => '@',
    }
}

/// Whether some 4-neighbour of `id` is an endpoint.
fn beside_endpoint(grid: &Grid, id: u32) -> bool {
    ENDPOINT_DIRS.iter().any(|&d| {
        grid.step(id, d)
            .is_some_and(|n| grid.kind(n) == CellKind::Endpoint)
    })
}

/// The hint for a map read with workstation letter `S` whose obstacles touch `S` cells but no `E`: the layout of
/// the Start-Kit's sortation maps, which workstation letter `E` reads.
fn swap_hint(grid: &Grid, letters: WorkstationLetter) -> &'static str {
    let beside_workstation = (0..grid.len() as u32).any(|id| {
        grid.kind(id) == CellKind::Obstacle
            && ENDPOINT_DIRS.iter().any(|&d| {
                grid.step(id, d)
                    .is_some_and(|n| grid.kind(n) == CellKind::Workstation)
            })
    });
    if letters == WorkstationLetter::S && beside_workstation {
        "; its obstacles touch 'S' cells: a map whose 'S' cells surround its chutes and whose 'E' cells are its \
         workstations (as in the Start-Kit's sortation maps) is read with workstation letter E"
    } else {
        ""
    }
}

/// The chute cell ids of `grid` (obstacles only so far), ascending, checked in the map's letters.
fn chute_cells(grid: &Grid, reading: &LorrReading, source_name: &str) -> Result<Vec<u32>> {
    let ep = reading.workstations.endpoint();
    let mut chutes = match &reading.chutes {
        Chutes::ObstaclesNextToEndpoints => {
            let found: Vec<u32> = (0..grid.len() as u32)
                .filter(|&id| grid.kind(id) == CellKind::Obstacle && beside_endpoint(grid, id))
                .collect();
            if found.is_empty() {
                return Err(lorr_err(
                    source_name,
                    format!(
                        "no obstacle ('@' or 'T') is next to an endpoint '{ep}', so the rule \
                         \"{OBSTACLES_NEXT_TO_ENDPOINTS}\" finds no chute: name the chutes as a list of \
                         cells{}",
                        swap_hint(grid, reading.workstations)
                    ),
                ));
            }
            found
        }
        Chutes::Listed(listed) => listed_cells(grid, listed, reading.workstations, source_name)?,
    };
    chutes.sort_unstable();
    if let Some(w) = chutes.windows(2).find(|w| w[0] == w[1]) {
        let (r, c) = grid.coords(w[0]);
        return Err(lorr_err(
            source_name,
            format!("chute cell {} (row {r}, column {c}) is named twice", w[0]),
        ));
    }
    for (i, &id) in chutes.iter().enumerate() {
        if !beside_endpoint(grid, id) {
            let (r, c) = grid.coords(id);
            return Err(lorr_err(
                source_name,
                format!(
                    "chute {i} (cell {id}, row {r}, column {c}) has no endpoint: none of its 4-neighbours is \
                     '{ep}'; mark one '{ep}' or leave the cell out of the chutes"
                ),
            ));
        }
    }
    Ok(chutes)
}

/// The cell ids of listed chutes, in the list's order, each inside the map and an obstacle.
fn listed_cells(
    grid: &Grid,
    listed: &[ChuteCell],
    letters: WorkstationLetter,
    source_name: &str,
) -> Result<Vec<u32>> {
    if listed.is_empty() {
        return Err(lorr_err(
            source_name,
            "the list of chutes is empty: name at least one '@' or 'T' cell beside an endpoint",
        ));
    }
    let (rows, cols) = (grid.rows() as u64, grid.cols() as u64);
    let mut ids = Vec::with_capacity(listed.len());
    for &cell in listed {
        let id = match cell {
            ChuteCell::Id(id) if id < rows * cols => id as u32,
            ChuteCell::Id(id) => {
                return Err(lorr_err(
                    source_name,
                    format!(
                        "chute cell {id} is outside the map: its cells are 0 to {} (row * {cols} + column)",
                        rows * cols - 1
                    ),
                ))
            }
            ChuteCell::RowCol(r, c) if r < rows && c < cols => (r * cols + c) as u32,
            ChuteCell::RowCol(r, c) => {
                return Err(lorr_err(
                    source_name,
                    format!(
                        "chute at row {r}, column {c} is outside the map ({rows} rows, {cols} columns, \
                         counted from 0)"
                    ),
                ))
            }
        };
        let kind = grid.kind(id);
        if kind != CellKind::Obstacle {
            let (r, c) = grid.coords(id);
            return Err(lorr_err(
                source_name,
                format!(
                    "chute cell {id} (row {r}, column {c}) is '{}', not an obstacle: a chute is an '@' or 'T' \
                     cell (robots never enter it)",
                    letter(kind, letters)
                ),
            ));
        }
        ids.push(id);
    }
    Ok(ids)
}

/// Reads a floor from row strings in the Start-Kit's letters, with the chutes `reading` names.
///
/// `name` is the floor's name, `source_name` names the input in errors.
///
/// # Errors
/// [`Error::FloorFormat`] in the map's letters (an unknown letter, no workstation or endpoint letter, a chute that
/// is not an obstacle, outside the map, named twice or beside no endpoint, a rule that finds no chute); the shape
/// errors of [`Grid::from_rows`]; and what [`Floor::new`] checks beyond the letters (connectivity, path lengths,
/// the memory budget).
pub fn from_rows<S: AsRef<str>>(
    name: &str,
    rows: &[S],
    reading: &LorrReading,
    source_name: &str,
) -> Result<Floor> {
    let (n_rows, n_cols, mut cells) = cells_of(rows, reading.workstations, source_name)?;
    check_goal_letters(&cells, reading.workstations, source_name)?;
    let grid = Grid::from_cells(n_rows, n_cols, cells.clone())?;
    for id in chute_cells(&grid, reading, source_name)? {
        cells[id as usize] = CellKind::Chute;
    }
    Floor::new(name, Grid::from_cells(n_rows, n_cols, cells)?)
}

/// Parses a MovingAI `.map` text in the Start-Kit's letters, with the chutes `reading` names; the floor is named
/// after the file's stem.
///
/// # Errors
/// The header errors of [`map_io::parse_movingai`] and those of [`from_rows`].
pub fn parse_movingai(text: &str, source_name: &str, reading: &LorrReading) -> Result<Floor> {
    let rows = map_io::movingai_rows(text, source_name)?;
    from_rows(
        map_io::movingai_name(source_name),
        &rows,
        reading,
        source_name,
    )
}

/// Reads a `.map` file the LoRR way ([`parse_movingai`]).
///
/// # Errors
/// [`Error::Io`] if it cannot be read, [`Error::FloorFormat`] if it is not a `.map` file or not UTF-8, and those of
/// [`parse_movingai`].
pub fn read_floor(path: impl AsRef<Path>, reading: &LorrReading) -> Result<Floor> {
    let path = path.as_ref();
    if path.extension().is_none_or(|e| e != "map") {
        return Err(lorr_err(
            &path.display().to_string(),
            "the LoRR reading reads MovingAI .map files (the Start-Kit's maps); a JSON floor is read with tmo's \
             reading",
        ));
    }
    let (shown, text) = map_io::read_floor_text(path)?;
    parse_movingai(&text, &shown, reading)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small sortation floor in the Start-Kit's letters: three chutes `@`, a wall `T` beside nothing.
    const HALL: [&str; 5] = [
        "TS..S..ST",
        ".E.E.E.E.",
        "E@E@E@E.T",
        ".E.E.E.E.",
        "TS..S..S.",
    ];

    fn rule() -> LorrReading {
        LorrReading::default()
    }

    fn listed(cells: Vec<ChuteCell>) -> LorrReading {
        LorrReading {
            chutes: Chutes::Listed(cells),
            ..Default::default()
        }
    }

    fn message(e: Error) -> String {
        match e {
            Error::FloorFormat { .. } => e.to_string(),
            other => panic!("expected a format error, got {other:?}"),
        }
    }

    #[test]
    fn the_rule_takes_every_obstacle_beside_an_endpoint() {
        let f = from_rows("hall", &HALL, &rule(), "hall.map").unwrap();
        // the @ at (2,1), (2,3), (2,5); the T at (2,8) touches no E, the corner T's neither
        assert_eq!(f.chutes(), &[19, 21, 23]);
        assert_eq!(f.workstations(), &[1, 4, 7, 37, 40, 43]);
        assert_eq!(f.grid().to_rows()[2], "e@e@e@e.T");
        assert_eq!(f.grid().to_rows()[0], "Tw..w..wT");
        // an E beside no chute is plain traversable floor, not a target: (1,7) touches no chute
        assert_eq!(f.target_of_cell(16), crate::floor::NONE);
    }

    #[test]
    fn listed_chutes_by_id_or_row_and_column_in_any_order() {
        let f = from_rows(
            "hall",
            &HALL,
            &listed(vec![ChuteCell::RowCol(2, 5), ChuteCell::Id(19)]),
            "hall.map",
        )
        .unwrap();
        assert_eq!(f.chutes(), &[19, 23]);
        // the @ left out stays an obstacle
        assert_eq!(f.grid().to_rows()[2], "e@eTe@e.T");
    }

    #[test]
    fn workstation_letter_e_swaps_the_roles() {
        // the Start-Kit's sortation layout: emitters on the walls, service points around the chutes
        let rows = ["E.......", ".S.S.S..", "S@S@S@S.", ".S.S.S.E"];
        let reading = LorrReading {
            workstations: WorkstationLetter::E,
            ..Default::default()
        };
        let f = from_rows("sk", &rows, &reading, "sk.map").unwrap();
        assert_eq!(f.chutes(), &[17, 19, 21]);
        assert_eq!(f.workstations(), &[0, 31]);
        // read with the default letters, the same map has no obstacle beside an 'E', and says which letter fits
        let e = message(from_rows("sk", &rows, &rule(), "sk.map").unwrap_err());
        assert!(
            e.contains("no obstacle ('@' or 'T') is next to an endpoint 'E'")
                && e.contains("is read with workstation letter E"),
            "{e}"
        );
    }

    #[test]
    fn errors_speak_the_maps_letters() {
        let e = message(from_rows("x", &["S.w", ".E@"], &rule(), "x.map").unwrap_err());
        assert!(
            e.contains("x.map (LoRR reading)")
                && e.contains("unknown letter 'w' at row 0, column 2"),
            "{e}"
        );
        let e = message(from_rows("x", &["...", ".@."], &rule(), "x.map").unwrap_err());
        assert!(e.contains("no 'S' and no 'E' cells"), "{e}");
        let e = message(from_rows("x", &["E..", "E@."], &rule(), "x.map").unwrap_err());
        assert!(
            e.contains("no workstation: mark at least one cell 'S'")
                && e.contains("workstation letter E"),
            "{e}"
        );
        let e = message(from_rows("x", &["S..", ".@."], &rule(), "x.map").unwrap_err());
        assert!(e.contains("no endpoint") && e.contains("'E'"), "{e}");
        assert!(!e.contains("'w'") && !e.contains("'e'"), "{e}");
    }

    #[test]
    fn listed_chutes_are_checked_in_the_maps_letters() {
        let read = |cells| from_rows("hall", &HALL, &listed(cells), "hall.map").map(|_| ());
        let e = message(read(vec![ChuteCell::Id(1)]).unwrap_err());
        assert!(
            e.contains("chute cell 1 (row 0, column 1) is 'S', not an obstacle"),
            "{e}"
        );
        let e = message(read(vec![ChuteCell::RowCol(2, 2)]).unwrap_err());
        assert!(e.contains("is 'E', not an obstacle"), "{e}");
        let e = message(read(vec![ChuteCell::Id(45)]).unwrap_err());
        assert!(
            e.contains("chute cell 45 is outside the map: its cells are 0 to 44"),
            "{e}"
        );
        let e = message(read(vec![ChuteCell::RowCol(5, 0)]).unwrap_err());
        assert!(
            e.contains("row 5, column 0 is outside the map (5 rows, 9 columns"),
            "{e}"
        );
        let e = message(read(vec![ChuteCell::Id(19), ChuteCell::RowCol(2, 1)]).unwrap_err());
        assert!(
            e.contains("chute cell 19 (row 2, column 1) is named twice"),
            "{e}"
        );
        let e = message(read(vec![ChuteCell::Id(19), ChuteCell::Id(26)]).unwrap_err());
        assert!(
            e.contains("chute 1 (cell 26, row 2, column 8) has no endpoint")
                && e.contains("is 'E'"),
            "{e}"
        );
        let e = message(read(vec![]).unwrap_err());
        assert!(e.contains("the list of chutes is empty"), "{e}");
    }

    #[test]
    fn checks_beyond_the_letters_pass_through() {
        // a wall cuts the right column off: not connected, whatever the reading
        let rows = ["S.T.", "E@T.", "..T."];
        assert!(matches!(
            from_rows("x", &rows, &rule(), "x.map"),
            Err(Error::Disconnected { .. })
        ));
        assert!(matches!(
            from_rows("x", &["S.", "E"], &rule(), "x.map"),
            Err(Error::RaggedRow { row: 1, .. })
        ));
        assert!(matches!(
            from_rows::<&str>("x", &[], &rule(), "x.map"),
            Err(Error::EmptyFloor)
        ));
    }

    #[test]
    fn movingai_text_and_files() {
        let text = format!("type octile\nheight 5\nwidth 9\nmap\n{}\n", HALL.join("\n"));
        let f = parse_movingai(&text, "dir/hall.map", &rule()).unwrap();
        assert_eq!((f.name(), f.n_chutes()), ("hall", 3));
        // the tmo reading of the same text sees the @ as chutes beside endpoints: another floor
        let tmo = map_io::parse_movingai(&text, "dir/hall.map").unwrap();
        assert_eq!(tmo.n_chutes(), 3);
        assert_eq!(tmo.grid(), f.grid());
        let e =
            parse_movingai("type octile\nheight 2\nwidth 9\nmap\n", "h.map", &rule()).unwrap_err();
        assert!(
            e.to_string()
                .contains("header says height 2 but 0 rows follow"),
            "{e}"
        );
        let e = message(read_floor("hall.json", &rule()).unwrap_err());
        assert!(e.contains("reads MovingAI .map files"), "{e}");
        assert!(matches!(
            read_floor("no/such/hall.map", &rule()),
            Err(Error::Io { .. })
        ));
    }
}
