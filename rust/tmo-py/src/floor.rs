//! `tmo._core.Floor`: a validated sortation floor shared with the core.

use std::sync::Arc;

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyString;
use tmo_core::generator::{self, SortationSpec};
use tmo_core::lorr::{self, ChuteCell, Chutes, LorrReading, WorkstationLetter};
use tmo_core::{map_io, Floor};

use crate::errors::{param, py_result, CoreError, Int};

/// A validated sortation floor: a grid of cells plus its chutes, their endpoints and the workstations.
///
/// Cell characters: ``.`` floor, ``e`` endpoint (drop-off beside a chute), ``w`` workstation (pick-up),
/// ``@`` chute, ``T`` obstacle; only ``.``, ``e`` and ``w`` are traversable. A floor is valid when it has at
/// least one workstation and one chute, every chute has an ``e`` 4-neighbour, and all traversable cells are
/// connected. A map in the League of Robot Runners' letters (``@`` and ``T`` obstacles, ``S`` and ``E``, no
/// chute letter) is read with ``reading="lorr"`` and its chutes named (:meth:`from_layout`,
/// :func:`load_floor`); the floor read is in tmo's letters.
///
/// Floors are immutable, compare equal when their names and layouts are equal, hash accordingly and pickle by
/// layout. There is no constructor: use :meth:`from_layout`, :meth:`from_json`, :meth:`generate`,
/// :meth:`study`, :meth:`small` or :func:`load_floor`.
///
/// Example:
///     >>> rows = ("w....", ".e.e.", "e@e@e", ".e.e.", "....w")
///     >>> f = Floor.from_layout(rows, name="tiny")
///     >>> f.chutes.tolist(), f.endpoints_of(0)
///     ([11, 13], [12, 6, 10, 16])
#[pyclass(frozen, module = "tmo._core", name = "Floor")]
pub struct PyFloor {
    pub inner: Arc<Floor>,
}

impl PyFloor {
    pub fn wrap(f: Floor) -> Self {
        PyFloor { inner: Arc::new(f) }
    }
}

fn ids<'py>(py: Python<'py>, v: &[u32]) -> Bound<'py, PyArray1<i64>> {
    v.iter()
        .map(|&x| x as i64)
        .collect::<Vec<_>>()
        .into_pyarray(py)
}

/// What `Floor.__reduce__` returns: the constructor and its arguments (layout, name).
type Reduced<'py> = (Bound<'py, PyAny>, (Vec<String>, String));

#[pymethods]
impl PyFloor {
    /// Parses and validates a floor from its row strings.
    ///
    /// Args:
    ///     layout: One string per row, all of the same length, written with ``. e w @ T`` (tmo's reading) or
    ///         with ``. @ T S E`` (the LoRR reading).
    ///     name: Name of the floor.
    ///     reading: ``"tmo"`` (the default: ``@`` marks the chutes) or ``"lorr"``: the League of Robot
    ///         Runners' Start-Kit and PlanViz letters, ``@`` and ``T`` obstacles, ``S`` workstations, ``E``
    ///         endpoints, ``.`` free, and the chutes named by ``chutes``.
    ///     chutes: With ``reading="lorr"``, and required there: which obstacles are chutes,
    ///         ``"obstacles-next-to-endpoints"`` (every ``@`` or ``T`` with an endpoint among its
    ///         4-neighbours) or a list of cells, each a cell id (``row * cols + col``) or a ``(row, column)``
    ///         pair, in any order.
    ///     workstation_letter: With ``reading="lorr"`` only, ``"S"`` (the default) or ``"E"``: the letter of
    ///         the workstations; the other letter marks the endpoints.
    ///
    /// Returns:
    ///     The floor, in tmo's letters.
    ///
    /// Raises:
    ///     FloorError: On an empty layout, ragged rows, an unknown character, no workstation, no chute, a
    ///         chute without endpoint, a disconnected floor or a path from a target longer than 65,534 steps;
    ///         the message names the cell and the fix, in the letters of the reading.
    ///     ConfigError: If the floor's distance tables would need more memory than tmo's budget (2048 MiB
    ///         unless the environment variable ``TMO_MEMORY_BUDGET_MB`` gives another; the message gives
    ///         the need), or if ``reading``, ``chutes`` or ``workstation_letter`` is not one of the above.
    #[staticmethod]
    #[pyo3(signature = (layout, name = "floor", *, reading = "tmo", chutes = None, workstation_letter = None))]
    fn from_layout(
        py: Python<'_>,
        layout: Vec<String>,
        name: &str,
        reading: &str,
        chutes: Option<&Bound<'_, PyAny>>,
        workstation_letter: Option<&str>,
    ) -> PyResult<Self> {
        let lorr_reading = reading_of(reading, chutes, workstation_letter)?;
        py_result(py.detach(|| match &lorr_reading {
            None => Floor::from_rows(name, &layout),
            Some(r) => lorr::from_rows(name, &layout, r, &format!("{name:?}")),
        }))
        .map(PyFloor::wrap)
    }

