//! The student: the depth encoder and a copy of the teacher's actor (and
//! estimator, where the teacher deploys one) in one var store, initialised
//! from the teacher's weights (Extreme Parkour's
//! `learn_vision`), and the teacher's labels.

use tacl_learn::student::{DepthEncoder, EncoderOut, StudentConfig};
use tacl_learn::tch::{self, Device, Kind, Tensor, nn};
use tacl_learn::{ActorCritic, Estimator, PolicyConfig, Ppo};
use tacl_train::error::{Result, TrainError};

/// Prefixes of the parameters the DAgger update trains: the encoder and the
/// whole actor (the reference fine-tunes all of it). The critic, the action
/// noise and the estimator stay as the teacher's.
pub const TRAINED: [&str; 2] = ["encoder.", "actor."];

/// The student's networks.
#[derive(Debug)]
pub struct Student {
    /// Every parameter (`encoder.*`, `actor.*`, `critic.*`, `std`, `estimator.*`).
    pub vs: nn::VarStore,
    /// The depth encoder.
    pub encoder: DepthEncoder,
    /// The actor, a copy of the teacher's.
    pub actor: ActorCritic,
    estimator: Option<Estimator>,
    yaw_cols: [i64; 2],
}

impl Student {
    /// A student of `teacher` (built from `policy`, the teacher run's
    /// `[policy]`) with an encoder of `cfg` on `device`, its actor and
    /// estimator equal to the teacher's.
    pub fn new(
        teacher: &Ppo,
        policy: &PolicyConfig,
        cfg: StudentConfig,
        device: Device,
    ) -> Result<Self> {
        let layout = teacher.ac.layout;
        if layout.n_priv_latent > 0 && !teacher.ac.has_history_encoder() {
            return Err(TrainError::config(
                "teacher",
                "the teacher's actor reads privileged latent state and has no history encoder \
                 to replace it with (train it with `ppo.dagger_update_freq` > 0 and a history)",
            ));
        }
        let scan_latent = policy.scan_encoder.last().copied().unwrap_or(0);
        if layout.n_scan > 0 && cfg.latent != scan_latent {
            return Err(TrainError::config(
                "student.latent",
                format!(
                    "{} must equal the teacher's scan latent, {scan_latent} (the last size of \
                     its policy.scan_encoder), which the student's latent replaces",
                    cfg.latent
                ),
            ));
        }
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let actor = ActorCritic::new(&root, layout, teacher.ac.num_actions as usize, policy);
        let estimator = teacher
            .estimator
            .is_some()
            .then(|| Estimator::new(&root, layout, &policy.estimator_hidden));
        let yaw_cols = cfg.hidden_proprio_cols;
        let encoder = DepthEncoder::new(&root, cfg, layout.n_proprio as i64)?;
        let src = teacher.vs.variables();
        tch::no_grad(|| {
            for (name, mut v) in vs.variables() {
                if let Some(t) = src.get(&name) {
                    v.copy_(t);
                }
            }
        });
        Ok(Self {
            vs,
            encoder,
            actor,
            estimator,
            yaw_cols,
        })
    }

    /// The parameters the update trains, by name.
    pub fn trained_parameters(&self) -> Vec<(String, Tensor)> {
        self.vs
            .variables()
            .into_iter()
            .filter(|(n, _)| TRAINED.iter().any(|p| n.starts_with(p)))
            .collect()
    }

    /// One encoder step on the frames `depth` (`[N, H, W]`) and the
    /// proprioception of `obs` (`[N, num_obs]`).
    pub fn encode(&self, depth: &Tensor, obs: &Tensor, state: &Tensor) -> (EncoderOut, Tensor) {
        let proprio = obs.narrow(1, 0, self.actor.layout.n_proprio as i64);
        self.encoder.step(depth, &proprio, state)
    }

    /// What the student's actor sees: `obs` with the yaw errors replaced by
    /// `yaw` (`[N, 2]`, the prediction) in the rows where `use_pred` (`[N]`,
    /// bool) holds and by `fallback` (`[N, 2]`) elsewhere, and the
    /// estimator's privileged explicit state where the teacher deploys one.
    pub fn actor_obs(
        &self,
        obs: &Tensor,
        yaw: &Tensor,
        fallback: &Tensor,
        use_pred: &Tensor,
    ) -> Tensor {
        let [a, b] = self.yaw_cols;
        let n_obs = obs.size()[1];
        let mixed = yaw.where_self(&use_pred.view([-1, 1]), fallback);
        let o = Tensor::cat(
            &[obs.narrow(1, 0, a), mixed, obs.narrow(1, b, n_obs - b)],
            1,
        );
        match &self.estimator {
            Some(e) => e.substitute(&o),
            None => o,
        }
    }

    /// The student's action means for `actor_obs` and the scan latent.
    pub fn action(&self, actor_obs: &Tensor, latent: &Tensor) -> Tensor {
        self.actor.actor_mean_with(actor_obs, Some(latent), true)
    }

    /// What the exported actor computes: the action means for `obs` (its
    /// yaw errors already the encoder's) and the scan latent, on the
    /// estimator's privileged explicit state where the teacher deploys one.
    pub fn deployed_action(&self, obs: &Tensor, latent: &Tensor) -> Tensor {
        match &self.estimator {
            Some(e) => self.action(&e.substitute(obs), latent),
            None => self.action(obs, latent),
        }
    }

    /// Whether the actor reads the estimator's privileged explicit state.
    pub fn has_estimator(&self) -> bool {
        self.estimator.is_some()
    }

    /// The true yaw errors of `obs`, `[N, 2]`, wrapped to [-pi, pi) when
    /// `wrap` (the teacher's observation may not wrap them).
    pub fn true_yaw(&self, obs: &Tensor, wrap: bool) -> Tensor {
        let [a, b] = self.yaw_cols;
        let y = obs.narrow(1, a, b - a);
        if wrap {
            let pi = std::f64::consts::PI;
            (y + pi).remainder(2.0 * pi) - pi
        } else {
            y
        }
    }
}

/// The teacher's label for `obs`: its action mean with the history
/// encoder's latent (what the student can reproduce: the reference's
/// `act_inference(obs, hist_encoding=True)`), on the estimator's state where
/// the teacher deploys one, the height scan and the true yaw errors.
pub fn teacher_action(teacher: &Ppo, obs: &Tensor) -> Tensor {
    tch::no_grad(|| {
        let o = match &teacher.estimator {
            Some(e) => e.substitute(obs),
            None => obs.shallow_clone(),
        };
        teacher.ac.actor_mean(&o, true)
    })
}

/// `data` (`rows x cols`, row-major) as a tensor on `device`.
pub fn tensor(data: &[f32], cols: usize, device: Device) -> Tensor {
    Tensor::from_slice(data)
        .view([-1, cols as i64])
        .to_device(device)
}

/// A float tensor as a vector (detached, on the CPU).
pub fn to_vec(t: &Tensor) -> Vec<f32> {
    let t = t
        .detach()
        .to_kind(Kind::Float)
        .to_device(Device::Cpu)
        .contiguous()
        .view([-1]);
    Vec::<f32>::try_from(&t).unwrap_or_default()
}
