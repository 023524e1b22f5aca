//! The run folder of every run kind: its layout (one owner of the file
//! names), its kind (read from the folder itself), and the start or resume
//! that prepares it. A new run needs a folder without a run in it and gets
//! its effective configuration; a resume reads the configuration the run
//! was started with, letting only the stopping rules and the display change.

use std::path::{Path, PathBuf};

use crate::core::settings::{Runner, RunnerKind};
use crate::error::{Result, TrainError};

/// What a run folder trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunKind {
    /// PPO on the teacher's observation (`tacl train`).
    Training,
    /// DAgger of a depth student from a teacher (`tacl distill`).
    Distillation,
}

impl RunKind {
    /// The kind of the run in `dir`; `None` when it holds no run.
    pub fn of(dir: &Path) -> Option<Self> {
        let l = RunLayout::new(dir);
        if l.config(Self::Distillation).is_file() {
            Some(Self::Distillation)
        } else if l.config(Self::Training).is_file() {
            Some(Self::Training)
        } else {
            None
        }
    }

    /// Whether `dir` holds a distillation.
    pub fn is_distillation(dir: &Path) -> bool {
        Self::of(dir) == Some(Self::Distillation)
    }

    /// The effective configuration's file name.
    pub fn config_file(self) -> &'static str {
        match self {
            Self::Training => RunLayout::TRAIN_CONFIG,
            Self::Distillation => RunLayout::DISTILL_CONFIG,
        }
    }

    /// The trained network's weights in a checkpoint.
    pub fn weights_file(self) -> &'static str {
        match self {
            Self::Training => RunLayout::POLICY,
            Self::Distillation => RunLayout::STUDENT,
        }
    }

    /// `training run` or `distillation`, for messages.
    pub fn noun(self) -> &'static str {
        match self {
            Self::Training => "run",
            Self::Distillation => "distillation",
        }
    }
}

/// The file names of a run folder:
///
/// ```text
/// config.toml | distill.toml     the effective configuration
/// metrics.jsonl, tb/             one line and one event per iteration
/// robot.xml, initial-policy.safetensors   a training run's own copies
/// teacher/                       a distillation's copy of its teacher run
/// checkpoints/ckpt_<iteration>/  policy.safetensors | student.safetensors,
///                                optimizer.safetensors, tasks/, env/,
///                                state.json
/// ```
#[derive(Clone, Debug)]
pub struct RunLayout {
    dir: PathBuf,
}

impl RunLayout {
    /// A training run's configuration.
    pub const TRAIN_CONFIG: &'static str = "config.toml";
    /// A distillation's configuration.
    pub const DISTILL_CONFIG: &'static str = "distill.toml";
    /// The metrics log, one JSON line per iteration.
    pub const METRICS: &'static str = "metrics.jsonl";
    /// The metrics log compressed, as committed results keep it (a resume
    /// unpacks it into [`RunLayout::METRICS`] first).
    pub const METRICS_GZ: &'static str = "metrics.jsonl.gz";
    /// The TensorBoard event files' folder.
    pub const TENSORBOARD: &'static str = "tb";
    /// The checkpoints' folder.
    pub const CHECKPOINTS: &'static str = "checkpoints";
    /// A training run's copy of its robot.
    pub const ROBOT: &'static str = "robot.xml";
    /// A training run's copy of its initial policy.
    pub const INIT_POLICY: &'static str = "initial-policy.safetensors";
    /// A distillation's copy of its teacher (a training run folder).
    pub const TEACHER: &'static str = "teacher";
    /// A training checkpoint's policy weights.
    pub const POLICY: &'static str = "policy.safetensors";
    /// A distillation checkpoint's student weights.
    pub const STUDENT: &'static str = "student.safetensors";
    /// A checkpoint's optimiser state.
    pub const OPTIMIZER: &'static str = "optimizer.safetensors";
    /// A checkpoint's task-source state folder.
    pub const TASKS: &'static str = "tasks";
    /// A training checkpoint's environment-state folder: one
    /// `rank-<r>.json.gz` per rank; a checkpoint that has it resumes as is,
    /// without restarting the environments.
    pub const ENV_STATE: &'static str = "env";
    /// A checkpoint's counters, written last.
    pub const STATE: &'static str = "state.json";

