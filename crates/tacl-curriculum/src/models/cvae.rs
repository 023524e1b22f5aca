//! The paper's model: a CVAE over a segment's descriptor conditioned on the
//! previous segment, and the difficulty evaluator on its latent mean.

use rand_chacha::ChaCha8Rng;
use tacl_descriptors::DescriptorBatch;
use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

use super::{
    DifficultyModel, FitStats, ModelConfig, PREDICT_CHUNK, elu_head, inputs, load_vs, minibatches,
    save_vs,
};
use crate::Result;
use crate::cpu_forward::{CpuForward, Linear};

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
        let eval = elu_head(&root / "evaluator", z, cfg.evaluator_hidden);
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
