//! PPO's hyper-parameters, with the reference's defaults and their ranges.

use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Result};

/// PPO hyper-parameters; defaults are the reference's (section 3.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Passes over one rollout. Range [1, 100].
    pub learning_epochs: usize,
    /// Minibatches per pass. Range [1, 1024].
    pub mini_batches: usize,
    /// Initial learning rate. Range (0, 1].
    pub learning_rate: f64,
    /// Adapt the learning rate from the KL (`adaptive`) or keep it (`fixed`).
    pub schedule: Schedule,
    /// Target KL of the adaptive schedule. Range (0, 1].
    pub desired_kl: f64,
    /// Ratio clip, also the value clip. Range (0, 1].
    pub clip_param: f64,
    /// Entropy bonus. Range [0, 1].
    pub entropy_coef: f64,
    /// Value-loss weight. Range [0, 100].
    pub value_loss_coef: f64,
    /// Clip the value loss around the old values.
    pub use_clipped_value_loss: bool,
    /// Discount. Range (0, 1].
    pub gamma: f64,
    /// GAE lambda. Range [0, 1].
    pub lam: f64,
    /// Gradient-norm clip. Range (0, 1000].
    pub max_grad_norm: f64,
    /// Train the state estimator and act on its estimate of the privileged
    /// explicit state during rollouts (reference `train_with_estimated_states`).
    /// Needs a layout with a privileged explicit part.
    pub estimator: bool,
    /// Estimator learning rate (own Adam). Range (0, 1].
    pub estimator_learning_rate: f64,
    /// Every this many iterations the rollout acts with the history encoder and
    /// a DAgger update follows (reference `dagger_update_freq`); 0 turns the
    /// history encoder off. Range [0, 100000].
    pub dagger_update_freq: usize,
    /// History-encoder learning rate (own Adam). Range (0, 1].
    pub dagger_learning_rate: f64,
    /// `[c0, c1, start, span]`: the weight of `||z_priv - sg(z_hist)||` in the
    /// main loss is `c0 + (c1 - c0) clip((counter - start) / span, 0, 1)`, the
    /// counter growing by one per update and per DAgger update (reference
    /// `priv_reg_coef_schedual`, which divides by its last entry, as here).
    pub priv_reg_coef_schedule: [f64; 4],
    /// Store the rollout policy's mean and log-probability as evaluated on the
    /// true privileged state with the privileged latent, which is what the
    /// update re-evaluates. The reference (false) stores them from the input
    /// the actions were sampled with (estimated state, history latent on DAgger
    /// iterations), so its KL and ratios measure that mismatch as well as the
    /// update: here that KL (0.1-8 early on) pinned the adaptive learning
    /// rate at its floor of 1e-5 and nothing was learnt.
    pub old_policy_on_true_states: bool,
}

/// Learning-rate schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    /// Divide by 1.5 above twice the target KL, multiply below half of it.
    Adaptive,
    /// Constant.
    Fixed,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            learning_epochs: 5,
            mini_batches: 4,
            learning_rate: 2e-4,
            schedule: Schedule::Adaptive,
            desired_kl: 0.01,
            clip_param: 0.2,
            entropy_coef: 0.01,
            value_loss_coef: 1.0,
            use_clipped_value_loss: true,
            gamma: 0.99,
            lam: 0.95,
            max_grad_norm: 1.0,
            estimator: true,
            estimator_learning_rate: 1e-4,
            dagger_update_freq: 20,
            dagger_learning_rate: 2e-4,
            priv_reg_coef_schedule: [0.0, 0.1, 2000.0, 3000.0],
            old_policy_on_true_states: true,
        }
    }
}

impl PpoConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let unit_open = |v: f64| v > 0.0 && v <= 1.0;
        let [c0, c1, start, span] = self.priv_reg_coef_schedule;
        let checks: [(&str, bool, &str, String); 14] = [
            (
                "learning_epochs",
                (1..=100).contains(&self.learning_epochs),
                "[1, 100]",
                self.learning_epochs.to_string(),
            ),
            (
                "mini_batches",
                (1..=1024).contains(&self.mini_batches),
                "[1, 1024]",
                self.mini_batches.to_string(),
            ),
            (
                "learning_rate",
                unit_open(self.learning_rate),
                "(0, 1]",
                self.learning_rate.to_string(),
            ),
            (
                "desired_kl",
                unit_open(self.desired_kl),
                "(0, 1]",
                self.desired_kl.to_string(),
            ),
            (
                "clip_param",
                unit_open(self.clip_param),
                "(0, 1]",
                self.clip_param.to_string(),
            ),
            (
                "entropy_coef",
                (0.0..=1.0).contains(&self.entropy_coef),
                "[0, 1]",
                self.entropy_coef.to_string(),
            ),
            (
                "value_loss_coef",
                (0.0..=100.0).contains(&self.value_loss_coef),
                "[0, 100]",
                self.value_loss_coef.to_string(),
            ),
            (
                "gamma",
                unit_open(self.gamma),
                "(0, 1]",
                self.gamma.to_string(),
            ),
            (
                "lam",
                (0.0..=1.0).contains(&self.lam),
                "[0, 1]",
                self.lam.to_string(),
            ),
            (
                "max_grad_norm",
                self.max_grad_norm > 0.0 && self.max_grad_norm <= 1000.0,
                "(0, 1000]",
                self.max_grad_norm.to_string(),
            ),
            (
                "estimator_learning_rate",
                unit_open(self.estimator_learning_rate),
                "(0, 1]",
                self.estimator_learning_rate.to_string(),
            ),
            (
                "dagger_update_freq",
                self.dagger_update_freq <= 100_000,
                "[0, 100000]",
                self.dagger_update_freq.to_string(),
            ),
            (
                "dagger_learning_rate",
                unit_open(self.dagger_learning_rate),
                "(0, 1]",
                self.dagger_learning_rate.to_string(),
            ),
            (
                "priv_reg_coef_schedule",
                [c0, c1].iter().all(|c| (0.0..=10.0).contains(c)) && start >= 0.0 && span > 0.0,
                "coefficients in [0, 10], start >= 0, span > 0",
                format!("{:?}", self.priv_reg_coef_schedule),
            ),
        ];
        match checks.into_iter().find(|c| !c.1) {
            Some((field, _, range, v)) => Err(LearnError::Config {
                field: format!("ppo.{field}"),
                reason: format!("{v} is outside the range {range}"),
            }),
            None => Ok(()),
        }
    }
}
