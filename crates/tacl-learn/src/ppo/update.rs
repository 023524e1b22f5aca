//! The update step: PPO's epochs x minibatches over one rollout, and the
//! DAgger step of the history encoder.

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use tch::{Kind, Tensor};

use super::{LossBatch, Ppo, Schedule, UpdateStats, clipped_losses};
use crate::storage::RolloutStorage;

impl Ppo {
    /// One update over `storage` (returns already computed); minibatches come
    /// from one permutation drawn from `rng`, reused for every epoch.
    pub fn update(&mut self, storage: &RolloutStorage, rng: &mut ChaCha8Rng) -> UpdateStats {
        let n = storage.steps * storage.envs;
        let dev = self.vs.device();
        let obs = self.borrowed(&storage.obs, storage.obs_dim);
        let actions = self.tensor(&storage.actions, storage.act_dim);
        let old_mu = self.tensor(&storage.mu, storage.act_dim);
        let old_sigma = self.tensor(&storage.sigma, storage.act_dim);
        let flat = |v: &[f32]| Tensor::from_slice(v).to_device(dev);
        let old_log_prob = flat(&storage.log_probs);
        let old_values = flat(&storage.values);
        let returns = flat(&storage.returns);
        let adv = flat(&storage.advantages);
        let adv = (&adv - adv.mean(Kind::Float)) / (adv.std(true) + 1e-8);
        let perm = permutation(n, rng);
        let batch = n / self.cfg.mini_batches;
        let reg_coef = self.priv_reg_coef();
        let mut stats = UpdateStats::default();
        let mut updates = 0.0;
        // The minibatch's observations are gathered into one buffer for the
        // whole update: a fresh allocation of this size per minibatch goes
        // to the kernel (mmap) and costs its page faults every time. The
        // graph that reads the buffer is gone by the next gather.
        let o_buf = Tensor::empty([batch as i64, storage.obs_dim as i64], (Kind::Float, dev));
        // Timed on several ranks only (see `timed`).
        let on_ranks = self.comm.size() > 1;
        for _ in 0..self.cfg.learning_epochs {
            for m in 0..self.cfg.mini_batches {
                let idx = Tensor::from_slice(&perm[m * batch..(m + 1) * batch]).to_device(dev);
                let o = obs.index_select_out(&o_buf, 0, &idx);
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
                // Every rank adapts the same learning rate: from the mean KL.
                let kl = timed(on_ranks, &mut stats.allreduce_s, || {
                    self.comm.mean_scalar(kl)
                });
                if self.cfg.schedule == Schedule::Adaptive {
                    if kl > 2.0 * self.cfg.desired_kl {
                        self.learning_rate = (self.learning_rate / 1.5).max(1e-5);
                    } else if kl > 0.0 && kl < self.cfg.desired_kl / 2.0 {
                        self.learning_rate = (self.learning_rate * 1.5).min(1e-2);
                    }
                    self.opt.lr = self.learning_rate;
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
                let mut loss = &surrogate + self.cfg.value_loss_coef * &value_loss
                    - self.cfg.entropy_coef * &entropy;
                if reg_coef > 0.0
                    && let Some((z_priv, z_hist)) = self.ac.latents(&o)
                {
                    let reg = (z_priv - z_hist.detach())
                        .norm_scalaropt_dim(2, [1], false)
                        .mean(Kind::Float);
                    stats.priv_reg_loss += reg.double_value(&[]);
                    loss += reg * reg_coef;
                }
                self.opt.zero_grad();
                loss.backward();
                timed(on_ranks, &mut stats.allreduce_s, || {
                    self.opt.average_grads(&*self.comm)
                });
                if self.opt.clip_grad_norm(self.cfg.max_grad_norm).is_finite() {
                    self.opt.step();
                } else {
                    // One bad minibatch must not poison every weight.
                    stats.skipped_steps += 1;
                }
                if let (Some(est), Some(eo)) = (&self.estimator, &mut self.est_opt) {
                    let est_loss = (est.predict(&o) - est.target(&o))
                        .square()
                        .mean(Kind::Float);
                    eo.zero_grad();
                    est_loss.backward();
                    timed(on_ranks, &mut stats.allreduce_s, || {
                        eo.average_grads(&*self.comm)
                    });
                    if eo.clip_grad_norm(self.cfg.max_grad_norm).is_finite() {
                        eo.step();
                    }
                    stats.estimator_loss += est_loss.double_value(&[]);
                }
                stats.surrogate_loss += surrogate.double_value(&[]);
                stats.value_loss += value_loss.double_value(&[]);
                stats.entropy += entropy.double_value(&[]);
                stats.kl += kl;
                updates += 1.0;
            }
        }
        self.counter += 1;
        stats.surrogate_loss /= updates;
        stats.value_loss /= updates;
        stats.entropy /= updates;
        stats.kl /= updates;
        stats.estimator_loss /= updates;
        stats.priv_reg_loss /= updates;
        stats.priv_reg_coef = reg_coef;
        stats.learning_rate = self.learning_rate;
        stats.action_std = self.ac.std.mean(Kind::Float).double_value(&[]);
        stats
    }

    /// The DAgger step of the reference (`update_dagger`): the same epochs x
    /// minibatches over `storage`, training only the history encoder towards
    /// the privileged encoder's latent. Returns the mean latent distance, or
    /// `None` without a history encoder.
    pub fn update_dagger(&mut self, storage: &RolloutStorage, rng: &mut ChaCha8Rng) -> Option<f64> {
        let opt = self.hist_opt.as_mut()?;
        let n = storage.steps * storage.envs;
        let obs = Tensor::from_slice(&storage.obs)
            .view([-1, storage.obs_dim as i64])
            .to_device(self.vs.device());
        let perm = permutation(n, rng);
        let batch = n / self.cfg.mini_batches;
        let (mut total, mut count) = (0.0, 0.0);
        for _ in 0..self.cfg.learning_epochs {
            for m in 0..self.cfg.mini_batches {
                let idx = Tensor::from_slice(&perm[m * batch..(m + 1) * batch])
                    .to_device(self.vs.device());
                let o = obs.index_select(0, &idx);
                let (z_priv, z_hist) = self.ac.latents(&o)?;
                let loss = (z_priv.detach() - z_hist)
                    .norm_scalaropt_dim(2, [1], false)
                    .mean(Kind::Float);
                opt.zero_grad();
                loss.backward();
                opt.average_grads(&*self.comm);
                if opt.clip_grad_norm(self.cfg.max_grad_norm).is_finite() {
                    opt.step();
                }
                total += loss.double_value(&[]);
                count += 1.0;
            }
        }
        self.counter += 1;
        Some(total / count)
    }
}

/// Runs `f`, adding its seconds to `total` when `on` (only on several ranks:
/// one process's figures stay free of clock readings, so a resumed run's
/// equal the uninterrupted one's).
fn timed<T>(on: bool, total: &mut f64, f: impl FnOnce() -> T) -> T {
    let t0 = on.then(std::time::Instant::now);
    let out = f();
    *total += t0.map_or(0.0, |t| t.elapsed().as_secs_f64());
    out
}

fn permutation(n: usize, rng: &mut ChaCha8Rng) -> Vec<i64> {
    let mut perm: Vec<i64> = (0..n as i64).collect();
    perm.shuffle(rng);
    perm
}
