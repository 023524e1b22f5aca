//! PPO as in the Extreme Parkour fork of rsl_rl (reference sections 3.2-3.4):
//! clipped surrogate, clipped value loss, entropy bonus, adaptive learning rate
//! from the KL of each minibatch, gradient-norm clip, epochs x minibatches over
//! one random permutation of the batch.

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::nn::{self, OptimizerConfig};
use tch::{Device, Kind, Tensor};

use crate::error::{LearnError, Result};
use crate::modules::{ActorCritic, ObsLayout, PolicyConfig};
use crate::storage::{RolloutStorage, Transition};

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
        }
    }
}

impl PpoConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let unit_open = |v: f64| v > 0.0 && v <= 1.0;
        let checks: [(&str, bool, &str, String); 10] = [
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

/// What the losses of one minibatch read (all of shape `[n]`).
#[derive(Clone, Copy)]
pub struct LossBatch<'a> {
    /// Log-probabilities under the current policy.
    pub log_prob: &'a Tensor,
    /// Log-probabilities at rollout time.
    pub old_log_prob: &'a Tensor,
    /// Normalised advantages.
    pub advantages: &'a Tensor,
    /// Current values.
    pub values: &'a Tensor,
    /// Values at rollout time.
    pub old_values: &'a Tensor,
    /// Returns.
    pub returns: &'a Tensor,
}

/// The clipped PPO losses of one minibatch (means over the batch):
/// `max(-A r, -A clip(r, 1 - c, 1 + c))` with `r = exp(logp - logp_old)`, and
/// the value loss `max((V - R)^2, (V_old + clip(V - V_old, -c, c) - R)^2)`
/// (or the plain `(V - R)^2`).
pub fn clipped_losses(b: &LossBatch, clip: f64, clipped_value: bool) -> (Tensor, Tensor) {
    let LossBatch {
        log_prob,
        old_log_prob,
        advantages,
        values,
        old_values,
        returns,
    } = *b;
    let ratio = (log_prob - old_log_prob).exp();
    let surrogate = -advantages * &ratio;
    let surrogate_clipped = -advantages * ratio.clamp(1.0 - clip, 1.0 + clip);
    let surrogate_loss = surrogate.max_other(&surrogate_clipped).mean(Kind::Float);
    let value_loss = if clipped_value {
        let v_clipped = old_values + (values - old_values).clamp(-clip, clip);
        let a = (values - returns).square();
        let b = (v_clipped - returns).square();
        a.max_other(&b).mean(Kind::Float)
    } else {
        (values - returns).square().mean(Kind::Float)
    };
    (surrogate_loss, value_loss)
}

/// Figures of one update.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct UpdateStats {
    /// Mean surrogate loss.
    pub surrogate_loss: f64,
    /// Mean value loss.
    pub value_loss: f64,
    /// Mean entropy.
    pub entropy: f64,
    /// Mean KL between the old and new policy.
    pub kl: f64,
    /// Learning rate after the update.
    pub learning_rate: f64,
    /// Mean action standard deviation.
    pub action_std: f64,
}

/// What the policy does for a batch of observations.
#[derive(Clone, Debug, Default)]
pub struct ActOutput {
    /// Sampled actions, `n x actions`.
    pub actions: Vec<f32>,
    /// Their log-probabilities, `n`.
    pub log_probs: Vec<f32>,
    /// Critic values, `n`.
    pub values: Vec<f32>,
    /// Action means, `n x actions`.
    pub mu: Vec<f32>,
    /// Action standard deviations, `n x actions`.
    pub sigma: Vec<f32>,
}

/// The learner: actor-critic, optimiser and hyper-parameters.
pub struct Ppo {
    /// Parameters (saved and loaded as safetensors).
    pub vs: nn::VarStore,
    /// Networks.
    pub ac: ActorCritic,
    opt: nn::Optimizer,
    /// Hyper-parameters.
    pub cfg: PpoConfig,
    /// Current learning rate.
    pub learning_rate: f64,
}

fn to_vec(t: &Tensor) -> Vec<f32> {
    let t = t
        .to_kind(Kind::Float)
        .to_device(Device::Cpu)
        .contiguous()
        .view([-1]);
    Vec::<f32>::try_from(&t).expect("float tensor")
}

impl Ppo {
    /// A learner for `layout` with `num_actions` actions on `device`.
    pub fn new(
        layout: ObsLayout,
        num_actions: usize,
        policy: &PolicyConfig,
        cfg: PpoConfig,
        device: Device,
    ) -> Result<Self> {
        cfg.validate()?;
        let vs = nn::VarStore::new(device);
        let ac = ActorCritic::new(&vs.root(), layout, num_actions, policy);
        let opt = nn::Adam::default()
            .build(&vs, cfg.learning_rate)
            .map_err(|e| LearnError::Torch(e.to_string()))?;
        let learning_rate = cfg.learning_rate;
        Ok(Self {
            vs,
            ac,
            opt,
            cfg,
            learning_rate,
        })
    }

