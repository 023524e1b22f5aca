//! The Metropolis-Hastings trajectory sampler: many chains in parallel, one
//! target difficulty each, energy `E(T) = E_hard(T) + sum_i |d_i - d_tar|`,
//! symmetric Gaussian waypoint moves with a decaying scale, a decaying
//! temperature. A move of waypoint `k` changes segments `k - 1` and `k`, and
//! segment `k + 1`'s previous patch and yaw; only those segments are scored,
//! for all chains in one batch per iteration, and only the two patches that
//! end or start at `k` are sampled from the map (the others are cached).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tacl_descriptors::{DescriptorBatch, DescriptorConfig};
use tacl_tasks::{HardEnergy, Trajectory};

use crate::Result;

mod chains;
mod config;
mod construct;
mod patches;
mod proposal;

use chains::{Chains, Step};
pub use config::McmcConfig;

/// The Metropolis-Hastings rule: accept a change of energy `delta_e` at
/// temperature `temp` when `u < exp(-delta_e / temp)`, `u` uniform in [0, 1).
/// A lower (or equal) energy is always accepted.
pub fn mh_accept(delta_e: f64, temp: f64, u: f64) -> bool {
    delta_e <= 0.0 || u < (-delta_e / temp).exp()
}

/// Scores segments: failure probabilities of a descriptor batch.
pub trait SegmentScorer {
    /// `d_i` for every segment of `batch`.
    fn score(&self, batch: &DescriptorBatch) -> Vec<f32>;
}

/// What a sampler run did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SamplerStats {
    /// Fraction of proposals accepted.
    pub acceptance: f64,
    /// Mean energy of the chains at the start.
    pub initial_energy: f64,
    /// Mean energy at the end.
    pub final_energy: f64,
    /// Mean difficulty-matching part `sum_i |d_i - d_tar| / N` at the end.
    pub final_mismatch: f64,
    /// Chains that end infeasible (`E_hard > 0`).
    pub infeasible: usize,
    /// Segment evaluations (descriptor + score).
    pub segment_evals: u64,
    /// Of which the greedy start's.
    pub construct_evals: u64,
    /// Patches sampled from the map (by the greedy start and the MH moves).
    pub patches: u64,
    /// Seconds spent.
    pub seconds: f64,
    /// Of which the greedy start.
    pub construct_seconds: f64,
    /// Of which the MH iterations' sampling of patches from the map.
    pub patch_seconds: f64,
    /// Of which the MH iterations' scoring (the evaluator).
    pub score_seconds: f64,
}

/// The output of a run: trajectories with their targets and predicted
/// difficulties.
#[derive(Clone, Debug, Default)]
pub struct Sampled {
    /// Final states of the chains.
    pub trajectories: Vec<Trajectory>,
    /// Each chain's target.
    pub targets: Vec<f32>,
    /// Predicted difficulty of every segment of each trajectory.
    pub difficulties: Vec<Vec<f32>>,
    /// Statistics.
    pub stats: SamplerStats,
}

/// Runs the chains, one per `cfg.chains`, from `init` (cycled if fewer), or
/// from a greedy construction when `cfg.init_candidates > 0` (`init` then
/// gives each chain's waypoint count and its fallback).
pub fn run(
    energy: &HardEnergy,
    desc: &DescriptorConfig,
    scorer: &dyn SegmentScorer,
    init: &[Trajectory],
    cfg: &McmcConfig,
    seed: u64,
) -> Result<Sampled> {
    cfg.validate()?;
    let t0 = std::time::Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut chains = Chains::start(energy, desc, scorer, init, cfg, &mut rng);
    let j_max = cfg.iterations.max(2) - 1;
    for j in 0..cfg.iterations {
        let f = j as f64 / j_max as f64;
        let decay = (cfg.proposal_std_final_m / cfg.proposal_std_m).powf(f as f32);
        let step = Step {
            sigma_m: cfg.proposal_std_m * decay,
            rot_std_rad: cfg.rotation_std_rad * decay,
            temp: cfg.temperature * (cfg.temperature_final / cfg.temperature).powf(f),
        };
        chains.step(energy, desc, scorer, cfg, &step);
    }
    Ok(chains.finish(energy, t0.elapsed().as_secs_f64()))
}
