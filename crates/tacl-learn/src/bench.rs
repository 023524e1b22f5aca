//! `tacl bench ppo`: samples per second of one PPO update at the reference
//! network sizes, and the machine's matmul peak to set them against.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tch::{Device, Kind, Tensor};

use crate::Result;
use crate::modules::{ObsLayout, PolicyConfig};
use crate::ppo::{Ppo, PpoConfig};
use crate::storage::RolloutStorage;

/// Figures of one timed update.
#[derive(Clone, Debug, Serialize)]
pub struct UpdateBench {
    /// Transitions in the batch (steps x envs).
    pub batch: usize,
    /// Seconds of the timed update (epochs x minibatches steps).
    pub seconds: f64,
    /// Batch samples x epochs per second.
    pub samples_per_s: f64,
    /// Floating-point operations of one sample through one epoch (forward
    /// plus backward, counted as 3 x 2 x multiply-adds of every linear layer).
    pub flops_per_sample: f64,
    /// Achieved GFLOP/s.
    pub gflops: f64,
}

/// Multiply-adds of one forward pass of the actor and critic, per sample.
pub fn macs_per_sample(layout: ObsLayout, actions: usize, p: &PolicyConfig) -> f64 {
    let chain = |input: usize, sizes: &[i64], out: Option<usize>| {
        let mut d = input as f64;
        let mut m = 0.0;
        for &h in sizes {
            m += d * h as f64;
            d = h as f64;
        }
        if let Some(o) = out {
            m += d * o as f64;
        }
        m
    };
    let scan = chain(layout.n_scan, &p.scan_encoder, None);
    let privenc = chain(layout.n_priv_latent, &p.priv_encoder, None);
    let backbone_in = layout.n_proprio
        + p.scan_encoder.last().copied().unwrap_or(0) as usize
        + layout.n_priv_explicit
        + p.priv_encoder.last().copied().unwrap_or(0) as usize;
    let backbone = chain(backbone_in, &p.actor_hidden, Some(actions));
    let critic = chain(p.critic_inputs(&layout), &p.critic_hidden, Some(1));
    scan + privenc + backbone + critic
}

/// Times one update over `steps x envs` synthetic transitions on `threads`
/// libtorch threads and `device`: the median of `repeats` updates after one
/// untimed warm-up update.
#[allow(clippy::too_many_arguments)]
pub fn ppo_update(
    layout: ObsLayout,
    envs: usize,
    steps: usize,
    threads: usize,
    seed: u64,
    repeats: usize,
    device: Device,
) -> Result<UpdateBench> {
    tch::set_num_threads(threads as i32);
    tch::manual_seed(seed as i64);
    let policy = PolicyConfig::default();
    // Plain PPO, as the PyTorch script: no estimator, no DAgger.
    let cfg = PpoConfig {
        estimator: false,
        dagger_update_freq: 0,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(layout, 12, &policy, cfg.clone(), device)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n_obs = layout.num_obs();
    let mut storage = RolloutStorage::new(steps, envs, n_obs, 12);
    let mut obs = vec![0.0f32; envs * n_obs];
    let mut rewards = vec![0.0f32; envs];
    let mut dones = vec![false; envs];
    for _ in 0..steps {
        obs.iter_mut()
            .for_each(|v| *v = rng.random_range(-1.0..1.0));
        rewards
            .iter_mut()
            .for_each(|v| *v = rng.random_range(0.0..0.05));
        dones
            .iter_mut()
            .for_each(|d| *d = rng.random::<f32>() < 0.001);
        let out = ppo.act(&obs, false);
        ppo.record(&mut storage, &obs, &out, &rewards, &dones, &dones);
    }
    ppo.finish_rollout(&mut storage, &obs);
    ppo.update(&storage, &mut rng);
    // The median of `repeats` timed updates after the warm-up one.
    let mut times: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            ppo.update(&storage, &mut rng);
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let seconds = times[times.len() / 2];
    let batch = steps * envs;
    let samples = (batch * cfg.learning_epochs) as f64;
    let flops_per_sample = 6.0 * macs_per_sample(layout, 12, &policy);
    Ok(UpdateBench {
        batch,
        seconds,
        samples_per_s: samples / seconds,
        flops_per_sample,
        gflops: samples * flops_per_sample / seconds / 1e9,
    })
}

/// The best of a few f32 matrix products of `n x n` on `threads` threads, GFLOP/s.
pub fn matmul_peak_gflops(n: i64, threads: usize) -> f64 {
    tch::set_num_threads(threads as i32);
    let a = Tensor::randn([n, n], (Kind::Float, Device::Cpu));
    let b = Tensor::randn([n, n], (Kind::Float, Device::Cpu));
    let _ = a.matmul(&b);
    let mut best = 0.0f64;
    for _ in 0..5 {
        let t = Instant::now();
        let c = a.matmul(&b);
        let _ = c.double_value(&[0, 0]);
        let s = t.elapsed().as_secs_f64();
        best = best.max(2.0 * (n as f64).powi(3) / s / 1e9);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The teacher observation's sizes (tacl-sim's layout).
    const TEACHER: ObsLayout = ObsLayout {
        n_proprio: 53,
        n_scan: 132,
        n_priv_explicit: 9,
        n_priv_latent: 29,
        history_len: 10,
    };

    #[test]
    fn teacher_network_has_the_expected_multiply_adds() {
        // scan 132*128 + 128*64 + 64*32; priv 29*64 + 64*20;
        // backbone (53 + 32 + 9 + 20)*512 + 512*256 + 256*128 + 128*12;
        // critic 753*512 + 512*256 + 256*128 + 128*1.
        let want = (27136 + 3136 + 223744 + 549504) as f64;
        assert_eq!(macs_per_sample(TEACHER, 12, &PolicyConfig::default()), want);
    }
}
