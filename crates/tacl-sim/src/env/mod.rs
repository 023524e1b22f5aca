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
use tacl_terrain::HeightMap;

mod contacts;
pub(crate) mod context;
mod control;
mod goals;
pub mod obs;
mod observe;
mod segment;
mod snapshot;
pub(crate) mod state;
mod step;
mod terminations;

pub use segment::{SegmentEnd, SegmentOutcome};
pub use snapshot::{EnvSnapshot, OneEnv};
pub use step::{EpisodeInfo, waypoint_completion};

use super::obs::N_OBS;
use crate::config::EnvConfig;
use crate::error::{Result, SimError};
use crate::robot::{NUM_JOINTS, RobotSpec, TerrainModel};
use crate::task::TaskSource;
use context::{Scene, Shared, env_seed, shared};
use state::EnvState;

/// N environments on one terrain.
pub struct VecEnv {
    scene: Scene,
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
        if !(1..=crate::MAX_ENVS).contains(&num_envs)
            || !(1..=crate::MAX_THREADS).contains(&num_threads)
        {
            return Err(SimError::Shape(format!(
                "need 1 to {} environments on 1 to {} threads, got {num_envs} envs on \
                 {num_threads} threads",
                crate::MAX_ENVS,
                crate::MAX_THREADS
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model = TerrainModel::build(robot, &map, &cfg.randomization, &cfg.physics, &mut rng)?;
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
                EnvState::new(
                    MjData::new(model.models[bucket].clone()),
                    bucket,
                    env_rng,
                    kp_factor,
                    kd_factor,
                )
            })
            .collect();
        let pool = worker_pool(num_threads)?;
        let action_delay = cfg.control.action_delay_steps;
        Ok(Self {
            scene: Scene {
                cfg,
                map,
                edge,
                model,
            },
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
        &self.scene.cfg
    }

    /// The terrain.
    pub fn map(&self) -> &HeightMap {
        &self.scene.map
    }

    /// The height map, shared.
    pub fn map_arc(&self) -> Arc<HeightMap> {
        self.scene.map.clone()
    }

    /// The compiled model(s) and their indices.
    pub fn terrain_model(&self) -> &TerrainModel {
        &self.scene.model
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

    /// Sets the action delay in policy steps (the reference adds 1 after 8000 iterations).
    pub fn set_action_delay(&mut self, steps: usize) {
        self.action_delay = steps.min(7);
    }

    /// Base position and orientation quaternion (w, x, y, z) of environment `i`.
    pub fn base_pose(&self, i: usize) -> ([f64; 3], [f64; 4]) {
        let r = self.scene.model.layout.root_qpos;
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
        let (r, d) = (
            self.scene.model.layout.root_qpos,
            self.scene.model.layout.root_dof,
        );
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

    /// Waypoints environment `i` has reached in its episode (the start
    /// excluded; a waypoint reached after its segment's time limit counts).
    pub fn goals_reached(&self, i: usize) -> usize {
        self.envs[i].goal_idx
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
            ..shared(&self.scene, self.global_step, self.action_delay)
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
    /// `tasks`. A training run restarts once, before its first iteration
    /// (its checkpoints keep [`VecEnv::snapshot`]); a distillation at every
    /// checkpoint, so that a resumed run continues exactly.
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
            ..shared(&self.scene, self.global_step, self.action_delay)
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
                e.task
                    .check_on(&self.scene.map)
                    .map_err(|reason| SimError::Task {
                        id: e.task.id,
                        env: i,
                        reason,
                    })?;
            }
        }
        Ok(())
    }

    fn reset_and_observe(&mut self) {
        const PARALLEL_RESETS: usize = 16;
        let sh = shared(&self.scene, self.global_step, self.action_delay);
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

/// A pool of `n` worker threads. (Pinning workers to cores was measured and
/// made 2 threads slower here: the calling thread's sequential work then
/// competes with a pinned worker.)
pub fn worker_pool(n: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| SimError::Shape(format!("cannot start {n} threads: {e}")))
}
