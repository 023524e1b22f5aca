//! [`VecEnv`]: N Go2 environments on one terrain, stepped over T threads, with
//! batched flat outputs. One `MjData` per environment, no allocation per step.
//!
//! A step is one parallel phase (physics, goals, terminations, rewards,
//! segment labels, and the observation of every environment that goes on),
//! then, on the calling thread, the task source hands a new trajectory to each
//! environment that finished, in environment order, and those restart (in
//! parallel when many do). Every environment draws from its own seeded
//! generator, so results do not depend on the thread count.

use std::sync::Arc;

use mujoco_rs::prelude::{MjData, MjModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tacl_terrain::{HeightMap, Mask};

use crate::config::EnvConfig;
use crate::error::{Result, SimError};
use crate::math::{quat_to_mat, rpy, world_to_body, wrap_pi, yaw_quat};
use crate::obs::{self, N_OBS, N_PROPRIO, proprio};
use crate::rewards::{self, NUM_TERMS, StepState};
use crate::robot::{BucketParams, Layout, NUM_JOINTS, RobotSpec, TerrainModel};
use crate::task::{Task, TaskSource};

/// How a labelled segment ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentEnd {
    /// The goal was reached within the time limit.
    Reached,
    /// The time limit passed first.
    Timeout,
    /// The robot fell (roll, pitch or pit).
    Fall,
    /// The episode ended for another reason (episode time limit).
    EpisodeEnd,
}

/// The label of one segment `tau_i = (p_i, p_i+1)` of a trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentOutcome {
    /// Environment index.
    pub env: usize,
    /// Trajectory id.
    pub trajectory_id: u64,
    /// Segment index i.
    pub segment: u32,
    /// Whether p_i+1 was reached within T_i (label y_i = 0).
    pub success: bool,
    /// How it ended.
    pub end: SegmentEnd,
    /// Time spent on the segment, s.
    pub duration_s: f32,
    /// Its limit T_i = l_i / v + eps, s.
    pub limit_s: f32,
}

/// Summary of a finished episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeInfo {
    /// Environment index.
    pub env: usize,
    /// Trajectory id.
    pub trajectory_id: u64,
    /// Policy steps.
    pub steps: u32,
    /// Sum of rewards.
    pub episode_return: f64,
    /// Goals reached.
    pub goals_reached: u32,
    /// Goals of the trajectory.
    pub num_goals: u32,
    /// Every goal reached.
    pub success: bool,
    /// Ended by a fall.
    pub fell: bool,
    /// Per reward term, the episode's sum (order of [`rewards::TERMS`]).
    pub reward_terms: [f64; NUM_TERMS],
    /// Straight-line distance of the base from the start `p0` at the end, m
    /// (what the HCL-E rule reads).
    pub distance_m: f32,
    /// Commanded forward speed at the end, m/s.
    pub command_mps: f32,
}

/// One environment's state.
struct EnvState {
    data: MjData<Arc<MjModel>>,
    bucket: usize,
    rng: ChaCha8Rng,
    task: Task,
    goal_idx: usize,
    reach_timer: u32,
    vx_cmd: f64,
    episode_step: u32,
    first_reset: bool,
    raw_action_hist: [[f32; NUM_JOINTS]; 8],
    hist_head: usize,
    action: [f64; NUM_JOINTS],
    last_action: [f64; NUM_JOINTS],
    dof_vel_prev: [f64; NUM_JOINTS],
    torques: [f64; NUM_JOINTS],
    last_torques: [f64; NUM_JOINTS],
    last_contact: [bool; 4],
    contact_filt: [bool; 4],
    kp_factor: [f64; NUM_JOINTS],
    kd_factor: [f64; NUM_JOINTS],
    history: [[f32; N_PROPRIO]; obs::HISTORY_LEN],
    scan: [f32; obs::N_SCAN],
    delta_yaw: f32,
    delta_next_yaw: f32,
    seg_start_step: u32,
    seg_limit_s: f64,
    labelling: bool,
    ep_return: f64,
    ep_terms: [f64; NUM_TERMS],
    step_terms: [f64; NUM_TERMS],
    st: StepState,
    // Per-step outputs, gathered after the parallel phase.
    reward: f32,
    done: bool,
    time_out: bool,
    seg_out: Vec<SegmentOutcome>,
    finished: Option<EpisodeInfo>,
    // Torques of every physics step, kept only while recording (benchmark).
    ctrl_log: Vec<[f64; NUM_JOINTS]>,
}

