//! The one error type of tmo-core, and the description of a broken plan it can carry. A leaf module: it depends
//! on no other module of the crate.
//!
//! Every fallible public function returns [`Result`]. Variants are grouped by [`ErrorKind`] so that bindings can map
//! them onto typed exceptions (input errors become `ValueError` subclasses in Python). Messages name the offending
//! value and say how to fix it.

use std::fmt;

use thiserror::Error;

/// Broad class of an [`Error`](enum@Error), used by bindings to choose an exception type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// A floor (map) that cannot be parsed or is not a usable sortation floor.
    Floor,
    /// A mapping that has the wrong shape or is not valid for its problem.
    Mapping,
    /// A bad problem definition, weight vector or simulation parameter.
    Config,
    /// A file could not be read or written.
    Io,
    /// An internal invariant was broken (a bug in tmo); never caused by user input.
    Internal,
}

/// Everything that can go wrong in tmo-core.
#[derive(Debug, Error)]
pub enum Error {
    /// The floor has no rows or no columns.
    #[error("floor is empty: give at least one non-empty row of cells")]
    EmptyFloor,
    /// A row whose length differs from the first row's.
    #[error("ragged floor: row {row} has {len} cells but row 0 has {expected}; all rows must have the same length")]
    RaggedRow {
        /// 0-based row index.
        row: usize,
        /// Its length.
        len: usize,
        /// Length of row 0.
        expected: usize,
    },
    /// A character that is not one of `. e w @ T`.
    #[error(
        "unknown cell character {ch:?} at row {row}, column {col}; use '.', 'e', 'w', '@' or 'T'"
    )]
    UnknownCell {
        /// The character.
        ch: char,
        /// 0-based row.
        row: usize,
        /// 0-based column.
        col: usize,
    },
    /// A floor too large for tmo's compact tables.
    #[error("floor of {rows}x{cols} cells is too large; tmo supports at most {max} cells")]
    FloorTooLarge {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// Largest supported number of cells.
        max: usize,
    },
    /// A floor without any `w` cell.
    #[error("floor has no workstations: mark at least one cell 'w'")]
    NoWorkstations,
    /// A floor without any `@` cell.
    #[error("floor has no chutes: mark at least one cell '@'")]
    NoChutes,
    /// A chute none of whose 4-neighbours is an endpoint.
    #[error("chute {chute} (cell {cell}, row {row}, column {col}) has no endpoint: mark at least one of its 4-neighbours 'e'")]
    ChuteWithoutEndpoint {
        /// Chute index.
        chute: usize,
        /// Cell id.
        cell: u32,
        /// Row.
        row: usize,
        /// Column.
        col: usize,
    },
    /// Traversable cells that cannot reach each other.
    #[error("floor is not connected: cell {cell} (row {row}, column {col}) cannot reach cell {other}; every traversable cell must reach every workstation and endpoint")]
    Disconnected {
        /// An unreachable cell.
        cell: u32,
        /// Its row.
        row: usize,
        /// Its column.
        col: usize,
        /// A cell it cannot reach.
        other: u32,
    },
    /// A floor on which some cell is farther from a target than the distance tables can hold.
    #[error("floor has a path of {steps} steps from the target at cell {cell} (row {row}, column {col}); tmo supports paths of at most {max} steps: open shortcuts between the far parts of the floor, or split it into smaller floors")]
    PathsTooLong {
        /// The target's cell id.
        cell: u32,
        /// Its row.
        row: usize,
        /// Its column.
        col: usize,
        /// The longest shortest path from it.
        steps: usize,
        /// The most steps supported.
        max: usize,
    },
    /// A floor file that could not be parsed.
    #[error("cannot parse floor {source_name}: {message}")]
    FloorFormat {
        /// File name or other description of the input.
        source_name: String,
        /// What is wrong.
        message: String,
    },
    /// More robots than traversable cells.
    #[error("{n_agents} robots do not fit on the {free} traversable cells of the floor; use at most {free} robots")]
    TooManyAgents {
        /// Requested robots.
        n_agents: usize,
        /// Traversable cells.
        free: usize,
    },
    /// A bad number of destinations.
    #[error("n_destinations = {n} is invalid: {reason}")]
    BadDestinationCount {
        /// The value given.
        n: usize,
        /// Why.
        reason: String,
    },
    /// A bad weight vector.
    #[error("invalid destination weights: {0}")]
    BadWeights(String),
    /// Chute rules (disabled or pinned chutes) that do not fit the floor or its destinations.
    #[error("invalid chute rules: {0}")]
    BadChuteRules(String),
    /// Volume scenarios that cannot be used.
    #[error("invalid volume scenarios: {0}")]
    BadScenarios(String),
    /// A bad simulation parameter or problem size.
    #[error("invalid parameter {name} = {value}: {fix}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given, formatted.
        value: String,
        /// How to fix it.
        fix: String,
    },
    /// An input whose memory need, computed before allocating, exceeds tmo's budget.
    #[error("{what} would need {need_mib} MiB, more than tmo's budget of {budget_mib} MiB; {fix}")]
    TooMuchMemory {
        /// What would be allocated.
        what: &'static str,
        /// The need, in MiB (rounded up).
        need_mib: u64,
        /// The budget, in MiB.
        budget_mib: u64,
        /// How to stay within it.
        fix: String,
    },
    /// A batch stopped by its caller (an interrupt) before it finished.
    #[error("the batch was cancelled before it finished")]
    Cancelled,
    /// An unknown preset name.
    #[error("unknown preset {0:?}; choose one of \"paper\", \"published\", \"public-simulator\"")]
    UnknownPreset(String),
    /// An unknown study setup.
    #[error("unknown setup {0}; the study has setups 1, 2, 3 and 4")]
    UnknownSetup(usize),
    /// A mapping of the wrong length.
    #[error("mapping{at} has {got} entries but the floor has {expected} chutes; give one destination per chute")]
    MappingLength {
        /// " 3" style position in a batch, or empty.
        at: String,
        /// Entries given.
        got: usize,
        /// Chutes on the floor.
        expected: usize,
    },
    /// A flat batch whose length is not a multiple of the number of chutes.
    #[error("a batch of {len} destinations is not a whole number of mappings of the floor's {chutes} chutes; give B x {chutes} destinations (one per chute and mapping)")]
    BatchShape {
        /// Destinations given.
        len: usize,
        /// Chutes on the floor.
        chutes: usize,
    },
    /// Destinations outside `0..n`.
    #[error(
        "mapping{at} has destinations out of range: {details}; every entry must be a destination 0 to {} (N = {n})",
        .n.saturating_sub(1)
    )]
    DestinationOutOfRange {
        /// Position in a batch, or empty.
        at: String,
        /// Number of destinations.
        n: usize,
        /// "chute i -> d" list (truncated).
        details: String,
    },
    /// Destinations that receive no chute.
    #[error(
        "mapping{at} is invalid: destination(s) {details} have no chute; every destination 0 to {} needs at least one (repair the mapping)",
        .n.saturating_sub(1)
    )]
    DestinationWithoutChute {
        /// Position in a batch, or empty.
        at: String,
        /// Number of destinations.
        n: usize,
        /// The destinations (truncated).
        details: String,
    },
    /// A mapping that breaks the problem's chute rules (a disabled chute given a destination, a pinned chute moved).
    #[error(
        "mapping{at} breaks the chute rules: {details}; repair it (tmo.repair keeps the rules)"
    )]
    RuleBroken {
        /// Position in a batch, or empty.
        at: String,
        /// The broken rules (truncated).
        details: String,
    },
    /// Cell ids in a mapping file that are not chutes.
    #[error("mapping names cell id(s) {details} that are not chutes of floor {floor}")]
    NotAChute {
        /// Floor name.
        floor: String,
        /// The ids (truncated).
        details: String,
    },
    /// A chute listed twice or not at all in a mapping file.
    #[error("mapping file is invalid: {0}")]
    MappingFormat(String),
    /// A repair asked for on a floor with fewer chutes than destinations.
    #[error("cannot repair: {chutes} chutes cannot give each of the {destinations} destinations a chute; use at most {chutes} destinations or a floor with at least {destinations} chutes")]
    RepairTooFewChutes {
        /// Chutes M.
        chutes: usize,
        /// Destinations N.
        destinations: usize,
    },
    /// A repair whose volume bounds U_j leave no room for every chute.
    #[error("cannot repair: the {chutes} chutes exceed the total volume bound sum U_j = {capacity} of the {destinations} destinations; raise delta (U_j = ceil(max(1, delta * M * v_j))) or use more destinations")]
    RepairCapacity {
        /// Chutes M.
        chutes: usize,
        /// Sum of the bounds.
        capacity: u64,
        /// Destinations N.
        destinations: usize,
    },
    /// An I/O failure.
    #[error("cannot access {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A plan that breaks the rules of motion: a bug in the planner.
    #[error("internal error, please report it: {0}")]
    Plan(#[from] PlanViolation),
    /// Some other broken invariant.
    #[error("internal error, please report it: {0}")]
    Internal(String),
}