    /// Parses a floor from the study's JSON format.
    ///
    /// The object needs ``layout`` (a list of row strings); ``name`` (default: ``name``), ``n_row`` and
    /// ``n_col`` are used when present (the sizes are checked against the layout); other keys are ignored.
    ///
    /// Args:
    ///     text: The JSON text.
    ///     name: Name used in error messages, and for the floor when the JSON has no ``name``.
    ///
    /// Returns:
    ///     The floor.
    ///
    /// Raises:
    ///     FloorError: On invalid JSON, a missing or malformed ``layout``, sizes that disagree with the
    ///         layout, or an invalid floor (see :meth:`from_layout`).
    #[staticmethod]
    #[pyo3(signature = (text, name = "floor"))]
    fn from_json(py: Python<'_>, text: &str, name: &str) -> PyResult<Self> {
        py_result(py.detach(|| map_io::parse_json(text, name))).map(PyFloor::wrap)
    }

    /// The generated floor of the study's setup ``k``.
    ///
    /// Args:
    ///     k: Setup number: 1 (33x57, 253 chutes), 2 (33x57, 105 chutes), 3 (50x86, 703 chutes) or 4
    ///         (50x86, 325 chutes). Each is identical cell for cell to the study's published floor.
    ///
    /// Returns:
    ///     The floor, named like the study's file (e.g. ``"sortation_33_57"``).
    ///
    /// Raises:
    ///     ConfigError: If ``k`` is not 1-4.
    #[staticmethod]
    fn study(py: Python<'_>, k: Int) -> PyResult<Self> {
        let k = setup_number(k)?;
        py_result(py.detach(|| generator::study_floor(k))).map(PyFloor::wrap)
    }

    /// A small dense floor for fast tests and demos (``"sortation_small"``, 17x23 cells, 40 chutes).
    ///
    /// Returns:
    ///     The floor.
    #[staticmethod]
    fn small(py: Python<'_>) -> PyResult<Self> {
        py_result(py.detach(|| generator::small_spec().floor())).map(PyFloor::wrap)
    }

