//! What a run logs every iteration: one [`MetricsRecord`] per line of
//! `metrics.jsonl` (and the same scalars in TensorBoard), built from the
//! window of finished episodes, the PPO update and the task source.

use std::collections::{BTreeMap, VecDeque};

use serde::{Deserialize, Serialize};
use tacl_curriculum::tacl::UpdateLog;
use tacl_learn::UpdateStats;
use tacl_sim::EpisodeInfo;
use tacl_sim::rewards::TERMS;

use crate::method::Method;

/// What the runner keeps of one finished episode for its logs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStat {
    /// Episode length, s.
    pub length_s: f32,
    /// Undiscounted return.
    pub episode_return: f32,
    /// Goals reached / goals of the trajectory.
    pub waypoint_completion: f32,
    /// Every goal reached.
    pub success: bool,
    /// Ended by a fall.
    pub fell: bool,
    /// Per reward term: episode sum / episode length in s.
    pub terms_per_s: Vec<f32>,
}

impl EpisodeStat {
    /// The statistics of `e`, an episode of policy steps of `dt_s`.
    pub fn of(e: &EpisodeInfo, dt_s: f64) -> Self {
        let length_s = (e.steps as f64 * dt_s) as f32;
        Self {
            length_s,
            episode_return: e.episode_return as f32,
            // f64 then f32 rounds as f32 division would (53 >= 2 x 24 + 2 bits).
            waypoint_completion: e.waypoint_completion() as f32,
            success: e.success,
            fell: e.fell,
            terms_per_s: e
                .reward_terms
                .iter()
                .map(|&v| (v / (length_s as f64).max(dt_s)) as f32)
                .collect(),
        }
    }
}

/// The mean of `v`, `None` when empty.
pub fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Where a run stands after an iteration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Progress {
    /// Iterations done.
    pub iteration: u64,
    /// Environment steps done.
    pub env_steps: u64,
    /// Training wall time, s.
    pub wall_s: f64,
    /// The run's method.
    pub method: Method,
}

/// One line of `metrics.jsonl`. Read back leniently (a part missing from a
/// line of an older run reads as its default).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MetricsRecord {
    /// Iterations done.
    pub iteration: u64,
    /// Environment steps done.
    pub env_steps: u64,
    /// Training wall time, s.
    pub wall_s: f64,
    /// The run's method.
    pub method: Method,
    /// Means over the window of finished episodes.
    pub episode: EpisodeMetrics,
    /// Per reward term, the window's mean of episode sum / length (1/s).
    pub reward: BTreeMap<String, f64>,
    /// The iteration's rollout.
    pub train: RolloutMetrics,
    /// The PPO update's losses.
    pub loss: LossMetrics,
    /// The policy after the update.
    pub policy: PolicyMetrics,
    /// Speed of the iteration.
    pub perf: PerfMetrics,
    /// The task source's scalars (labels, terrain level, ...).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub tasks: BTreeMap<String, f64>,
    /// The curriculum update made after this iteration, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curriculum: Option<UpdateLog>,
}

/// Means over the window of finished episodes (absent while it is empty).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Episode length, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_s: Option<f64>,
    /// Undiscounted return.
    #[serde(rename = "return", default, skip_serializing_if = "Option::is_none")]
    pub episode_return: Option<f64>,
    /// Fraction of the goals reached.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoint_completion: Option<f64>,
    /// Fraction of the episodes that reached every goal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory_success: Option<f64>,
    /// Fraction of the episodes that ended in a fall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_rate: Option<f64>,
    /// Episodes in the window.
    pub count: usize,
}

impl EpisodeMetrics {
    /// The means of `window`.
    pub fn of(window: &VecDeque<EpisodeStat>) -> Self {
        let avg = |f: &dyn Fn(&EpisodeStat) -> f64| mean(window.iter().map(f));
        Self {
            length_s: avg(&|e| e.length_s as f64),
            episode_return: avg(&|e| e.episode_return as f64),
            waypoint_completion: avg(&|e| e.waypoint_completion as f64),
            trajectory_success: avg(&|e| f64::from(u8::from(e.success))),
            fall_rate: avg(&|e| f64::from(u8::from(e.fell))),
            count: window.len(),
        }
    }
}

/// What the iteration's rollout saw.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RolloutMetrics {
    /// Mean reward per environment step.
    pub mean_step_reward: f64,
    /// Fraction of the labelled segments reached in time (`None` without labels).
    pub segment_success: Option<f64>,
    /// Labelled segments.
    pub segments: usize,
    /// The action delay in force, policy steps.
    pub action_delay_steps: usize,
}

/// The update's losses.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LossMetrics {
    /// PPO's clipped surrogate.
    pub surrogate: f64,
    /// Value loss.
    pub value: f64,
    /// Policy entropy.
    pub entropy: f64,
    /// Estimator loss (0 without the estimator).
    pub estimator: f64,
    /// Privileged regularisation loss.
    pub priv_reg: f64,
    /// Its coefficient.
    pub priv_reg_coef: f64,
    /// Minibatch steps skipped for non-finite losses.
    pub skipped_steps: u64,
    /// DAgger loss of the history encoder, on DAgger iterations.
    pub dagger: Option<f64>,
}

/// The policy after the update.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PolicyMetrics {
    /// Learning rate (KL-adaptive).
    pub learning_rate: f64,
    /// Mean KL of the update.
    pub kl: f64,
    /// Mean action standard deviation.
    pub action_std: f64,
}

/// Speed of the iteration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PerfMetrics {
    /// Environment steps per second, end to end.
    pub steps_per_s: f64,
    /// Seconds of the rollout.
    pub collect_s: f64,
    /// Seconds of the PPO (and DAgger) update.
    pub learn_s: f64,
    /// Seconds of the task source's end of iteration (a curriculum update
    /// when one is due); absent in runs written before it was logged.
    #[serde(default)]
    pub curriculum_s: f64,
    /// Seconds the update spent averaging gradients and KL over MPI ranks
    /// (only written on several ranks).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub allreduce_s: Option<f64>,
}

impl MetricsRecord {
    /// The record of the iteration that left the run at `state`.
    pub fn new(
        state: &Progress,
        window: &VecDeque<EpisodeStat>,
        stats: &UpdateStats,
        dagger: Option<f64>,
        train: RolloutMetrics,
        perf: PerfMetrics,
    ) -> Self {
        let reward = TERMS
            .iter()
            .enumerate()
            .filter_map(|(k, (name, _))| {
                mean(
                    window
                        .iter()
                        .map(|e| e.terms_per_s.get(k).copied().unwrap_or(0.0) as f64),
                )
                .map(|v| (name.to_string(), v))
            })
            .collect();
        Self {
            iteration: state.iteration,
            env_steps: state.env_steps,
            wall_s: state.wall_s,
            method: state.method,
            episode: EpisodeMetrics::of(window),
            reward,
            train,
            loss: LossMetrics {
                surrogate: stats.surrogate_loss,
                value: stats.value_loss,
                entropy: stats.entropy,
                estimator: stats.estimator_loss,
                priv_reg: stats.priv_reg_loss,
                priv_reg_coef: stats.priv_reg_coef,
                skipped_steps: stats.skipped_steps,
                dagger,
            },
            policy: PolicyMetrics {
                learning_rate: stats.learning_rate,
                kl: stats.kl,
                action_std: stats.action_std,
            },
            perf,
            tasks: BTreeMap::new(),
            curriculum: None,
        }
    }
}