impl Error {
    /// The broad class of this error.
    pub fn kind(&self) -> ErrorKind {
        use Error::*;
        match self {
            EmptyFloor
            | RaggedRow { .. }
            | UnknownCell { .. }
            | FloorTooLarge { .. }
            | NoWorkstations
            | NoChutes
            | ChuteWithoutEndpoint { .. }
            | Disconnected { .. }
            | PathsTooLong { .. }
            | FloorFormat { .. } => ErrorKind::Floor,
            MappingLength { .. }
            | BatchShape { .. }
            | DestinationOutOfRange { .. }
            | DestinationWithoutChute { .. }
            | NotAChute { .. }
            | RuleBroken { .. }
            | MappingFormat(_) => ErrorKind::Mapping,
            TooManyAgents { .. }
            | BadDestinationCount { .. }
            | BadWeights(_)
            | BadChuteRules(_)
            | BadScenarios(_)
            | BadParameter { .. }
            | TooMuchMemory { .. }
            | UnknownPreset(_)
            | UnknownSetup(_)
            | RepairTooFewChutes { .. }
            | RepairCapacity { .. } => ErrorKind::Config,
            Io { .. } => ErrorKind::Io,
            Plan(_) | Internal(_) | Cancelled => ErrorKind::Internal,
        }
    }
}