    fn tensor(&self, data: &[f32], cols: usize) -> Tensor {
        Tensor::from_slice(data)
            .view([-1, cols as i64])
            .to_device(self.vs.device())
    }

    /// Samples actions for `obs` (`n x num_obs`); no gradients.
    pub fn act(&self, obs: &[f32], hist_encoding: bool) -> ActOutput {
        tch::no_grad(|| {
            let o = self.tensor(obs, self.ac.layout.num_obs());
            let mean = self.ac.actor_mean(&o, hist_encoding);
            let std = self.ac.std.expand_as(&mean);
            let actions = &mean + &std * mean.randn_like();
            let log_probs = self.ac.log_prob(&mean, &actions);
            ActOutput {
                actions: to_vec(&actions),
                log_probs: to_vec(&log_probs),
                values: to_vec(&self.ac.value(&o)),
                mu: to_vec(&mean),
                sigma: to_vec(&std),
            }
        })
    }

    /// Action means for `obs` (deterministic policy).
    pub fn act_inference(&self, obs: &[f32]) -> Vec<f32> {
        tch::no_grad(|| {
            to_vec(
                &self
                    .ac
                    .actor_mean(&self.tensor(obs, self.ac.layout.num_obs()), false),
            )
        })
    }

    /// Critic values for `obs`.
    pub fn values(&self, obs: &[f32]) -> Vec<f32> {
        tch::no_grad(|| to_vec(&self.ac.value(&self.tensor(obs, self.ac.layout.num_obs()))))
    }

    /// Stores one step taken with `out` (what [`Self::act`] returned for `obs`),
    /// with this learner's discount for the time-out bootstrap.
    pub fn record(
        &self,
        storage: &mut RolloutStorage,
        obs: &[f32],
        out: &ActOutput,
        rewards: &[f32],
        dones: &[bool],
        time_outs: &[bool],
    ) {
        let t = Transition {
            obs,
            actions: &out.actions,
            rewards,
            dones,
            time_outs,
            values: &out.values,
            log_probs: &out.log_probs,
            mu: &out.mu,
            sigma: &out.sigma,
        };
        storage.add(&t, self.cfg.gamma as f32);
    }

    /// Computes the returns of a full `storage` from the observations that
    /// follow its last step.
    pub fn finish_rollout(&self, storage: &mut RolloutStorage, last_obs: &[f32]) {
        let last = self.values(last_obs);
        storage.compute_returns(&last, self.cfg.gamma as f32, self.cfg.lam as f32);
    }

