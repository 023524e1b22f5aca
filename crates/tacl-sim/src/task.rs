//! Where an environment's next trajectory comes from when an episode ends.
//! A task is a [`Trajectory`] of tacl-tasks: the robot starts at `p0` facing
//! `p1` and tracks `p1 .. pN` in order; its `level` (map-hcl lanes) gates the
//! `feet_edge` penalty.

pub use tacl_tasks::Trajectory;

use crate::error::Result;

/// Supplies a task whenever an environment (re)starts. Called in environment
/// order from one thread, so a seeded source gives the same tasks whatever the
/// thread count.
pub trait TaskSource {
    /// Writes the next task of environment `env` into `task` (reuse its vector).
    fn next_task(&mut self, env: usize, task: &mut Trajectory) -> Result<()>;
}

/// Cycles through a fixed list of tasks.
#[derive(Clone, Debug)]
pub struct FixedTasks {
    tasks: Vec<Trajectory>,
    next: usize,
}

impl FixedTasks {
    /// A source over `tasks` (not empty), handed out in order, round robin.
    pub fn new(tasks: Vec<Trajectory>) -> Self {
        assert!(!tasks.is_empty(), "FixedTasks needs at least one task");
        Self { tasks, next: 0 }
    }
}

impl TaskSource for FixedTasks {
    fn next_task(&mut self, _env: usize, task: &mut Trajectory) -> Result<()> {
        task.copy_from(&self.tasks[self.next % self.tasks.len()]);
        self.next += 1;
        Ok(())
    }
}
