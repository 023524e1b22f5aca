//! PPO as in the Extreme Parkour fork of rsl_rl (reference sections 3.2-3.4):
//! clipped surrogate, clipped value loss, entropy bonus, adaptive learning rate
//! from the KL of each minibatch, gradient-norm clip, epochs x minibatches over
//! one random permutation of the batch.

use std::sync::Arc;

use serde::Serialize;
use tch::nn;
use tch::{Device, Kind, Tensor};

use tacl_dist::Comm;

use crate::error::{LearnError, Result};
use crate::modules::{ActorCritic, Estimator, ObsLayout, PolicyConfig};
use crate::optim::Adam;
use crate::storage::{RolloutStorage, Transition};

mod config;
mod losses;
mod update;
mod weights;

pub use config::{PpoConfig, Schedule};
pub use losses::{LossBatch, clipped_losses};
pub use weights::{load_weights, read_checked};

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
    /// Mean estimator MSE (0 without the estimator).
    pub estimator_loss: f64,
    /// Mean privileged-latent regularisation term (0 while its weight is 0).
    pub priv_reg_loss: f64,
    /// Weight of that term in this update.
    pub priv_reg_coef: f64,
    /// Minibatch steps skipped because a gradient was not finite.
    pub skipped_steps: u64,
    /// Seconds spent averaging over the ranks (gradients, KL); 0 in one
    /// process.
    pub allreduce_s: f64,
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

/// The learner: actor-critic, estimator, optimisers and hyper-parameters.
pub struct Ppo {
    /// Parameters (saved and loaded as safetensors).
    pub vs: nn::VarStore,
    /// Networks.
    pub ac: ActorCritic,
    /// State estimator, when [`PpoConfig::estimator`] is on.
    pub estimator: Option<Estimator>,
    opt: Adam,
    est_opt: Option<Adam>,
    hist_opt: Option<Adam>,
    /// Hyper-parameters.
    pub cfg: PpoConfig,
    /// Current learning rate.
    pub learning_rate: f64,
    /// Updates and DAgger updates so far (drives the privileged-latent
    /// regularisation schedule).
    pub counter: u64,
    /// The ranks whose gradients and KL are averaged ([`tacl_dist::Single`]
    /// in one process).
    comm: Arc<dyn Comm>,
}

fn to_vec(t: &Tensor) -> Vec<f32> {
    let t = t
        .to_kind(Kind::Float)
        .to_device(Device::Cpu)
        .contiguous()
        .view([-1]);
    Vec::<f32>::try_from(&t).expect("float tensor")
}