    /// The layout of the run folder `dir`.
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
        }
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The effective configuration of a run of `kind`.
    pub fn config(&self, kind: RunKind) -> PathBuf {
        self.dir.join(kind.config_file())
    }

    /// The metrics log.
    pub fn metrics(&self) -> PathBuf {
        self.dir.join(Self::METRICS)
    }

    /// The metrics log compressed.
    pub fn metrics_gz(&self) -> PathBuf {
        self.dir.join(Self::METRICS_GZ)
    }

    /// Whether the run keeps a metrics log, plain or compressed.
    pub fn has_metrics(&self) -> bool {
        self.metrics().is_file() || self.metrics_gz().is_file()
    }

    /// The metrics log's text: `metrics.jsonl`, else `metrics.jsonl.gz`.
    pub fn read_metrics(&self) -> Result<String> {
        let plain = self.metrics();
        if plain.is_file() {
            return std::fs::read_to_string(&plain).map_err(|e| TrainError::io(&plain, e));
        }
        let gz = self.metrics_gz();
        let file = std::fs::File::open(&gz).map_err(|e| {
            TrainError::io(&plain, format!("{e} (nor is there {})", Self::METRICS_GZ))
        })?;
        let mut text = String::new();
        std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(file), &mut text)
            .map_err(|e| TrainError::io(&gz, e))?;
        Ok(text)
    }

    /// Writes `metrics.jsonl.gz` from `metrics.jsonl` into the folder
    /// `dst` (a committed copy of the run).
    pub fn compress_metrics_into(&self, dst: &Path) -> Result<()> {
        use std::io::Write;
        let text = self.read_metrics()?;
        let out = RunLayout::new(dst).metrics_gz();
        let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        z.write_all(text.as_bytes())
            .map_err(|e| TrainError::io(&out, e))?;
        let bytes = z.finish().map_err(|e| TrainError::io(&out, e))?;
        tacl_terrain::io::write_bytes_atomic(&out, &bytes)?;
        Ok(())
    }

    /// The checkpoints' folder.
    pub fn checkpoints(&self) -> PathBuf {
        self.dir.join(Self::CHECKPOINTS)
    }

    /// A distillation's teacher copy.
    pub fn teacher(&self) -> PathBuf {
        self.dir.join(Self::TEACHER)
    }
}

/// A run kind's configuration file, as the shared start and resume see it.
pub trait RunFile: Clone + PartialEq + Sized {
    /// Its `[runner]` table's own fields.
    type Kind: RunnerKind;
    /// The run kind.
    const KIND: RunKind;
    /// The `[runner]` table.
    fn runner(&self) -> &Runner<Self::Kind>;
    /// The `[runner]` table, to change.
    fn runner_mut(&mut self) -> &mut Runner<Self::Kind>;
    /// Reads and validates the file `path`.
    fn load(path: &Path) -> Result<Self>;
    /// Writes this as the run folder `dir`'s effective configuration.
    fn write(&self, dir: &Path) -> Result<()>;
    /// Checks that this process can run it (before anything is written).
    fn check_start(&self, saved: Option<&Path>) -> Result<()>;
    /// What a resume with `self` given compares against the run's `run`
    /// (both normalised: paths as the files they name, records the run
    /// writes itself taken from `run`).
    fn comparable(&self, run: &Self) -> (Self, Self);
    /// A new run's start in the (created) folder `dir`: what it copies into
    /// the folder and records; returns the effective configuration.
    fn start(&self, dir: &Path) -> Result<Self>;
    /// Notes a resume gives about the run's configuration `self`.
    fn on_resume(&self, _dir: &Path) {}
}