    /// Generates a sortation floor in the study's pattern.
    ///
    /// ``corner x corner`` obstacle blocks in the four corners; workstations every ``ws_spacing`` cells along
    /// the bottom row and the left column from ``ws_offset`` on, and at the 180-degree rotations of those
    /// positions on the top row and the right column; a rectangular block of chutes whose first chute is at
    /// (``margin``, ``margin``), spaced ``pitch`` apart, every 4-neighbour of a chute an endpoint. The
    /// defaults are the study's conventions: ``Floor.generate(33, 57)`` has the layout of :meth:`study`
    /// ``(1)`` (but is named ``"sortation_33_57_p2"``).
    ///
    /// Args:
    ///     rows: Grid rows.
    ///     cols: Grid columns.
    ///     pitch: Distance between neighbouring chutes (2 = dense, 3 = sparse; at least 2).
    ///     name: Floor name (default ``"sortation_{rows}_{cols}_p{pitch}"``).
    ///     margin: Row and column of the first chute, and the free margin kept at the far edges (at least 1).
    ///     chute_rows: Rows of chutes (default: as many as fit).
    ///     chute_cols: Columns of chutes (default: as many as fit).
    ///     corner: Side of the corner obstacle blocks (0 = none).
    ///     ws_offset: Position of the first workstation along the bottom row and the left column.
    ///     ws_spacing: Spacing of the workstations along the sides (at least 1).
    ///
    /// Returns:
    ///     The floor.
    ///
    /// Raises:
    ///     ConfigError: If a parameter does not fit the floor (the message names it), or the floor's tables
    ///         would need more memory than tmo's budget (see :meth:`from_layout`).
    ///     FloorError: If the generated grid is not a valid floor.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (rows, cols, *, pitch = Int(2), name = None, margin = Int(6), chute_rows = None, chute_cols = None,
                        corner = Int(4), ws_offset = Int(5), ws_spacing = Int(6)),
           text_signature = "(rows, cols, *, pitch=2, name=None, margin=6, chute_rows=None, chute_cols=None, \
                              corner=4, ws_offset=5, ws_spacing=6)")]
    fn generate(
        py: Python<'_>,
        rows: Int,
        cols: Int,
        pitch: Int,
        name: Option<String>,
        margin: Int,
        chute_rows: Option<Int>,
        chute_cols: Option<Int>,
        corner: Int,
        ws_offset: Int,
        ws_spacing: Int,
    ) -> PyResult<Self> {
        let rows: usize = param("rows", rows)?;
        let cols: usize = param("cols", cols)?;
        let pitch: usize = param("pitch", pitch)?;
        let spec = SortationSpec {
            name: name.unwrap_or_else(|| format!("sortation_{rows}_{cols}_p{pitch}")),
            rows,
            cols,
            pitch,
            margin: param("margin", margin)?,
            chute_rows: chute_rows.map(|n| param("chute_rows", n)).transpose()?,
            chute_cols: chute_cols.map(|n| param("chute_cols", n)).transpose()?,
            corner: param("corner", corner)?,
            ws_offset: param("ws_offset", ws_offset)?,
            ws_spacing: param("ws_spacing", ws_spacing)?,
        };
        py_result(py.detach(|| spec.floor())).map(PyFloor::wrap)
    }

    /// Name of the floor.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Number of rows.
    #[getter]
    fn rows(&self) -> usize {
        self.inner.rows()
    }

    /// Number of columns.
    #[getter]
    fn cols(&self) -> usize {
        self.inner.cols()
    }

    /// The row strings (``rows`` strings of ``cols`` characters).
    #[getter]
    fn layout(&self) -> Vec<String> {
        self.inner.grid().to_rows()
    }

    /// Number of chutes M.
    #[getter]
    fn n_chutes(&self) -> usize {
        self.inner.n_chutes()
    }

    /// Chute cell ids in chute-index order (ascending id), shape ``[M]``.
    #[getter]
    fn chutes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        ids(py, self.inner.chutes())
    }

    /// Workstation cell ids, ascending, shape ``[W]``.
    #[getter]
    fn workstations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        ids(py, self.inner.workstations())
    }

    /// Cell ids of every endpoint beside some chute, ascending (an endpoint shared by two chutes once).
    #[getter]
    fn endpoints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        ids(py, &self.inner.targets()[self.inner.workstations().len()..])
    }

    /// Number of traversable cells (``.``, ``e``, ``w``): the most robots the floor can hold.
    #[getter]
    fn n_traversable(&self) -> usize {
        self.inner.traversable().len()
    }

    /// The endpoint cell ids of a chute, in east, north, west, south order.
    ///
    /// Args:
    ///     chute: Chute index (position in :attr:`chutes`).
    ///
    /// Returns:
    ///     The chute's ``e`` 4-neighbours (1 to 4 cell ids).
    ///
    /// Raises:
    ///     IndexError: If ``chute`` is not in ``0..M-1``.
    fn endpoints_of(&self, chute: i64) -> PyResult<Vec<i64>> {
        let Some(chute) = usize::try_from(chute)
            .ok()
            .filter(|&c| c < self.inner.n_chutes())
        else {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "chute index {chute} out of range: floor {} has {} chutes",
                self.inner.name(),
                self.inner.n_chutes()
            )));
        };
        Ok(self
            .inner
            .endpoints_of(chute)
            .iter()
            .map(|&x| x as i64)
            .collect())
    }

    /// The chute index of a cell id.
    ///
    /// Args:
    ///     cell: A cell id.
    ///
    /// Returns:
    ///     Its position in :attr:`chutes`, or None if the cell is not a chute.
    fn chute_index(&self, cell: i64) -> Option<usize> {
        u32::try_from(cell)
            .ok()
            .and_then(|c| self.inner.chute_index(c))
    }

    /// The ``(row, col)`` of a cell id.
    ///
    /// Args:
    ///     cell: A cell id in ``0..rows*cols-1``.
    ///
    /// Returns:
    ///     Row and column.
    ///
    /// Raises:
    ///     IndexError: If the cell is outside the floor.
    fn coords(&self, cell: i64) -> PyResult<(usize, usize)> {
        let n = self.inner.grid().len() as i64;
        if !(0..n).contains(&cell) {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "cell id {cell} is outside the floor (0..{n})"
            )));
        }
        Ok(self.inner.grid().coords(cell as u32))
    }

    /// Shortest-path length (in moves) from a cell to a target cell, from the floor's distance tables.
    ///
    /// Args:
    ///     cell: Any cell id.
    ///     target: A workstation or chute endpoint.
    ///
    /// Returns:
    ///     The distance, or None if ``cell`` cannot reach ``target`` (e.g. it is a chute or an obstacle).
    ///
    /// Raises:
    ///     IndexError: If a cell id is outside the floor.
    ///     ValueError: If ``target`` is not a workstation or endpoint.
    fn distance(&self, py: Python<'_>, cell: i64, target: i64) -> PyResult<Option<u32>> {
        let n = self.inner.grid().len() as i64;
        if !(0..n).contains(&cell) || !(0..n).contains(&target) {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "distance({cell}, {target}): cell ids must be in 0..{n}"
            )));
        }
        let (cell, target) = (cell as u32, target as u32);
        let t = self.inner.target_of_cell(target);
        if cell as usize >= self.inner.grid().len() || t == tmo_core::floor::NONE {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "distance({cell}, {target}): the second cell must be a workstation or chute endpoint of the floor"
            )));
        }
        // the first call builds the floor's distance tables
        let d = py.detach(|| self.inner.tables().dist(t, cell));
        Ok((d != tmo_core::dist::INF).then_some(d as u32))
    }

    /// The floor in the study's JSON format.
    ///
    /// Keys ``name``, ``n_row``, ``n_col``, ``n_endpoint`` (the count of ``e`` cells; reading ignores it) and
    /// ``layout``.
    fn to_json(&self, py: Python<'_>) -> String {
        py.detach(|| map_io::to_json(&self.inner))
    }

    /// The floor as a MovingAI ``.map`` text.
    ///
    /// Args:
    ///     letters: ``"tmo"`` writes tmo's cell letters (``. e w @ T``); ``"lorr"`` the League of Robot
    ///         Runners' Start-Kit and PlanViz letters (workstations ``S``, endpoints ``E``, ``. @ T`` kept).
    ///         :func:`load_floor` reads both back unchanged.
    ///
    /// Raises:
    ///     ValueError: If ``letters`` is neither.
    #[pyo3(signature = (letters = "tmo"))]
    fn to_movingai(&self, py: Python<'_>, letters: &str) -> PyResult<String> {
        let letters = match letters {
            "tmo" => map_io::MapLetters::Tmo,
            "lorr" => map_io::MapLetters::Lorr,
            other => {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "unknown letters {other:?}: use \"tmo\" (. e w @ T) or \"lorr\" (. E S @ T, \
                     the Start-Kit's and PlanViz's)"
                )))
            }
        };
        Ok(py.detach(|| map_io::to_movingai_letters(&self.inner, letters)))
    }

    /// Bytes the floor's distance tables hold once built, from its numbers of cells and targets.
    ///
    /// Nothing is built: the figure is what the tables will hold.
    fn table_bytes(&self) -> u64 {
        self.inner.table_bytes()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyFloor>().is_ok_and(|o| {
            let o = o.get();
            o.inner.name() == self.inner.name() && o.inner.grid() == self.inner.grid()
        })
    }

    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.inner.name().hash(&mut h);
        self.inner.grid().to_rows().hash(&mut h);
        h.finish()
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Reduced<'py>> {
        let ctor = slf.get_type().getattr("from_layout")?;
        let f = &slf.get().inner;
        Ok((ctor, (f.grid().to_rows(), f.name().to_string())))
    }

    fn __repr__(&self) -> String {
        format!(
            "Floor(name={:?}, rows={}, cols={}, chutes={}, workstations={})",
            self.inner.name(),
            self.inner.rows(),
            self.inner.cols(),
            self.inner.n_chutes(),
            self.inner.workstations().len()
        )
    }
}