/// What is wrong with a plan.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ViolationKind {
    /// `from` and `to` have different lengths.
    Shape,
    /// A robot jumps to a non-adjacent cell.
    NotAdjacent {
        /// Robot.
        agent: usize,
    },
    /// A robot moves onto a chute, an obstacle or off the grid.
    NotTraversable {
        /// Robot.
        agent: usize,
    },
    /// Two robots end on the same cell.
    Vertex {
        /// First robot.
        a: usize,
        /// Second robot.
        b: usize,
    },
    /// Two robots exchange cells.
    Swap {
        /// First robot.
        a: usize,
        /// Second robot.
        b: usize,
    },
}

/// A rule broken at timestep `step`, with the cells involved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlanViolation {
    /// Timestep of the move (0 = the first move).
    pub step: usize,
    /// The broken rule and the robots involved.
    pub kind: ViolationKind,
    /// The cell moved from (of the first robot involved).
    pub from: u32,
    /// The cell moved to (of the first robot involved).
    pub to: u32,
}

impl fmt::Display for PlanViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid plan at step {}: ", self.step)?;
        match &self.kind {
            ViolationKind::Shape => write!(f, "from and to have different lengths"),
            ViolationKind::NotAdjacent { agent } => {
                write!(
                    f,
                    "robot {agent} jumps from cell {} to non-adjacent cell {}",
                    self.from, self.to
                )
            }
            ViolationKind::NotTraversable { agent } => {
                write!(
                    f,
                    "robot {agent} moves from cell {} onto non-traversable cell {}",
                    self.from, self.to
                )
            }
            ViolationKind::Vertex { a, b } => {
                write!(f, "robots {a} and {b} both end on cell {}", self.to)
            }
            ViolationKind::Swap { a, b } => {
                write!(
                    f,
                    "robots {a} and {b} swap cells {} and {}",
                    self.from, self.to
                )
            }
        }
    }
}

impl std::error::Error for PlanViolation {}

/// Result alias used throughout tmo-core.
pub type Result<T> = std::result::Result<T, Error>;

/// Formats at most `max` items of a list, with "... (k more)" when truncated.
pub(crate) fn short_list<T: std::fmt::Display>(items: &[T], max: usize) -> String {
    let mut s: Vec<String> = items.iter().take(max).map(|x| x.to_string()).collect();
    if items.len() > max {
        s.push(format!("... ({} more)", items.len() - max));
    }
    s.join(", ")
}
