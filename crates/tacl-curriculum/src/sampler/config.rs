//! The sampler's settings.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::{Result, config_err};

/// Sampler settings (open in the paper; named here).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct McmcConfig {
    /// Chains = trajectories produced per update. Range [1, 10^6].
    pub chains: usize,
    /// MH iterations J. Range [1, 10^5].
    pub iterations: usize,
    /// Proposal standard deviation at the first iteration, m. Range (0, 10].
    pub proposal_std_m: f32,
    /// Proposal standard deviation at the last iteration, m. Range (0, proposal_std_m].
    pub proposal_std_final_m: f32,
    /// Temperature at the first iteration. Range (0, 10^3].
    pub temperature: f64,
    /// Temperature at the last iteration. Range (0, temperature].
    pub temperature_final: f64,
    /// Lower end alpha of the target interval. Range [0, beta).
    pub alpha: f32,
    /// Upper end beta of the target interval. Range (alpha, 1].
    pub beta: f32,
    /// Centre of the truncated Gaussian of targets ("moderate difficulty").
    /// Range [0, 1].
    pub target_mean: f32,
    /// Its standard deviation. Range (0, 10].
    pub target_std: f32,
    /// Probability that a proposal translates the whole trajectory by one
    /// Gaussian offset (the proposal scale) instead of moving one waypoint:
    /// lets a chain carry its shape to terrain of the right height without
    /// breaking its segment lengths. Range [0, 1 - rotate_prob].
    pub translate_prob: f32,
    /// Probability that a proposal rotates the whole trajectory about one of
    /// its waypoints by a Gaussian angle. Range [0, 1 - translate_prob].
    pub rotate_prob: f32,
    /// Standard deviation of that angle at the first iteration, rad; it decays
    /// by the same factor as the proposal scale. Range (0, pi].
    pub rotation_std_rad: f32,
    /// Chains start from a greedy construction when above 0: each waypoint is
    /// the best of this many random feasible candidates for the chain's target
    /// (the first segment's start drawn uniformly over the feasible cells).
    /// 0 starts them from the given trajectories (the current task set).
    /// Range [0, 4096].
    pub init_candidates: usize,
}

impl Default for McmcConfig {
    fn default() -> Self {
        Self {
            chains: 1024,
            iterations: 60,
            proposal_std_m: 0.6,
            proposal_std_final_m: 0.05,
            temperature: 0.1,
            temperature_final: 0.005,
            alpha: 0.2,
            beta: 0.8,
            target_mean: 0.5,
            target_std: 0.2,
            translate_prob: 0.25,
            rotate_prob: 0.15,
            rotation_std_rad: 0.6,
            init_candidates: 32,
        }
    }
}

impl McmcConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, r: String| Err(config_err(&format!("sampler.{f}"), r));
        for (f, v) in [("alpha", self.alpha), ("beta", self.beta)] {
            if !(0.0..=1.0).contains(&v) {
                return bad(
                    f,
                    format!("{v} is outside [0, 1] (the target interval's bounds)"),
                );
            }
        }
        if !(0.0..=1.0).contains(&self.target_mean) {
            return bad(
                "target_mean",
                format!("{} is outside the range [0, 1]", self.target_mean),
            );
        }
        if self.alpha >= self.beta {
            return bad(
                "alpha and sampler.beta",
                format!("alpha = {} must be below beta = {}", self.alpha, self.beta),
            );
        }
        if !(1..=1_000_000).contains(&self.chains) {
            return bad(
                "chains",
                format!("{} is outside the range [1, 10^6]", self.chains),
            );
        }
        if !(1..=100_000).contains(&self.iterations) {
            return bad(
                "iterations",
                format!("{} is outside the range [1, 10^5]", self.iterations),
            );
        }
        let std_ok = self.proposal_std_m > 0.0
            && self.proposal_std_m <= 10.0
            && self.proposal_std_final_m > 0.0
            && self.proposal_std_final_m <= self.proposal_std_m;
        if !std_ok {
            return bad(
                "proposal_std_m",
                "need 0 < proposal_std_final_m <= proposal_std_m <= 10".into(),
            );
        }
        let temp_ok = self.temperature > 0.0
            && self.temperature <= 1e3
            && self.temperature_final > 0.0
            && self.temperature_final <= self.temperature;
        if !temp_ok {
            return bad(
                "temperature",
                "need 0 < temperature_final <= temperature <= 1000".into(),
            );
        }
        let probs_ok = (0.0..=1.0).contains(&self.translate_prob)
            && (0.0..=1.0).contains(&self.rotate_prob)
            && self.translate_prob + self.rotate_prob <= 1.0;
        if !probs_ok {
            return bad(
                "translate_prob",
                format!(
                    "translate_prob = {} and rotate_prob = {} must lie in [0, 1] and sum to at most 1",
                    self.translate_prob, self.rotate_prob
                ),
            );
        }
        if !(self.rotation_std_rad > 0.0 && self.rotation_std_rad <= std::f32::consts::PI) {
            return bad(
                "rotation_std_rad",
                format!("{} is outside the range (0, pi]", self.rotation_std_rad),
            );
        }
        if self.init_candidates > 4096 {
            return bad(
                "init_candidates",
                format!("{} is outside the range [0, 4096]", self.init_candidates),
            );
        }
        if !(self.target_std > 0.0 && self.target_std <= 10.0) {
            return bad(
                "target_std",
                format!("{} is outside the range (0, 10]", self.target_std),
            );
        }
        Ok(())
    }

    /// Draws a target from the truncated Gaussian on `[alpha, beta]`.
    pub fn draw_target(&self, rng: &mut impl Rng) -> f32 {
        loop {
            // Box-Muller; rejection keeps the truncation exact.
            let (u1, u2): (f32, f32) = (rng.random::<f32>().max(1e-12), rng.random());
            let g = (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos();
            let t = self.target_mean + self.target_std * g;
            if (self.alpha..=self.beta).contains(&t) {
                return t;
            }
        }
    }
}