/// Reads a floor file: ``.map`` as MovingAI, anything else as the study's JSON.
///
/// Args:
///     path: The file. Without a ``name`` in the JSON, the floor is named after the file's stem.
///     reading: ``"tmo"`` (the default: tmo's letters, ``@`` marks the chutes) or ``"lorr"``: a ``.map`` file
///         in the League of Robot Runners' Start-Kit and PlanViz letters, whose chutes ``chutes`` names (see
///         :meth:`Floor.from_layout`). The reading is never guessed from the file.
///     chutes: With ``reading="lorr"``, and required there: ``"obstacles-next-to-endpoints"`` or a list
///         of cell ids and ``(row, column)`` pairs.
///     workstation_letter: With ``reading="lorr"`` only: ``"S"`` (the default) or ``"E"``, the letter of the
///         workstations.
///
/// Returns:
///     The floor, in tmo's letters.
///
/// Raises:
///     TmoIOError: If the file cannot be read.
///     FloorError: If it cannot be parsed or is not a valid floor (a LoRR-read map's errors use its letters).
///     ConfigError: If ``reading``, ``chutes`` or ``workstation_letter`` is not one of the above.
#[pyfunction]
#[pyo3(signature = (path, *, reading = "tmo", chutes = None, workstation_letter = None))]
pub fn load_floor(
    py: Python<'_>,
    path: std::path::PathBuf,
    reading: &str,
    chutes: Option<&Bound<'_, PyAny>>,
    workstation_letter: Option<&str>,
) -> PyResult<PyFloor> {
    let lorr_reading = reading_of(reading, chutes, workstation_letter)?;
    py_result(py.detach(move || match &lorr_reading {
        None => map_io::read_floor(path),
        Some(r) => lorr::read_floor(path, r),
    }))
    .map(PyFloor::wrap)
}

