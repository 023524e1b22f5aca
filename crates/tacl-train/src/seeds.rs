//! Seeds of a run: every draw derives its own stream from the run seed, a
//! purpose and an iteration, so that a resumed run draws what the
//! uninterrupted one would have.

/// Environments' per-restart draws.
pub const ENV: u64 = 1;
/// The task source's draws at a restart.
pub const TASKS: u64 = 2;
/// libtorch's generator (action noise) for an iteration.
pub const TORCH: u64 = 3;
/// Minibatch permutations of an iteration's update.
pub const PERM: u64 = 4;

/// A mix of the run seed with a purpose and an iteration (splitmix64).
pub fn derive_seed(seed: u64, purpose: u64, iteration: u64) -> u64 {
    let mut z = seed ^ purpose.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    for v in [purpose, iteration] {
        z = z.wrapping_add(v.wrapping_mul(0xBF58_476D_1CE4_E5B9) ^ 0x94D0_49BB_1331_11EB);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}
