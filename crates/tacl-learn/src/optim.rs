//! Adam (Kingma & Ba; PyTorch's defaults) over a chosen set of parameters, with
//! its state in named tensors so that a checkpoint can hold it. `tch`'s own
//! optimiser keeps its moments inside libtorch with no way to read them back,
//! and a resumed run must continue with the same moments to reproduce the
//! uninterrupted one.

use tch::{Kind, Tensor};

/// One Adam optimiser.
#[derive(Debug)]
pub struct Adam {
    names: Vec<String>,
    params: Vec<Tensor>,
    exp_avg: Vec<Tensor>,
    exp_avg_sq: Vec<Tensor>,
    /// Steps taken (bias correction).
    pub steps: i64,
    /// Learning rate.
    pub lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
}

impl Adam {
    /// Adam over `params` (name, tensor), betas (0.9, 0.999), eps 1e-8.
    pub fn new(mut params: Vec<(String, Tensor)>, lr: f64) -> Self {
        // Sorted names give one order whatever the store's hashing.
        params.sort_by(|a, b| a.0.cmp(&b.0));
        let zeros = |p: &Tensor| tch::no_grad(|| p.zeros_like());
        let exp_avg = params.iter().map(|(_, p)| zeros(p)).collect();
        let exp_avg_sq = params.iter().map(|(_, p)| zeros(p)).collect();
        let (names, params) = params.into_iter().unzip();
        Self {
            names,
            params,
            exp_avg,
            exp_avg_sq,
            steps: 0,
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }

    /// Clears the gradients.
    pub fn zero_grad(&mut self) {
        for p in &mut self.params {
            p.zero_grad();
        }
    }

    /// Scales the gradients so that their joint L2 norm is at most `max`;
    /// returns the norm before clipping (non-finite when a gradient is: the
    /// caller should then skip the step).
    pub fn clip_grad_norm(&mut self, max: f64) -> f64 {
        tch::no_grad(|| {
            let norms: Vec<Tensor> = self
                .params
                .iter()
                .map(|p| p.grad())
                .filter(|g| g.defined())
                .map(|g| g.norm())
                .collect();
            if norms.is_empty() {
                return 0.0;
            }
            let total = Tensor::stack(&norms, 0).norm().double_value(&[]);
            if !total.is_finite() {
                return total;
            }
            let coef = max / (total + 1e-6);
            if coef < 1.0 {
                for p in &self.params {
                    let mut g = p.grad();
                    if g.defined() {
                        let _ = g.g_mul_scalar_(coef);
                    }
                }
            }
            total
        })
    }

    /// Averages the gradients over the ranks of `comm` (one flat buffer, as
    /// rsl_rl's multi-GPU training does), so that every rank takes the same
    /// step; nothing to do in one process.
    pub fn average_grads(&mut self, comm: &dyn tacl_dist::Comm) {
        if comm.size() == 1 {
            return;
        }
        tch::no_grad(|| {
            let grads: Vec<Tensor> = self
                .params
                .iter()
                .map(|p| p.grad())
                .filter(|g| g.defined())
                .collect();
            if grads.is_empty() {
                return;
            }
            let flat = Tensor::cat(&grads.iter().map(|g| g.view([-1])).collect::<Vec<_>>(), 0)
                .to_device(tch::Device::Cpu);
            let mut buf = Vec::<f32>::try_from(&flat).expect("float gradients");
            comm.mean_f32(&mut buf);
            let mean = Tensor::from_slice(&buf).to_device(grads[0].device());
            let mut at = 0i64;
            for g in &grads {
                let n = g.numel() as i64;
                let mut g = g.shallow_clone();
                g.copy_(&mean.narrow(0, at, n).view_as(&g));
                at += n;
            }
        });
    }

    /// The moments, for [`crate::Ppo::broadcast_from_root`].
    pub(crate) fn moments_mut(&mut self) -> impl Iterator<Item = &mut Tensor> {
        self.exp_avg.iter_mut().chain(self.exp_avg_sq.iter_mut())
    }

    /// One Adam step from the current gradients.
    pub fn step(&mut self) {
        self.steps += 1;
        let t = self.steps as f64;
        let bc1 = 1.0 - self.beta1.powf(t);
        let bc2 = 1.0 - self.beta2.powf(t);
        let (b1, b2, eps, lr) = (self.beta1, self.beta2, self.eps, self.lr);
        tch::no_grad(|| {
            for ((p, m), v) in self
                .params
                .iter_mut()
                .zip(&mut self.exp_avg)
                .zip(&mut self.exp_avg_sq)
            {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                // In place, as torch.optim.Adam: two temporaries per tensor.
                let _ = m.lerp_(&g, 1.0 - b1);
                let _ = v.g_mul_scalar_(b2);
                let _ = v.addcmul_(&(&g * (1.0 - b2)), &g);
                let mut denom = v.sqrt();
                let _ = denom.g_div_scalar_(bc2.sqrt());
                let _ = denom.g_add_scalar_(eps);
                let _ = p.addcdiv_(&(&*m * (-lr / bc1)), &denom);
            }
        });
    }

    /// The state as named tensors (`<prefix>.m.<param>`, `<prefix>.v.<param>`,
    /// `<prefix>.steps`, `<prefix>.lr`), for a checkpoint.
    pub fn state(&self, prefix: &str) -> Vec<(String, Tensor)> {
        let mut out = Vec::with_capacity(2 * self.names.len() + 2);
        for (i, n) in self.names.iter().enumerate() {
            out.push((format!("{prefix}.m.{n}"), self.exp_avg[i].shallow_clone()));
            out.push((
                format!("{prefix}.v.{n}"),
                self.exp_avg_sq[i].shallow_clone(),
            ));
        }
        out.push((
            format!("{prefix}.steps"),
            Tensor::from_slice(&[self.steps]).to_kind(Kind::Int64),
        ));
        out.push((format!("{prefix}.lr"), Tensor::from_slice(&[self.lr])));
        out
    }

    /// Restores the state written by [`Self::state`]; names what is missing or
    /// of another shape.
    pub fn load_state(
        &mut self,
        prefix: &str,
        tensors: &std::collections::HashMap<String, Tensor>,
    ) -> Result<(), String> {
        let get = |k: &str| tensors.get(k).ok_or_else(|| format!("`{k}` is missing"));
        for (i, n) in self.names.iter().enumerate() {
            for (kind, dst) in [("m", &mut self.exp_avg[i]), ("v", &mut self.exp_avg_sq[i])] {
                let key = format!("{prefix}.{kind}.{n}");
                let src = get(&key)?;
                if src.size() != dst.size() {
                    return Err(format!(
                        "`{key}` has shape {:?}, the network needs {:?}",
                        src.size(),
                        dst.size()
                    ));
                }
                tch::no_grad(|| dst.copy_(src));
            }
        }
        self.steps = get(&format!("{prefix}.steps"))?.int64_value(&[0]);
        self.lr = get(&format!("{prefix}.lr"))?.double_value(&[0]);
        Ok(())
    }
}
