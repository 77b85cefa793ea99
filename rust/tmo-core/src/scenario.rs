//! Volume scenarios: alternative destination volumes a problem may be evaluated under (a weekday and a peak day,
//! say), each with a name and a probability.
//!
//! The simulator runs one volume at a time; a problem's scenarios are data that callers evaluate one by one with
//! [`crate::Problem::scenario_problem`], on the same random streams (common random numbers).

use crate::error::{Error, Result};
use crate::weights;

/// One volume profile of a problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Its name, unique within the problem.
    pub name: String,
    /// Its probability (any positive scale; [`check`] normalises the set to sum 1).
    pub probability: f64,
    /// The destination weights, normalised over all N entries (recirculation last).
    pub weights: Vec<f64>,
}

/// Checks scenarios for a problem of `n_destinations` destinations and returns them with their weights
/// normalised and their probabilities scaled to sum 1.
///
/// Errors ([`Error::BadScenarios`]): an empty or repeated name, a probability that is not finite and > 0, or
/// weights that [`weights::normalise`] refuses (named with the scenario).
pub fn check(scenarios: Vec<Scenario>, n_destinations: usize) -> Result<Vec<Scenario>> {
    let bad = |msg: String| Err(Error::BadScenarios(msg));
    let mut seen = std::collections::HashSet::new();
    let mut total = 0.0;
    for s in &scenarios {
        if s.name.trim().is_empty() {
            return bad("a scenario has an empty name; give each scenario a name".into());
        }
        if !seen.insert(s.name.as_str()) {
            return bad(format!(
                "scenario {:?} is given twice; names must be unique",
                s.name
            ));
        }
        if !(s.probability.is_finite() && s.probability > 0.0) {
            return bad(format!(
                "scenario {:?} has probability {}; use a finite number > 0 (any scale: they are normalised)",
                s.name, s.probability
            ));
        }
        total += s.probability;
    }
    if !total.is_finite() {
        return bad(
            "the scenario probabilities sum to more than the largest float; scale them down".into(),
        );
    }
    scenarios
        .into_iter()
        .map(|s| {
            let w = weights::normalise(&s.weights, n_destinations)
                .map_err(|e| Error::BadScenarios(format!("scenario {:?}: {e}", s.name)))?;
            Ok(Scenario {
                probability: s.probability / total,
                weights: w,
                name: s.name,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sc(name: &str, p: f64, w: &[f64]) -> Scenario {
        Scenario {
            name: name.into(),
            probability: p,
            weights: w.to_vec(),
        }
    }

    #[test]
    fn scenarios_are_normalised_and_checked() {
        let s = check(
            vec![sc("a", 1.0, &[2.0, 2.0]), sc("b", 3.0, &[1.0, 0.0])],
            2,
        )
        .unwrap();
        assert_eq!(s[0].probability, 0.25);
        assert_eq!(s[0].weights, vec![0.5, 0.5]);
        for (v, needle) in [
            (vec![sc("", 1.0, &[1.0, 0.0])], "empty name"),
            (
                vec![sc("a", 1.0, &[1.0, 0.0]), sc("a", 1.0, &[1.0, 0.0])],
                "twice",
            ),
            (vec![sc("a", 0.0, &[1.0, 0.0])], "probability 0"),
            (
                vec![sc("a", 1.0, &[1.0])],
                "scenario \"a\": invalid destination weights",
            ),
        ] {
            let e = check(v, 2).unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
        }
    }
}
