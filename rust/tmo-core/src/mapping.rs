//! Task mappings: `theta[i]` is the destination of chute i. This module checks them and turns a
//! valid one into the per-destination tables the simulator needs.
//!
//! A disabled chute ([`crate::rules`]) has the entry [`NO_DESTINATION`] and serves no destination: it has no drop
//! candidates, so no robot is ever sent to it.

use crate::error::{short_list, Error, Result};
use crate::floor::Floor;
use crate::problem::Problem;
use crate::rules::ChuteRules;
pub use crate::rules::NO_DESTINATION;

/// A checked mapping's entry for a disabled chute (see [`check`]).
pub const UNASSIGNED: u32 = u32::MAX;

/// One way in which a mapping is not valid for its problem.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Violation {
    /// The mapping's length differs from the number of chutes.
    Length {
        /// Entries given.
        got: usize,
        /// Chutes on the floor.
        expected: usize,
    },
    /// Chute `chute` has destination `dest` outside `0..N`.
    OutOfRange {
        /// Chute index.
        chute: usize,
        /// The value.
        dest: i64,
    },
    /// Destination `dest` has no chute.
    NoChute {
        /// Destination index.
        dest: usize,
    },
    /// Disabled chute `chute` has destination `dest` instead of [`NO_DESTINATION`].
    DisabledAssigned {
        /// Chute index.
        chute: usize,
        /// The value.
        dest: i64,
    },
    /// Pinned chute `chute` has destination `dest` instead of its pin `pinned`.
    PinMoved {
        /// Chute index.
        chute: usize,
        /// The value.
        dest: i64,
        /// The destination it is pinned to.
        pinned: u32,
    },
}

/// Every violation of `theta` (destinations per chute) for `n_destinations` destinations on a floor of
/// `n_chutes` chutes without chute rules. Empty means valid. A wrong length is reported alone.
pub fn violations(theta: &[i64], n_chutes: usize, n_destinations: usize) -> Vec<Violation> {
    violations_with(theta, n_chutes, n_destinations, &ChuteRules::none())
}

/// [`violations`] under chute rules: a disabled chute must be [`NO_DESTINATION`] (and serves no destination), a
/// pinned chute must keep its pin. Violations come by chute (out of range, disabled, pinned), then by destination.
pub fn violations_with(
    theta: &[i64],
    n_chutes: usize,
    n_destinations: usize,
    rules: &ChuteRules,
) -> Vec<Violation> {
    if theta.len() != n_chutes {
        return vec![Violation::Length {
            got: theta.len(),
            expected: n_chutes,
        }];
    }
    let mut out = Vec::new();
    let mut has = vec![false; n_destinations];
    for (chute, &d) in theta.iter().enumerate() {
        if rules.is_disabled(chute) {
            if d != NO_DESTINATION {
                out.push(Violation::DisabledAssigned { chute, dest: d });
            }
        } else if d < 0 || d as u64 >= n_destinations as u64 {
            out.push(Violation::OutOfRange { chute, dest: d });
        } else {
            if let Some(p) = rules.pinned(chute).filter(|&p| i64::from(p) != d) {
                out.push(Violation::PinMoved {
                    chute,
                    dest: d,
                    pinned: p,
                });
            }
            has[d as usize] = true;
        }
    }
    out.extend(
        has.iter()
            .enumerate()
            .filter(|(_, &h)| !h)
            .map(|(dest, _)| Violation::NoChute { dest }),
    );
    out
}

