//! Checkpoints: one folder per checkpoint, `checkpoints/ckpt_<iteration>/`,
//! holding the policy weights (`policy.safetensors`), the optimiser state
//! (`optimizer.safetensors`), the task source's state (`tasks/`) and the
//! runner's counters (`state.json`, written last). A checkpoint is written
//! into a `.partial-*` folder, synced, and renamed into place, and an old one
//! is renamed to `.deleting-*` before it is removed, so a run killed at any
//! moment keeps every other checkpoint whole and leaves no half folder under
//! a checkpoint's name.
//!
//! Checkpoints at multiples of `runner.save_interval` are *resume points*:
//! the environments restart there, so the run continues from one exactly. A
//! checkpoint written where a budget stopped the run off the interval is for
//! evaluation and export; a resume continues from the resume point before it
//! and recomputes the iterations in between, which gives the uninterrupted
//! run's results exactly.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::core::folder::RunLayout;
use crate::error::{Result, TrainError};

/// The runner's counters at a checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunnerState {
    /// Iterations done; the next one to run.
    pub iteration: u64,
    /// Environment steps so far (all environments).
    pub env_steps: u64,
    /// Training wall time so far, s.
    pub wall_s: f64,
    /// The episode statistics window of the logs.
    pub episodes: Vec<crate::metrics::EpisodeStat>,
    /// Method of the run.
    pub method: crate::method::Method,
}

impl RunnerState {
    /// The counters, for the logs.
    pub fn progress(&self) -> crate::metrics::Progress {
        crate::metrics::Progress {
            iteration: self.iteration,
            env_steps: self.env_steps,
            wall_s: self.wall_s,
            method: self.method,
        }
    }
}

/// The `checkpoints/` folder of a run.
#[derive(Clone, Debug)]
pub struct Checkpoints {
    dir: PathBuf,
    /// The test fault of [`crate::faults::Faults::abort_during_prune`].
    abort_during_prune: bool,
}

/// Name of the folder of the checkpoint after `iteration` iterations.
pub fn folder_name(iteration: u64) -> String {
    format!("ckpt_{iteration:08}")
}

fn sync_dir(p: &Path) {
    // Best effort: a folder's entries are durable once the folder is synced.
    if let Ok(f) = fs::File::open(p) {
        let _ = f.sync_all();
    }
}

impl Checkpoints {
    /// The checkpoints of the run in `run_dir`.
    pub fn new(run_dir: &Path) -> Self {
        Self {
            dir: run_dir.join(crate::core::folder::RunLayout::CHECKPOINTS),
            abort_during_prune: false,
        }
    }

    /// The same, injecting `faults`' pruning fault (a run's writer).
    pub fn with_faults(self, faults: &crate::faults::Faults) -> Self {
        Self {
            abort_during_prune: faults.abort_during_prune,
            ..self
        }
    }

