//! Where the parts of an experiment live: `runs/<run>/`,
//! `evals/<run>/<protocol>-<iteration>.json`, `figures/`, and reading them
//! back.

use std::path::PathBuf;

use tacl_eval::{EvalReport, Protocol};
use tacl_train::core::checkpoint::{Checkpoints, RunnerState};

/// Where the parts of an experiment live.
#[derive(Clone, Debug)]
pub struct Layout {
    /// The experiment folder.
    pub root: PathBuf,
}

impl Layout {
    /// The run folder of `run`.
    pub fn run_dir(&self, run: &str) -> PathBuf {
        self.root.join("runs").join(run)
    }
    /// The evaluation file of a run's checkpoint.
    pub fn eval_file(&self, run: &str, protocol: Protocol, iteration: u64) -> PathBuf {
        self.root
            .join("evals")
            .join(run)
            .join(format!("{}-{iteration:08}.json", protocol.name()))
    }
    /// Figures.
    pub fn figures(&self) -> PathBuf {
        self.root.join("figures")
    }

    /// The counters of a run's newest checkpoint.
    pub fn last_state(&self, run: &str) -> Option<RunnerState> {
        Checkpoints::new(&self.run_dir(run))
            .latest()
            .and_then(|(_, d)| Checkpoints::read_state(&d).ok())
    }

    /// Whether a run has used its budget of `env_steps`.
    pub fn finished(&self, run: &str, env_steps: u64) -> bool {
        self.last_state(run)
            .is_some_and(|s| s.env_steps >= env_steps)
    }
}

/// Reads every evaluation of a run for `protocol`, by iteration.
pub fn read_evals(layout: &Layout, run: &str, protocol: Protocol) -> Vec<EvalReport> {
    let dir = layout.root.join("evals").join(run);
    let mut v: Vec<EvalReport> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(&format!("{}-", protocol.name()))
        })
        .filter_map(|e| std::fs::read_to_string(e.path()).ok())
        .filter_map(|t| serde_json::from_str::<EvalReport>(&t).ok())
        .collect();
    v.sort_by_key(|r| r.iteration);
    v
}
