//! A [`VecEnv`]'s whole state between two steps: every environment's MuJoCo
//! integration state (`mj_getState` with `mjSTATE_INTEGRATION`: time,
//! positions, velocities, controls, applied forces, the solver's warm start),
//! its own buffers (task, goal, timers, command, action and observation
//! history, contacts, episode sums) and random stream, and the step's outputs
//! the learner reads next. Restored into environments built the same way (the
//! same configuration, robot, map, count and construction seed), the next
//! step gives what it would have given without the interruption, so that a
//! checkpoint need not restart anything.

use mujoco_rs::wrappers::mj_data::MjtState;
use serde::{Deserialize, Serialize};
use tacl_tasks::rng_state::RngState;

use super::VecEnv;
use super::obs::N_OBS;
use crate::error::{Result, SimError};
use crate::robot::NUM_JOINTS;
use crate::task::Trajectory;

const STATE: u32 = MjtState::mjSTATE_INTEGRATION as u32;

/// Every environment's state and the last step's outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvSnapshot {
    /// Policy steps since the last restart (the push schedule's clock).
    pub global_step: u64,
    /// The action delay in force, policy steps.
    pub action_delay: usize,
    /// The observations, `num_envs x N_OBS`.
    pub obs: Vec<f32>,
    /// The last step's rewards.
    pub rewards: Vec<f32>,
    /// The last step's episode ends.
    pub dones: Vec<bool>,
    /// The last step's time-outs.
    pub time_outs: Vec<bool>,
    /// One entry per environment.
    pub envs: Vec<OneEnv>,
}

/// One environment's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OneEnv {
    /// MuJoCo's integration state.
    pub physics: Vec<f64>,
    /// Its model's randomisation bucket (checked, not set).
    pub bucket: usize,
    /// Its random stream.
    pub rng: RngState,
    /// The trajectory it follows.
    pub task: Trajectory,
    /// The goal it heads to.
    pub goal_idx: usize,
    /// Steps within reach of the goal so far.
    pub reach_timer: u32,
    /// The forward-speed command, m/s.
    pub vx_cmd: f64,
    /// Policy steps of the episode.
    pub episode_step: u32,
    /// Whether the next reset is the first after a restart.
    pub first_reset: bool,
    /// The raw actions of the last 8 steps (the delay line).
    pub raw_action_hist: Vec<[f32; NUM_JOINTS]>,
    /// The delay line's head.
    pub hist_head: usize,
    /// The applied action.
    pub action: [f64; NUM_JOINTS],
    /// The applied action before.
    pub last_action: [f64; NUM_JOINTS],
    /// Joint velocities before the last step.
    pub dof_vel_prev: [f64; NUM_JOINTS],
    /// Torques of the last physics step.
    pub torques: [f64; NUM_JOINTS],
    /// Torques of the previous policy step.
    pub last_torques: [f64; NUM_JOINTS],
    /// Feet contacts of the last step, raw.
    pub last_contact: [bool; 4],
    /// Filtered feet contacts.
    pub contact_filt: [bool; 4],
    /// Motor-strength factors.
    pub kp_factor: [f64; NUM_JOINTS],
    /// Damping factors.
    pub kd_factor: [f64; NUM_JOINTS],
    /// The proprioceptive history, oldest first (`HISTORY_LEN x N_PROPRIO`).
    pub history: Vec<Vec<f32>>,
    /// The height scan.
    pub scan: Vec<f32>,
    /// Yaw errors to the goal and the next one, as observed.
    pub delta_yaw: f32,
    /// Yaw error to the next goal.
    pub delta_next_yaw: f32,
    /// The step the open segment started at.
    pub seg_start_step: u32,
    /// The open segment's time limit, s.
    pub seg_limit_s: f64,
    /// Whether the open segment is labelled.
    pub labelling: bool,
    /// The episode's return.
    pub ep_return: f64,
    /// Sums per reward term.
    pub ep_terms: Vec<f64>,
    /// The last step's reward.
    pub reward: f32,
    /// The last step ended the episode.
    pub done: bool,
    /// The last step's end was a time-out.
    pub time_out: bool,
}

impl VecEnv {
    /// The whole state, to continue from with [`VecEnv::restore`]; refused
    /// when a number in it is not finite (a state that cannot be continued).
    pub fn snapshot(&self) -> Result<EnvSnapshot> {
        let envs = self
            .envs
            .iter()
            .map(|e| OneEnv {
                physics: e.data.state(STATE).into_vec(),
                bucket: e.bucket,
                rng: RngState::of(&e.rng),
                task: e.task.clone(),
                goal_idx: e.goal_idx,
                reach_timer: e.reach_timer,
                vx_cmd: e.vx_cmd,
                episode_step: e.episode_step,
                first_reset: e.first_reset,
                raw_action_hist: e.raw_action_hist.to_vec(),
                hist_head: e.hist_head,
                action: e.action,
                last_action: e.last_action,
                dof_vel_prev: e.dof_vel_prev,
                torques: e.torques,
                last_torques: e.last_torques,
                last_contact: e.last_contact,
                contact_filt: e.contact_filt,
                kp_factor: e.kp_factor,
                kd_factor: e.kd_factor,
                history: e.history.iter().map(|h| h.to_vec()).collect(),
                scan: e.scan.to_vec(),
                delta_yaw: e.delta_yaw,
                delta_next_yaw: e.delta_next_yaw,
                seg_start_step: e.seg_start_step,
                seg_limit_s: e.seg_limit_s,
                labelling: e.labelling,
                ep_return: e.ep_return,
                ep_terms: e.ep_terms.to_vec(),
                reward: e.reward,
                done: e.done,
                time_out: e.time_out,
            })
            .collect();
        let s = EnvSnapshot {
            global_step: self.global_step,
            action_delay: self.action_delay,
            obs: self.obs.clone(),
            rewards: self.rewards.clone(),
            dones: self.dones.clone(),
            time_outs: self.time_outs.clone(),
            envs,
        };
        s.check_finite()?;
        Ok(s)
    }

