//! What an environment is asked to do: a waypoint trajectory, and where the
//! next one comes from when an episode ends.

use tacl_terrain::HeightMap;

use crate::error::{Result, SimError};

/// A waypoint trajectory `p0 .. pN` in world metres: the robot starts at `p0`
/// facing `p1` and tracks `p1 .. pN` in order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Task {
    /// Caller's id of the trajectory, reported with every label.
    pub id: u64,
    /// Waypoints, world m; at least 2.
    pub waypoints_m: Vec<[f32; 2]>,
    /// Terrain level (map-hcl tasks), which gates the `feet_edge` penalty.
    pub level: Option<u32>,
}

impl Task {
    /// Checks the trajectory against the map: at least 2 finite waypoints, all
    /// on the map.
    pub fn validate(&self, map: &HeightMap, env: usize) -> Result<()> {
        let bad = |reason: String| {
            Err(SimError::Task {
                id: self.id,
                env,
                reason,
            })
        };
        if self.waypoints_m.len() < 2 {
            return bad(format!(
                "{} waypoints; at least 2 are needed",
                self.waypoints_m.len()
            ));
        }
        for (i, p) in self.waypoints_m.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return bad(format!("waypoint {i} {p:?} is not finite"));
            }
            if !map.contains(p[0], p[1]) {
                let [ox, oy] = map.origin_m();
                let [ex, ey] = map.extent_m();
                return bad(format!(
                    "waypoint {i} ({}, {}) is off the map (x {ox}..{}, y {oy}..{})",
                    p[0],
                    p[1],
                    ox + ex,
                    oy + ey
                ));
            }
        }
        Ok(())
    }

    /// Number of goals (`N`).
    pub fn num_goals(&self) -> usize {
        self.waypoints_m.len() - 1
    }
}

/// Supplies a task whenever an environment (re)starts. Called in environment
/// order from one thread, so a seeded source gives the same tasks whatever the
/// thread count.
pub trait TaskSource {
    /// Writes the next task of environment `env` into `task` (reuse its vector).
    fn next_task(&mut self, env: usize, task: &mut Task) -> Result<()>;
}

/// Cycles through a fixed list of tasks.
#[derive(Clone, Debug)]
pub struct FixedTasks {
    tasks: Vec<Task>,
    next: usize,
}

impl FixedTasks {
    /// A source over `tasks` (not empty), handed out in order, round robin.
    pub fn new(tasks: Vec<Task>) -> Self {
        assert!(!tasks.is_empty(), "FixedTasks needs at least one task");
        Self { tasks, next: 0 }
    }
}

impl TaskSource for FixedTasks {
    fn next_task(&mut self, _env: usize, task: &mut Task) -> Result<()> {
        let t = &self.tasks[self.next % self.tasks.len()];
        self.next += 1;
        task.id = t.id;
        task.level = t.level;
        task.waypoints_m.clear();
        task.waypoints_m.extend_from_slice(&t.waypoints_m);
        Ok(())
    }
}
