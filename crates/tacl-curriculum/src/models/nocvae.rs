//! The ablation's model: the evaluator on the descriptors directly, without
//! the CVAE's latent.

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use tacl_descriptors::DescriptorBatch;
use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Tensor};

use super::{DifficultyModel, FitStats, ModelConfig, PREDICT_CHUNK, elu_head, load_vs, save_vs};
use crate::Result;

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
        let head = elu_head(&root / "head", 2 * flat + 2, cfg.evaluator_hidden);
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