/// Read-only context of a step, shared by all threads.
struct Shared<'a> {
    cfg: &'a EnvConfig,
    layout: &'a Layout,
    buckets: &'a [BucketParams],
    map: &'a HeightMap,
    edge: &'a Mask,
    ground_m: f64,
    scales: [f64; NUM_TERMS],
    dt_s: f64,
    max_steps: u32,
    resample_steps: u32,
    push_now: bool,
    refresh_now: bool,
    delay: usize,
    record: bool,
}

/// N environments on one terrain.
pub struct VecEnv {
    cfg: EnvConfig,
    map: Arc<HeightMap>,
    edge: Mask,
    model: TerrainModel,
    envs: Vec<EnvState>,
    obs: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<bool>,
    time_outs: Vec<bool>,
    segments: Vec<SegmentOutcome>,
    episodes: Vec<EpisodeInfo>,
    pool: rayon::ThreadPool,
    global_step: u64,
    action_delay: usize,
    record_controls: bool,
}

impl VecEnv {
    /// Builds `num_envs` environments of `robot` on `map`, stepped over
    /// `num_threads` threads, every draw seeded from `seed`.
    pub fn new(
        cfg: EnvConfig,
        robot: &RobotSpec,
        map: Arc<HeightMap>,
        num_envs: usize,
        num_threads: usize,
        seed: u64,
    ) -> Result<Self> {
        cfg.validate()?;
        if num_envs == 0 || num_threads == 0 {
            return Err(SimError::Shape(format!(
                "need at least one environment and one thread, got {num_envs} envs on {num_threads} threads"
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model = TerrainModel::build(robot, &map, &cfg.randomization, &mut rng)?;
        let edge = tacl_terrain::layers::extreme_parkour_edge_mask(&map);
        let dr = &cfg.randomization;
        let envs = (0..num_envs)
            .map(|i| {
                let bucket = i % model.models.len();
                let mut env_rng = ChaCha8Rng::seed_from_u64(env_seed(seed, i));
                let mut kp_factor = [1.0; NUM_JOINTS];
                let mut kd_factor = [1.0; NUM_JOINTS];
                if dr.motor_strength {
                    let [lo, hi] = dr.motor_strength_range;
                    for f in kp_factor.iter_mut().chain(kd_factor.iter_mut()) {
                        *f = env_rng.random_range(lo..=hi);
                    }
                }
                EnvState {
                    data: MjData::new(model.models[bucket].clone()),
                    bucket,
                    rng: env_rng,
                    task: Task::default(),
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
            })
            .collect();
        let pool = worker_pool(num_threads)?;
        let action_delay = cfg.control.action_delay_steps;
        Ok(Self {
            cfg,
            map,
            edge,
            model,
            envs,
            obs: vec![0.0; num_envs * N_OBS],
            rewards: vec![0.0; num_envs],
            dones: vec![false; num_envs],
            time_outs: vec![false; num_envs],
            segments: Vec::with_capacity(num_envs * 2),
            episodes: Vec::with_capacity(num_envs),
            pool,
            global_step: 0,
            action_delay,
            record_controls: false,
        })
    }

    /// Number of environments.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The configuration in force.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// The terrain.
    pub fn map(&self) -> &HeightMap {
        &self.map
    }

    /// The compiled model(s) and their indices.
    pub fn terrain_model(&self) -> &TerrainModel {
        &self.model
    }

    /// Observations, `num_envs x 753`, row-major.
    pub fn observations(&self) -> &[f32] {
        &self.obs
    }

    /// Rewards of the last step.
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }

    /// Which environments ended their episode in the last step (and were reset).
    pub fn dones(&self) -> &[bool] {
        &self.dones
    }

    /// Which of those ended by a time-out or by completing the trajectory (PPO
    /// bootstraps their value, reference quirk 7.10).
    pub fn time_outs(&self) -> &[bool] {
        &self.time_outs
    }

    /// Segment labels produced by the last step.
    pub fn segment_outcomes(&self) -> &[SegmentOutcome] {
        &self.segments
    }

    /// Episodes finished in the last step.
    pub fn finished_episodes(&self) -> &[EpisodeInfo] {
        &self.episodes
    }

    /// Index of the current goal of every environment (for curricula).
    pub fn goal_indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.envs.iter().map(|e| e.goal_idx)
    }

    /// Sets the action delay in policy steps (the reference adds 1 after 8000 iterations).
    pub fn set_action_delay(&mut self, steps: usize) {
        self.action_delay = steps.min(7);
    }

    /// Base position and orientation quaternion (w, x, y, z) of environment `i`.
    pub fn base_pose(&self, i: usize) -> ([f64; 3], [f64; 4]) {
        let r = self.model.layout.root_qpos;
        let q = self.envs[i].data.qpos();
        (
            [q[r], q[r + 1], q[r + 2]],
            [q[r + 3], q[r + 4], q[r + 5], q[r + 6]],
        )
    }

    /// Overwrites the base state of environment `i`: position, orientation
    /// (w, x, y, z), linear velocity (world) and angular velocity (body). For
    /// tests and scripted motions; the next step simulates from there.
    pub fn set_base_state(
        &mut self,
        i: usize,
        pos: [f64; 3],
        quat: [f64; 4],
        lin_vel: [f64; 3],
        ang_vel: [f64; 3],
    ) {
        let (r, d) = (self.model.layout.root_qpos, self.model.layout.root_dof);
        let data = &mut self.envs[i].data;
        data.qpos_mut()[r..r + 3].copy_from_slice(&pos);
        data.qpos_mut()[r + 3..r + 7].copy_from_slice(&quat);
        data.qvel_mut()[d..d + 3].copy_from_slice(&lin_vel);
        data.qvel_mut()[d + 3..d + 6].copy_from_slice(&ang_vel);
        data.forward();
    }

    /// The MuJoCo data of environment `i` (read-only; benchmarks, inspection).
    pub fn data(&self, i: usize) -> &MjData<Arc<MjModel>> {
        &self.envs[i].data
    }

    /// Keeps (or stops keeping) the torques of every physics step, per
    /// environment, so a benchmark can replay them with bare `mj_step` calls.
    pub fn record_controls(&mut self, on: bool) {
        self.record_controls = on;
        for e in &mut self.envs {
            e.ctrl_log.clear();
        }
    }

    /// Torques recorded for environment `i` since the last [`Self::record_controls`].
    pub fn control_log(&self, i: usize) -> &[[f64; NUM_JOINTS]] {
        &self.envs[i].ctrl_log
    }

    /// Commanded forward speed of environment `i`, m/s.
    pub fn command(&self, i: usize) -> f64 {
        self.envs[i].vx_cmd
    }

    /// Recomputes every observation from the current state (heading and scan
    /// included) without stepping; the history is left as it is.
    pub fn refresh_observations(&mut self) {
        let sh = Shared {
            refresh_now: true,
            record: false,
            ..shared(
                &self.cfg,
                &self.model,
                &self.map,
                &self.edge,
                self.global_step,
                self.action_delay,
            )
        };
        for (e, o) in self.envs.iter_mut().zip(self.obs.chunks_mut(N_OBS)) {
            e.observe(&sh, o, false);
        }
    }

    /// Starts every environment on a new task.
    pub fn reset(&mut self, tasks: &mut dyn TaskSource) -> Result<()> {
        for e in &mut self.envs {
            e.done = true;
        }
        self.assign_tasks(tasks)?;
        self.reset_and_observe();
        Ok(())
    }

    /// Starts every environment afresh as if just built with `seed` for its
    /// per-environment draws (commands, reset angles, random episode start):
    /// the state afterwards depends only on the construction, `seed` and
    /// `tasks`. The runner restarts at every checkpoint, so that a resumed
    /// run continues exactly as the uninterrupted one.
    pub fn restart(&mut self, seed: u64, tasks: &mut dyn TaskSource) -> Result<()> {
        for (i, e) in self.envs.iter_mut().enumerate() {
            e.rng = ChaCha8Rng::seed_from_u64(env_seed(seed, i));
            e.first_reset = true;
        }
        self.global_step = 0;
        self.reset(tasks)
    }

    /// Applies `actions` (`num_envs x 12`, policy order) for one policy step.
    pub fn step(&mut self, actions: &[f32], tasks: &mut dyn TaskSource) -> Result<()> {
        let n = self.envs.len();
        if actions.len() != n * NUM_JOINTS {
            return Err(SimError::Shape(format!(
                "{} actions given for {n} environments x {NUM_JOINTS} joints",
                actions.len()
            )));
        }
        self.global_step += 1;
        let sh = Shared {
            record: self.record_controls,
            ..shared(
                &self.cfg,
                &self.model,
                &self.map,
                &self.edge,
                self.global_step,
                self.action_delay,
            )
        };
        // Phase 1, parallel: physics, goals, terminations, rewards, labels, and
        // the observation of every environment that goes on.
        let envs = &mut self.envs;
        let obs = &mut self.obs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(actions.par_chunks(NUM_JOINTS))
                .zip(obs.par_chunks_mut(N_OBS))
                .enumerate()
                .for_each(|(i, ((e, a), o))| {
                    e.advance(i, a, &sh);
                    if !e.done {
                        e.observe(&sh, o, true);
                    }
                });
        });
        self.segments.clear();
        self.episodes.clear();
        for (i, e) in self.envs.iter_mut().enumerate() {
            self.rewards[i] = e.reward;
            self.dones[i] = e.done;
            self.time_outs[i] = e.time_out;
            self.segments.extend_from_slice(&e.seg_out);
            if let Some(info) = e.finished.take() {
                self.episodes.push(info);
            }
        }
        self.assign_tasks(tasks)?;
        self.reset_and_observe();
        Ok(())
    }

    fn assign_tasks(&mut self, tasks: &mut dyn TaskSource) -> Result<()> {
        for (i, e) in self.envs.iter_mut().enumerate() {
            if e.done {
                tasks.next_task(i, &mut e.task)?;
                e.task.validate(&self.map, i)?;
            }
        }
        Ok(())
    }

    fn reset_and_observe(&mut self) {
        const PARALLEL_RESETS: usize = 16;
        let sh = shared(
            &self.cfg,
            &self.model,
            &self.map,
            &self.edge,
            self.global_step,
            self.action_delay,
        );
        // Resets are few per step: a parallel dispatch costs more than doing
        // them here, unless many environments restart at once.
        let done = self.envs.iter().filter(|e| e.done).count();
        let envs = &mut self.envs;
        let obs = &mut self.obs;
        let restart = |(e, o): (&mut EnvState, &mut [f32])| {
            if e.done {
                e.reset(&sh);
                e.observe(&sh, o, true);
            }
        };
        if done > PARALLEL_RESETS {
            self.pool.install(|| {
                envs.par_iter_mut()
                    .zip(obs.par_chunks_mut(N_OBS))
                    .for_each(restart)
            });
        } else {
            envs.iter_mut().zip(obs.chunks_mut(N_OBS)).for_each(restart);
        }
    }
}

/// The seed of environment `i`'s generator.
fn env_seed(seed: u64, i: usize) -> u64 {
    seed ^ (0x5EED_0000_0000 + i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// The read-only context of a step at `global_step` (no control recording).
fn shared<'a>(
    cfg: &'a EnvConfig,
    model: &'a TerrainModel,
    map: &'a HeightMap,
    edge: &'a Mask,
    global_step: u64,
    delay: usize,
) -> Shared<'a> {
    let dt_s = cfg.policy_dt_s();
    let rd = &cfg.randomization;
    let push_every = (rd.push_interval_s / dt_s).ceil().max(1.0) as u64;
    Shared {
        cfg,
        layout: &model.layout,
        buckets: &model.buckets,
        map,
        edge,
        ground_m: model.ground_level_m as f64,
        scales: rewards::scaled(&cfg.rewards, dt_s),
        dt_s,
        max_steps: cfg.max_episode_steps(),
        resample_steps: (cfg.episode.command_resample_s / dt_s).round().max(1.0) as u32,
        push_now: rd.push && global_step.is_multiple_of(push_every),
        refresh_now: global_step.is_multiple_of(cfg.goals.refresh_steps as u64),
        delay,
        record: false,
    }
}

/// A pool of `n` worker threads. (Pinning workers to cores was measured and
/// made 2 threads slower here: the calling thread's sequential work then
/// competes with a pinned worker.)
pub fn worker_pool(n: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| SimError::Shape(format!("cannot start {n} threads: {e}")))
}

