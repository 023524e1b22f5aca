//! Seeded map generators: [`map_a`] (the paper's unstructured training map) and
//! [`hcl`] (the Extreme Parkour curriculum map). Both build heights in integer
//! units of 0.005 m, like legged_gym, so a generated map survives the 16-bit PNG
//! round trip exactly.

pub mod grid;
pub mod hcl;
pub mod map_a;
pub mod roughness;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::{Result, TerrainError};

/// Vertical quantum of generated maps, m.
pub const UNIT_M: f64 = 0.005;
/// Grid spacing of generated maps, m.
pub const CELL_M: f64 = 0.05;

/// A built-in map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// The unstructured training map of the paper (platforms and blocks).
    MapA,
    /// The Extreme Parkour curriculum map (4 families x 10 levels x 8 instances).
    MapHcl,
}

impl Preset {
    /// Every preset, in documentation order.
    pub const ALL: [Preset; 2] = [Preset::MapA, Preset::MapHcl];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::MapA => "map-a",
            Preset::MapHcl => "map-hcl",
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = TerrainError;

    fn from_str(s: &str) -> Result<Self> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                TerrainError::field(
                    "command line",
                    "preset",
                    format!("unknown preset `{s}`: expected one of map-a, map-hcl"),
                )
            })
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A generator for one part of a map, seeded from the map seed and the part's
/// coordinates, so parts are independent of generation order and thread count.
pub fn part_rng(seed: u64, parts: &[u64]) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(mix_seed(seed, parts))
}

/// `seed` folded with `parts` by splitmix64: well mixed, platform
/// independent (seeds of map parts, counter-based draws).
pub fn mix_seed(seed: u64, parts: &[u64]) -> u64 {
    let mut z = seed ^ 0x9E37_79B9_7F4A_7C15;
    for &p in parts {
        z = z
            .wrapping_add(p.wrapping_mul(0xBF58_476D_1CE4_E5B9))
            .wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

/// Python's `round()` on a float: to nearest, ties to even.
#[inline]
pub(crate) fn py_round(x: f64) -> i32 {
    x.round_ties_even() as i32
}

/// `numpy.random.randint(lo, hi)`: uniform in `[lo, hi)`.
#[inline]
pub(crate) fn randint(rng: &mut impl rand::Rng, lo: i32, hi: i32) -> i32 {
    assert!(lo < hi, "empty randint range [{lo}, {hi})");
    rng.random_range(lo..hi)
}

/// `numpy.random.uniform(lo, hi)`.
#[inline]
pub(crate) fn uniform(rng: &mut impl rand::Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}
