//! The curriculum's files, each one serde type: the update records of a run
//! (`curriculum/update_NNNN.json`, update 0 the start set) and the loop's
//! state in a checkpoint (`tasks/tacl_state.json` beside the evaluator's
//! weights). The trainer writes them and the evaluation and the report read
//! them, all through these types.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tacl_descriptors::SegmentRef;
use tacl_tasks::Trajectory;

use crate::sampler::SamplerStats;
use crate::{CurriculumError, Result};

/// The loop's state file inside a checkpoint's `tasks/` folder.
pub const STATE_FILE: &str = "tacl_state.json";

/// The folder of a run's update records.
pub const UPDATES_DIR: &str = "curriculum";

/// What started an update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Trigger {
    /// Not an update: the start set, before any evaluator (record 0).
    #[default]
    Start,
    /// The mean waypoint completion reached `kappa_wp`.
    Completion,
    /// `update_every_iterations` passed.
    Schedule,
}

/// What one curriculum update did (logged every update, and the `log` of
/// its record).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateLog {
    /// Updates so far, this one included (0: the start set).
    pub update: u64,
    /// Policy iteration of the update.
    pub iteration: u64,
    /// Why.
    pub trigger: Trigger,
    /// Whether the sampled task set replaced the old one (false: the
    /// evaluator's held-out accuracy was below `min_adopt_accuracy`, the old
    /// set was kept and scored by the refitted model).
    pub adopted: bool,
    /// The refit and the sampling; absent from the start set's record.
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub refit: Option<Refit>,
}

/// The figures of an update's refit and sampler run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Refit {
    /// Mean waypoint completion on curriculum tasks at the trigger.
    pub completion: f64,
    /// Balanced training labels.
    pub train_labels: usize,
    /// Evaluator accuracy on held-out labels before the refit (the previous
    /// model on new data).
    pub accuracy_before: Option<f64>,
    /// Accuracy after the refit.
    pub accuracy: Option<f64>,
    /// Expected calibration error on the held-out labels (10 bins).
    pub calibration_error: Option<f64>,
    /// Sampler figures (all zero when the set was kept).
    pub sampler: SamplerStats,
    /// Mean predicted difficulty of the new tasks' segments.
    pub mean_predicted_difficulty: f64,
    /// Failure rate of the recent evaluation labels (the prior of the
    /// correction).
    pub label_failure_rate: f64,
    /// Logit shift applied to the evaluator (0 without prior correction).
    pub prior_logit_shift: f32,
    /// Seconds of the whole update.
    pub seconds: f64,
}

/// One update of a run: its log, the task set it left and the predicted
/// difficulty of every segment of that set (none for the start set).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateRecord {
    /// What the update did.
    pub log: UpdateLog,
    /// The task set after the update.
    pub trajectories: Vec<Trajectory>,
    /// Predicted difficulty per segment of each trajectory.
    pub difficulties: Vec<Vec<f32>>,
}

impl UpdateRecord {
    /// The start set: update 0, before any evaluator scored it.
    pub fn start(tasks: &[Trajectory]) -> Self {
        Self {
            log: UpdateLog {
                adopted: true,
                ..Default::default()
            },
            trajectories: tasks.to_vec(),
            difficulties: Vec::new(),
        }
    }

    /// The refit of an update made by the loop (the start set has none).
    pub fn refit(&self) -> Option<&Refit> {
        self.log.refit.as_ref()
    }

    /// The record's file in a run folder.
    pub fn path(run_dir: &Path, update: u64) -> PathBuf {
        run_dir
            .join(UPDATES_DIR)
            .join(format!("update_{update:04}.json"))
    }

    /// Writes the record to [`Self::path`] atomically. The JSON goes through
    /// a `serde_json::Value`, so keys are sorted and numbers widened to f64,
    /// as these files have always been written.
    pub fn write(&self, run_dir: &Path) -> Result<PathBuf> {
        let path = Self::path(run_dir, self.log.update);
        let dir = run_dir.join(UPDATES_DIR);
        std::fs::create_dir_all(&dir).map_err(|e| file_err(&dir, e))?;
        let text = serde_json::to_value(self)
            .map_err(|e| file_err(&path, e))?
            .to_string();
        tacl_terrain::io::write_bytes_atomic(&path, text.as_bytes())?;
        Ok(path)
    }

    /// Every record of the run in `run_dir`, in update order; files that are
    /// not records are skipped.
    pub fn read_all(run_dir: &Path) -> Vec<Self> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(run_dir.join(UPDATES_DIR))
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        files
            .iter()
            .filter_map(|p| std::fs::read_to_string(p).ok())
            .filter_map(|t| serde_json::from_str(&t).ok())
            .collect()
    }
}

/// The state of the loop that a checkpoint keeps (the model weights go
/// beside it, see `Tacl::save`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TaclState {
    /// The current task set.
    pub tasks: Vec<Trajectory>,
    /// Labels: (segment, failed), oldest first.
    pub labels: Vec<(SegmentRef, bool)>,
    /// Iteration of the last update.
    pub last_update: u64,
    /// Updates so far.
    pub updates: u64,
    /// Whether a model has been fitted.
    pub fitted: bool,
    /// Recent completions on curriculum tasks.
    pub completions: Vec<f32>,
    /// Logit shift of the prior correction at the last update.
    #[serde(default)]
    pub prior_logit_shift: f32,
    /// The success queue, oldest first. Empty in checkpoints written before
    /// 2026-12-15, which rebuilt the queues from `labels`: that lost the
    /// failures older than the label window, so a resumed run fitted its next
    /// evaluator on other labels than an uninterrupted one.
    #[serde(default)]
    pub success_queue: Vec<SegmentRef>,
    /// The failure queue, oldest first.
    #[serde(default)]
    pub failure_queue: Vec<SegmentRef>,
    /// Id of the next trajectory handed out.
    #[serde(default)]
    pub next_id: u64,
}

/// One rank's draws of the TACL loop between two steps (what a restart
/// would reset): saved with every checkpoint, so that a run goes on without
/// restarting its environments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaclDraws {
    /// The random stream.
    pub rng: tacl_tasks::rng_state::RngState,
    /// The seed of the last reseed.
    pub seed: u64,
    /// Id of the next trajectory handed out.
    pub next_id: u64,
    /// The trajectories handed out and not yet ended, by id.
    pub live: Vec<(u64, Trajectory)>,
}

impl TaclState {
    /// Writes [`STATE_FILE`] into a checkpoint's `tasks/` folder.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let p = dir.join(STATE_FILE);
        let body = serde_json::to_string(self).map_err(|e| checkpoint_err(&p, e))?;
        std::fs::write(&p, body).map_err(|e| checkpoint_err(&p, e))
    }

    /// Reads [`STATE_FILE`] from a checkpoint's `tasks/` folder.
    pub fn read(dir: &Path) -> Result<Self> {
        let p = dir.join(STATE_FILE);
        let text = std::fs::read_to_string(&p).map_err(|e| checkpoint_err(&p, e))?;
        serde_json::from_str(&text).map_err(|e| checkpoint_err(&p, format!("corrupt: {e}")))
    }
}

fn file_err(path: &Path, e: impl std::fmt::Display) -> CurriculumError {
    CurriculumError::File {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

pub(crate) fn checkpoint_err(path: &Path, e: impl std::fmt::Display) -> CurriculumError {
    CurriculumError::Checkpoint {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}
