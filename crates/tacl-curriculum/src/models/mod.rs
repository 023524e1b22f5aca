//! Difficulty models over transition descriptors.
//!
//! * [`CvaeEvaluator`]: the paper's CVAE over `x = (H_c, M_c)` conditioned on
//!   `c = (H_p, M_p, sin delta, cos delta)`, loss
//!   `lambda_h |M_c * (H_c - H'_c)|^2 + lambda_m BCE(M_c, M'_c) + lambda_kl KL`,
//!   and the evaluator `D(z)` on the encoder's mean, trained by BCE after the
//!   CVAE;
//! * [`NoCvaeEvaluator`]: the ablation, separate CNNs on the previous and the
//!   current (height, mask) patch, fused with the yaw, trained by BCE.
//!
//! Both predict the failure probability of a segment under the current
//! policy, and save and load their weights as safetensors.

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tacl_descriptors::DescriptorBatch;
use tch::nn;
use tch::{Device, Tensor};

use crate::{CurriculumError, Result, config_err};

mod cvae;
mod nocvae;

pub use cvae::CvaeEvaluator;
pub use nocvae::NoCvaeEvaluator;

/// Sizes and training settings of the models (open in the paper; named here).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// CVAE hidden width (encoder and decoder). Range [4, 4096].
    pub hidden: i64,
    /// Latent size. Range [1, 256].
    pub latent: i64,
    /// Evaluator hidden width. Range [4, 4096].
    pub evaluator_hidden: i64,
    /// Weight of the masked height error.
    pub lambda_h: f64,
    /// Weight of the mask BCE.
    pub lambda_m: f64,
    /// Weight of the KL term.
    pub lambda_kl: f64,
    /// Learning rate (Adam). Range (0, 1].
    pub learning_rate: f64,
    /// Minibatch size. Range [1, 10^6].
    pub batch_size: usize,
    /// Passes over the training set per refit, CVAE and evaluator each.
    /// Range [1, 10^4].
    pub epochs: usize,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            hidden: 128,
            latent: 16,
            evaluator_hidden: 32,
            lambda_h: 1.0,
            lambda_m: 0.1,
            lambda_kl: 1e-3,
            learning_rate: 1e-3,
            batch_size: 256,
            epochs: 40,
        }
    }
}

impl ModelConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        let checks = [
            ("hidden", (4..=4096).contains(&self.hidden), "[4, 4096]"),
            ("latent", (1..=256).contains(&self.latent), "[1, 256]"),
            (
                "evaluator_hidden",
                (4..=4096).contains(&self.evaluator_hidden),
                "[4, 4096]",
            ),
            (
                "learning_rate",
                self.learning_rate > 0.0 && self.learning_rate <= 1.0,
                "(0, 1]",
            ),
            (
                "batch_size",
                (1..=1_000_000).contains(&self.batch_size),
                "[1, 10^6]",
            ),
            ("epochs", (1..=10_000).contains(&self.epochs), "[1, 10^4]"),
            (
                "lambda_h",
                self.lambda_h.is_finite() && self.lambda_h >= 0.0,
                "finite, >= 0",
            ),
            (
                "lambda_m",
                self.lambda_m.is_finite() && self.lambda_m >= 0.0,
                "finite, >= 0",
            ),
            (
                "lambda_kl",
                self.lambda_kl.is_finite() && self.lambda_kl >= 0.0,
                "finite, >= 0",
            ),
        ];
        for (f, ok, range) in checks {
            if !ok {
                return Err(config_err(
                    &format!("model.{f}"),
                    format!("outside the range {range}"),
                ));
            }
        }
        Ok(())
    }
}

/// Figures of one refit.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FitStats {
    /// Final mean training loss of the representation (CVAE; 0 without one).
    pub cvae_loss: f64,
    /// Final mean evaluator BCE.
    pub evaluator_loss: f64,
    /// Training samples.
    pub samples: usize,
}

/// The shift of the failure logit that turns a model trained on balanced
/// classes into the failure probability under labels whose failure rate is
/// `failure_rate` (the label-shift correction: the class-conditional
/// descriptors are the same, only the prior odds differ). 0 for a rate of 1/2;
/// the rate is clamped to [0.01, 0.99].
pub fn prior_logit_shift(failure_rate: f64) -> f32 {
    let r = failure_rate.clamp(0.01, 0.99);
    (r / (1.0 - r)).ln() as f32
}

/// Applies [`prior_logit_shift`]'s `shift` to probabilities in place.
pub fn shift_probabilities(p: &mut [f32], shift: f32) {
    if shift == 0.0 {
        return;
    }
    for q in p {
        let x = q.clamp(1e-6, 1.0 - 1e-6);
        let logit = (x / (1.0 - x)).ln() + shift;
        *q = 1.0 / (1.0 + (-logit).exp());
    }
}

/// A model of segment failure probability.
pub trait DifficultyModel: Send {
    /// Name in logs (`cvae` or `nocvae`).
    fn name(&self) -> &'static str;
    /// Refits on `batch` with labels (1 = failed).
    fn fit(&mut self, batch: &DescriptorBatch, failed: &[f32], rng: &mut ChaCha8Rng) -> FitStats;
    /// Failure probabilities of `batch`.
    fn predict(&self, batch: &DescriptorBatch) -> Vec<f32>;
    /// Writes the weights (safetensors).
    fn save(&self, path: &std::path::Path) -> Result<()>;
    /// Reads weights written by [`Self::save`]; names the file and the
    /// mismatch otherwise.
    fn load(&mut self, path: &std::path::Path) -> Result<()>;
}

pub(crate) fn inputs(b: &DescriptorBatch, dev: Device) -> (Tensor, Tensor) {
    let n = b.len as i64;
    let c = b.cells as i64;
    let t = |v: &[f32], w: i64| Tensor::from_slice(v).view([n, w]).to_device(dev);
    let x = Tensor::cat(&[t(&b.h_c, c), t(&b.m_c, c)], 1);
    let yaw = Tensor::from_slice(&b.yaw).view([n, 1]).to_device(dev);
    let cond = Tensor::cat(&[t(&b.h_p, c), t(&b.m_p, c), yaw.sin(), yaw.cos()], 1);
    (x, cond)
}

pub(crate) fn load_vs(vs: &mut nn::VarStore, path: &std::path::Path) -> Result<()> {
    vs.load(path).map_err(|e| CurriculumError::Weights {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

pub(crate) fn save_vs(vs: &nn::VarStore, path: &std::path::Path) -> Result<()> {
    vs.save(path).map_err(|e| CurriculumError::Weights {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// The evaluators' head: `n_in -> hidden` (ELU) `-> 1` logit, its layers
/// named `p/0` and `p/1`.
pub(crate) fn elu_head(p: nn::Path, n_in: i64, hidden: i64) -> nn::Sequential {
    nn::seq()
        .add(nn::linear(&p / "0", n_in, hidden, Default::default()))
        .add_fn(|x| x.elu())
        .add(nn::linear(&p / "1", hidden, 1, Default::default()))
}

/// Minibatch index tensors over `n` samples, `epochs` passes.
pub(crate) fn minibatches(
    n: usize,
    size: usize,
    epochs: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Tensor> {
    let mut out = Vec::new();
    let mut perm: Vec<i64> = (0..n as i64).collect();
    for _ in 0..epochs {
        perm.shuffle(rng);
        for chunk in perm.chunks(size.max(1)) {
            out.push(Tensor::from_slice(chunk));
        }
    }
    out
}

pub(crate) const PREDICT_CHUNK: usize = 16384;