    /// Continues from `s`, taken from environments built as these are.
    pub fn restore(&mut self, s: &EnvSnapshot) -> Result<()> {
        let n = self.envs.len();
        let shape = |what: &str, got: usize, want: usize| {
            (got != want).then(|| {
                SimError::Shape(format!(
                    "environment snapshot: {what} has {got} entries, these environments need {want}"
                ))
            })
        };
        let checks = [
            shape("envs", s.envs.len(), n),
            shape("obs", s.obs.len(), n * N_OBS),
            shape("rewards", s.rewards.len(), n),
            shape("dones", s.dones.len(), n),
            shape("time_outs", s.time_outs.len(), n),
        ];
        if let Some(e) = checks.into_iter().flatten().next() {
            return Err(e);
        }
        s.check_finite()?;
        for (i, (e, o)) in self.envs.iter_mut().zip(&s.envs).enumerate() {
            let bad = |what: &str| {
                SimError::Shape(format!("environment snapshot: environment {i}: {what}"))
            };
            if o.bucket != e.bucket {
                return Err(bad("another randomisation bucket (built otherwise)"));
            }
            let lens = [
                (o.raw_action_hist.len(), e.raw_action_hist.len()),
                (o.history.len(), e.history.len()),
                (o.scan.len(), e.scan.len()),
                (o.ep_terms.len(), e.ep_terms.len()),
            ];
            if lens.iter().any(|(a, b)| a != b)
                || o.history.iter().any(|h| h.len() != e.history[0].len())
            {
                return Err(bad("buffers of other sizes"));
            }
            e.data
                .set_state(&o.physics, STATE)
                .map_err(|err| bad(&format!("MuJoCo state: {err}")))?;
            e.rng = o.rng.rng();
            e.task = o.task.clone();
            e.goal_idx = o.goal_idx;
            e.reach_timer = o.reach_timer;
            e.vx_cmd = o.vx_cmd;
            e.episode_step = o.episode_step;
            e.first_reset = o.first_reset;
            e.raw_action_hist.copy_from_slice(&o.raw_action_hist);
            e.hist_head = o.hist_head;
            e.action = o.action;
            e.last_action = o.last_action;
            e.dof_vel_prev = o.dof_vel_prev;
            e.torques = o.torques;
            e.last_torques = o.last_torques;
            e.last_contact = o.last_contact;
            e.contact_filt = o.contact_filt;
            e.kp_factor = o.kp_factor;
            e.kd_factor = o.kd_factor;
            for (h, g) in e.history.iter_mut().zip(&o.history) {
                h.copy_from_slice(g);
            }
            e.scan.copy_from_slice(&o.scan);
            e.delta_yaw = o.delta_yaw;
            e.delta_next_yaw = o.delta_next_yaw;
            e.seg_start_step = o.seg_start_step;
            e.seg_limit_s = o.seg_limit_s;
            e.labelling = o.labelling;
            e.ep_return = o.ep_return;
            e.ep_terms.copy_from_slice(&o.ep_terms);
            e.reward = o.reward;
            e.done = o.done;
            e.time_out = o.time_out;
            e.seg_out.clear();
            e.finished = None;
        }
        self.global_step = s.global_step;
        self.action_delay = s.action_delay;
        self.obs.copy_from_slice(&s.obs);
        self.rewards.copy_from_slice(&s.rewards);
        self.dones.copy_from_slice(&s.dones);
        self.time_outs.copy_from_slice(&s.time_outs);
        self.segments.clear();
        self.episodes.clear();
        Ok(())
    }
}

impl EnvSnapshot {
    /// Refuses a non-finite number: JSON cannot hold it, and no run goes on
    /// from one.
    fn check_finite(&self) -> Result<()> {
        let bad = |what: &str, i: usize| {
            Err(SimError::Shape(format!(
                "environment snapshot: a non-finite number in {what} of environment {i}"
            )))
        };
        for (i, o) in self.obs.chunks(N_OBS.max(1)).enumerate() {
            if o.iter().any(|x| !x.is_finite()) {
                return bad("the observation", i);
            }
        }
        for (i, e) in self.envs.iter().enumerate() {
            let f64s = e.physics.iter().chain(&e.ep_terms).chain(
                e.action
                    .iter()
                    .chain(&e.last_action)
                    .chain(&e.dof_vel_prev)
                    .chain(&e.torques)
                    .chain(&e.last_torques)
                    .chain(&e.kp_factor)
                    .chain(&e.kd_factor),
            );
            let f32s = e
                .history
                .iter()
                .flatten()
                .chain(&e.scan)
                .chain(e.raw_action_hist.iter().flatten());
            let scalars = [
                e.vx_cmd,
                e.seg_limit_s,
                e.ep_return,
                e.reward as f64,
                e.delta_yaw as f64,
                e.delta_next_yaw as f64,
            ];
            if f64s.chain(&scalars).any(|x| !x.is_finite())
                || f32s.into_iter().any(|x| !x.is_finite())
            {
                return bad("the state", i);
            }
        }
        Ok(())
    }
}