// Joint loops index several per-joint arrays at once; a range reads best.
#[allow(clippy::needless_range_loop)]
impl EnvState {
    fn joint_state(&self, l: &Layout) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
        let (qp, qv) = (self.data.qpos(), self.data.qvel());
        (
            std::array::from_fn(|j| qp[l.qpos_adr[j]]),
            std::array::from_fn(|j| qv[l.dof_adr[j]]),
        )
    }

    fn base(&self, l: &Layout) -> ([f64; 3], [f64; 4], [f64; 3], [f64; 3]) {
        let (qp, qv) = (self.data.qpos(), self.data.qvel());
        let (r, d) = (l.root_qpos, l.root_dof);
        (
            [qp[r], qp[r + 1], qp[r + 2]],
            [qp[r + 3], qp[r + 4], qp[r + 5], qp[r + 6]],
            [qv[d], qv[d + 1], qv[d + 2]],
            [qv[d + 3], qv[d + 4], qv[d + 5]],
        )
    }

    fn goal(&self, k: usize) -> [f64; 2] {
        let w = &self.task.waypoints_m;
        let p = w[(k + 1).min(w.len() - 1)];
        [p[0] as f64, p[1] as f64]
    }

    fn yaw_err(&self, sh: &Shared, target: f64, yaw: f64) -> f64 {
        let e = target - yaw;
        if sh.cfg.goals.wrap_yaw { wrap_pi(e) } else { e }
    }

    fn segment_limit_s(&self, sh: &Shared, i: usize) -> f64 {
        let w = &self.task.waypoints_m;
        let l = ((w[i + 1][0] - w[i][0]) as f64).hypot((w[i + 1][1] - w[i][1]) as f64);
        l / self.vx_cmd + sh.cfg.segments.time_tolerance_s
    }

    fn label(&mut self, env: usize, sh: &Shared, success: bool, end: SegmentEnd) {
        if !self.labelling {
            return;
        }
        self.seg_out.push(SegmentOutcome {
            env,
            trajectory_id: self.task.id,
            segment: self.goal_idx as u32,
            success,
            end,
            duration_s: ((self.episode_step - self.seg_start_step) as f64 * sh.dt_s) as f32,
            limit_s: self.seg_limit_s as f32,
        });
        if !success {
            self.labelling = false;
        }
    }

    /// Phase 1: one policy step of physics, goals, terminations and rewards.
    fn advance(&mut self, env: usize, raw: &[f32], sh: &Shared) {
        let l = sh.layout;
        let c = &sh.cfg.control;
        self.seg_out.clear();
        self.finished = None;
        // Action pipeline: history of raw actions, delay, clip.
        self.hist_head = (self.hist_head + 1) % self.raw_action_hist.len();
        self.raw_action_hist[self.hist_head].copy_from_slice(raw);
        let delayed = &self.raw_action_hist[(self.hist_head + 8 - sh.delay) % 8];
        self.last_action = self.action;
        for j in 0..NUM_JOINTS {
            self.action[j] = (delayed[j] as f64).clamp(-c.clip_actions, c.clip_actions);
        }
        let (_, dof_vel_before) = self.joint_state(l);
        self.dof_vel_prev = dof_vel_before;
        self.last_torques = self.torques;
        let target: [f64; NUM_JOINTS] =
            std::array::from_fn(|j| c.default_joint_rad[j] + c.action_scale * self.action[j]);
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
        self.episode_step += 1;

        // Contacts after the last physics step.
        let mut foot_force = [[0.0f64; 3]; 4];
        let mut penalised_hit = 0u32;
        for (ci, con) in self.data.contact().iter().enumerate() {
            let (g1, g2) = (con.geom[0] as usize, con.geom[1] as usize);
            let (robot_geom, sign) = if g1 == l.terrain_geom {
                (g2, 1.0)
            } else {
                (g1, -1.0)
            };
            let f = self.data.contact_force(ci);
            let fr = &con.frame;
            let fw = [
                sign * (f[0] * fr[0] + f[1] * fr[3] + f[2] * fr[6]),
                sign * (f[0] * fr[1] + f[1] * fr[4] + f[2] * fr[7]),
                sign * (f[0] * fr[2] + f[1] * fr[5] + f[2] * fr[8]),
            ];
            let foot = l.geom_foot[robot_geom];
            if foot >= 0 {
                for k in 0..3 {
                    foot_force[foot as usize][k] += fw[k];
                }
            } else if l.geom_penalised[robot_geom] >= 0
                && (fw[0] * fw[0] + fw[1] * fw[1] + fw[2] * fw[2]).sqrt() > 0.1
            {
                penalised_hit |= 1 << l.geom_penalised[robot_geom];
            }
        }
        let mut stumble = false;
        for (k, f) in foot_force.iter().enumerate() {
            let contact = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() > 2.0;
            self.contact_filt[k] = contact || self.last_contact[k];
            self.last_contact[k] = contact;
            stumble |= f[0].hypot(f[1]) > 4.0 * f[2].abs();
        }
        let mut feet_on_edge = 0;
        let foot_pos = self.data.geom_xpos();
        for k in 0..4 {
            let p = foot_pos[l.foot_geom[k]];
            if self.contact_filt[k] && self.edge_at(sh, p[0], p[1]) {
                feet_on_edge += 1;
            }
        }

        // Base state and goals.
        let (pos, quat, vel_w, ang_b) = self.base(l);
        let rot = quat_to_mat(quat);
        let [roll, pitch, yaw] = rpy(quat);
        let prev_goal = self.goal_idx;
        if self.reach_timer > sh.cfg.goals.reach_delay_steps {
            self.goal_idx += 1;
            self.reach_timer = 0;
        }
        let num_goals = self.task.num_goals();
        if self.goal_idx > prev_goal {
            // Segment prev_goal reached.
            let elapsed = (self.episode_step - self.seg_start_step) as f64 * sh.dt_s;
            let ok = elapsed <= self.seg_limit_s;
            let idx = self.goal_idx;
            self.goal_idx = prev_goal;
            self.label(
                env,
                sh,
                ok,
                if ok {
                    SegmentEnd::Reached
                } else {
                    SegmentEnd::Timeout
                },
            );
            self.goal_idx = idx;
            if self.goal_idx < num_goals {
                self.seg_start_step = self.episode_step;
                self.seg_limit_s = self.segment_limit_s(sh, self.goal_idx);
            }
        }
        let g = self.goal(self.goal_idx.min(num_goals - 1));
        let rel = [g[0] - pos[0], g[1] - pos[1]];
        let dist = rel[0].hypot(rel[1]);
        if dist < sh.cfg.goals.reach_radius_m {
            self.reach_timer += 1;
        } else if sh.cfg.goals.reset_timer_on_leave {
            self.reach_timer = 0;
        }
        let target_yaw = rel[1].atan2(rel[0]);
        // Segment time limit.
        if self.goal_idx < num_goals && self.labelling {
            let elapsed = (self.episode_step - self.seg_start_step) as f64 * sh.dt_s;
            if elapsed > self.seg_limit_s {
                self.label(env, sh, false, SegmentEnd::Timeout);
            }
        }

        // Commands and pushes.
        if self.episode_step.is_multiple_of(sh.resample_steps) {
            let [lo, hi] = sh.cfg.episode.lin_vel_x_mps;
            self.vx_cmd = self.rng.random_range(lo..=hi);
        }
        if sh.push_now {
            let v = sh.cfg.randomization.push_max_vel_mps;
            let d = l.root_dof;
            let vx = self.rng.random_range(-v..=v);
            let vy = self.rng.random_range(-v..=v);
            let qv = self.data.qvel_mut();
            qv[d] = vx;
            qv[d + 1] = vy;
        }

        // Terminations.
        let t = &sh.cfg.termination;
        // A diverged simulation (MuJoCo resets NaN states itself) counts as a fall.
        let diverged = !(pos[2].is_finite() && quat[0].is_finite());
        let fell = diverged
            || roll.abs() > t.max_roll_rad
            || pitch.abs() > t.max_pitch_rad
            || pos[2] < sh.ground_m - t.fall_depth_m;
        let completed = self.goal_idx >= num_goals;
        let timed_out = self.episode_step > sh.max_steps;
        self.done = fell || completed || timed_out;
        self.time_out = !fell && (completed || timed_out);

        // Rewards.
        let (q, qd) = self.joint_state(l);
        let st = &mut self.st;
        let inv = 1.0 / (dist + 1e-5);
        st.goal_dir = [rel[0] * inv, rel[1] * inv];
        st.lin_vel_world = vel_w;
        st.lin_vel_body = world_to_body(&rot, vel_w);
        st.ang_vel_body = ang_b;
        st.projected_gravity = world_to_body(&rot, [0.0, 0.0, -1.0]);
        st.vx_cmd = self.vx_cmd;
        st.yaw_error = if sh.cfg.goals.wrap_yaw {
            wrap_pi(target_yaw - yaw)
        } else {
            target_yaw - yaw
        };
        for j in 0..NUM_JOINTS {
            st.dof_err[j] = q[j] - sh.cfg.control.default_joint_rad[j];
        }
        st.dof_vel = qd;
        st.last_dof_vel = self.dof_vel_prev;
        st.action = self.action;
        st.last_action = self.last_action;
        st.torques = self.torques;
        st.last_torques = self.last_torques;
        st.collisions = penalised_hit.count_ones();
        st.stumble = stumble;
        st.feet_on_edge = feet_on_edge;
        st.edge_penalty_on = self
            .task
            .level
            .is_none_or(|lv| lv > sh.cfg.rewards.feet_edge_min_level);
        st.flat_class = false;
        st.dt_s = sh.dt_s;
        let mut r = rewards::evaluate(
            st,
            &sh.scales,
            sh.cfg.rewards.only_positive_rewards,
            &mut self.step_terms,
        );
        // A diverged state has no meaningful reward; a NaN here would reach
        // the returns and, through the gradients, every weight.
        if diverged || !r.is_finite() {
            r = 0.0;
            self.step_terms = [0.0; NUM_TERMS];
        }
        self.reward = r as f32;
        self.ep_return += r;
        for k in 0..NUM_TERMS {
            self.ep_terms[k] += self.step_terms[k];
        }

        if self.done {
            if !completed {
                self.label(
                    env,
                    sh,
                    false,
                    if fell {
                        SegmentEnd::Fall
                    } else {
                        SegmentEnd::EpisodeEnd
                    },
                );
            }
            self.finished = Some(EpisodeInfo {
                env,
                trajectory_id: self.task.id,
                steps: self.episode_step,
                episode_return: self.ep_return,
                goals_reached: self.goal_idx.min(num_goals) as u32,
                num_goals: num_goals as u32,
                success: completed,
                fell,
                reward_terms: self.ep_terms,
                distance_m: {
                    let p0 = self.task.waypoints_m[0];
                    if pos[0].is_finite() && pos[1].is_finite() {
                        ((pos[0] - p0[0] as f64).hypot(pos[1] - p0[1] as f64)) as f32
                    } else {
                        0.0
                    }
                },
                command_mps: self.vx_cmd as f32,
            });
        }
    }

    fn edge_at(&self, sh: &Shared, x: f64, y: f64) -> bool {
        sh.map
            .nearest_cell(x as f32, y as f32)
            .is_some_and(|(ix, iy)| sh.edge.get(ix, iy))
    }

    /// Starts the episode of the task already in `self.task`.
    fn reset(&mut self, sh: &Shared) {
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

    fn refresh_heading(&mut self, sh: &Shared) {
        let (pos, quat, _, _) = self.base(sh.layout);
        let yaw = rpy(quat)[2];
        let n = self.task.num_goals();
        let g = self.goal(self.goal_idx.min(n - 1));
        let g2 = self.goal((self.goal_idx + 1).min(n - 1));
        self.delta_yaw = self.yaw_err(sh, (g[1] - pos[1]).atan2(g[0] - pos[0]), yaw) as f32;
        self.delta_next_yaw = self.yaw_err(sh, (g2[1] - pos[1]).atan2(g2[0] - pos[0]), yaw) as f32;
    }

    fn refresh_scan(&mut self, sh: &Shared) {
        let (pos, quat, _, _) = self.base(sh.layout);
        let yaw = rpy(quat)[2];
        let (s, c) = (yaw.sin() as f32, yaw.cos() as f32);
        let (bx, by, bz) = (pos[0] as f32, pos[1] as f32, pos[2] as f32);
        let mut k = 0;
        for &px in &obs::SCAN_X_M {
            for &py in &obs::SCAN_Y_M {
                let (wx, wy) = (bx + c * px - s * py, by + s * px + c * py);
                self.scan[k] = (bz - 0.3 - sh.map.scan_min3(wx, wy)).clamp(-1.0, 1.0);
                k += 1;
            }
        }
    }

    /// Phase 3: writes the 753-value observation.
    fn observe(&mut self, sh: &Shared, o: &mut [f32], update_history: bool) {
        if sh.refresh_now {
            self.refresh_heading(sh);
            self.refresh_scan(sh);
        }
        let l = sh.layout;
        let (_, quat, _, ang_b) = self.base(l);
        let [roll, pitch, _] = rpy(quat);
        let (q, qd) = self.joint_state(l);
        let p = &mut o[..N_PROPRIO];
        p.fill(0.0);
        for k in 0..3 {
            p[proprio::ANG_VEL + k] = ang_b[k] as f32 * obs::ANG_VEL_SCALE;
        }
        p[proprio::ROLL_PITCH] = roll as f32;
        p[proprio::ROLL_PITCH + 1] = pitch as f32;
        p[proprio::DELTA_YAW] = self.delta_yaw;
        p[proprio::DELTA_NEXT_YAW] = self.delta_next_yaw;
        p[proprio::COMMAND] = self.vx_cmd as f32;
        p[proprio::NOT_FLAT] = 1.0;
        p[proprio::FLAT] = 0.0;
        let last_raw = &self.raw_action_hist[self.hist_head];
        for j in 0..NUM_JOINTS {
            p[proprio::DOF_POS + j] = (q[j] - sh.cfg.control.default_joint_rad[j]) as f32;
            p[proprio::DOF_VEL + j] = qd[j] as f32 * obs::DOF_VEL_SCALE;
            p[proprio::LAST_ACTION + j] = last_raw[j];
        }
        for k in 0..4 {
            p[proprio::CONTACT + k] = self.contact_filt[k] as u8 as f32 - 0.5;
        }
        o[obs::SCAN_START..obs::SCAN_START + obs::N_SCAN].copy_from_slice(&self.scan);
        let (_, _, vel_w, _) = self.base(l);
        let vb = world_to_body(&quat_to_mat(quat), vel_w);
        let pe = &mut o[obs::PRIV_EXPLICIT_START..obs::PRIV_LATENT_START];
        pe.fill(0.0);
        for k in 0..3 {
            pe[k] = vb[k] as f32 * obs::LIN_VEL_SCALE;
        }
        let b = &sh.buckets[self.bucket];
        let pl = &mut o[obs::PRIV_LATENT_START..obs::HISTORY_START];
        pl[0] = b.added_mass_kg as f32;
        for k in 0..3 {
            pl[1 + k] = b.com_offset_m[k] as f32;
        }
        pl[4] = b.friction as f32;
        for j in 0..NUM_JOINTS {
            pl[5 + j] = (self.kp_factor[j] - 1.0) as f32;
            pl[17 + j] = (self.kd_factor[j] - 1.0) as f32;
        }
        for (h, frame) in self.history.iter().enumerate() {
            o[obs::HISTORY_START + h * N_PROPRIO..obs::HISTORY_START + (h + 1) * N_PROPRIO]
                .copy_from_slice(frame);
        }
        for v in o.iter_mut() {
            *v = v.clamp(-obs::CLIP_OBS, obs::CLIP_OBS);
        }
        if !update_history {
            return;
        }
        // History update after the observation, delta yaws masked.
        let mut frame = [0.0f32; N_PROPRIO];
        frame.copy_from_slice(&o[..N_PROPRIO]);
        frame[proprio::DELTA_YAW] = 0.0;
        frame[proprio::DELTA_NEXT_YAW] = 0.0;
        if self.episode_step <= 1 {
            self.history = [frame; obs::HISTORY_LEN];
        } else {
            self.history.rotate_left(1);
            self.history[obs::HISTORY_LEN - 1] = frame;
        }
    }
}
