//! One environment's state: its MuJoCo data, task, goal and segment
//! bookkeeping, action and contact histories, and what a step outputs; the
//! start of an episode.

use std::sync::Arc;

use mujoco_rs::prelude::{MjData, MjModel};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::EpisodeInfo;
use super::context::Shared;
use super::obs::{self, N_PROPRIO};
use super::segment::SegmentOutcome;
use crate::math::{wrap_pi, yaw_quat};
use crate::rewards::{NUM_TERMS, StepState};
use crate::robot::{Layout, NUM_JOINTS};
use crate::task::Trajectory;

/// One environment's state.
pub(crate) struct EnvState {
    pub(crate) data: MjData<Arc<MjModel>>,
    pub(crate) bucket: usize,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) task: Trajectory,
    pub(crate) goal_idx: usize,
    pub(crate) reach_timer: u32,
    pub(crate) vx_cmd: f64,
    pub(crate) episode_step: u32,
    pub(crate) first_reset: bool,
    pub(crate) raw_action_hist: [[f32; NUM_JOINTS]; 8],
    pub(crate) hist_head: usize,
    pub(crate) action: [f64; NUM_JOINTS],
    pub(crate) last_action: [f64; NUM_JOINTS],
    pub(crate) dof_vel_prev: [f64; NUM_JOINTS],
    pub(crate) torques: [f64; NUM_JOINTS],
    pub(crate) last_torques: [f64; NUM_JOINTS],
    pub(crate) last_contact: [bool; 4],
    pub(crate) contact_filt: [bool; 4],
    pub(crate) kp_factor: [f64; NUM_JOINTS],
    pub(crate) kd_factor: [f64; NUM_JOINTS],
    pub(crate) history: [[f32; N_PROPRIO]; obs::HISTORY_LEN],
    pub(crate) scan: [f32; obs::N_SCAN],
    pub(crate) delta_yaw: f32,
    pub(crate) delta_next_yaw: f32,
    pub(crate) seg_start_step: u32,
    pub(crate) seg_limit_s: f64,
    pub(crate) labelling: bool,
    pub(crate) ep_return: f64,
    pub(crate) ep_terms: [f64; NUM_TERMS],
    pub(crate) step_terms: [f64; NUM_TERMS],
    pub(crate) st: StepState,
    // Per-step outputs, gathered after the parallel phase.
    pub(crate) reward: f32,
    pub(crate) done: bool,
    pub(crate) time_out: bool,
    pub(crate) seg_out: Vec<SegmentOutcome>,
    pub(crate) finished: Option<EpisodeInfo>,
    // Torques of every physics step, kept only while recording (benchmark).
    pub(crate) ctrl_log: Vec<[f64; NUM_JOINTS]>,
}

// Joint loops index several per-joint arrays at once; a range reads best.
#[allow(clippy::needless_range_loop)]
impl EnvState {
    /// A fresh environment (waiting for its first task) with its own
    /// generator and motor-strength factors.
    pub(crate) fn new(
        data: MjData<Arc<MjModel>>,
        bucket: usize,
        rng: ChaCha8Rng,
        kp_factor: [f64; NUM_JOINTS],
        kd_factor: [f64; NUM_JOINTS],
    ) -> Self {
        EnvState {
            data,
            bucket,
            rng,
            task: Trajectory::default(),
            goal_idx: 0,
            reach_timer: 0,
            vx_cmd: 0.0,
            episode_step: 0,
            first_reset: true,
            raw_action_hist: [[0.0; NUM_JOINTS]; 8],
            hist_head: 0,
            action: [0.0; NUM_JOINTS],
            last_action: [0.0; NUM_JOINTS],
            dof_vel_prev: [0.0; NUM_JOINTS],
            torques: [0.0; NUM_JOINTS],
            last_torques: [0.0; NUM_JOINTS],
            last_contact: [false; 4],
            contact_filt: [false; 4],
            kp_factor,
            kd_factor,
            history: [[0.0; N_PROPRIO]; obs::HISTORY_LEN],
            scan: [0.0; obs::N_SCAN],
            delta_yaw: 0.0,
            delta_next_yaw: 0.0,
            seg_start_step: 0,
            seg_limit_s: 0.0,
            labelling: false,
            ep_return: 0.0,
            ep_terms: [0.0; NUM_TERMS],
            step_terms: [0.0; NUM_TERMS],
            st: StepState::default(),
            reward: 0.0,
            done: true,
            time_out: false,
            seg_out: Vec::with_capacity(4),
            finished: None,
            ctrl_log: Vec::new(),
        }
    }

