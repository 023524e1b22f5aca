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
use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

use crate::cpu_forward::{CpuForward, Linear};
use crate::{CurriculumError, Result, config_err};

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
                [self.lambda_h, self.lambda_m, self.lambda_kl]
                    .iter()
                    .all(|l| l.is_finite() && *l >= 0.0),
                "finite, >= 0 (all three weights)",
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

fn inputs(b: &DescriptorBatch, dev: Device) -> (Tensor, Tensor) {
    let n = b.len as i64;
    let c = b.cells as i64;
    let t = |v: &[f32], w: i64| Tensor::from_slice(v).view([n, w]).to_device(dev);
    let x = Tensor::cat(&[t(&b.h_c, c), t(&b.m_c, c)], 1);
    let yaw = Tensor::from_slice(&b.yaw).view([n, 1]).to_device(dev);
    let cond = Tensor::cat(&[t(&b.h_p, c), t(&b.m_p, c), yaw.sin(), yaw.cos()], 1);
    (x, cond)
}

fn load_vs(vs: &mut nn::VarStore, path: &std::path::Path) -> Result<()> {
    vs.load(path).map_err(|e| CurriculumError::Weights {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

fn save_vs(vs: &nn::VarStore, path: &std::path::Path) -> Result<()> {
    vs.save(path).map_err(|e| CurriculumError::Weights {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// Minibatch index tensors over `n` samples, `epochs` passes.
fn minibatches(n: usize, size: usize, epochs: usize, rng: &mut ChaCha8Rng) -> Vec<Tensor> {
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

const PREDICT_CHUNK: usize = 16384;

/// The CVAE and the evaluator on its latent mean.
pub struct CvaeEvaluator {
    vs: nn::VarStore,
    enc: nn::Sequential,
    dec: nn::Sequential,
    eval: nn::Sequential,
    cfg: ModelConfig,
    cells: i64,
    /// The prediction path on the CPU (none on other devices), rebuilt from
    /// the weights after every change of them.
    cpu: Option<CpuForward>,
}

impl CvaeEvaluator {
    /// A fresh model for patches of `cells` cells.
    pub fn new(cells: usize, cfg: ModelConfig, dev: Device) -> Result<Self> {
        cfg.validate()?;
        let vs = nn::VarStore::new(dev);
        let c = cells as i64;
        let (h, z) = (cfg.hidden, cfg.latent);
        let root = vs.root();
        let enc = nn::seq()
            .add(nn::linear(
                &root / "cvae" / "enc0",
                4 * c + 2,
                h,
                Default::default(),
            ))
            .add_fn(|x| x.elu())
            .add(nn::linear(
                &root / "cvae" / "enc1",
                h,
                2 * z,
                Default::default(),
            ));
        let dec = nn::seq()
            .add(nn::linear(
                &root / "cvae" / "dec0",
                z + 2 * c + 2,
                h,
                Default::default(),
            ))
            .add_fn(|x| x.elu())
            .add(nn::linear(
                &root / "cvae" / "dec1",
                h,
                2 * c,
                Default::default(),
            ));
        let eval = nn::seq()
            .add(nn::linear(
                &root / "evaluator" / "0",
                z,
                cfg.evaluator_hidden,
                Default::default(),
            ))
            .add_fn(|x| x.elu())
            .add(nn::linear(
                &root / "evaluator" / "1",
                cfg.evaluator_hidden,
                1,
                Default::default(),
            ));
        let mut m = Self {
            vs,
            enc,
            dec,
            eval,
            cfg,
            cells: c,
            cpu: None,
        };
        m.refresh_cpu();
        Ok(m)
    }

    /// Rebuilds the CPU prediction path from the current weights.
    fn refresh_cpu(&mut self) {
        if self.vs.device() != Device::Cpu {
            self.cpu = None;
            return;
        }
        let vars = self.vs.variables();
        let get = |name: &str| -> Vec<f32> {
            vars.get(name)
                .map(|t| Vec::<f32>::try_from(&t.flatten(0, -1)).unwrap_or_default())
                .unwrap_or_default()
        };
        let w: Vec<Vec<f32>> = [
            "cvae.enc0.weight",
            "cvae.enc0.bias",
            "cvae.enc1.weight",
            "cvae.enc1.bias",
            "evaluator.0.weight",
            "evaluator.0.bias",
            "evaluator.1.weight",
            "evaluator.1.bias",
        ]
        .iter()
        .map(|n| get(n))
        .collect();
        let lin = |i: usize| Linear {
            weight: &w[2 * i],
            bias: &w[2 * i + 1],
        };
        self.cpu = Some(CpuForward::new(
            self.cells as usize,
            lin(0),
            lin(1),
            lin(2),
            lin(3),
        ));
    }

    /// The libtorch prediction path (any device; the reference of the CPU
    /// one).
    pub fn predict_libtorch(&self, batch: &DescriptorBatch) -> Vec<f32> {
        let mut out = Vec::with_capacity(batch.len);
        let (x, cond) = inputs(batch, self.vs.device());
        tch::no_grad(|| {
            for s in (0..batch.len).step_by(PREDICT_CHUNK) {
                let k = PREDICT_CHUNK.min(batch.len - s) as i64;
                let (mu, _) = self.encode(&x.narrow(0, s as i64, k), &cond.narrow(0, s as i64, k));
                let p = self
                    .eval
                    .forward(&mu)
                    .sigmoid()
                    .flatten(0, -1)
                    .to_device(Device::Cpu);
                out.extend(Vec::<f32>::try_from(&p).unwrap_or_default());
            }
        });
        out
    }

    /// Encoder mean and log-variance.
    fn encode(&self, x: &Tensor, cond: &Tensor) -> (Tensor, Tensor) {
        let o = self.enc.forward(&Tensor::cat(&[x, cond], 1));
        let z = self.cfg.latent;
        (o.narrow(1, 0, z), o.narrow(1, z, z).clamp(-10.0, 10.0))
    }
}

impl DifficultyModel for CvaeEvaluator {
    fn name(&self) -> &'static str {
        "cvae"
    }

    fn fit(&mut self, batch: &DescriptorBatch, failed: &[f32], rng: &mut ChaCha8Rng) -> FitStats {
        let dev = self.vs.device();
        let (x, cond) = inputs(batch, dev);
        let y = Tensor::from_slice(failed).to_device(dev);
        let c = self.cells;
        let mut opt = nn::Adam::default()
            .build(&self.vs, self.cfg.learning_rate)
            .expect("Adam");
        let mut stats = FitStats {
            samples: batch.len,
            ..Default::default()
        };
        // The CVAE first; the evaluator's parameters get no gradient here.
        let mut last = 0.0;
        for idx in minibatches(batch.len, self.cfg.batch_size, self.cfg.epochs, rng) {
            let idx = idx.to_device(dev);
            let (xb, cb) = (x.index_select(0, &idx), cond.index_select(0, &idx));
            let (mu, logvar) = self.encode(&xb, &cb);
            let z = &mu + (&logvar * 0.5).exp() * mu.randn_like();
            let out = self.dec.forward(&Tensor::cat(&[&z, &cb], 1));
            let (h_true, m_true) = (xb.narrow(1, 0, c), xb.narrow(1, c, c));
            let (h_rec, m_logit) = (out.narrow(1, 0, c), out.narrow(1, c, c));
            let rec_h = ((&h_rec - &h_true).square() * &m_true)
                .sum_dim_intlist(1, false, Kind::Float)
                .mean(Kind::Float);
            let rec_m = m_logit.binary_cross_entropy_with_logits::<Tensor>(
                &m_true,
                None,
                None,
                tch::Reduction::Mean,
            );
            let kl = ((&logvar.exp() + mu.square() - 1.0 - &logvar) * 0.5)
                .sum_dim_intlist(1, false, Kind::Float)
                .mean(Kind::Float);
            let loss =
                rec_h * self.cfg.lambda_h + rec_m * self.cfg.lambda_m + kl * self.cfg.lambda_kl;
            opt.zero_grad();
            loss.backward();
            opt.step();
            last = loss.double_value(&[]);
        }
        stats.cvae_loss = last;
        // The evaluator on the (fixed) latent means.
        let mu_all = tch::no_grad(|| self.encode(&x, &cond).0);
        let mut last = 0.0;
        for idx in minibatches(batch.len, self.cfg.batch_size, self.cfg.epochs, rng) {
            let idx = idx.to_device(dev);
            let logit = self
                .eval
                .forward(&mu_all.index_select(0, &idx))
                .squeeze_dim(1);
            let loss = logit.binary_cross_entropy_with_logits::<Tensor>(
                &y.index_select(0, &idx),
                None,
                None,
                tch::Reduction::Mean,
            );
            opt.zero_grad();
            loss.backward();
            opt.step();
            last = loss.double_value(&[]);
        }
        stats.evaluator_loss = last;
        self.refresh_cpu();
        stats
    }

    fn predict(&self, batch: &DescriptorBatch) -> Vec<f32> {
        match &self.cpu {
            Some(cpu) => cpu.predict(batch),
            None => self.predict_libtorch(batch),
        }
    }

    fn save(&self, path: &std::path::Path) -> Result<()> {
        save_vs(&self.vs, path)
    }

    fn load(&mut self, path: &std::path::Path) -> Result<()> {
        // Refreshed even after an error: a failed load may have changed some
        // of the weights, and both paths must keep predicting alike.
        let r = load_vs(&mut self.vs, path);
        self.refresh_cpu();
        r
    }
}

/// The ablation: separate CNNs on the previous and the current (height,
/// mask) patch, fused with the yaw.
pub struct NoCvaeEvaluator {
    vs: nn::VarStore,
    prev: nn::Sequential,
    curr: nn::Sequential,
    head: nn::Sequential,
    cfg: ModelConfig,
    rows: i64,
    cols: i64,
}

fn cnn(p: nn::Path) -> nn::Sequential {
    let c1 = nn::ConvConfig {
        padding: 1,
        ..Default::default()
    };
    let c2 = nn::ConvConfig {
        padding: 1,
        stride: 2,
        ..Default::default()
    };
    nn::seq()
        .add(nn::conv2d(&p / "conv0", 2, 8, 3, c1))
        .add_fn(|x| x.elu())
        .add(nn::conv2d(&p / "conv1", 8, 8, 3, c2))
        .add_fn(|x| x.elu().flatten(1, -1))
}

impl NoCvaeEvaluator {
    /// A fresh model for `rows x cols` patches.
    pub fn new(rows: usize, cols: usize, cfg: ModelConfig, dev: Device) -> Result<Self> {
        cfg.validate()?;
        let vs = nn::VarStore::new(dev);
        let root = vs.root();
        let (r, c) = (rows as i64, cols as i64);
        let flat = 8 * ((r + 1) / 2) * ((c + 1) / 2);
        let head = nn::seq()
            .add(nn::linear(
                &root / "head" / "0",
                2 * flat + 2,
                cfg.evaluator_hidden,
                Default::default(),
            ))
            .add_fn(|x| x.elu())
            .add(nn::linear(
                &root / "head" / "1",
                cfg.evaluator_hidden,
                1,
                Default::default(),
            ));
        Ok(Self {
            prev: cnn(&root / "prev"),
            curr: cnn(&root / "curr"),
            head,
            vs,
            cfg,
            rows: r,
            cols: c,
        })
    }

    fn logits(&self, b: &DescriptorBatch, from: i64, n: i64) -> Tensor {
        let dev = self.vs.device();
        let cells = (self.rows * self.cols) as usize;
        let (s, e) = (from as usize * cells, (from + n) as usize * cells);
        let img = |h: &[f32], m: &[f32]| {
            let h = Tensor::from_slice(&h[s..e]).view([n, 1, self.rows, self.cols]);
            let m = Tensor::from_slice(&m[s..e]).view([n, 1, self.rows, self.cols]);
            Tensor::cat(&[h, m], 1).to_device(dev)
        };
        let yaw = Tensor::from_slice(&b.yaw[from as usize..(from + n) as usize])
            .view([n, 1])
            .to_device(dev);
        let f = Tensor::cat(
            &[
                self.prev.forward(&img(&b.h_p, &b.m_p)),
                self.curr.forward(&img(&b.h_c, &b.m_c)),
                yaw.sin(),
                yaw.cos(),
            ],
            1,
        );
        self.head.forward(&f).squeeze_dim(1)
    }
}

impl DifficultyModel for NoCvaeEvaluator {
    fn name(&self) -> &'static str {
        "nocvae"
    }

    fn fit(&mut self, batch: &DescriptorBatch, failed: &[f32], rng: &mut ChaCha8Rng) -> FitStats {
        let dev = self.vs.device();
        let y = Tensor::from_slice(failed).to_device(dev);
        let mut opt = nn::Adam::default()
            .build(&self.vs, self.cfg.learning_rate)
            .expect("Adam");
        let mut last = 0.0;
        let mut perm: Vec<usize> = (0..batch.len).collect();
        let size = self.cfg.batch_size.max(1);
        let mut mb = DescriptorBatch::new(batch.cells);
        for _ in 0..self.cfg.epochs {
            perm.shuffle(rng);
            for chunk in perm.chunks(size) {
                mb.resize(chunk.len());
                for (i, &j) in chunk.iter().enumerate() {
                    mb.copy_from(i, batch, j);
                }
                let idx: Vec<i64> = chunk.iter().map(|&j| j as i64).collect();
                let yb = y.index_select(0, &Tensor::from_slice(&idx).to_device(dev));
                let loss = self
                    .logits(&mb, 0, chunk.len() as i64)
                    .binary_cross_entropy_with_logits::<Tensor>(
                        &yb,
                        None,
                        None,
                        tch::Reduction::Mean,
                    );
                opt.zero_grad();
                loss.backward();
                opt.step();
                last = loss.double_value(&[]);
            }
        }
        FitStats {
            cvae_loss: 0.0,
            evaluator_loss: last,
            samples: batch.len,
        }
    }

    fn predict(&self, batch: &DescriptorBatch) -> Vec<f32> {
        let mut out = Vec::with_capacity(batch.len);
        tch::no_grad(|| {
            for s in (0..batch.len).step_by(PREDICT_CHUNK) {
                let k = PREDICT_CHUNK.min(batch.len - s) as i64;
                let p = self
                    .logits(batch, s as i64, k)
                    .sigmoid()
                    .to_device(Device::Cpu);
                out.extend(Vec::<f32>::try_from(&p).unwrap_or_default());
            }
        });
        out
    }

    fn save(&self, path: &std::path::Path) -> Result<()> {
        save_vs(&self.vs, path)
    }

    fn load(&mut self, path: &std::path::Path) -> Result<()> {
        load_vs(&mut self.vs, path)
    }
}
