//! A ChaCha8 stream's exact position, as checkpoints keep it: the seed, the
//! stream and the word position, from which the generator continues with
//! the very next number it would have drawn.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

/// Where a [`ChaCha8Rng`] stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    /// The generator's 32-byte seed.
    pub seed: [u8; 32],
    /// Its stream.
    pub stream: u64,
    /// Its word position, as (high, low) 64-bit halves.
    pub word_pos: [u64; 2],
}

impl RngState {
    /// Where `rng` stands now.
    pub fn of(rng: &ChaCha8Rng) -> Self {
        let pos = rng.get_word_pos();
        Self {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: [(pos >> 64) as u64, pos as u64],
        }
    }

    /// A generator at this position.
    pub fn rng(&self) -> ChaCha8Rng {
        let mut r = ChaCha8Rng::from_seed(self.seed);
        r.set_stream(self.stream);
        r.set_word_pos(((self.word_pos[0] as u128) << 64) | self.word_pos[1] as u128);
        r
    }
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;

    #[test]
    fn a_restored_generator_draws_what_the_original_would() {
        let mut a = ChaCha8Rng::seed_from_u64(9);
        a.set_stream(3);
        for _ in 0..7 {
            let _: u32 = a.random();
        }
        let mut b = RngState::of(&a).rng();
        let x: Vec<u64> = (0..5).map(|_| a.random()).collect();
        let y: Vec<u64> = (0..5).map(|_| b.random()).collect();
        assert_eq!(x, y);
        let json = serde_json::to_string(&RngState::of(&a)).unwrap();
        let back: RngState = serde_json::from_str(&json).unwrap();
        assert_eq!(back, RngState::of(&a));
    }
}