    /// Joint angles and velocities, policy order.
    pub(crate) fn joint_state(&self, l: &Layout) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
        let (qp, qv) = (self.data.qpos(), self.data.qvel());
        (
            std::array::from_fn(|j| qp[l.qpos_adr[j]]),
            std::array::from_fn(|j| qv[l.dof_adr[j]]),
        )
    }

    /// Base position, orientation (w, x, y, z), linear velocity (world) and
    /// angular velocity (body).
    pub(crate) fn base(&self, l: &Layout) -> ([f64; 3], [f64; 4], [f64; 3], [f64; 3]) {
        let (qp, qv) = (self.data.qpos(), self.data.qvel());
        let (r, d) = (l.root_qpos, l.root_dof);
        (
            [qp[r], qp[r + 1], qp[r + 2]],
            [qp[r + 3], qp[r + 4], qp[r + 5], qp[r + 6]],
            [qv[d], qv[d + 1], qv[d + 2]],
            [qv[d + 3], qv[d + 4], qv[d + 5]],
        )
    }

    /// Goal `k` (waypoint `k + 1`, the last one past the end), world m.
    pub(crate) fn goal(&self, k: usize) -> [f64; 2] {
        let w = &self.task.waypoints_m;
        let p = w[(k + 1).min(w.len() - 1)];
        [p[0] as f64, p[1] as f64]
    }

    /// `target - yaw`, wrapped to [-pi, pi] when the configuration says so.
    pub(crate) fn yaw_err(&self, sh: &Shared, target: f64, yaw: f64) -> f64 {
        let e = target - yaw;
        if sh.cfg.goals.wrap_yaw { wrap_pi(e) } else { e }
    }

    /// Starts the episode of the task already in `self.task`.
    pub(crate) fn reset(&mut self, sh: &Shared) {
        let l = sh.layout;
        let c = &sh.cfg.control;
        let e = &sh.cfg.episode;
        self.data.reset();
        let w = &self.task.waypoints_m;
        let (p0, p1) = (w[0], w[1]);
        let yaw = ((p1[1] - p0[1]) as f64).atan2((p1[0] - p0[0]) as f64);
        let mut ground = f32::NEG_INFINITY;
        for dx in [-0.3f32, 0.0, 0.3] {
            for dy in [-0.3f32, 0.0, 0.3] {
                ground = ground.max(sh.map.sample_bilinear(p0[0] + dx, p0[1] + dy));
            }
        }
        let r = l.root_qpos;
        let q = yaw_quat(yaw);
        {
            let qp = self.data.qpos_mut();
            qp[r] = p0[0] as f64;
            qp[r + 1] = p0[1] as f64;
            qp[r + 2] = ground as f64 + e.spawn_height_m;
            qp[r + 3..r + 7].copy_from_slice(&q);
        }
        let [lo, hi] = e.reset_joint_offset_rad;
        for j in 0..NUM_JOINTS {
            let mut a = c.default_joint_rad[j]
                + if hi > lo {
                    self.rng.random_range(lo..hi)
                } else {
                    lo
                };
            if e.clamp_reset_to_joint_range {
                let [jl, jh] = l.joint_range[j];
                a = a.clamp(jl, jh);
            }
            self.data.qpos_mut()[l.qpos_adr[j]] = a;
        }
        self.data.qvel_mut().fill(0.0);
        self.data.forward();
        let [vlo, vhi] = e.lin_vel_x_mps;
        self.vx_cmd = self.rng.random_range(vlo..=vhi);
        self.episode_step = 0;
        if self.first_reset && e.init_at_random_episode_length {
            self.episode_step = self.rng.random_range(0..sh.max_steps);
        }
        self.first_reset = false;
        self.goal_idx = 0;
        self.reach_timer = 0;
        self.raw_action_hist = [[0.0; NUM_JOINTS]; 8];
        self.action = [0.0; NUM_JOINTS];
        self.last_action = [0.0; NUM_JOINTS];
        self.dof_vel_prev = [0.0; NUM_JOINTS];
        self.torques = [0.0; NUM_JOINTS];
        self.last_torques = [0.0; NUM_JOINTS];
        self.last_contact = [false; 4];
        self.contact_filt = [false; 4];
        self.history = [[0.0; N_PROPRIO]; obs::HISTORY_LEN];
        self.seg_start_step = self.episode_step;
        self.seg_limit_s = self.segment_limit_s(sh, 0);
        self.labelling = true;
        self.ep_return = 0.0;
        self.ep_terms = [0.0; NUM_TERMS];
        self.refresh_heading(sh);
        self.refresh_scan(sh);
    }
}
