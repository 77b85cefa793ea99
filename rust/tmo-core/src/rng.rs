//! Seed derivation: every simulation owns a ChaCha8 stream named by (master seed, mapping index, simulation index).
//!
//! The key is `ChaCha8Rng::seed_from_u64(master_seed)` (rand_core's portable PCG expansion of the seed) and the
//! 64-bit stream id is `mapping_index << 32 | simulation_index`, so every simulation of a batch has its own
//! independent stream and the result of one simulation does not depend on which thread or worker ran it, nor on
//! the other simulations of the batch.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random stream type of a simulation.
pub type SimRng = ChaCha8Rng;

/// The stream of simulation `sim` of mapping `mapping` under master seed `seed`.
pub fn sim_rng(seed: u64, mapping: u64, sim: u32) -> SimRng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((mapping << 32) | sim as u64);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_differ_and_repeat() {
        let a = sim_rng(7, 0, 0).next_u64();
        assert_eq!(a, sim_rng(7, 0, 0).next_u64());
        assert_ne!(a, sim_rng(7, 0, 1).next_u64());
        assert_ne!(a, sim_rng(7, 1, 0).next_u64());
        assert_ne!(a, sim_rng(8, 0, 0).next_u64());
    }
}
