//! The task source of a run: what each [`Method`] trains on.

use std::path::Path;

use crate::config::TrainConfig;
use crate::curriculum::{HclTasks, TaclTasks};
use crate::error::{Result, TrainError};
use crate::method::Method;
use crate::tasks::{FileTasks, RandomFeasibleTasks, TrainingTasks};
use crate::terrain::Terrain;

/// Builds the method's task source for `num_envs` environments (this
/// rank's share of `cfg.runner.num_envs`).
pub fn task_source(
    method: Method,
    cfg: &TrainConfig,
    terrain: &Terrain,
    num_envs: usize,
    run_dir: &Path,
) -> Result<Box<dyn TrainingTasks>> {
    Ok(match method {
        Method::Tacl | Method::TaclNoCvae => Box::new(TaclTasks::new(
            terrain.tacl(cfg, method.cvae(), num_envs)?,
            method,
            run_dir,
        )),
        Method::Hcl => {
            let lanes = terrain.hcl.as_ref().ok_or_else(|| {
                TrainError::config(
                    "tasks.source",
                    "`hcl` needs map-hcl and its trajectories.json",
                )
            })?;
            Box::new(HclTasks::new(
                lanes,
                num_envs,
                cfg.env.episode.episode_length_s as f32,
                cfg.seed,
            )?)
        }
        Method::File => Box::new(FileTasks::from_config(cfg, terrain)?),
        Method::Randst => Box::new(RandomFeasibleTasks::new(
            terrain.random_feasible(cfg)?,
            cfg.seed,
        )),
    })
}
