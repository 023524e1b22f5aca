//! The deployed student as a [`TrialPolicy`]: a camera on every
//! environment, the GRU state kept per environment and reset where an
//! episode ended, the encoder stepped when a frame arrives (its latent and
//! yaw held in between, as the reference), the actor seeing the predicted
//! yaw errors everywhere (`predicted`: no true yaw at deployment) or the
//! true ones (`commanded`: a waypoint follower's heading).

use tacl_eval::rollout::TrialPolicy;
use tacl_learn::tch::{self, Kind, Tensor};
use tacl_sim::VecEnv;
use tacl_sim::camera::{DepthCameraConfig, DepthRig};

use crate::config::YawSource;
use crate::student::{Student, tensor, to_vec};

/// The student acting alone.
pub struct StudentPolicy<'a> {
    student: &'a Student,
    camera: DepthCameraConfig,
    threads: usize,
    seed: u64,
    rig: Option<DepthRig>,
    state: Option<Tensor>,
    held: Option<(Tensor, Tensor)>,
    new_frame: bool,
    yaw: YawSource,
    wrap_yaw: bool,
}

impl<'a> StudentPolicy<'a> {
    /// `student` with cameras of `camera` (pitches drawn from `seed`),
    /// rendering on `threads` threads, its actor on the yaw errors of
    /// `yaw` (the true ones wrapped to [-pi, pi) when `wrap_yaw`).
    pub fn new(
        student: &'a Student,
        camera: DepthCameraConfig,
        yaw: YawSource,
        wrap_yaw: bool,
        threads: usize,
        seed: u64,
    ) -> Self {
        Self {
            student,
            yaw,
            wrap_yaw,
            camera,
            threads,
            seed,
            rig: None,
            state: None,
            held: None,
            new_frame: false,
        }
    }
}

impl StudentPolicy<'_> {
    /// The frame environment `i`'s student sees now (normalised depth,
    /// row-major, the camera's output size); `None` before the start.
    pub fn frame(&self, i: usize) -> Option<&[f32]> {
        let len = self.camera.output_px[0] * self.camera.output_px[1];
        self.rig
            .as_ref()
            .and_then(|r| r.frames().get(i * len..(i + 1) * len))
    }
}

fn sim_error(e: impl std::fmt::Display) -> tacl_eval::EvalError {
    tacl_eval::EvalError::config("student", e)
}

impl TrialPolicy for StudentPolicy<'_> {
    fn start(&mut self, env: &VecEnv) -> tacl_eval::Result<()> {
        let mut rig = DepthRig::new(self.camera.clone(), env, self.threads, self.seed)?;
        self.new_frame = rig.observe(env, &[]);
        self.rig = Some(rig);
        self.state = Some(self.student.encoder.zero_state(env.num_envs() as i64));
        self.held = None;
        Ok(())
    }

    fn act(&mut self, env: &VecEnv) -> tacl_eval::Result<Vec<f32>> {
        let (Some(rig), Some(state)) = (&self.rig, self.state.take()) else {
            return Err(sim_error("act before start"));
        };
        let dev = self.student.vs.device();
        let s = self.student;
        let actions = tch::no_grad(|| {
            let obs = tensor(env.observations(), s.actor.layout.num_obs(), dev);
            let state = if self.new_frame || self.held.is_none() {
                let [w, h] = self.camera.output_px;
                let depth = tensor(rig.frames(), w * h, dev).view([-1, h as i64, w as i64]);
                let (out, next) = s.encode(&depth, &obs, &state);
                self.held = Some((out.latent, out.yaw));
                next
            } else {
                state
            };
            let (latent, yaw) = self.held.as_ref().expect("set above");
            let n = obs.size()[0];
            let predicted = self.yaw == YawSource::Predicted;
            let use_pred = Tensor::full([n], i64::from(predicted), (Kind::Bool, dev));
            let truth = s.true_yaw(&obs, self.wrap_yaw);
            let o = s.actor_obs(&obs, yaw, &truth, &use_pred);
            (to_vec(&s.action(&o, latent)), state)
        });
        let (actions, state) = actions;
        self.state = Some(state);
        if actions.iter().any(|a| !a.is_finite()) {
            return Err(sim_error("the student's actions are not finite"));
        }
        Ok(actions)
    }

    fn stepped(&mut self, env: &VecEnv) -> tacl_eval::Result<()> {
        let dev = self.student.vs.device();
        if let Some(state) = &self.state {
            let d = Tensor::from_slice(env.dones()).to_device(dev);
            self.state = Some(tch::no_grad(|| {
                tacl_learn::student::DepthEncoder::reset_where(state, &d)
            }));
        }
        if let Some(rig) = &mut self.rig {
            self.new_frame = rig.observe(env, env.dones());
        }
        Ok(())
    }
}
