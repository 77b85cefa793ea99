//! The limits that keep accepted input from aborting the process: memory needs are computed before anything is
//! allocated and refused past the memory budget ([`memory_budget`]), and the counts that name random streams stay
//! within the range where every stream is distinct.
//!
//! The budget is [`DEFAULT_MEMORY_BUDGET`] (2 GiB) unless the environment variable [`MEMORY_BUDGET_VAR`]
//! (`TMO_MEMORY_BUDGET_MB`) gives another number of MiB; it is read at every check, so a process may change it
//! between two floors.
//!
//! A leaf module: it only computes and compares.

use crate::error::{Error, Result};

/// The memory budget (bytes) when [`MEMORY_BUDGET_VAR`] is not set: the most one allocation of tmo may need (the
/// tables of a floor, the positions a batch records). 2 GiB.
pub const DEFAULT_MEMORY_BUDGET: u64 = 2 << 30;

/// The environment variable that overrides [`DEFAULT_MEMORY_BUDGET`]: a whole number of MiB, at least 1.
pub const MEMORY_BUDGET_VAR: &str = "TMO_MEMORY_BUDGET_MB";

/// The most worker threads a batch may ask for.
pub const MAX_THREADS: usize = 1024;

/// The most robots a problem may have: robot ids are `u16`, and `u16::MAX` marks "no robot" in the planner.
pub const MAX_AGENTS: usize = 65_534;

/// Mapping indices of the seed derivation are below this (`index_offset + B`): the stream id is
/// `index << 32 | simulation`, so a larger index would repeat the stream of a smaller one.
pub const MAX_MAPPING_INDEX: u64 = 1 << 32;

/// Targets whose breadth-first searches the table build holds at once (see [`table_build_bytes`]).
pub const TABLE_BLOCK: usize = 64;

/// Checks a thread count: `None` (all cores) or 1 to [`MAX_THREADS`].
///
/// # Errors
/// [`Error::BadParameter`] otherwise.
pub fn check_threads(n_threads: Option<usize>) -> Result<()> {
    match n_threads {
        Some(n) if n == 0 || n > MAX_THREADS => Err(Error::BadParameter {
            name: "n_threads",
            value: n.to_string(),
            fix: format!("use 1 to {MAX_THREADS} threads, or None for all cores"),
        }),
        _ => Ok(()),
    }
}

