//! The Extreme Parkour actor-critic (reference section 3.1): a scan encoder, a
//! privileged encoder (or the history encoder), an actor backbone on
//! `[proprio, scan latent, privileged explicit, latent]`, a critic on the whole
//! observation, and a state-independent learnable standard deviation. Sizes
//! come from [`ObsLayout`] and [`PolicyConfig`], so the same module serves the
//! 753-value teacher observation and small test problems.

use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

/// Where the parts of the observation are, in order
/// `[proprio, scan, priv_explicit, priv_latent, history]`. The simulator
/// defines the layout (tacl-sim's `obs`); the learner receives it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObsLayout {
    /// Proprioception size (53 in the teacher).
    pub n_proprio: usize,
    /// Height-scan size (132).
    pub n_scan: usize,
    /// Privileged explicit size (9).
    pub n_priv_explicit: usize,
    /// Privileged latent size (29).
    pub n_priv_latent: usize,
    /// Proprio frames of history (10).
    pub history_len: usize,
}

impl ObsLayout {
    /// Whole observation size.
    pub fn num_obs(&self) -> usize {
        self.n_proprio * (1 + self.history_len)
            + self.n_scan
            + self.n_priv_explicit
            + self.n_priv_latent
    }
}

/// Network sizes; the defaults are the reference's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyConfig {
    /// Actor backbone hidden sizes. Every size list: up to 8 layers of
    /// [1, 4096] units each; the actor and critic need at least one, the
    /// scan and privileged encoders one where the observation has that part.
    pub actor_hidden: Vec<i64>,
    /// Critic hidden sizes.
    pub critic_hidden: Vec<i64>,
    /// Scan encoder sizes (last = latent, Tanh output).
    pub scan_encoder: Vec<i64>,
    /// Privileged encoder sizes (last = latent).
    pub priv_encoder: Vec<i64>,
    /// Initial action standard deviation. Range (0, 10].
    pub init_noise_std: f64,
    /// Estimator hidden sizes (proprio -> privileged explicit state).
    pub estimator_hidden: Vec<i64>,
    /// Factor on the initial weights and bias of the actor's output layer.
    /// The reference keeps PyTorch's default initialisation (1.0), whose
    /// untrained action means reach |7| on the teacher observation, beyond the
    /// 4.8 action clip, so the untrained Go2 falls within seconds; 0.01
    /// starts from the default pose plus exploration noise. Range (0, 1].
    pub actor_output_gain: f64,
    /// Whether the critic reads the proprioceptive history (the reference's
    /// critic reads the whole observation). The critic already sees the
    /// privileged state the history stands in for, and the history is 530
    /// of the 753 inputs: `false` feeds it the first 223 only.
    pub critic_history: bool,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            actor_hidden: vec![512, 256, 128],
            critic_hidden: vec![512, 256, 128],
            scan_encoder: vec![128, 64, 32],
            priv_encoder: vec![64, 20],
            init_noise_std: 1.0,
            estimator_hidden: vec![128, 64],
            actor_output_gain: 1.0,
            critic_history: true,
        }
    }
}

impl PolicyConfig {
    /// Checks every field against its range for an observation of `layout`,
    /// before any network is built.
    pub fn validate(&self, layout: &ObsLayout, num_actions: usize) -> crate::Result<()> {
        let bad = |field: &str, reason: String| crate::LearnError::Config {
            field: format!("policy.{field}"),
            reason,
        };
        for (name, sizes, needed) in [
            ("actor_hidden", &self.actor_hidden, true),
            ("critic_hidden", &self.critic_hidden, true),
            ("scan_encoder", &self.scan_encoder, layout.n_scan > 0),
            ("priv_encoder", &self.priv_encoder, layout.n_priv_latent > 0),
            ("estimator_hidden", &self.estimator_hidden, false),
        ] {
            let least = usize::from(needed);
            if !(least..=8).contains(&sizes.len()) {
                return Err(bad(
                    name,
                    format!("{} layers; the range is [{least}, 8] layers", sizes.len()),
                ));
            }
            if let Some(s) = sizes.iter().find(|s| !(1..=4096).contains(*s)) {
                return Err(bad(
                    name,
                    format!("a layer of {s} units in {sizes:?}; the range is [1, 4096] units"),
                ));
            }
        }
        if !(self.init_noise_std > 0.0 && self.init_noise_std <= 10.0) {
            return Err(bad(
                "init_noise_std",
                format!("{} is outside the range (0, 10]", self.init_noise_std),
            ));
        }
        if !(self.actor_output_gain > 0.0 && self.actor_output_gain <= 1.0) {
            return Err(bad(
                "actor_output_gain",
                format!("{} is outside the range (0, 1]", self.actor_output_gain),
            ));
        }
        // Each list within its range can still ask for more than any machine
        // holds (8 layers of 4096 units: 10^8 parameters a network).
        let n = self.parameters(layout, num_actions) + self.estimator_parameters(layout);
        if n > MAX_NETWORK_PARAMETERS {
            return Err(bad(
                "(network sizes)",
                format!(
                    "the actor-critic and estimator have {n} parameters; the limit is \
                     {MAX_NETWORK_PARAMETERS} (the reference's have {})",
                    PolicyConfig::default().parameters(layout, num_actions)
                        + PolicyConfig::default().estimator_parameters(layout)
                ),
            ));
        }
        Ok(())
    }