/// A `tmo.ConfigError` for the reading argument `name` given `value`.
fn reading_error(name: &'static str, value: String, fix: &str) -> PyErr {
    PyErr::from(CoreError(tmo_core::Error::BadParameter {
        name,
        value,
        fix: fix.into(),
    }))
}

/// The LoRR reading that `reading`, `chutes` and `workstation_letter` state, or None for tmo's reading.
fn reading_of(
    reading: &str,
    chutes: Option<&Bound<'_, PyAny>>,
    workstation_letter: Option<&str>,
) -> PyResult<Option<LorrReading>> {
    match reading {
        "tmo" => {
            if chutes.is_some() || workstation_letter.is_some() {
                return Err(reading_error(
                    "reading",
                    "\"tmo\"".into(),
                    "chutes and workstation_letter go with reading=\"lorr\"; in tmo's reading the '@' cells are \
                     the chutes and the 'w' (or 'S') cells the workstations",
                ));
            }
            Ok(None)
        }
        "lorr" => {
            let workstations = match workstation_letter {
                None | Some("S") => WorkstationLetter::S,
                Some("E") => WorkstationLetter::E,
                Some(other) => {
                    return Err(reading_error(
                        "workstation_letter",
                        format!("{other:?}"),
                        "use \"S\" (service points are workstations, emitters endpoints) or \"E\" (the reverse)",
                    ))
                }
            };
            let Some(chutes) = chutes else {
                return Err(reading_error(
                    "chutes",
                    "None".into(),
                    "the LoRR reading needs its chutes named (the Start-Kit's letters mark none): give \
                     chutes=\"obstacles-next-to-endpoints\" or a list of cell ids and (row, column) pairs",
                ));
            };
            let chutes = chutes_of(chutes)?;
            Ok(Some(LorrReading {
                chutes,
                workstations,
            }))
        }
        other => Err(reading_error(
            "reading",
            format!("{other:?}"),
            "use \"tmo\" (tmo's letters, '@' marks the chutes) or \"lorr\" (the Start-Kit's letters, chutes \
             named)",
        )),
    }
}