/// Number of threads used for `n_threads` (`None` = all available cores).
pub fn resolve_threads(n_threads: Option<usize>) -> usize {
    n_threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// The memory budget in bytes: [`MEMORY_BUDGET_VAR`] in MiB when it is set, else [`DEFAULT_MEMORY_BUDGET`].
///
/// # Errors
/// [`Error::BadParameter`] naming the variable when it is set but is not a whole number of MiB of at least 1.
pub fn memory_budget() -> Result<u64> {
    match std::env::var(MEMORY_BUDGET_VAR) {
        Err(std::env::VarError::NotPresent) => Ok(DEFAULT_MEMORY_BUDGET),
        Ok(s) => parse_budget_mib(&s),
        Err(std::env::VarError::NotUnicode(s)) => parse_budget_mib(&s.to_string_lossy()),
    }
}

/// A budget of `s` MiB, as [`MEMORY_BUDGET_VAR`] gives it.
fn parse_budget_mib(s: &str) -> Result<u64> {
    s.trim()
        .parse::<u64>()
        .ok()
        .filter(|&mib| mib >= 1)
        .map(|mib| mib.saturating_mul(1 << 20))
        .ok_or_else(|| Error::BadParameter {
            name: MEMORY_BUDGET_VAR,
            value: format!("{s:?}"),
            fix: "set it to a whole number of MiB, at least 1 (e.g. 8192), or unset it for the 2048 MiB default"
                .into(),
        })
}

/// Bytes the distance tables of a floor with `n_cells` cells and `n_targets` targets hold: the `u16` table
/// `L(cell, target)`, the 4-bit masks of the closer neighbours (two cells per byte) and one byte of
/// traversable-neighbour mask per cell.
pub fn table_bytes(n_cells: usize, n_targets: usize) -> u64 {
    let cells = n_cells as u64;
    let targets = n_targets as u64;
    cells
        .saturating_mul(targets)
        .saturating_mul(2)
        .saturating_add(cells.div_ceil(2).saturating_mul(targets))
        .saturating_add(cells)
}

/// Bytes the building of those tables needs at its peak: [`table_bytes`], the distances of one block of
/// [`TABLE_BLOCK`] targets (`u16` per cell each) and a breadth-first queue (`u32` per cell) for each of
/// `n_threads` threads.
pub fn table_build_bytes(n_cells: usize, n_targets: usize, n_threads: usize) -> u64 {
    let cells = n_cells as u64;
    let block = n_targets.min(TABLE_BLOCK) as u64;
    table_bytes(n_cells, n_targets)
        .saturating_add(cells.saturating_mul(block).saturating_mul(2))
        .saturating_add(cells.saturating_mul(4).saturating_mul(n_threads as u64))
}

/// Bytes of the per-cell arrays of a floor of `n_cells` cells besides its tables (kinds, target index,
/// traversable ids and the checks' scratch): 16 per cell, an upper bound.
pub fn floor_bytes(n_cells: usize) -> u64 {
    (n_cells as u64).saturating_mul(16)
}

/// Bytes of the robot positions a batch records: `(T + 1) x N_a` cells of 4 bytes per simulation.
pub fn positions_bytes(n_simulations: u64, horizon: u32, n_agents: usize) -> u64 {
    n_simulations
        .saturating_mul(horizon as u64 + 1)
        .saturating_mul(n_agents as u64)
        .saturating_mul(4)
}

/// Checks that `what` fits into the memory budget ([`memory_budget`]).
///
/// # Errors
/// [`Error::TooMuchMemory`] naming `what`, the need and the budget, and `fix`; [`Error::BadParameter`] if
/// [`MEMORY_BUDGET_VAR`] is set to something that is not a budget.
pub fn check_memory(what: &'static str, bytes: u64, fix: &str) -> Result<()> {
    check_memory_within(what, bytes, memory_budget()?, fix)
}

/// [`check_memory`] against the budget `budget` (bytes) instead of [`memory_budget`].
///
/// # Errors
/// [`Error::TooMuchMemory`] naming `what`, the need and the budget, and `fix`.
pub fn check_memory_within(what: &'static str, bytes: u64, budget: u64, fix: &str) -> Result<()> {
    if bytes > budget {
        return Err(Error::TooMuchMemory {
            what,
            need_mib: bytes.div_ceil(1 << 20),
            budget_mib: budget >> 20,
            fix: format!(
                "{fix}, or raise the budget: set the environment variable {MEMORY_BUDGET_VAR} to at least {} \
                 (MiB)",
                bytes.div_ceil(1 << 20)
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_refuses_only_past_it() {
        let budget = DEFAULT_MEMORY_BUDGET;
        assert!(check_memory_within("x", budget, budget, "").is_ok());
        let e = check_memory_within("distance tables", budget + 1, budget, "use a smaller floor")
            .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("distance tables would need 2049 MiB, more than tmo's budget of 2048 MiB"),
            "{msg}"
        );
        assert!(
            msg.contains(
                "use a smaller floor, or raise the budget: set the environment variable \
                 TMO_MEMORY_BUDGET_MB to at least 2049"
            ),
            "{msg}"
        );
        assert_eq!(positions_bytes(u64::MAX, u32::MAX, usize::MAX), u64::MAX);
        assert_eq!(table_bytes(10, 3), 10 * 3 * 2 + 5 * 3 + 10);
        assert_eq!(table_bytes(usize::MAX, usize::MAX), u64::MAX);
        assert_eq!(
            table_build_bytes(10, 3, 2),
            table_bytes(10, 3) + 10 * 3 * 2 + 2 * 10 * 4
        );
    }

    #[test]
    fn budgets_in_mib_parse_and_bad_ones_name_the_variable() {
        assert_eq!(parse_budget_mib("1").unwrap(), 1 << 20);
        assert_eq!(parse_budget_mib(" 8192 ").unwrap(), 8192 << 20);
        for bad in ["0", "-5", "2.5", "lots", ""] {
            let e = parse_budget_mib(bad).unwrap_err().to_string();
            assert!(
                e.contains("TMO_MEMORY_BUDGET_MB") && e.contains("whole number of MiB"),
                "{e}"
            );
        }
    }
}
