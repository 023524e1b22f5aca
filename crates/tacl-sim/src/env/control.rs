//! The action pipeline and the PD controller: raw actions through the delay
//! buffer and the clip, joint targets around the default pose, torques at
//! every physics step; and the commands and pushes of the episode.

use rand::Rng;

use super::context::Shared;
use super::state::EnvState;
use crate::robot::NUM_JOINTS;

// Joint loops index several per-joint arrays at once; a range reads best.
#[allow(clippy::needless_range_loop)]
impl EnvState {
    /// Takes the policy's raw action: history of raw actions, delay, clip;
    /// returns the joint targets, rad.
    pub(crate) fn take_action(&mut self, raw: &[f32], sh: &Shared) -> [f64; NUM_JOINTS] {
        let c = &sh.cfg.control;
        self.hist_head = (self.hist_head + 1) % self.raw_action_hist.len();
        self.raw_action_hist[self.hist_head].copy_from_slice(raw);
        let delayed = &self.raw_action_hist[(self.hist_head + 8 - sh.delay) % 8];
        self.last_action = self.action;
        for j in 0..NUM_JOINTS {
            self.action[j] = (delayed[j] as f64).clamp(-c.clip_actions, c.clip_actions);
        }
        let (_, dof_vel_before) = self.joint_state(sh.layout);
        self.dof_vel_prev = dof_vel_before;
        self.last_torques = self.torques;
        std::array::from_fn(|j| c.default_joint_rad[j] + c.action_scale * self.action[j])
    }

    /// `decimation` physics steps under PD torques towards `target`.
    pub(crate) fn pd_steps(&mut self, target: &[f64; NUM_JOINTS], sh: &Shared) {
        let l = sh.layout;
        let c = &sh.cfg.control;
        for _ in 0..c.decimation {
            let (q, qd) = self.joint_state(l);
            for j in 0..NUM_JOINTS {
                let tau = self.kp_factor[j] * c.kp * (target[j] - q[j])
                    - self.kd_factor[j] * c.kd * qd[j];
                self.torques[j] = tau.clamp(-l.torque_limit[j], l.torque_limit[j]);
            }
            let ctrl = self.data.ctrl_mut();
            for j in 0..NUM_JOINTS {
                ctrl[l.actuator[j]] = self.torques[j];
            }
            if sh.record {
                self.ctrl_log.push(self.torques);
            }
            self.data.step();
        }
    }

    /// A new forward-speed command every `command_resample_s`, and the
    /// random push of the base when one is due.
    pub(crate) fn commands_and_pushes(&mut self, sh: &Shared) {
        if self.episode_step.is_multiple_of(sh.resample_steps) {
            let [lo, hi] = sh.cfg.episode.lin_vel_x_mps;
            self.vx_cmd = self.rng.random_range(lo..=hi);
        }
        if sh.push_now {
            let v = sh.cfg.randomization.push_max_vel_mps;
            let d = sh.layout.root_dof;
            let vx = self.rng.random_range(-v..=v);
            let vy = self.rng.random_range(-v..=v);
            let qv = self.data.qvel_mut();
            qv[d] = vx;
            qv[d + 1] = vy;
        }
    }
}
