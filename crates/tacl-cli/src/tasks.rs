//! Adapters from the tasks crate to the simulator's `TaskSource`.

use rand_chacha::ChaCha8Rng;
use tacl_sim::{SimError, Task, TaskSource};
use tacl_tasks::RandomFeasibleSampler;

/// Hands every (re)starting environment a new uniformly random feasible
/// trajectory (RandST).
pub struct RandomFeasibleTasks<'a> {
    /// The sampler.
    pub sampler: RandomFeasibleSampler<'a>,
    /// Its generator.
    pub rng: ChaCha8Rng,
}

impl TaskSource for RandomFeasibleTasks<'_> {
    fn next_task(&mut self, env: usize, task: &mut Task) -> tacl_sim::Result<()> {
        let t = self
            .sampler
            .sample(&mut self.rng)
            .map_err(|e| SimError::Task {
                id: 0,
                env,
                reason: e.to_string(),
            })?;
        task.id = t.id;
        task.level = t.level;
        task.waypoints_m.clear();
        task.waypoints_m.extend_from_slice(&t.waypoints_m);
        Ok(())
    }
}