    /// One update over `storage` (returns already computed); minibatches come
    /// from one permutation drawn from `rng`, reused for every epoch.
    pub fn update(&mut self, storage: &RolloutStorage, rng: &mut ChaCha8Rng) -> UpdateStats {
        let n = storage.steps * storage.envs;
        let dev = self.vs.device();
        let obs = self.tensor(&storage.obs, storage.obs_dim);
        let actions = self.tensor(&storage.actions, storage.act_dim);
        let old_mu = self.tensor(&storage.mu, storage.act_dim);
        let old_sigma = self.tensor(&storage.sigma, storage.act_dim);
        let flat = |v: &[f32]| Tensor::from_slice(v).to_device(dev);
        let old_log_prob = flat(&storage.log_probs);
        let old_values = flat(&storage.values);
        let returns = flat(&storage.returns);
        let adv = flat(&storage.advantages);
        let adv = (&adv - adv.mean(Kind::Float)) / (adv.std(true) + 1e-8);
        let mut perm: Vec<i64> = (0..n as i64).collect();
        perm.shuffle(rng);
        let batch = n / self.cfg.mini_batches;
        let mut stats = UpdateStats::default();
        let mut updates = 0.0;
        for _ in 0..self.cfg.learning_epochs {
            for m in 0..self.cfg.mini_batches {
                let idx = Tensor::from_slice(&perm[m * batch..(m + 1) * batch]).to_device(dev);
                let o = obs.index_select(0, &idx);
                let mean = self.ac.actor_mean(&o, false);
                let a = actions.index_select(0, &idx);
                let log_prob = self.ac.log_prob(&mean, &a);
                let values = self.ac.value(&o);
                let entropy = self.ac.entropy(batch as i64).mean(Kind::Float);
                // KL to the rollout policy drives the learning rate.
                let kl = tch::no_grad(|| {
                    let sigma = self.ac.std.expand_as(&mean);
                    let (mu0, s0) = (
                        old_mu.index_select(0, &idx),
                        old_sigma.index_select(0, &idx),
                    );
                    let log_term: Tensor = (&sigma / &s0 + 1e-5).log();
                    let quad: Tensor =
                        (s0.square() + (&mu0 - &mean).square()) / (sigma.square() * 2.0);
                    let kl = (log_term + quad - 0.5)
                        .sum_dim_intlist(-1, false, Kind::Float)
                        .mean(Kind::Float);
                    kl.double_value(&[])
                });
                if self.cfg.schedule == Schedule::Adaptive {
                    if kl > 2.0 * self.cfg.desired_kl {
                        self.learning_rate = (self.learning_rate / 1.5).max(1e-5);
                    } else if kl > 0.0 && kl < self.cfg.desired_kl / 2.0 {
                        self.learning_rate = (self.learning_rate * 1.5).min(1e-2);
                    }
                    self.opt.set_lr(self.learning_rate);
                }
                let (olp, a_mb, ov, r) = (
                    old_log_prob.index_select(0, &idx),
                    adv.index_select(0, &idx),
                    old_values.index_select(0, &idx),
                    returns.index_select(0, &idx),
                );
                let batch_in = LossBatch {
                    log_prob: &log_prob,
                    old_log_prob: &olp,
                    advantages: &a_mb,
                    values: &values,
                    old_values: &ov,
                    returns: &r,
                };
                let (surrogate, value_loss) = clipped_losses(
                    &batch_in,
                    self.cfg.clip_param,
                    self.cfg.use_clipped_value_loss,
                );
                let loss = &surrogate + self.cfg.value_loss_coef * &value_loss
                    - self.cfg.entropy_coef * &entropy;
                self.opt
                    .backward_step_clip_norm(&loss, self.cfg.max_grad_norm);
                stats.surrogate_loss += surrogate.double_value(&[]);
                stats.value_loss += value_loss.double_value(&[]);
                stats.entropy += entropy.double_value(&[]);
                stats.kl += kl;
                updates += 1.0;
            }
        }
        stats.surrogate_loss /= updates;
        stats.value_loss /= updates;
        stats.entropy /= updates;
        stats.kl /= updates;
        stats.learning_rate = self.learning_rate;
        stats.action_std = self.ac.std.mean(Kind::Float).double_value(&[]);
        stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(v: &[f32]) -> Tensor {
        Tensor::from_slice(v)
    }

    fn losses(
        lp: &[f32],
        adv: &[f32],
        v: &[f32],
        ov: &[f32],
        r: &[f32],
        clipped: bool,
    ) -> (f64, f64) {
        let (lp, old, adv, v, ov, r) = (t(lp), t(&vec![0.0; lp.len()]), t(adv), t(v), t(ov), t(r));
        let b = LossBatch {
            log_prob: &lp,
            old_log_prob: &old,
            advantages: &adv,
            values: &v,
            old_values: &ov,
            returns: &r,
        };
        let (s, vl) = clipped_losses(&b, 0.2, clipped);
        (s.double_value(&[]), vl.double_value(&[]))
    }

    #[test]
    fn clipped_losses_on_a_known_batch() {
        // Ratios e^0.5 = 1.6487 (clipped to 1.2 for A > 0, kept for A < 0),
        // e^-0.5 = 0.6065 (clipped to 0.8 for A < 0), 1.
        let (s, _) = losses(
            &[0.5, -0.5, 0.0, 0.5],
            &[1.0, -1.0, 2.0, -1.0],
            &[0.0; 4],
            &[0.0; 4],
            &[0.0; 4],
            true,
        );
        let want = (-1.2 + 0.8 - 2.0 + 0.5f64.exp()) / 4.0;
        assert!((s - want).abs() < 1e-5, "{s}");
        // V 1.0, V_old 0.5, R 0 -> clipped V 0.7: max(1, 0.49) = 1;
        // V 0.0, V_old 0.5, R 1 -> clipped 0.3: max(1, 0.49) = 1;
        // V 0.6, V_old 0.5, R 0.6 -> 0 either way.
        let (_, v) = losses(
            &[0.0; 3],
            &[0.0; 3],
            &[1.0, 0.0, 0.6],
            &[0.5; 3],
            &[0.0, 1.0, 0.6],
            true,
        );
        assert!((v - 2.0 / 3.0).abs() < 1e-5, "{v}");
        // Clipping raises the loss: V 0.9, V_old 0, R 0.5: 0.16 vs 0.09 -> 0.16;
        // V -0.1, V_old 0.5, R -0.1: 0 vs (0.3 + 0.1)^2 = 0.16.
        let (_, v) = losses(
            &[0.0; 2],
            &[0.0; 2],
            &[0.9, -0.1],
            &[0.0, 0.5],
            &[0.5, -0.1],
            true,
        );
        assert!((v - 0.16).abs() < 1e-5, "{v}");
        let (_, v) = losses(
            &[0.0; 2],
            &[0.0; 2],
            &[0.9, -0.1],
            &[0.0, 0.5],
            &[0.5, -0.1],
            false,
        );
        assert!((v - 0.08).abs() < 1e-5, "{v}");
    }
}
