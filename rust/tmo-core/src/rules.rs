//! Operating rules of a floor's chutes: chutes out of service and chutes whose destination is fixed.
//!
//! A *disabled* chute is out of service: it has no destination (its mapping entry is [`NO_DESTINATION`]), no robot
//! is ever sent to it, so it never opens, fills or closes. A *pinned* chute keeps a fixed destination (a carrier's
//! dedicated chute, say): every valid mapping gives it that destination. A problem without rules (the default) has
//! every chute in service and none pinned.

use crate::error::{Error, Result};

/// The mapping entry of a disabled chute: it serves no destination.
pub const NO_DESTINATION: i64 = -1;

/// Which chutes are out of service and which have a fixed destination.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ChuteRules {
    /// `disabled[i]`: chute i is out of service (empty when no chute is).
    disabled: Vec<bool>,
    /// `pinned[i]`: the fixed destination of chute i, if any (empty when no chute is pinned).
    pinned: Vec<Option<u32>>,
}

impl ChuteRules {
    /// No rule: every chute in service, none pinned.
    pub fn none() -> Self {
        ChuteRules::default()
    }

    /// Rules for a floor of `n_chutes` chutes and `n_destinations` destinations: the `disabled` chute indices and
    /// the `(chute, destination)` pins.
    ///
    /// Errors ([`Error::BadChuteRules`]): a chute index outside `0..n_chutes`, a destination outside
    /// `0..n_destinations`, a chute listed twice, a chute both disabled and pinned, or fewer chutes in service than
    /// destinations (every destination needs one).
    ///
    /// ```
    /// use tmo_core::rules::ChuteRules;
    /// let r = ChuteRules::new(4, 2, &[3], &[(0, 1)]).unwrap();
    /// assert!(r.is_disabled(3) && r.pinned(0) == Some(1) && r.n_enabled(4) == 3);
    /// assert!(ChuteRules::new(4, 2, &[3], &[(3, 1)]).is_err());
    /// ```
    pub fn new(
        n_chutes: usize,
        n_destinations: usize,
        disabled: &[usize],
        pinned: &[(usize, usize)],
    ) -> Result<Self> {
        let bad = |msg: String| Err(Error::BadChuteRules(msg));
        let chute_range = |c: usize, what: &str| {
            if c >= n_chutes {
                Err(Error::BadChuteRules(format!(
                    "{what} chute {c} does not exist: the floor has chutes 0 to {}",
                    n_chutes.saturating_sub(1)
                )))
            } else {
                Ok(())
            }
        };
        let mut off = vec![false; n_chutes];
        for &c in disabled {
            chute_range(c, "disabled")?;
            if off[c] {
                return bad(format!(
                    "disabled chute {c} is listed twice; list each chute once"
                ));
            }
            off[c] = true;
        }
        let mut pins = vec![None; n_chutes];
        for &(c, d) in pinned {
            chute_range(c, "pinned")?;
            if d >= n_destinations {
                return bad(format!(
                    "chute {c} is pinned to destination {d}, but the destinations are 0 to {} (N = {n_destinations})",
                    n_destinations.saturating_sub(1)
                ));
            }
            if pins[c].is_some() {
                return bad(format!(
                    "pinned chute {c} is listed twice; pin each chute once"
                ));
            }
            if off[c] {
                return bad(format!(
                    "chute {c} is both pinned and disabled; a chute out of service serves no destination"
                ));
            }
            pins[c] = Some(d as u32);
        }
        let enabled = n_chutes - disabled.len();
        if enabled < n_destinations {
            return bad(format!(
                "{} of the {n_chutes} chutes are disabled, which leaves {enabled} for {n_destinations} destinations; \
                 every destination needs a chute in service",
                disabled.len()
            ));
        }
        Ok(ChuteRules {
            disabled: if disabled.is_empty() { Vec::new() } else { off },
            pinned: if pinned.is_empty() { Vec::new() } else { pins },
        })
    }

    /// Whether there is no rule.
    pub fn is_empty(&self) -> bool {
        self.disabled.is_empty() && self.pinned.is_empty()
    }

    /// Whether chute `c` is out of service.
    #[inline]
    pub fn is_disabled(&self, c: usize) -> bool {
        self.disabled.get(c).copied().unwrap_or(false)
    }

    /// The fixed destination of chute `c`, if it is pinned.
    #[inline]
    pub fn pinned(&self, c: usize) -> Option<u32> {
        self.pinned.get(c).copied().flatten()
    }

    /// The disabled chutes, ascending.
    pub fn disabled_chutes(&self) -> Vec<usize> {
        (0..self.disabled.len())
            .filter(|&c| self.disabled[c])
            .collect()
    }

    /// The pinned chutes and their destinations, by ascending chute.
    pub fn pinned_chutes(&self) -> Vec<(usize, u32)> {
        (0..self.pinned.len())
            .filter_map(|c| self.pinned[c].map(|d| (c, d)))
            .collect()
    }

    /// The number of chutes in service on a floor of `n_chutes` chutes.
    pub fn n_enabled(&self, n_chutes: usize) -> usize {
        n_chutes - self.disabled.iter().filter(|&&d| d).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_are_checked() {
        assert!(ChuteRules::none().is_empty());
        let r = ChuteRules::new(5, 2, &[4, 0], &[(2, 1)]).unwrap();
        assert_eq!(r.disabled_chutes(), vec![0, 4]);
        assert_eq!(r.pinned_chutes(), vec![(2, 1)]);
        assert_eq!(r.n_enabled(5), 3);
        assert!(!r.is_disabled(1) && r.pinned(1).is_none());
        for (dis, pin, needle) in [
            (vec![5], vec![], "does not exist"),
            (vec![1, 1], vec![], "twice"),
            (vec![], vec![(0, 2)], "destinations are 0 to 1"),
            (vec![], vec![(0, 1), (0, 0)], "twice"),
            (vec![0, 1, 2, 3], vec![], "leaves 1 for 2"),
        ] {
            let e = ChuteRules::new(5, 2, &dis, &pin).unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
        }
    }
}
