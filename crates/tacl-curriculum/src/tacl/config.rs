//! The settings of the TACL loop.

use serde::{Deserialize, Serialize};
use tacl_descriptors::DescriptorConfig;

use crate::models::ModelConfig;
use crate::sampler::McmcConfig;
use crate::{Result, config_err};

/// Settings of the loop. The paper leaves them open; the defaults are sized
/// for the CPU profile (see docs/curriculum.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaclConfig {
    /// Update when the mean waypoint completion on the current tasks reaches
    /// this (kappa_wp). Range (0, 1].
    pub kappa_wp: f32,
    /// ... or when this many policy iterations have passed (K_upd). Range [1, 10^6].
    pub update_every_iterations: u64,
    /// No update sooner than this many iterations after the last. Range [1, K_upd].
    pub min_update_gap_iterations: u64,
    /// Episodes on curriculum tasks averaged for the completion trigger. Range [1, 10^6].
    pub completion_window: usize,
    /// Fraction of the environments running evaluation rollouts. Range (0, 1).
    pub eval_fraction: f32,
    /// Capacity of each label queue. Range [1, 10^7].
    pub queue_size: usize,
    /// Labels of each class needed before the first update. Range [1, queue_size].
    pub min_labels_per_class: usize,
    /// Fraction of the balanced set held out to measure the evaluator. Range [0, 0.5].
    pub holdout_fraction: f32,
    /// Descriptor geometry.
    pub descriptors: DescriptorConfig,
    /// Model sizes and training.
    pub model: ModelConfig,
    /// The sampler.
    pub sampler: McmcConfig,
    /// Correct the evaluator, trained on balanced queues, to the failure rate
    /// of the recent evaluation labels before the sampler reads it, so that a
    /// target d_tar means that failure probability under the current policy
    /// (the paper reads D_k directly; with balanced classes that overstates
    /// difficulty whenever the policy fails less than half its segments).
    pub prior_correction: bool,
    /// Before the first adopted update, curriculum environments run random
    /// feasible trajectories each of whose segments crosses a height range
    /// of at most this, m; 0 draws any (the paper's random start). An easy
    /// start, as legged_gym starts its robots on the lowest levels. Where the
    /// map has too little such ground, the flattest of a few hundred draws.
    /// Range [0, 10].
    pub initial_max_crossed_m: f32,
    /// An update keeps the current task set when the refitted evaluator's
    /// held-out accuracy is below this (an evaluator at chance would steer
    /// the sampler by noise); the model is refitted either way. 0 adopts
    /// every update (the paper). Range [0, 1); above 0 needs
    /// `holdout_fraction` above 0.
    pub min_adopt_accuracy: f32,
}

impl Default for TaclConfig {
    fn default() -> Self {
        Self {
            kappa_wp: 0.8,
            update_every_iterations: 200,
            min_update_gap_iterations: 20,
            completion_window: 200,
            eval_fraction: 0.25,
            queue_size: 4096,
            min_labels_per_class: 128,
            holdout_fraction: 0.1,
            descriptors: DescriptorConfig::default(),
            model: ModelConfig::default(),
            sampler: McmcConfig::default(),
            prior_correction: true,
            initial_max_crossed_m: 0.0,
            min_adopt_accuracy: 0.0,
        }
    }
}

impl TaclConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, r: String| Err(config_err(&format!("curriculum.{f}"), r));
        if !(self.kappa_wp > 0.0 && self.kappa_wp <= 1.0) {
            return bad(
                "kappa_wp",
                format!("{} is outside the range (0, 1]", self.kappa_wp),
            );
        }
        if !(1..=1_000_000).contains(&self.update_every_iterations) {
            return bad(
                "update_every_iterations",
                format!(
                    "{} is outside the range [1, 10^6]",
                    self.update_every_iterations
                ),
            );
        }
        if !(1..=self.update_every_iterations).contains(&self.min_update_gap_iterations) {
            return bad(
                "min_update_gap_iterations",
                format!(
                    "{} is outside the range [1, update_every_iterations]",
                    self.min_update_gap_iterations
                ),
            );
        }
        if !(1..=1_000_000).contains(&self.completion_window) {
            return bad(
                "completion_window",
                format!("{} is outside the range [1, 10^6]", self.completion_window),
            );
        }
        if !(self.eval_fraction > 0.0 && self.eval_fraction < 1.0) {
            return bad(
                "eval_fraction",
                format!("{} is outside the range (0, 1)", self.eval_fraction),
            );
        }
        if !(1..=10_000_000).contains(&self.queue_size) {
            return bad(
                "queue_size",
                format!("{} is outside the range [1, 10^7]", self.queue_size),
            );
        }
        if !(1..=self.queue_size).contains(&self.min_labels_per_class) {
            return bad(
                "min_labels_per_class",
                format!(
                    "{} is outside the range [1, queue_size]",
                    self.min_labels_per_class
                ),
            );
        }
        if !(0.0..=0.5).contains(&self.holdout_fraction) {
            return bad(
                "holdout_fraction",
                format!("{} is outside the range [0, 0.5]", self.holdout_fraction),
            );
        }
        if !(0.0..=10.0).contains(&self.initial_max_crossed_m) {
            return bad(
                "initial_max_crossed_m",
                format!(
                    "{} is outside the range [0, 10]",
                    self.initial_max_crossed_m
                ),
            );
        }
        if !(0.0..1.0).contains(&self.min_adopt_accuracy) {
            return bad(
                "min_adopt_accuracy",
                format!("{} is outside the range [0, 1)", self.min_adopt_accuracy),
            );
        }
        if self.min_adopt_accuracy > 0.0 && self.holdout_fraction <= 0.0 {
            return bad(
                "min_adopt_accuracy",
                format!(
                    "{} needs held-out labels, but holdout_fraction is 0",
                    self.min_adopt_accuracy
                ),
            );
        }
        self.descriptors
            .validate()
            .map_err(|e| config_err("curriculum.descriptors", e.to_string()))?;
        self.model.validate()?;
        self.sampler.validate()
    }
}