/// Checks `theta` and converts it to `u32` destinations ([`UNASSIGNED`] for disabled chutes). `at` names the
/// mapping's position in a batch.
pub fn check(theta: &[i64], problem: &Problem, at: Option<usize>) -> Result<Vec<u32>> {
    let n = problem.n_destinations();
    let m = problem.floor().n_chutes();
    let at = at.map(|i| format!(" {i}")).unwrap_or_default();
    let v = violations_with(theta, m, n, problem.rules());
    if let Some(Violation::Length { got, expected }) = v.first() {
        return Err(Error::MappingLength {
            at,
            got: *got,
            expected: *expected,
        });
    }
    let bad: Vec<String> = v
        .iter()
        .filter_map(|x| match x {
            Violation::OutOfRange { chute, dest } => Some(format!("chute {chute} -> {dest}")),
            _ => None,
        })
        .collect();
    if !bad.is_empty() {
        return Err(Error::DestinationOutOfRange {
            at,
            n,
            details: short_list(&bad, 5),
        });
    }
    let broken: Vec<String> = v
        .iter()
        .filter_map(|x| match x {
            Violation::DisabledAssigned { chute, dest } => Some(format!(
                "disabled chute {chute} -> {dest} (use {NO_DESTINATION})"
            )),
            Violation::PinMoved {
                chute,
                dest,
                pinned,
            } => Some(format!("chute {chute} pinned to {pinned} -> {dest}")),
            _ => None,
        })
        .collect();
    if !broken.is_empty() {
        return Err(Error::RuleBroken {
            at,
            details: short_list(&broken, 5),
        });
    }
    let missing: Vec<usize> = v
        .iter()
        .filter_map(|x| match x {
            Violation::NoChute { dest } => Some(*dest),
            _ => None,
        })
        .collect();
    if !missing.is_empty() {
        return Err(Error::DestinationWithoutChute {
            at,
            n,
            details: short_list(&missing, 8),
        });
    }
    Ok(theta
        .iter()
        .map(|&d| {
            if d == NO_DESTINATION {
                UNASSIGNED
            } else {
                d as u32
            }
        })
        .collect())
}

/// A drop candidate: an endpoint (as a target index) of a chute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Candidate {
    /// Target index of the endpoint.
    pub target: u32,
    /// Chute index.
    pub chute: u32,
}

/// The tables the simulator derives from one valid mapping.
#[derive(Debug, Clone)]
pub struct MappingPlan {
    /// Destination of each chute.
    pub dest_of_chute: Vec<u32>,
    /// Drop candidates of each destination: its chutes in ascending index, each chute's endpoints in E, N, W, S
    /// order (an endpoint shared by two chutes appears once per chute). Flattened; see `cand_start`.
    pub candidates: Vec<Candidate>,
    /// `candidates[cand_start[d]..cand_start[d + 1]]` belong to destination d.
    pub cand_start: Vec<u32>,
    /// Spread x_d of each destination: mean Euclidean distance of its chutes from their centroid.
    pub spread: Vec<f64>,
    /// For each workstation w, a permutation of every destination's candidates sorted by the path length from w
    /// (stable, so ties keep candidate order): `by_ws[w * candidates.len() + cand_start[d] + k]` is the index
    /// (within destination d's candidates) of the k-th nearest one. Drops are always assigned at a workstation,
    /// so target assignment can stop scanning once the distance alone exceeds the best cost found.
    pub by_ws: Vec<u32>,
}

impl MappingPlan {
    /// Builds the plan of a valid mapping (`theta` from [`check`]).
    pub fn new(floor: &Floor, theta: &[u32], n_destinations: usize) -> Self {
        let chutes_of = chutes_by_destination(theta, n_destinations);
        let mut candidates = Vec::new();
        let mut cand_start = Vec::with_capacity(n_destinations + 1);
        let mut spread = Vec::with_capacity(n_destinations);
        for chutes in &chutes_of {
            cand_start.push(candidates.len() as u32);
            for &c in chutes {
                for &e in floor.endpoints_of(c as usize) {
                    candidates.push(Candidate {
                        target: floor.target_of_cell(e),
                        chute: c,
                    });
                }
            }
            spread.push(spread_of(floor, chutes));
        }
        cand_start.push(candidates.len() as u32);
        let tables = floor.tables();
        let total = candidates.len();
        let mut by_ws = Vec::with_capacity(floor.workstations().len() * total);
        for &w in floor.workstations() {
            for seg in cand_start.windows(2) {
                let own = &candidates[seg[0] as usize..seg[1] as usize];
                let mut idx: Vec<u32> = (0..own.len() as u32).collect();
                idx.sort_by_key(|&k| tables.dist(own[k as usize].target, w));
                by_ws.extend_from_slice(&idx);
            }
        }
        MappingPlan {
            dest_of_chute: theta.to_vec(),
            candidates,
            cand_start,
            spread,
            by_ws,
        }
    }