/// The chutes of a LoRR reading: the rule's name, or an iterable of cell ids and `(row, column)` pairs.
fn chutes_of(chutes: &Bound<'_, PyAny>) -> PyResult<Chutes> {
    const FIX: &str =
        "give \"obstacles-next-to-endpoints\" or a list of cell ids and (row, column) pairs";
    if let Ok(name) = chutes.cast::<PyString>() {
        let name = name.to_str()?;
        return if name == lorr::OBSTACLES_NEXT_TO_ENDPOINTS {
            Ok(Chutes::ObstaclesNextToEndpoints)
        } else {
            Err(reading_error("chutes", format!("{name:?}"), FIX))
        };
    }
    let items = chutes
        .try_iter()
        .map_err(|_| reading_error("chutes", chutes.to_string(), FIX))?;
    let mut cells = Vec::new();
    for item in items {
        let item = item?;
        let bad = || reading_error("chutes", format!("an entry {item}"), FIX);
        let index = |v: &Bound<'_, PyAny>| -> PyResult<u64> {
            let Int(n) = v.extract::<Int>().map_err(|_| bad())?;
            u64::try_from(n).map_err(|_| bad())
        };
        let cell = if let Ok(id) = index(&item) {
            ChuteCell::Id(id)
        } else {
            let pair: Vec<Bound<'_, PyAny>> = item
                .try_iter()
                .map_err(|_| bad())?
                .collect::<PyResult<_>>()?;
            match pair.as_slice() {
                [r, c] => ChuteCell::RowCol(index(r)?, index(c)?),
                _ => return Err(bad()),
            }
        };
        cells.push(cell);
    }
    Ok(Chutes::Listed(cells))
}

/// A study setup number as the core takes it; a negative or huge one is refused as it was given.
pub fn setup_number(k: Int) -> PyResult<usize> {
    usize::try_from(k.0).map_err(|_| {
        PyErr::from(CoreError(tmo_core::Error::BadParameter {
            name: "setup",
            value: k.0.to_string(),
            fix: "use a study setup number, 1 to 4".into(),
        }))
    })
}
