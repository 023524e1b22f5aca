//! The depth student of Extreme Parkour's stage 2 (Extreme Parkour's
//! `depth_backbone.py` and `learn_vision`): a depth backbone (two
//! convolutions, then a 32-value latent), combined with proprioception and
//! fed to a GRU whose output is the scan latent the actor takes in place of
//! the height-scan encoder's, and the two yaw errors the teacher reads from
//! privileged data. The student's actor is a copy of the teacher's
//! ([`crate::ActorCritic`]) driven through [`crate::ActorCritic::actor_mean_with`].
//!
//! Differences from the reference, each a fix of a listed quirk: the GRU
//! state is reset where an episode ended ([`DepthEncoder::reset_where`]),
//! not carried into the next episode.

use serde::{Deserialize, Serialize};
use tch::nn::{self, RNN};
use tch::{Kind, Tensor};

/// Sizes of the student's encoder; the defaults are the reference's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudentConfig {
    /// Depth image (height, width) the backbone takes. Reference (58, 87).
    pub image_px: [i64; 2],
    /// Hidden units of the backbone's first linear layer. Reference 128.
    pub backbone_hidden: i64,
    /// Latent of the image and of the GRU's output. Reference 32.
    pub latent: i64,
    /// Hidden units of the image + proprioception MLP. Reference 128.
    pub combine_hidden: i64,
    /// GRU state size. Reference 512.
    pub gru_hidden: i64,
    /// Scale of the predicted yaw errors (tanh output times this), rad.
    /// Reference 1.5.
    pub yaw_scale: f64,
    /// Proprioception columns the encoder does not see (the true yaw
    /// errors, which it predicts). Reference 6..8.
    pub hidden_proprio_cols: [i64; 2],
}

impl Default for StudentConfig {
    fn default() -> Self {
        Self {
            image_px: [58, 87],
            backbone_hidden: 128,
            latent: 32,
            combine_hidden: 128,
            gru_hidden: 512,
            yaw_scale: 1.5,
            hidden_proprio_cols: [6, 8],
        }
    }
}

impl StudentConfig {
    /// Checks the sizes; errors name the field and its range.
    pub fn validate(&self, n_proprio: i64) -> crate::Result<()> {
        let bad = |field: &str, reason: String| {
            Err(crate::LearnError::Config {
                field: format!("student.{field}"),
                reason,
            })
        };
        let [h, w] = self.image_px;
        if !(16..=512).contains(&h) || !(16..=512).contains(&w) {
            return bad("image_px", format!("{h} x {w} is outside [16, 512] each"));
        }
        for (f, v) in [
            ("backbone_hidden", self.backbone_hidden),
            ("latent", self.latent),
            ("combine_hidden", self.combine_hidden),
            ("gru_hidden", self.gru_hidden),
        ] {
            if !(1..=4096).contains(&v) {
                return bad(f, format!("{v} is outside [1, 4096]"));
            }
        }
        if !(self.yaw_scale > 0.0 && self.yaw_scale <= 10.0) {
            return bad(
                "yaw_scale",
                format!("{} is outside (0, 10]", self.yaw_scale),
            );
        }
        let [a, b] = self.hidden_proprio_cols;
        if !(0 <= a && a + 2 == b && b <= n_proprio) {
            return bad(
                "hidden_proprio_cols",
                format!("{a}..{b}: need two columns within the {n_proprio} of proprioception"),
            );
        }
        // Each size within its range can still ask for more than any machine
        // holds: a 512 x 512 image into 4096 units is 1.7 10^10 parameters.
        let n = self.parameters(n_proprio);
        let max = crate::modules::MAX_NETWORK_PARAMETERS;
        if n > max {
            return bad(
                "(network sizes)",
                format!(
                    "image_px {h} x {w}, backbone_hidden {}, latent {}, combine_hidden {} and \
                     gru_hidden {} make an encoder of {n} parameters; the limit is {max} (the \
                     reference's has {}); reduce image_px or backbone_hidden",
                    self.backbone_hidden,
                    self.latent,
                    self.combine_hidden,
                    self.gru_hidden,
                    StudentConfig::default().parameters(n_proprio)
                ),
            );
        }
        Ok(())
    }

    /// Parameters of the encoder these sizes build ([`DepthEncoder::new`]).
    pub fn parameters(&self, n_proprio: i64) -> u64 {
        use crate::modules::mlp_parameters;
        let u = |v: i64| v.max(0) as u64;
        let (z, g) = (u(self.latent), u(self.gru_hidden));
        let convs = (25 * 32 + 32) + (32 * 64 * 9 + 64);
        let backbone = mlp_parameters(u(self.conv_out()), &[self.backbone_hidden], Some(z));
        let combine = mlp_parameters(z + u(n_proprio), &[self.combine_hidden], Some(z));
        // PyTorch's GRU: three gates, input and hidden weights, two biases each.
        let gru = 3 * (z * g + g * g + 2 * g);
        let head = g * (z + 2) + z + 2;
        convs + backbone + combine + gru + head
    }

    /// Values after the second convolution and flatten.
    fn conv_out(&self) -> i64 {
        let [h, w] = self.image_px;
        // Conv k5 -> max-pool 2 -> conv k3.
        let (h, w) = ((h - 4) / 2 - 2, (w - 4) / 2 - 2);
        64 * h * w
    }
}

