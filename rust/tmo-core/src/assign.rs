//! Greedy target assignment: a robot at cell v is sent to the candidate g minimising
//! `L(v, g) + alpha * N_r(g)`, where N_r(g) counts the robots currently heading to g. Ties go to the first candidate.
//! Integral alpha takes an integer fast path with identical results.

use crate::dist::DistTables;
use crate::mapping::Candidate;

/// Per-target counters and the cost function.
#[derive(Debug, Clone)]
pub struct Assigner {
    alpha: f64,
    alpha_int: Option<u64>,
    /// Robots heading to each target (N_r).
    pub n_r: Vec<u32>,
}

impl Assigner {
    /// An assigner for `n_targets` targets.
    pub fn new(alpha: f64, n_targets: usize) -> Self {
        let alpha_int =
            (alpha.fract() == 0.0 && (0.0..=4.0e9).contains(&alpha)).then_some(alpha as u64);
        Assigner {
            alpha,
            alpha_int,
            n_r: vec![0; n_targets],
        }
    }

    /// The best of the candidates produced by `cands` (target index, payload) for a robot whose distance row
    /// (distances from its cell to every target) is `row`; `None` when there is no candidate.
    #[inline]
    fn best<T: Copy>(
        &self,
        row: &[u16],
        cands: impl Iterator<Item = (u32, T)>,
    ) -> Option<(u32, T)> {
        let mut best = None;
        if let Some(a) = self.alpha_int {
            let mut best_cost = u64::MAX;
            for (t, p) in cands {
                let cost = row[t as usize] as u64 + a * self.n_r[t as usize] as u64;
                if cost < best_cost {
                    best_cost = cost;
                    best = Some((t, p));
                }
            }
        } else {
            let mut best_cost = f64::INFINITY;
            for (t, p) in cands {
                let cost = row[t as usize] as f64 + self.alpha * self.n_r[t as usize] as f64;
                if cost < best_cost {
                    best_cost = cost;
                    best = Some((t, p));
                }
            }
        }
        best
    }

    /// Chooses a workstation (targets `0..n_workstations`) for a robot at `cell` and counts the robot toward it.
    pub fn workstation(&mut self, tables: &DistTables, cell: u32, n_workstations: usize) -> u32 {
        let row = tables.row(cell);
        let (t, ()) = self
            .best(row, (0..n_workstations as u32).map(|t| (t, ())))
            .expect("a floor has workstations");
        self.n_r[t as usize] += 1;
        t
    }

    /// Chooses among drop candidates whose chute passes `open` and counts the robot toward the chosen endpoint.
    pub fn drop(
        &mut self,
        tables: &DistTables,
        cell: u32,
        cands: &[Candidate],
        open: impl Fn(u32) -> bool,
    ) -> Option<Candidate> {
        let row = tables.row(cell);
        let (t, c) = self.best(
            row,
            cands
                .iter()
                .filter(|c| open(c.chute))
                .map(|c| (c.target, *c)),
        )?;
        self.n_r[t as usize] += 1;
        Some(c)
    }

    /// The same choice as [`Assigner::drop`], scanning the candidates in `order` (ascending distance from `cell`,
    /// see [`crate::mapping::MappingPlan::by_ws`]) and stopping as soon as the distance alone exceeds the best cost
    /// found, since the congestion term is never negative. Ties still go to the first candidate in candidate order.
    pub fn drop_sorted(
        &mut self,
        tables: &DistTables,
        cell: u32,
        cands: &[Candidate],
        order: &[u32],
        open: impl Fn(u32) -> bool,
    ) -> Option<Candidate> {
        let row = tables.row(cell);
        let mut best_k = u32::MAX;
        if let Some(a) = self.alpha_int {
            let mut best_cost = u64::MAX;
            for &k in order {
                let c = cands[k as usize];
                let l = row[c.target as usize] as u64;
                if l > best_cost {
                    break;
                }
                let cost = l + a * self.n_r[c.target as usize] as u64;
                if (cost < best_cost || (cost == best_cost && k < best_k)) && open(c.chute) {
                    best_cost = cost;
                    best_k = k;
                }
            }
        } else {
            let mut best_cost = f64::INFINITY;
            for &k in order {
                let c = cands[k as usize];
                let l = row[c.target as usize] as f64;
                if l > best_cost {
                    break;
                }
                let cost = l + self.alpha * self.n_r[c.target as usize] as f64;
                if (cost < best_cost || (cost == best_cost && k < best_k)) && open(c.chute) {
                    best_cost = cost;
                    best_k = k;
                }
            }
        }
        let c = *cands.get(best_k as usize)?;
        self.n_r[c.target as usize] += 1;
        Some(c)
    }

    /// A robot reached target `t`.
    #[inline]
    pub fn arrived(&mut self, t: u32) {
        self.n_r[t as usize] -= 1;
    }
}