    /// Parameters of the actor-critic these sizes build for `layout` and
    /// `num_actions` (every weight, bias and the std), as [`ActorCritic::new`]
    /// lays them out.
    pub fn parameters(&self, layout: &ObsLayout, num_actions: usize) -> u64 {
        let l = |n: usize| n as u64;
        let last = |v: &[i64]| v.last().map_or(0, |&x| x as u64);
        let mut n = 0;
        let scan_latent = if layout.n_scan > 0 {
            n += mlp_parameters(l(layout.n_scan), &self.scan_encoder, None);
            last(&self.scan_encoder)
        } else {
            0
        };
        let priv_latent = if layout.n_priv_latent > 0 {
            n += mlp_parameters(l(layout.n_priv_latent), &self.priv_encoder, None);
            if layout.history_len >= 4 {
                let (p, len) = (l(layout.n_proprio), l(layout.history_len));
                let l2 = (len - 4) / 2;
                n += p * 30 + 30 + 30 * 20 * 4 + 20 + 20 * 10 * 2 + 10;
                n += 10 * l2 * last(&self.priv_encoder) + last(&self.priv_encoder);
            }
            last(&self.priv_encoder)
        } else {
            0
        };
        let backbone_in =
            l(layout.n_proprio) + scan_latent + l(layout.n_priv_explicit) + priv_latent;
        n += mlp_parameters(backbone_in, &self.actor_hidden, Some(l(num_actions)));
        n += mlp_parameters(l(self.critic_inputs(layout)), &self.critic_hidden, Some(1));
        n + l(num_actions)
    }

    /// How many leading observation values the critic reads: all of them,
    /// or all but the history (the layout's last part).
    pub fn critic_inputs(&self, layout: &ObsLayout) -> usize {
        if self.critic_history {
            layout.num_obs()
        } else {
            layout.num_obs() - layout.n_proprio * layout.history_len
        }
    }

    /// Parameters of the estimator these sizes build for `layout`.
    pub fn estimator_parameters(&self, layout: &ObsLayout) -> u64 {
        mlp_parameters(
            layout.n_proprio as u64,
            &self.estimator_hidden,
            Some(layout.n_priv_explicit as u64),
        )
    }
}

/// The most parameters the networks of one configuration may have: 10^8,
/// 0.4 GB of weights and about four times that while training (gradients
/// and the optimiser's moments); the reference's teacher has 0.7 M and its
/// depth student 8.9 M.
pub const MAX_NETWORK_PARAMETERS: u64 = 100_000_000;

/// Weights and biases of the linear layers `input -> sizes.. -> out`.
pub(crate) fn mlp_parameters(input: u64, sizes: &[i64], out: Option<u64>) -> u64 {
    let mut d = input;
    let mut n = 0u64;
    for h in sizes.iter().map(|&h| h as u64).chain(out) {
        n = n.saturating_add(d.saturating_mul(h).saturating_add(h));
        d = h;
    }
    n
}

fn mlp(
    p: nn::Path,
    input: i64,
    sizes: &[i64],
    last_act: Option<fn(&Tensor) -> Tensor>,
    out: Option<i64>,
) -> nn::Sequential {
    let mut s = nn::seq();
    let mut d = input;
    let n = sizes.len();
    for (k, &h) in sizes.iter().enumerate() {
        s = s.add(nn::linear(&p / k.to_string(), d, h, Default::default()));
        let is_last_hidden = k + 1 == n && out.is_none();
        s = match (is_last_hidden, last_act) {
            (true, Some(f)) => s.add_fn(f),
            _ => s.add_fn(|x| x.elu()),
        };
        d = h;
    }
    if let Some(o) = out {
        s = s.add(nn::linear(&p / n.to_string(), d, o, Default::default()));
    }
    s
}

/// The history encoder of section 3.1 (for 10 frames): per frame
/// Linear(proprio, 30)-ELU, Conv1d(30, 20, k 4, s 2)-ELU, Conv1d(20, 10, k 2)-ELU,
/// flatten, Linear(30, latent)-ELU.
#[derive(Debug)]
struct HistoryEncoder {
    frame: nn::Linear,
    conv1: nn::Conv1D,
    conv2: nn::Conv1D,
    out: nn::Linear,
    n_proprio: i64,
    len: i64,
}

