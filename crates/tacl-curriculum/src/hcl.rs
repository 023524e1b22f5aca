//! HCL-E: Extreme Parkour's level rule (reference section 1.10). At the end
//! of an episode on level `l`, the straight-line distance from the spawn is
//! compared with the commanded speed times the episode length: beyond 0.8 of
//! it the robot moves up a level, below 0.4 of it down; past the top level it
//! goes to a uniformly random level.

use rand::Rng;

/// The rule's thresholds (reference values by default).
#[derive(Clone, Debug, PartialEq)]
pub struct HclRule {
    /// Levels (10).
    pub levels: u32,
    /// Promotion above this fraction of `vx_cmd * episode_length_s` (0.8).
    pub up_fraction: f32,
    /// Demotion below this fraction (0.4).
    pub down_fraction: f32,
    /// Episode length, s (20).
    pub episode_length_s: f32,
}

impl Default for HclRule {
    fn default() -> Self {
        Self {
            levels: 10,
            up_fraction: 0.8,
            down_fraction: 0.4,
            episode_length_s: 20.0,
        }
    }
}

impl HclRule {
    /// The next level after an episode on `level` that ended `distance_m`
    /// from its spawn under the command `vx_cmd_mps`.
    pub fn next_level(
        &self,
        level: u32,
        distance_m: f32,
        vx_cmd_mps: f32,
        rng: &mut impl Rng,
    ) -> u32 {
        let threshold = vx_cmd_mps * self.episode_length_s;
        let up = distance_m > self.up_fraction * threshold;
        let down = distance_m < self.down_fraction * threshold;
        let l = level as i64 + i64::from(up) - i64::from(down);
        if l >= self.levels as i64 {
            rng.random_range(0..self.levels)
        } else {
            l.max(0) as u32
        }
    }
}
