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
    /// `cfg.runner.num_envs` environments on `cfg.runner.num_threads` threads.
    pub env: VecEnv,
    /// The task source of `cfg.tasks.source`.
    pub tasks: Box<dyn TrainingTasks>,
}

impl Environment {
    /// Builds everything `cfg` names; a curriculum writes its records into
    /// `run_dir`. The environments start on their first tasks.
    pub fn new(cfg: TrainConfig, run_dir: &Path) -> Result<Self> {
        cfg.validate()?;
        let terrain = load_terrain(&cfg)?;
        let robot = cfg.robot_spec()?;
        let env = VecEnv::new(
            cfg.effective_env(),
            &robot,
            terrain.map.clone(),
            cfg.runner.num_envs,
            cfg.runner.num_threads,
            cfg.seed,
        )?;
        let tasks = task_source(cfg.tasks.source, &cfg, &terrain, run_dir)?;
        let mut e = Self {
            cfg,
            terrain,
            env,
            tasks,
        };
        e.restart(0)?;
        Ok(e)
    }

    /// Restarts every environment with the seeds the runner uses at
    /// `iteration` (it restarts at 0 and at every checkpoint).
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