/// The parameters of `vs` whose names start with one of `prefixes`.
fn params_under(vs: &nn::VarStore, prefixes: &[&str]) -> Vec<(String, Tensor)> {
    vs.variables()
        .into_iter()
        .filter(|(n, _)| prefixes.iter().any(|p| n.starts_with(p)))
        .collect()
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
        if cfg.estimator && layout.n_priv_explicit == 0 {
            return Err(LearnError::Config {
                field: "ppo.estimator".into(),
                reason: "the observation has no privileged explicit part to estimate".into(),
            });
        }
        policy.validate(&layout, num_actions)?;
        let vs = nn::VarStore::new(device);
        let ac = ActorCritic::new(&vs.root(), layout, num_actions, policy);
        if policy.actor_output_gain != 1.0 {
            let last = format!("actor.backbone.{}.", policy.actor_hidden.len());
            tch::no_grad(|| {
                for (_, mut t) in params_under(&vs, &[&last]) {
                    let _ = t.g_mul_scalar_(policy.actor_output_gain);
                }
            });
        }
        let estimator = cfg
            .estimator
            .then(|| Estimator::new(&vs.root(), layout, &policy.estimator_hidden));
        // The main optimiser covers the whole actor-critic (as the reference's
        // `actor_critic.parameters()`); the history encoder gets no gradient
        // from the main loss, only from the DAgger step.
        let opt = Adam::new(
            params_under(&vs, &["actor.", "critic.", "std"]),
            cfg.learning_rate,
        );
        let est_opt = cfg.estimator.then(|| {
            Adam::new(
                params_under(&vs, &["estimator."]),
                cfg.estimator_learning_rate,
            )
        });
        let hist_opt = (cfg.dagger_update_freq > 0 && ac.has_history_encoder()).then(|| {
            Adam::new(
                params_under(&vs, &["actor.history_encoder."]),
                cfg.dagger_learning_rate,
            )
        });
        let learning_rate = cfg.learning_rate;
        Ok(Self {
            vs,
            ac,
            estimator,
            opt,
            est_opt,
            hist_opt,
            cfg,
            learning_rate,
            counter: 0,
            comm: Arc::new(tacl_dist::Single),
        })
    }

    /// Trains data-parallel over `comm`'s ranks: every minibatch's gradients
    /// and KL are averaged over them.
    pub fn set_comm(&mut self, comm: Arc<dyn Comm>) {
        self.comm = comm;
    }

    /// The optimisers: the main one, the estimator's and the history
    /// encoder's when there are.
    fn optimizers_mut(&mut self) -> impl Iterator<Item = &mut Adam> {
        [
            Some(&mut self.opt),
            self.est_opt.as_mut(),
            self.hist_opt.as_mut(),
        ]
        .into_iter()
        .flatten()
    }

    /// Gives every rank rank 0's parameters, optimiser moments, step counts,
    /// learning rate and counter (at the start and after a resume, as
    /// rsl_rl broadcasts its parameters).
    pub fn broadcast_from_root(&mut self) {
        if self.comm.size() == 1 {
            return;
        }
        let mut vars: Vec<(String, Tensor)> = self.vs.variables().into_iter().collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let mut tensors: Vec<Tensor> = vars.into_iter().map(|(_, t)| t).collect();
        for o in self.optimizers_mut() {
            tensors.extend(o.moments_mut().map(|t| t.shallow_clone()));
        }
        let mut bytes = Vec::new();
        if self.comm.is_root() {
            for t in &tensors {
                bytes.extend(to_vec(t).iter().flat_map(|v| v.to_le_bytes()));
            }
            let mut scalars = vec![self.learning_rate, self.counter as f64, self.opt.lr];
            scalars.extend(self.optimizers_mut().map(|o| o.steps as f64));
            bytes.extend(scalars.iter().flat_map(|v| v.to_le_bytes()));
        }
        self.comm.broadcast(0, &mut bytes);
        let mut at = 0;
        tch::no_grad(|| {
            for t in &mut tensors {
                let n = t.numel();
                let vals: Vec<f32> = bytes[at..at + 4 * n]
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
                    .collect();
                at += 4 * n;
                let src = Tensor::from_slice(&vals).to_device(t.device()).view_as(t);
                t.copy_(&src);
            }
        });
        let scalars: Vec<f64> = bytes[at..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        self.learning_rate = scalars[0];
        self.counter = scalars[1] as u64;
        self.opt.lr = scalars[2];
        for (o, s) in self.optimizers_mut().zip(&scalars[3..]) {
            o.steps = *s as i64;
        }
    }

    /// `data` as a `rows x cols` tensor on the learner's device; on the CPU
    /// without a copy (the rollout's observations are hundreds of MB at the
    /// reference sizes). The tensor must not outlive `data`.
    fn borrowed(&self, data: &[f32], cols: usize) -> Tensor {
        if self.vs.device() != Device::Cpu {
            return self.tensor(data, cols);
        }
        let rows = (data.len() / cols) as i64;
        // SAFETY: `data` is a live, contiguous f32 slice of rows x cols values;
        // the caller keeps the tensor (and every view of it) within `data`'s
        // borrow, and libtorch only reads it (index_select copies).
        unsafe {
            Tensor::from_blob(
                data.as_ptr().cast::<u8>(),
                &[rows, cols as i64],
                &[cols as i64, 1],
                Kind::Float,
                Device::Cpu,
            )
        }
    }

    fn tensor(&self, data: &[f32], cols: usize) -> Tensor {
        Tensor::from_slice(data)
            .view([-1, cols as i64])
            .to_device(self.vs.device())
    }

    /// Whether iteration `it` acts with the history encoder and is followed
    /// by a DAgger update.
    pub fn is_dagger_iteration(&self, it: u64) -> bool {
        self.hist_opt.is_some() && it.is_multiple_of(self.cfg.dagger_update_freq as u64)
    }

    /// Samples actions for `obs` (`n x num_obs`); no gradients. With the
    /// estimator on, the actor sees the estimated privileged explicit state
    /// and the critic the true one (as the reference).
    pub fn act(&self, obs: &[f32], hist_encoding: bool) -> ActOutput {
        tch::no_grad(|| {
            let o = self.tensor(obs, self.ac.layout.num_obs());
            let o_actor = match &self.estimator {
                Some(e) => e.substitute(&o),
                None => o.shallow_clone(),
            };
            let sample_mean = self.ac.actor_mean(&o_actor, hist_encoding);
            let std = self.ac.std.expand_as(&sample_mean);
            let actions = &sample_mean + &std * sample_mean.randn_like();
            let mismatch = self.estimator.is_some() || hist_encoding;
            let mean = if self.cfg.old_policy_on_true_states && mismatch {
                self.ac.actor_mean(&o, false)
            } else {
                sample_mean
            };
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

    /// The deployed policy's action means for `obs`: the estimator's
    /// privileged explicit state when there is one, the privileged-encoder
    /// latent (what `export::actor_onnx` writes).
    pub fn act_deterministic(&self, obs: &[f32]) -> Vec<f32> {
        tch::no_grad(|| {
            let o = self.tensor(obs, self.ac.layout.num_obs());
            let o = match &self.estimator {
                Some(e) => e.substitute(&o),
                None => o,
            };
            to_vec(&self.ac.actor_mean(&o, false))
        })
    }

    /// Action means for `obs` (deterministic policy on the observation as
    /// given).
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

    /// The weight of the privileged-latent regularisation now.
    pub fn priv_reg_coef(&self) -> f64 {
        let [c0, c1, start, span] = self.cfg.priv_reg_coef_schedule;
        let f = ((self.counter as f64 - start) / span).clamp(0.0, 1.0);
        c0 + (c1 - c0) * f
    }
}
