//! Task sources of a training run. Each is a [`TaskSource`] for the
//! environments plus what the runner needs from it: a seed at a restart,
//! the labels of every step, a hook at the end of each iteration (where a
//! curriculum updates), and its state in checkpoints, its draws included (so
//! that a resumed run draws the same tasks).

use std::path::Path;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_curriculum::tacl::UpdateLog;
use tacl_dist::Comm;
use tacl_sim::{EpisodeInfo, SegmentOutcome, SimError, TaskSource};
use tacl_tasks::rng_state::RngState;
use tacl_tasks::{RandomFeasibleSampler, Trajectory};

use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::method::Method;
use crate::terrain::Terrain;

/// A task source the runner can drive.
pub trait TrainingTasks: TaskSource {
    /// The method it implements.
    fn method(&self) -> Method;
    /// Reseeds every draw; called at every restart of the environments.
    fn reseed(&mut self, seed: u64);
    /// Sees the labels and finished episodes of one environment step.
    fn observe(&mut self, _segments: &[SegmentOutcome], _episodes: &[EpisodeInfo]) {}
    /// Called after each iteration's update, with the iteration just done
    /// (counting from 1); returns the curriculum update made, if any.
    fn end_iteration(&mut self, _iteration: u64) -> Result<Option<UpdateLog>> {
        Ok(None)
    }
    /// Scalars to log every iteration (name, value).
    fn scalars(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// Writes the source's state into a checkpoint folder.
    fn save(&self, _dir: &Path) -> Result<()> {
        Ok(())
    }
    /// Restores the state written by [`Self::save`].
    fn load(&mut self, _dir: &Path) -> Result<()> {
        Ok(())
    }
    /// The ranks of a data-parallel run (see [`crate::dist`]): a curriculum
    /// gathers its labels on rank 0 and hands out rank 0's task set.
    fn set_comm(&mut self, _comm: Arc<dyn Comm>) {}
    /// Called on every rank before rank 0 writes a checkpoint (a source that
    /// keeps per-environment state gathers it on rank 0 here).
    fn before_checkpoint(&mut self) -> Result<()> {
        Ok(())
    }
    /// This rank's draws between two steps, what [`Self::reseed`] would
    /// reset (random stream, trajectories handed out), as the source's own
    /// serde type: checkpoints keep it for every rank, so that a run goes
    /// on without restarting its environments.
    fn draws(&self) -> Result<serde_json::Value> {
        Ok(serde_json::Value::Null)
    }
    /// Continues the draws of [`Self::draws`] (after [`Self::load`]).
    fn set_draws(&mut self, _draws: serde_json::Value) -> Result<()> {
        Ok(())
    }
}

/// A source's draws as JSON (its own serde type).
pub(crate) fn to_draws(v: &impl serde::Serialize) -> Result<serde_json::Value> {
    serde_json::to_value(v).map_err(|e| TrainError::config("tasks", e))
}

/// Reads draws written by [`to_draws`] back with their type.
pub(crate) fn from_draws<T: serde::de::DeserializeOwned>(v: serde_json::Value) -> Result<T> {
    serde_json::from_value(v).map_err(|e| TrainError::Checkpoint {
        path: "tasks draws".into(),
        reason: format!("not this task source's draws: {e}"),
    })
}

/// The draws of a source whose only draws are one stream.
pub(crate) fn rng_draws(rng: &ChaCha8Rng) -> Result<serde_json::Value> {
    to_draws(&RngState::of(rng))
}

/// Continues the stream of [`rng_draws`].
pub(crate) fn set_rng_draws(rng: &mut ChaCha8Rng, draws: serde_json::Value) -> Result<()> {
    *rng = from_draws::<RngState>(draws)?.rng();
    Ok(())
}

/// A task error of environment `env` (no trajectory id yet).
pub(crate) fn task_error(env: usize, e: impl std::fmt::Display) -> SimError {
    SimError::Task {
        id: 0,
        env,
        reason: e.to_string(),
    }
}

/// RandST: every (re)starting environment gets a new uniformly random
/// feasible trajectory.
pub struct RandomFeasibleTasks {
    /// The sampler.
    pub sampler: RandomFeasibleSampler,
    /// Its generator.
    pub rng: ChaCha8Rng,
}

impl RandomFeasibleTasks {
    /// RandST over `sampler`, seeded.
    pub fn new(sampler: RandomFeasibleSampler, seed: u64) -> Self {
        Self {
            sampler,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }
}

impl TaskSource for RandomFeasibleTasks {
    fn next_task(&mut self, env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        let t = self
            .sampler
            .sample(&mut self.rng)
            .map_err(|e| task_error(env, e))?;
        task.copy_from(&t);
        Ok(())
    }
}

impl TrainingTasks for RandomFeasibleTasks {
    fn method(&self) -> Method {
        Method::Randst
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    fn draws(&self) -> Result<serde_json::Value> {
        rng_draws(&self.rng)
    }

    fn set_draws(&mut self, draws: serde_json::Value) -> Result<()> {
        set_rng_draws(&mut self.rng, draws)
    }
}

/// The trajectories of a file, each start drawing one uniformly at random.
pub struct FileTasks {
    trajectories: Vec<Trajectory>,
    rng: ChaCha8Rng,
}

impl FileTasks {
    /// A source over `trajectories` (not empty), seeded.
    pub fn new(trajectories: Vec<Trajectory>, seed: u64) -> Self {
        assert!(!trajectories.is_empty(), "FileTasks needs trajectories");
        Self {
            trajectories,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The source of `cfg`: `tasks.file`, or the map folder's
    /// trajectories.json, each trajectory checked against the map.
    pub fn from_config(cfg: &TrainConfig, terrain: &Terrain) -> Result<Self> {
        let file = cfg
            .tasks
            .file
            .clone()
            .or_else(|| terrain.dir.as_ref().map(|d| d.join("trajectories.json")))
            .expect("validated: a file or a map folder");
        let t = tacl_tasks::io::load(&file)?;
        if t.is_empty() {
            return Err(TrainError::io(&file, "no trajectories in the file"));
        }
        for (i, tr) in t.iter().enumerate() {
            tr.check_on(&terrain.map).map_err(|reason| {
                let e = SimError::Task {
                    id: tr.id,
                    env: 0,
                    reason,
                };
                TrainError::io(&file, format!("trajectory {i}: {e}"))
            })?;
        }
        Ok(Self::new(t, cfg.seed))
    }
}

impl TaskSource for FileTasks {
    fn next_task(&mut self, _env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        let k = self.rng.random_range(0..self.trajectories.len());
        task.copy_from(&self.trajectories[k]);
        Ok(())
    }
}

impl TrainingTasks for FileTasks {
    fn method(&self) -> Method {
        Method::File
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    fn draws(&self) -> Result<serde_json::Value> {
        rng_draws(&self.rng)
    }

    fn set_draws(&mut self, draws: serde_json::Value) -> Result<()> {
        set_rng_draws(&mut self.rng, draws)
    }
}