    /// Drop candidates of destination `d`.
    #[inline]
    pub fn candidates_of(&self, d: usize) -> &[Candidate] {
        &self.candidates[self.cand_start[d] as usize..self.cand_start[d + 1] as usize]
    }

    /// Destination `d`'s candidates and their order by distance from workstation number `w` (see `by_ws`).
    #[inline]
    pub fn candidates_from_workstation(&self, d: usize, w: usize) -> (&[Candidate], &[u32]) {
        let (a, b) = (self.cand_start[d] as usize, self.cand_start[d + 1] as usize);
        let base = w * self.candidates.len();
        (&self.candidates[a..b], &self.by_ws[base + a..base + b])
    }
}

/// The chutes of each destination, in ascending index (`theta` from [`check`]; disabled chutes serve none).
fn chutes_by_destination(theta: &[u32], n_destinations: usize) -> Vec<Vec<u32>> {
    let mut chutes_of: Vec<Vec<u32>> = vec![Vec::new(); n_destinations];
    for (i, &d) in theta.iter().enumerate() {
        if let Some(list) = chutes_of.get_mut(d as usize) {
            list.push(i as u32);
        }
    }
    chutes_of
}

/// The base closed time `closed_coef * x_d^2 + closed_base` of each chute, from its destination's spread (0 for a
/// disabled chute, which never fills).
pub fn base_closed_times(plan: &MappingPlan, closed_coef: f64, closed_base: f64) -> Vec<f64> {
    plan.dest_of_chute
        .iter()
        .map(|&d| {
            plan.spread
                .get(d as usize)
                .map_or(0.0, |x| closed_coef * x.powi(2) + closed_base)
        })
        .collect()
}

/// The spread x_d of every destination of a valid mapping (`theta` from [`check`]), as the simulator uses it
/// for closed times: [`spread_of`] the destination's chutes.
pub fn spreads(floor: &Floor, theta: &[u32], n_destinations: usize) -> Vec<f64> {
    chutes_by_destination(theta, n_destinations)
        .iter()
        .map(|chutes| spread_of(floor, chutes))
        .collect()
}

/// Mean Euclidean distance of the given chutes from their centroid, in (row, col) cells; 0 for fewer than two.
pub fn spread_of(floor: &Floor, chutes: &[u32]) -> f64 {
    if chutes.len() < 2 {
        return 0.0;
    }
    let pts: Vec<(f64, f64)> = chutes
        .iter()
        .map(|&c| floor.position(floor.chutes()[c as usize]))
        .collect();
    let n = pts.len() as f64;
    let cr = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let cc = pts.iter().map(|p| p.1).sum::<f64>() / n;
    pts.iter()
        .map(|p| ((p.0 - cr).powi(2) + (p.1 - cc).powi(2)).sqrt())
        .sum::<f64>()
        / n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn violations_listed() {
        assert_eq!(
            violations(&[0, 1], 3, 2),
            vec![Violation::Length {
                got: 2,
                expected: 3
            }]
        );
        assert_eq!(
            violations(&[0, 5, -1], 3, 3),
            vec![
                Violation::OutOfRange { chute: 1, dest: 5 },
                Violation::OutOfRange { chute: 2, dest: -1 },
                Violation::NoChute { dest: 1 },
                Violation::NoChute { dest: 2 }
            ]
        );
        assert!(violations(&[1, 0, 1], 3, 2).is_empty());
    }

    #[test]
    fn plan_candidates_and_spread() {
        let f = Floor::from_rows("t", &["w....", ".e.e.", "e@e@e", ".e.e.", "....w"]).unwrap();
        let plan = MappingPlan::new(&f, &[1, 1], 2);
        assert!(plan.candidates_of(0).is_empty());
        let c = plan.candidates_of(1);
        assert_eq!(c.len(), 8);
        // shared endpoint 12 appears for both chutes
        let t12 = f.target_of_cell(12);
        assert_eq!(c.iter().filter(|x| x.target == t12).count(), 2);
        assert_eq!(
            c[0],
            Candidate {
                target: t12,
                chute: 0
            }
        );
        assert!((plan.spread[1] - 1.0).abs() < 1e-12);
        assert_eq!(spreads(&f, &[1, 1], 2), plan.spread);
        assert_eq!(spreads(&f, &[0, 1], 2), vec![0.0, 0.0]);
    }
}