    /// The folder itself.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Complete checkpoints, oldest first: (iteration, folder).
    pub fn list(&self) -> Vec<(u64, PathBuf)> {
        let Ok(rd) = fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        let mut v: Vec<(u64, PathBuf)> = rd
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                let it = name.strip_prefix("ckpt_")?.parse().ok()?;
                let p = e.path();
                p.join(crate::core::folder::RunLayout::STATE)
                    .is_file()
                    .then_some((it, p))
            })
            .collect();
        v.sort();
        v
    }

    /// The newest complete checkpoint.
    pub fn latest(&self) -> Option<(u64, PathBuf)> {
        self.list().pop()
    }

    /// Complete checkpoints a run resumes from exactly, newest first: those
    /// that keep the environments' state ([`RunLayout::ENV_STATE`]), and
    /// those at multiples of `save_interval`, where a run that does not keep
    /// it restarts its environments.
    pub fn resume_points(&self, save_interval: u64) -> Vec<(u64, PathBuf)> {
        let mut v: Vec<_> = self
            .list()
            .into_iter()
            .filter(|(i, d)| {
                i.is_multiple_of(save_interval.max(1)) || d.join(RunLayout::ENV_STATE).is_dir()
            })
            .collect();
        v.reverse();
        v
    }

    /// The checkpoint after exactly `iteration` iterations.
    pub fn at(&self, iteration: u64) -> Result<PathBuf> {
        self.list()
            .into_iter()
            .find(|(i, _)| *i == iteration)
            .map(|(_, p)| p)
            .ok_or_else(|| TrainError::Checkpoint {
                path: self.dir.join(folder_name(iteration)),
                reason: format!(
                    "no complete checkpoint after {iteration} iterations (have: {:?})",
                    self.list().iter().map(|c| c.0).collect::<Vec<_>>()
                ),
            })
    }

    /// Writes a checkpoint: `fill` writes the files into the staging folder
    /// it is given; then `state.json`, a sync and the rename. Old checkpoints
    /// beyond `keep` (0: keep all) are removed afterwards, except the newest
    /// resume point (a multiple of `save_interval`).
    pub fn write(
        &self,
        state: &RunnerState,
        keep: usize,
        save_interval: u64,
        fill: impl FnOnce(&Path) -> Result<()>,
    ) -> Result<PathBuf> {
        fs::create_dir_all(&self.dir).map_err(|e| TrainError::io(&self.dir, e))?;
        let name = folder_name(state.iteration);
        let staging = self.dir.join(format!(".partial-{name}"));
        if staging.exists() {
            fs::remove_dir_all(&staging).map_err(|e| TrainError::io(&staging, e))?;
        }
        fs::create_dir_all(&staging).map_err(|e| TrainError::io(&staging, e))?;
        fill(&staging)?;
        let state_path = staging.join(crate::core::folder::RunLayout::STATE);
        let json = serde_json::to_vec_pretty(state).map_err(|e| TrainError::io(&state_path, e))?;
        fs::write(&state_path, json).map_err(|e| TrainError::io(&state_path, e))?;
        for e in fs::read_dir(&staging).map_err(|e| TrainError::io(&staging, e))? {
            let p = e.map_err(|e| TrainError::io(&staging, e))?.path();
            if p.is_file()
                && let Ok(f) = fs::File::open(&p)
            {
                let _ = f.sync_all();
            }
        }
        sync_dir(&staging);
        let final_path = self.dir.join(&name);
        if final_path.exists() {
            // Only after a resume that re-ran past an older checkpoint; the
            // rename below needs the name free.
            fs::remove_dir_all(&final_path).map_err(|e| TrainError::io(&final_path, e))?;
        }
        fs::rename(&staging, &final_path).map_err(|e| TrainError::io(&final_path, e))?;
        sync_dir(&self.dir);
        self.prune(keep, save_interval);
        Ok(final_path)
    }

    /// Removes what a killed run left (`.deleting-*` folders, checkpoint
    /// folders without `state.json` from older versions' pruning) and the
    /// checkpoints beyond the newest `keep`, sparing the newest resume point.
    /// Each goes by a rename to `.deleting-*` first: a kill part-way leaves
    /// nothing under a checkpoint's name. Best effort: a folder that cannot
    /// be removed is tried again at the next checkpoint.
    pub fn prune(&self, keep: usize, save_interval: u64) {
        let Ok(rd) = fs::read_dir(&self.dir) else {
            return;
        };
        for e in rd.filter_map(|e| e.ok()) {
            let name = e.file_name().to_string_lossy().into_owned();
            let p = e.path();
            if name.starts_with(".deleting-") {
                let _ = fs::remove_dir_all(&p);
            } else if name.starts_with("ckpt_")
                && p.is_dir()
                && !p.join(crate::core::folder::RunLayout::STATE).is_file()
            {
                self.remove(&p, &name);
            }
        }
        if keep == 0 {
            return;
        }
        let all = self.list();
        let spared = self.resume_points(save_interval).first().map(|c| c.0);
        for (it, p) in all.iter().take(all.len().saturating_sub(keep)) {
            if Some(*it) != spared {
                self.remove(p, &folder_name(*it));
            }
        }
    }

    fn remove(&self, p: &Path, name: &str) {
        let doomed = self.dir.join(format!(".deleting-{name}"));
        if fs::rename(p, &doomed).is_ok() {
            sync_dir(&self.dir);
            if self.abort_during_prune {
                // Test hook: die like a killed process, between the rename
                // and the removal.
                std::process::abort();
            }
            let _ = fs::remove_dir_all(&doomed);
        }
    }

    /// The newest resume point (a multiple of `save_interval`) that `load`
    /// loads (it reads the folder into the caller's learner and task source;
    /// the counters come from `state.json` first), with its iteration and
    /// folder; `None` when there is none. A checkpoint that does not load is
    /// named in a warning and the one before it is tried; when none loads,
    /// the error names every one.
    pub fn load_resume_point(
        &self,
        save_interval: u64,
        mut load: impl FnMut(&Path) -> Result<()>,
    ) -> Result<Option<(u64, PathBuf, RunnerState)>> {
        let mut bad = Vec::new();
        for (it, dir) in self.resume_points(save_interval) {
            match Self::read_state(&dir).and_then(|s| load(&dir).map(|()| s)) {
                Ok(state) => return Ok(Some((it, dir, state))),
                Err(e) => {
                    eprintln!(
                        "warning: checkpoint {} does not load ({e}); trying the one before it",
                        dir.display()
                    );
                    bad.push((dir, e.to_string()));
                }
            }
        }
        if bad.is_empty() {
            return Ok(None);
        }
        Err(TrainError::Checkpoint {
            path: self.dir.clone(),
            reason: format!(
                "no checkpoint to resume from loads ({}); start a new run in another folder",
                describe(&bad)
            ),
        })
    }

    /// Reads the counters of the checkpoint in `dir`.
    pub fn read_state(dir: &Path) -> Result<RunnerState> {
        let p = dir.join(crate::core::folder::RunLayout::STATE);
        let text = fs::read_to_string(&p).map_err(|e| TrainError::Checkpoint {
            path: p.clone(),
            reason: e.to_string(),
        })?;
        serde_json::from_str(&text).map_err(|e| TrainError::Checkpoint {
            path: p,
            reason: format!("corrupt: {e}"),
        })
    }
}

/// `path (reason); ...` of checkpoints that are not whole.
pub fn describe(bad: &[(PathBuf, String)]) -> String {
    bad.iter()
        .map(|(p, r)| format!("{}: {r}", p.display()))
        .collect::<Vec<_>>()
        .join("; ")
}