impl HistoryEncoder {
    fn new(p: nn::Path, n_proprio: i64, len: i64, latent: i64) -> Self {
        let c1 = nn::ConvConfig {
            stride: 2,
            ..Default::default()
        };
        // Lengths: 10 -> (10 - 4) / 2 + 1 = 4 -> 4 - 2 + 1 = 3; 10 channels x 3.
        let l1 = (len - 4) / 2 + 1;
        let l2 = l1 - 1;
        Self {
            frame: nn::linear(&p / "frame", n_proprio, 30, Default::default()),
            conv1: nn::conv1d(&p / "conv1", 30, 20, 4, c1),
            conv2: nn::conv1d(&p / "conv2", 20, 10, 2, Default::default()),
            out: nn::linear(&p / "out", 10 * l2, latent, Default::default()),
            n_proprio,
            len,
        }
    }

    fn forward(&self, hist: &Tensor) -> Tensor {
        let n = hist.size()[0];
        let f = hist
            .reshape([n * self.len, self.n_proprio])
            .apply(&self.frame)
            .elu();
        let f = f.view([n, self.len, 30]).permute([0, 2, 1]);
        let c = f.apply(&self.conv1).elu().apply(&self.conv2).elu();
        c.flatten(1, -1).apply(&self.out).elu()
    }
}

/// Actor and critic.
#[derive(Debug)]
pub struct ActorCritic {
    /// Observation layout.
    pub layout: ObsLayout,
    /// Number of actions.
    pub num_actions: i64,
    scan_encoder: Option<nn::Sequential>,
    priv_encoder: Option<nn::Sequential>,
    history_encoder: Option<HistoryEncoder>,
    backbone: nn::Sequential,
    critic: nn::Sequential,
    critic_inputs: i64,
    /// Learnable action standard deviation.
    pub std: Tensor,
}

impl ActorCritic {
    /// Builds the networks under `p` (parameter names `actor.*`, `critic.*`, `std`).
    pub fn new(p: &nn::Path, layout: ObsLayout, num_actions: usize, cfg: &PolicyConfig) -> Self {
        let a = p / "actor";
        let scan_encoder = (layout.n_scan > 0).then(|| {
            mlp(
                &a / "scan_encoder",
                layout.n_scan as i64,
                &cfg.scan_encoder,
                Some(|x: &Tensor| x.tanh()),
                None,
            )
        });
        let priv_latent = *cfg.priv_encoder.last().unwrap_or(&0);
        let priv_encoder = (layout.n_priv_latent > 0).then(|| {
            mlp(
                &a / "priv_encoder",
                layout.n_priv_latent as i64,
                &cfg.priv_encoder,
                None,
                None,
            )
        });
        let history_encoder = (layout.n_priv_latent > 0 && layout.history_len >= 4).then(|| {
            HistoryEncoder::new(
                &a / "history_encoder",
                layout.n_proprio as i64,
                layout.history_len as i64,
                priv_latent,
            )
        });
        let scan_latent = if layout.n_scan > 0 {
            *cfg.scan_encoder.last().unwrap_or(&0)
        } else {
            0
        };
        let backbone_in = layout.n_proprio as i64
            + scan_latent
            + layout.n_priv_explicit as i64
            + if layout.n_priv_latent > 0 {
                priv_latent
            } else {
                0
            };
        let backbone = mlp(
            &a / "backbone",
            backbone_in,
            &cfg.actor_hidden,
            None,
            Some(num_actions as i64),
        );
        let critic_inputs = cfg.critic_inputs(&layout) as i64;
        let critic = mlp(
            p / "critic",
            critic_inputs,
            &cfg.critic_hidden,
            None,
            Some(1),
        );
        let std = p.var(
            "std",
            &[num_actions as i64],
            nn::Init::Const(cfg.init_noise_std),
        );
        Self {
            layout,
            num_actions: num_actions as i64,
            scan_encoder,
            priv_encoder,
            history_encoder,
            backbone,
            critic,
            critic_inputs,
            std,
        }
    }

    /// Action mean; `hist_encoding` takes the latent from the history encoder
    /// instead of the privileged encoder.
    pub fn actor_mean(&self, obs: &Tensor, hist_encoding: bool) -> Tensor {
        self.actor_mean_with(obs, None, hist_encoding)
    }

