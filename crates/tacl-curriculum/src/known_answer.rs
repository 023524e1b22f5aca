//! The TACL loop closed on the known answer: environments "run" their tasks
//! under [`CapabilityModel`], every outcome drawn from a counter-based
//! uniform of (seed, trajectory id, segment), so that a loop driven through
//! the curriculum's verbs from anywhere (the Python package's test) draws the
//! same outcomes and reaches the same figures as [`run`] with the same seed
//! and threads.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tacl_descriptors::SegmentRef;
use tacl_tasks::{HardEnergy, RandomFeasibleSampler, SamplerConfig, Trajectory};
use tacl_terrain::HeightMap;

use crate::synthetic::CapabilityModel;
use crate::tacl::Tacl;
use crate::{Result, config_err};

/// Sizes of the loop.
#[derive(Clone, Debug)]
pub struct LoopConfig {
    /// Policy iterations; every environment runs one task an iteration.
    pub iterations: u64,
    /// Held-out random feasible trajectories for the evaluator's accuracy.
    pub heldout_trajectories: usize,
    /// Seed of the outcomes and of the held-out set.
    pub seed: u64,
}

/// What the loop reached.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LoopFigures {
    /// Curriculum updates made.
    pub updates: u64,
    /// Labels held at the end (successes, failures).
    pub label_counts: (usize, usize),
    /// Accuracy of the final evaluator on the balanced held-out labels.
    pub evaluator_accuracy: f64,
    /// Accuracy of the Bayes classifier (known probabilities) on them.
    pub bayes_accuracy: f64,
    /// Held-out segments (balanced).
    pub heldout_segments: usize,
    /// Mean true failure probability of the final task set's segments.
    pub tasks_mean_true_failure: f64,
    /// Mean waypoint completion on curriculum tasks (the loop's window).
    pub completion: f64,
}

/// A uniform in [0, 1) from (seed, trajectory id, segment): splitmix64.
pub fn outcome_uniform(seed: u64, trajectory_id: u64, segment: usize) -> f32 {
    let z = tacl_terrain::generate::mix_seed(seed, &[trajectory_id, segment as u64]);
    (z >> 40) as f32 / (1u64 << 24) as f32
}

/// The outcomes a rollout of `waypoints` would give under `model`: one per
/// segment up to and including the first failure (true: success).
pub fn label(
    map: &HeightMap,
    model: &CapabilityModel,
    waypoints: &[[f32; 2]],
    seed: u64,
    trajectory_id: u64,
) -> Vec<bool> {
    let mut out = Vec::new();
    for i in 0..waypoints.len().saturating_sub(1) {
        let p = model.failure_probability(map, &SegmentRef::along(waypoints, i));
        let ok = outcome_uniform(seed, trajectory_id, i) >= p;
        out.push(ok);
        if !ok {
            break;
        }
    }
    out
}

/// Runs the loop on `tacl` (fresh from [`Tacl::new`]) and measures it.
pub fn run(
    tacl: &mut Tacl,
    energy: &HardEnergy,
    model: &CapabilityModel,
    num_envs: usize,
    cfg: &LoopConfig,
) -> Result<LoopFigures> {
    let map = energy.map();
    for it in 1..=cfg.iterations {
        for env in 0..num_envs {
            let t = tacl.next_task(env)?;
            let ok = label(map, model, &t.waypoints_m, cfg.seed, t.id);
            for (i, &s) in ok.iter().enumerate() {
                tacl.record_segment(t.id, i, s);
            }
            let reached = ok.iter().filter(|&&s| s).count();
            tacl.record_episode(t.id, reached as f32 / t.num_segments() as f32);
        }
        tacl.maybe_update(it)?;
    }
    figures(tacl, energy, model, cfg)
}

/// The figures of a loop's final state (also what the Python test reads).
pub fn figures(
    tacl: &Tacl,
    energy: &HardEnergy,
    model: &CapabilityModel,
    cfg: &LoopConfig,
) -> Result<LoopFigures> {
    let map = energy.map();
    let mut rs = RandomFeasibleSampler::new(energy.clone(), SamplerConfig::default())
        .map_err(|e| config_err("map", e.to_string()))?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let (mut fail, mut succ) = (Vec::new(), Vec::new());
    for k in 0..cfg.heldout_trajectories {
        let t: Trajectory = rs
            .sample(&mut rng)
            .map_err(|e| config_err("map", e.to_string()))?;
        for (i, ok) in label(map, model, &t.waypoints_m, cfg.seed, k as u64)
            .into_iter()
            .enumerate()
        {
            let s = SegmentRef::of(&t, i);
            if ok { succ.push(s) } else { fail.push(s) }
        }
    }
    let n = fail.len().min(succ.len());
    let segs: Vec<SegmentRef> = fail[..n].iter().chain(&succ[..n]).copied().collect();
    let pred = tacl.predict_segments(&segs);
    let correct = pred
        .iter()
        .enumerate()
        .filter(|(i, p)| (**p > 0.5) == (*i < n))
        .count();
    let bayes: f64 = segs
        .iter()
        .map(|s| {
            let p = model.failure_probability(map, s) as f64;
            p.max(1.0 - p)
        })
        .sum();
    let task_segs = tacl_descriptors::segments_of(tacl.tasks());
    let true_fail: f64 = task_segs
        .iter()
        .map(|s| model.failure_probability(map, s) as f64)
        .sum();
    let k = segs.len().max(1) as f64;
    Ok(LoopFigures {
        updates: tacl.updates(),
        label_counts: tacl.label_counts(),
        evaluator_accuracy: correct as f64 / k,
        bayes_accuracy: bayes / k,
        heldout_segments: segs.len(),
        tasks_mean_true_failure: true_fail / task_segs.len().max(1) as f64,
        completion: tacl.completion(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outcomes_are_uniform_and_repeat() {
        let u: Vec<f32> = (0..4000).map(|k| outcome_uniform(3, k, 1)).collect();
        assert!(u.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mean = u.iter().sum::<f32>() / u.len() as f32;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
        assert_eq!(outcome_uniform(3, 17, 2), outcome_uniform(3, 17, 2));
        assert_ne!(outcome_uniform(3, 17, 2), outcome_uniform(4, 17, 2));
    }

    #[test]
    fn labels_stop_at_the_first_failure() {
        let map = HeightMap::flat(100, 100, 0.05, [0.0, 0.0], 0.0);
        let w = [[1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [4.0, 1.0]];
        // Flat ground far below the capability: every segment succeeds.
        let easy = CapabilityModel::default();
        assert_eq!(label(&map, &easy, &w, 1, 0), [true; 3]);
        // A capability far below flat ground's zero difficulty: the first fails.
        let hard = CapabilityModel {
            capability_m: -1.0,
            ..Default::default()
        };
        assert_eq!(label(&map, &hard, &w, 1, 0), [false]);
    }
}
