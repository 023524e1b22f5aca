//! A run's environments and task source without its learner: what the Python
//! package and `tacl rollout` drive, built and restarted exactly as the
//! runner does at its first iteration, so that the same configuration and
//! seed give the same observations from Rust, from the command line and from
//! Python.

use std::path::Path;

use tacl_sim::VecEnv;

use crate::config::TrainConfig;
use crate::error::Result;
use crate::seeds::{self, derive_seed};
use crate::sources::task_source;
use crate::tasks::TrainingTasks;
use crate::terrain::{Terrain, load_terrain};

/// Environments, terrain and the configured task source of one run.
pub struct Environment {
    /// The configuration in force.
    pub cfg: TrainConfig,
    /// The map and its layers.
    pub terrain: Terrain,
    /// The environments (`cfg.runner.num_envs`, or one rank's share) on
    /// `cfg.runner.num_threads` threads.
    pub env: VecEnv,
    /// The task source of `cfg.tasks.source`.
    pub tasks: Box<dyn TrainingTasks>,
}

impl Environment {
    /// Builds everything `cfg` names, `cfg.runner.num_envs` environments
    /// in one process; a curriculum writes its records into `run_dir`. The
    /// environments start on their first tasks.
    pub fn new(cfg: TrainConfig, run_dir: &Path) -> Result<Self> {
        cfg.validate()?;
        let (n, threads) = (cfg.runner.num_envs, cfg.runner.num_threads);
        let (terrain, env) = Self::parts(&cfg, n, threads, cfg.seed)?;
        let tasks = task_source(cfg.tasks.source, &cfg, &terrain, n, run_dir)?;
        let mut e = Self::assemble(cfg, terrain, env, tasks);
        e.restart(0)?;
        Ok(e)
    }

    /// The terrain and `num_envs` environments of `cfg` on `num_threads`
    /// threads (one rank's share of `runner.num_envs` in a run of several;
    /// a distillation's own sizes), seeded with `seed`, not yet restarted
    /// on tasks.
    pub fn parts(
        cfg: &TrainConfig,
        num_envs: usize,
        num_threads: usize,
        seed: u64,
    ) -> Result<(Terrain, VecEnv)> {
        let terrain = load_terrain(cfg)?;
        let robot = cfg.robot_spec()?;
        let env = VecEnv::new(
            cfg.effective_env(),
            &robot,
            terrain.map.clone(),
            num_envs,
            num_threads,
            seed,
        )?;
        Ok((terrain, env))
    }

    /// The environment of [`Environment::parts`] and a task source.
    pub fn assemble(
        cfg: TrainConfig,
        terrain: Terrain,
        env: VecEnv,
        tasks: Box<dyn TrainingTasks>,
    ) -> Self {
        Self {
            cfg,
            terrain,
            env,
            tasks,
        }
    }

    /// Restarts every environment with the seeds the runner uses at
    /// `iteration` (a run restarts at 0; runs begun before checkpoints kept
    /// the environments' state, also at every save interval).
    pub fn restart(&mut self, iteration: u64) -> Result<()> {
        let seed = self.cfg.seed;
        self.tasks
            .reseed(derive_seed(seed, seeds::TASKS, iteration));
        self.env.restart(
            derive_seed(seed, seeds::ENV, iteration),
            self.tasks.as_mut(),
        )?;
        Ok(())
    }

    /// One policy step: `actions` is `num_envs x 12`, row-major. The task
    /// source sees the step's labels and finished episodes.
    pub fn step(&mut self, actions: &[f32]) -> Result<()> {
        self.env.step(actions, self.tasks.as_mut())?;
        self.tasks
            .observe(self.env.segment_outcomes(), self.env.finished_episodes());
        Ok(())
    }
}
