//! Task sources of a training run. Each is a [`TaskSource`] for the
//! environments plus what the runner needs from it: a seed at every restart
//! (so that a resumed run draws the same tasks), the labels of every step, a
//! hook at the end of each iteration (where a curriculum updates), and its
//! state in checkpoints.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_sim::{EpisodeInfo, SegmentOutcome, SimError, Task, TaskSource};
use tacl_tasks::{RandomFeasibleSampler, Trajectory};

use crate::error::Result;

/// A task source the runner can drive.
pub trait TrainingTasks: TaskSource {
    /// Method name, as in `--method`.
    fn name(&self) -> &'static str;
    /// Reseeds every draw; called at every restart (each checkpoint).
    fn reseed(&mut self, seed: u64);
    /// Sees the labels and finished episodes of one environment step.
    fn observe(&mut self, _segments: &[SegmentOutcome], _episodes: &[EpisodeInfo]) {}
    /// Called after each iteration's update, with the iteration just done
    /// (counting from 1); returns what to log, if anything happened.
    fn end_iteration(&mut self, _iteration: u64) -> Result<Option<serde_json::Value>> {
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
}

/// Copies `t` into the environment's reusable task.
pub fn fill_task(task: &mut Task, t: &Trajectory) {
    task.id = t.id;
    task.level = t.level;
    task.waypoints_m.clear();
    task.waypoints_m.extend_from_slice(&t.waypoints_m);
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
    fn next_task(&mut self, env: usize, task: &mut Task) -> tacl_sim::Result<()> {
        let t = self
            .sampler
            .sample(&mut self.rng)
            .map_err(|e| SimError::Task {
                id: 0,
                env,
                reason: e.to_string(),
            })?;
        fill_task(task, &t);
        Ok(())
    }
}

impl TrainingTasks for RandomFeasibleTasks {
    fn name(&self) -> &'static str {
        "randst"
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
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
}

impl TaskSource for FileTasks {
    fn next_task(&mut self, _env: usize, task: &mut Task) -> tacl_sim::Result<()> {
        let k = self.rng.random_range(0..self.trajectories.len());
        fill_task(task, &self.trajectories[k]);
        Ok(())
    }
}

impl TrainingTasks for FileTasks {
    fn name(&self) -> &'static str {
        "file"
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }
}