/// What one encoder step gives.
#[derive(Debug)]
pub struct EncoderOut {
    /// The scan latent for the actor, `[N, latent]`.
    pub latent: Tensor,
    /// Predicted yaw errors (to the current and the next goal), rad, `[N, 2]`.
    pub yaw: Tensor,
}

/// The depth backbone, the combination MLP and the GRU with its head.
#[derive(Debug)]
pub struct DepthEncoder {
    cfg: StudentConfig,
    conv1: nn::Conv2D,
    conv2: nn::Conv2D,
    fc1: nn::Linear,
    fc2: nn::Linear,
    combine: nn::Sequential,
    gru: nn::GRU,
    head: nn::Linear,
    n_proprio: i64,
}

impl DepthEncoder {
    /// Builds it under `p` (parameter names `encoder.*`) for `n_proprio`
    /// values of proprioception.
    pub fn new(p: &nn::Path, cfg: StudentConfig, n_proprio: i64) -> crate::Result<Self> {
        cfg.validate(n_proprio)?;
        let p = p / "encoder";
        let combine = nn::seq()
            .add(nn::linear(
                &p / "combine0",
                cfg.latent + n_proprio,
                cfg.combine_hidden,
                Default::default(),
            ))
            .add_fn(|x| x.elu())
            .add(nn::linear(
                &p / "combine1",
                cfg.combine_hidden,
                cfg.latent,
                Default::default(),
            ));
        let gru_cfg = nn::RNNConfig {
            batch_first: true,
            ..Default::default()
        };
        Ok(Self {
            conv1: nn::conv2d(&p / "conv1", 1, 32, 5, Default::default()),
            conv2: nn::conv2d(&p / "conv2", 32, 64, 3, Default::default()),
            fc1: nn::linear(
                &p / "fc1",
                cfg.conv_out(),
                cfg.backbone_hidden,
                Default::default(),
            ),
            fc2: nn::linear(
                &p / "fc2",
                cfg.backbone_hidden,
                cfg.latent,
                Default::default(),
            ),
            combine,
            gru: nn::gru(&p / "gru", cfg.latent, cfg.gru_hidden, gru_cfg),
            head: nn::linear(
                &p / "head",
                cfg.gru_hidden,
                cfg.latent + 2,
                Default::default(),
            ),
            n_proprio,
            cfg,
        })
    }

    /// The sizes.
    pub fn config(&self) -> &StudentConfig {
        &self.cfg
    }

    /// The image latent alone (`depth` `[N, H, W]`): conv-pool-ELU-conv-ELU,
    /// flatten, linear-ELU, linear-ELU.
    pub fn image_latent(&self, depth: &Tensor) -> Tensor {
        depth
            .unsqueeze(1)
            .apply(&self.conv1)
            .max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], false)
            .elu()
            .apply(&self.conv2)
            .elu()
            .flatten(1, -1)
            .apply(&self.fc1)
            .elu()
            .apply(&self.fc2)
            .elu()
    }

    /// A zero GRU state for `n` environments, `[1, N, gru_hidden]`.
    pub fn zero_state(&self, n: i64) -> Tensor {
        self.gru.zero_state(n).0
    }

    /// One step: `depth` `[N, H, W]` (normalised), `proprio` `[N, n_proprio]`
    /// (its yaw columns are zeroed here), `state` `[1, N, gru_hidden]`.
    /// Returns the outputs and the next state.
    pub fn step(&self, depth: &Tensor, proprio: &Tensor, state: &Tensor) -> (EncoderOut, Tensor) {
        let [a, b] = self.cfg.hidden_proprio_cols;
        let n = proprio.size()[0];
        let mask = Tensor::ones([1, self.n_proprio], (Kind::Float, proprio.device()));
        let _ = mask.narrow(1, a, b - a).fill_(0.0);
        let prop = proprio * mask;
        let x = Tensor::cat(&[self.image_latent(depth), prop], 1).apply(&self.combine);
        let next = self.gru.step(&x, &nn::GRUState(state.shallow_clone())).0;
        let out = next.view([n, self.cfg.gru_hidden]).apply(&self.head).tanh();
        let latent = out.narrow(1, 0, self.cfg.latent);
        let yaw = out.narrow(1, self.cfg.latent, 2) * self.cfg.yaw_scale;
        (EncoderOut { latent, yaw }, next)
    }

    /// `state` with the rows of the environments whose episode ended
    /// (`done` `[N]`, bool) set to zero.
    pub fn reset_where(state: &Tensor, done: &Tensor) -> Tensor {
        let keep = done.logical_not().to_kind(Kind::Float).view([1, -1, 1]);
        state * keep
    }
}

/// The DAgger loss of the reference (its `update_depth_actor`): the mean over
/// rows of the L2 norm (not squared) of the action error, plus the same of
/// the yaw error.
pub fn dagger_loss(
    student: &Tensor,
    teacher: &Tensor,
    yaw: &Tensor,
    yaw_target: &Tensor,
) -> Tensor {
    mean_l2_error(student, teacher) + mean_l2_error(yaw, yaw_target)
}

/// The mean over rows of the L2 norm of `a - b` (`[N, k]` each): one term
/// of [`dagger_loss`].
pub fn mean_l2_error(a: &Tensor, b: &Tensor) -> Tensor {
    (a - b)
        .norm_scalaropt_dim(2.0, [1], false)
        .mean(Kind::Float)
}

/// Parameter count of a module built under a var store.
pub fn parameter_count(vs: &nn::VarStore) -> i64 {
    vs.trainable_variables()
        .iter()
        .map(|t| t.numel() as i64)
        .sum()
}
