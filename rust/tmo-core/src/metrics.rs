//! What one simulation returns: raw counts (so every ratio can be derived) and the derived metrics of SPEC
//! section 4.

/// Result of one simulation.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SimOutcome {
    /// Timesteps simulated (T).
    pub horizon: u32,
    /// Packages picked up at workstations (finished pick-up tasks).
    pub pickups: u64,
    /// Packages dropped into non-recirculation chutes.
    pub sorted: u64,
    /// Packages dropped into recirculation chutes (sent back to the queue).
    pub recirculated: u64,
    /// Chute closures.
    pub closures: u64,
    /// Closed chute-steps: the drawn closed time of each closure, cut at T.
    pub closed_chute_steps: u64,
    /// Robot-steps spent on each cell (row-major), if recorded.
    pub visits: Option<Vec<u32>>,
    /// Robot cells at t = 0 and after every step (`(T + 1) * N_a` entries), if recorded.
    pub positions: Option<Vec<u32>>,
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

impl SimOutcome {
    /// Tasks finished per timestep: (pick-ups + sorted) / T. The study's objective.
    pub fn throughput(&self) -> f64 {
        ratio(self.pickups + self.sorted, self.horizon as u64)
    }

    /// The study's recirculation rate: recirculated / (pick-ups + sorted + recirculated); 0 when nothing finished.
    pub fn recirculation_rate(&self) -> f64 {
        ratio(
            self.recirculated,
            self.pickups + self.sorted + self.recirculated,
        )
    }

    /// Packages sorted per timestep: sorted / T.
    pub fn sorted_per_step(&self) -> f64 {
        ratio(self.sorted, self.horizon as u64)
    }

    /// Share of drops that went to recirculation: recirculated / (sorted + recirculated).
    pub fn recirculated_share(&self) -> f64 {
        ratio(self.recirculated, self.sorted + self.recirculated)
    }
}
