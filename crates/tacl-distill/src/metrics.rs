//! What a distillation logs every iteration: one [`DistillRecord`] a line of
//! `metrics.jsonl`, the same scalars in TensorBoard.

use serde::{Deserialize, Serialize};
use tacl_train::metrics::EpisodeMetrics;

/// One iteration of a distillation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DistillRecord {
    /// Iterations done.
    pub iteration: u64,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Wall time so far, s.
    pub wall_s: f64,
    /// The update's losses.
    pub loss: DistillLosses,
    /// The student's episodes (it acts; the teacher only labels).
    pub episode: EpisodeMetrics,
    /// Fraction of the iteration's segments reached in time.
    pub segment_success: Option<f64>,
    /// Fraction of the actor's steps that saw the predicted yaw (within
    /// `learn.yaw_tolerance_rad` of the truth) rather than the true one.
    pub yaw_predicted_share: f64,
    /// Fraction of the yaw targets beyond the head's reach
    /// (`student.yaw_scale`).
    pub yaw_target_out_of_reach: f64,
    /// Speed.
    pub perf: DistillPerf,
}

/// The DAgger losses of an update.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DistillLosses {
    /// Mean L2 norm of the action error (student against teacher).
    pub action: f64,
    /// Mean L2 norm of the yaw error, rad.
    pub yaw: f64,
    /// The gradient norm before clipping.
    pub grad_norm: f64,
    /// Updates skipped in all because the gradient was not finite.
    pub skipped_updates: u64,
}

/// Seconds and rates of an iteration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DistillPerf {
    /// Environment steps per second of the whole iteration.
    pub steps_per_s: f64,
    /// Rollout (physics, cameras, encoder and actor forward), s.
    pub collect_s: f64,
    /// Rendering the frames, s (part of `collect_s`).
    pub render_s: f64,
    /// The backward pass and the optimiser step, s.
    pub learn_s: f64,
}
