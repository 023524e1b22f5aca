//! The loop on several ranks of a data-parallel run: every rank hands out
//! tasks and labels its own evaluation rollouts; at the end of each
//! iteration rank 0 collects the others' new labels and completions
//! ([`RankLabels`]), updates as one curriculum, and every rank adopts rank
//! 0's task set ([`TaskSet`]). Trajectory ids stay each rank's own, so the
//! ranks' labels are resolved to segments before they travel.

use serde::{Deserialize, Serialize};
use tacl_descriptors::SegmentRef;
use tacl_tasks::Trajectory;

use super::Tacl;

/// A rank's labels and curriculum-task completions since rank 0 last
/// collected them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RankLabels {
    /// Segments and whether they failed, in the order they were labelled.
    pub labels: Vec<(SegmentRef, bool)>,
    /// Waypoint completions of finished curriculum-task episodes.
    pub completions: Vec<f32>,
}

/// Rank 0's task set and update counters, which every rank adopts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskSet {
    /// The trajectories curriculum environments draw from.
    pub tasks: Vec<Trajectory>,
    /// Updates so far.
    pub updates: u64,
    /// Iteration of the last update.
    pub last_update: u64,
}

impl Tacl {
    /// Keeps (or stops keeping) what this rank labels for
    /// [`Self::take_rank_labels`].
    pub fn keep_rank_labels(&mut self, on: bool) {
        self.outbox = on.then(RankLabels::default);
    }

    /// What this rank labelled since the last call.
    pub fn take_rank_labels(&mut self) -> RankLabels {
        self.outbox.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// Another rank's labels, counted as this loop's own (rank 0).
    pub fn add_rank_labels(&mut self, r: RankLabels) {
        let keep = self.outbox.take();
        for (s, failed) in r.labels {
            self.push_label(s, failed);
        }
        for c in r.completions {
            self.push_completion(c);
        }
        self.outbox = keep;
    }

    /// The task set to hand the other ranks.
    pub fn task_set(&self) -> TaskSet {
        TaskSet {
            tasks: self.tasks.clone(),
            updates: self.updates,
            last_update: self.last_update,
        }
    }

    /// Adopts rank 0's task set (a rank other than 0, after each update).
    pub fn adopt_task_set(&mut self, t: TaskSet) {
        self.tasks = t.tasks;
        self.updates = t.updates;
        self.last_update = t.last_update;
        self.completions.clear();
    }
}