/// Prepares the run folder `out` for a run of kind `C`: a new run needs a
/// folder without a run in it and gets its effective configuration; a
/// resume reads the configuration the run was started with (only the
/// stopping rules and the display of `cfg` may differ). Returns the
/// configuration in force.
pub fn prepare<C: RunFile>(cfg: Option<&C>, out: &Path, resume: bool) -> Result<C> {
    let saved = RunLayout::new(out).config(C::KIND);
    if let Some(c) = cfg {
        c.check_start(None)?;
    }
    if resume {
        if !saved.is_file() {
            return Err(TrainError::Checkpoint {
                path: out.to_path_buf(),
                reason: format!(
                    "no {} to resume here ({} is missing)",
                    C::KIND.noun(),
                    C::KIND.config_file()
                ),
            });
        }
        let run = C::load(&saved)?;
        run.check_start(Some(&saved))?;
        run.on_resume(out);
        let Some(c) = cfg else {
            return Ok(run);
        };
        let (mut a, mut b) = c.comparable(&run);
        *a.runner_mut() = a.runner().without_stopping_rules();
        *b.runner_mut() = b.runner().without_stopping_rules();
        if a != b {
            return Err(TrainError::Config {
                file: Some(saved),
                field: "(whole file)".into(),
                reason: "the configuration given differs from the run's beyond its stopping \
                         rules; resume without --config, or start a new run"
                    .into(),
            });
        }
        let mut merged = run.clone();
        *merged.runner_mut() = run.runner().with_stopping_rules_of(c.runner());
        return Ok(merged);
    }
    let cfg = cfg.expect("a new run needs a configuration");
    if saved.exists() {
        return Err(TrainError::io(
            out,
            format!(
                "already holds a {} ({}); pass --resume to continue it or choose another --out",
                C::KIND.noun(),
                C::KIND.config_file()
            ),
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| TrainError::io(out, e))?;
    let run = cfg.start(out)?;
    run.write(out)?;
    Ok(run)
}

/// Saves a resume's stopping rules in the run's configuration, as a start's
/// are, so that a later resume without them keeps them. Called once the
/// resume point has loaded: a refused resume leaves the run as it was.
pub fn record_resume_rules<C: RunFile>(cfg: &C, out: &Path) -> Result<()> {
    if C::load(&RunLayout::new(out).config(C::KIND))? != *cfg {
        cfg.write(out)?;
    }
    Ok(())
}

/// Undoes a start that failed: created armed for a new run, it records what
/// the folder held; dropped while still armed (an error or a panic before
/// the run's first checkpoint), it removes what the start added, the folder
/// itself when the start made it. So a corrected rerun finds the folder as
/// it was.
pub struct StartGuard {
    dir: PathBuf,
    armed: bool,
    existed: bool,
    before: std::collections::BTreeSet<std::ffi::OsString>,
}

impl StartGuard {
    /// Records `dir`; `armed` false (a resume) makes the guard do nothing.
    pub fn new(dir: &Path, armed: bool) -> Self {
        let existed = dir.exists();
        let before = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        Self {
            dir: dir.to_path_buf(),
            armed,
            existed,
            before,
        }
    }

    /// The start went through: keep everything.
    pub fn disarm(&mut self) {
        self.armed = false;
    }
}

impl Drop for StartGuard {
    fn drop(&mut self) {
        if !self.armed {
            return;
        }
        if !self.existed {
            let _ = std::fs::remove_dir_all(&self.dir);
            return;
        }
        for e in std::fs::read_dir(&self.dir).into_iter().flatten().flatten() {
            if !self.before.contains(&e.file_name()) {
                let p = e.path();
                let _ = if p.is_dir() {
                    std::fs::remove_dir_all(&p)
                } else {
                    std::fs::remove_file(&p)
                };
            }
        }
    }
}
