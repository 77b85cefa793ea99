//! A task-mapping problem: a floor, N destinations (recirculation last), N_a robots, a horizon T, the destination
//! weights and the simulator configuration.

use std::sync::Arc;

use crate::config::SimConfig;
use crate::error::{Error, Result};
use crate::floor::Floor;
use crate::generator;
use crate::limits;
use crate::rules::ChuteRules;
use crate::scenario::{self, Scenario};
use crate::weights;

/// Largest horizon T supported (priority keys pack the assignment step into 24 bits).
pub const MAX_HORIZON: u32 = (1 << 24) - 2;

/// One of the study's four setups.
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    /// Setup number 1..=4.
    pub number: usize,
    /// Number of destinations N, recirculation included.
    pub n_destinations: usize,
    /// Number of robots N_a.
    pub n_agents: usize,
}

/// The study's setups: floor `generator::study_floor(k)`, N and N_a.
pub const SETUPS: [Setup; 4] = [
    Setup {
        number: 1,
        n_destinations: 100,
        n_agents: 600,
    },
    Setup {
        number: 2,
        n_destinations: 42,
        n_agents: 600,
    },
    Setup {
        number: 3,
        n_destinations: 300,
        n_agents: 1200,
    },
    Setup {
        number: 4,
        n_destinations: 139,
        n_agents: 1200,
    },
];

/// Horizon of the study's simulations.
pub const STUDY_HORIZON: u32 = 5000;

/// A validated problem. Cheap to clone (the floor is shared).
#[derive(Debug, Clone)]
pub struct Problem {
    floor: Arc<Floor>,
    n_destinations: usize,
    n_agents: usize,
    horizon: u32,
    weights: Vec<f64>,
    config: SimConfig,
    rules: ChuteRules,
    scenarios: Vec<Scenario>,
}

impl Problem {
    /// Builds a problem. `weights = None` uses the 7:2:1 weights (legacy variant if `config.legacy_weights`).
    pub fn new(
        floor: Arc<Floor>,
        n_destinations: usize,
        n_agents: usize,
        horizon: u32,
        weights: Option<&[f64]>,
        config: SimConfig,
    ) -> Result<Self> {
        config.validate()?;
        let m = floor.n_chutes();
        if n_destinations < 2 {
            return Err(Error::BadDestinationCount {
                n: n_destinations,
                reason: "need at least 2 (one package destination plus recirculation, which is the last)".into(),
            });
        }
        if n_destinations > m {
            return Err(Error::BadDestinationCount {
                n: n_destinations,
                reason: format!("the floor has only {m} chutes and every destination needs one; use at most {m}"),
            });
        }
        let free = floor.traversable().len();
        if n_agents == 0 {
            return Err(Error::BadParameter {
                name: "n_agents",
                value: "0".into(),
                fix: "use at least 1 robot".into(),
            });
        }
        if n_agents > free {
            return Err(Error::TooManyAgents { n_agents, free });
        }
        if n_agents > limits::MAX_AGENTS {
            return Err(Error::BadParameter {
                name: "n_agents",
                value: n_agents.to_string(),
                fix: format!("use at most {} robots", limits::MAX_AGENTS),
            });
        }
        if horizon == 0 || horizon > MAX_HORIZON {
            return Err(Error::BadParameter {
                name: "horizon",
                value: horizon.to_string(),
                fix: format!("use 1..={MAX_HORIZON} timesteps"),
            });
        }
        let weights = match weights {
            Some(w) => weights::normalise(w, n_destinations)?,
            None => weights::seven_two_one(n_destinations, config.legacy_weights)?,
        };
        Ok(Problem {
            floor,
            n_destinations,
            n_agents,
            horizon,
            weights,
            config,
            rules: ChuteRules::none(),
            scenarios: Vec::new(),
        })
    }

    /// The study's setup `k` (1..=4) with T = 5000 and the named preset.
    pub fn setup(k: usize, preset: &str) -> Result<Self> {
        let s = SETUPS
            .get(k.wrapping_sub(1))
            .ok_or(Error::UnknownSetup(k))?;
        let floor = Arc::new(generator::study_floor(k)?);
        Problem::new(
            floor,
            s.n_destinations,
            s.n_agents,
            STUDY_HORIZON,
            None,
            SimConfig::preset(preset)?,
        )
    }

    /// The floor.
    pub fn floor(&self) -> &Arc<Floor> {
        &self.floor
    }

    /// N, recirculation included.
    pub fn n_destinations(&self) -> usize {
        self.n_destinations
    }

    /// N_a.
    pub fn n_agents(&self) -> usize {
        self.n_agents
    }

    /// T.
    pub fn horizon(&self) -> u32 {
        self.horizon
    }

    /// Weights normalised over all N entries (the volume).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The simulator configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The chute rules (disabled and pinned chutes; none by default).
    pub fn rules(&self) -> &ChuteRules {
        &self.rules
    }

    /// The volume scenarios (none by default), probabilities summing to 1.
    pub fn scenarios(&self) -> &[Scenario] {
        &self.scenarios
    }

    /// The number of chutes in service (all of them without disabled chutes).
    pub fn n_enabled_chutes(&self) -> usize {
        self.rules.n_enabled(self.floor.n_chutes())
    }

    /// A copy with other robots, horizon or configuration (weights, rules and scenarios kept).
    pub fn with(&self, n_agents: usize, horizon: u32, config: SimConfig) -> Result<Self> {
        let p = Problem::new(
            self.floor.clone(),
            self.n_destinations,
            n_agents,
            horizon,
            Some(&self.weights),
            config,
        )?;
        Ok(Problem {
            rules: self.rules.clone(),
            scenarios: self.scenarios.clone(),
            ..p
        })
    }

    /// A copy with other destination weights (normalised as in [`Problem::new`]; rules and scenarios kept).
    pub fn with_weights(&self, weights: &[f64]) -> Result<Self> {
        Ok(Problem {
            weights: weights::normalise(weights, self.n_destinations)?,
            ..self.clone()
        })
    }

    /// A copy with the given chute rules ([`ChuteRules::new`] checks them against this floor and N).
    pub fn with_rules(&self, disabled: &[usize], pinned: &[(usize, usize)]) -> Result<Self> {
        let rules = ChuteRules::new(self.floor.n_chutes(), self.n_destinations, disabled, pinned)?;
        Ok(Problem {
            rules,
            ..self.clone()
        })
    }

    /// A copy with the given volume scenarios ([`scenario::check`] normalises them; empty removes them).
    pub fn with_scenarios(&self, scenarios: Vec<Scenario>) -> Result<Self> {
        Ok(Problem {
            scenarios: scenario::check(scenarios, self.n_destinations)?,
            ..self.clone()
        })
    }

    /// The problem of scenario `k`: this one with the scenario's weights and no scenarios.
    pub fn scenario_problem(&self, k: usize) -> Result<Self> {
        let s = self.scenarios.get(k).ok_or_else(|| Error::BadParameter {
            name: "scenario",
            value: k.to_string(),
            fix: format!(
                "use 0 to {} (the problem has {} scenarios)",
                self.scenarios.len().saturating_sub(1),
                self.scenarios.len()
            ),
        })?;
        Ok(Problem {
            weights: s.weights.clone(),
            scenarios: Vec::new(),
            ..self.clone()
        })
    }
}