    /// [`Self::actor_mean`] with `scan_latent` in place of the scan
    /// encoder's output (the depth student's latent), when given.
    pub fn actor_mean_with(
        &self,
        obs: &Tensor,
        scan_latent: Option<&Tensor>,
        hist_encoding: bool,
    ) -> Tensor {
        let l = &self.layout;
        let mut at = 0i64;
        let mut take = |n: usize| {
            let t = obs.narrow(1, at, n as i64);
            at += n as i64;
            t
        };
        let proprio = take(l.n_proprio);
        let scan = take(l.n_scan);
        let pe = take(l.n_priv_explicit);
        let pl = take(l.n_priv_latent);
        let hist = take(l.n_proprio * l.history_len);
        let mut parts = vec![proprio];
        match (scan_latent, &self.scan_encoder) {
            (Some(z), _) => parts.push(z.shallow_clone()),
            (None, Some(enc)) => parts.push(enc.forward(&scan)),
            (None, None) => {}
        }
        if l.n_priv_explicit > 0 {
            parts.push(pe);
        }
        if let Some(enc) = &self.priv_encoder {
            let latent = match (&self.history_encoder, hist_encoding) {
                (Some(h), true) => h.forward(&hist),
                _ => enc.forward(&pl),
            };
            parts.push(latent);
        }
        Tensor::cat(&parts, 1).apply(&self.backbone)
    }

    /// The privileged-encoder latent and the history-encoder latent (DAgger).
    pub fn latents(&self, obs: &Tensor) -> Option<(Tensor, Tensor)> {
        let l = &self.layout;
        let (enc, hist_enc) = (self.priv_encoder.as_ref()?, self.history_encoder.as_ref()?);
        let pl_at = (l.n_proprio + l.n_scan + l.n_priv_explicit) as i64;
        let pl = obs.narrow(1, pl_at, l.n_priv_latent as i64);
        let hist = obs.narrow(
            1,
            pl_at + l.n_priv_latent as i64,
            (l.n_proprio * l.history_len) as i64,
        );
        Some((enc.forward(&pl), hist_enc.forward(&hist)))
    }

    /// Whether the actor has a history encoder (DAgger).
    pub fn has_history_encoder(&self) -> bool {
        self.history_encoder.is_some()
    }

    /// Critic value, shape `[n]`.
    pub fn value(&self, obs: &Tensor) -> Tensor {
        obs.narrow(1, 0, self.critic_inputs)
            .apply(&self.critic)
            .squeeze_dim(1)
    }

    /// Log-probability of `actions` under N(mean, std), summed over actions.
    pub fn log_prob(&self, mean: &Tensor, actions: &Tensor) -> Tensor {
        let var = self.std.square();
        let log_std = self.std.log();
        let sq: Tensor = (actions - mean).square() / (&var * 2.0);
        let lp: Tensor = -sq - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln();
        lp.sum_dim_intlist(-1, false, Kind::Float)
    }

    /// Entropy of the action distribution (per sample, summed over actions).
    pub fn entropy(&self, n: i64) -> Tensor {
        let e = (0.5 + 0.5 * (2.0 * std::f64::consts::PI).ln()) + self.std.log();
        e.sum(Kind::Float).expand([n], false)
    }
}

/// The state estimator of section 3.1: an MLP from the current proprio to the
/// privileged explicit state (base velocity and the like), trained by MSE; with
/// `train_with_estimated_states` the rollouts act on its output.
#[derive(Debug)]
pub struct Estimator {
    net: nn::Sequential,
    layout: ObsLayout,
}

impl Estimator {
    /// Builds the estimator under `p` (parameter names `estimator.*`).
    pub fn new(p: &nn::Path, layout: ObsLayout, hidden: &[i64]) -> Self {
        let net = mlp(
            p / "estimator",
            layout.n_proprio as i64,
            hidden,
            None,
            Some(layout.n_priv_explicit as i64),
        );
        Self { net, layout }
    }

    /// Predicted privileged explicit state of `obs` (`n x num_obs`).
    pub fn predict(&self, obs: &Tensor) -> Tensor {
        obs.narrow(1, 0, self.layout.n_proprio as i64)
            .apply(&self.net)
    }

    /// The true privileged explicit state in `obs`.
    pub fn target(&self, obs: &Tensor) -> Tensor {
        let at = (self.layout.n_proprio + self.layout.n_scan) as i64;
        obs.narrow(1, at, self.layout.n_priv_explicit as i64)
    }

    /// `obs` with its privileged explicit part replaced by the prediction.
    pub fn substitute(&self, obs: &Tensor) -> Tensor {
        let l = &self.layout;
        let at = (l.n_proprio + l.n_scan) as i64;
        let est = self.predict(obs);
        let head = obs.narrow(1, 0, at);
        let tail_at = at + l.n_priv_explicit as i64;
        let tail = obs.narrow(1, tail_at, l.num_obs() as i64 - tail_at);
        Tensor::cat(&[head, est, tail], 1)
    }
}
