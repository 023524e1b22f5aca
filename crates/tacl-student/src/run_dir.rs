//! The distillation's run folder: `distill.toml` (the effective
//! configuration), `teacher/` (a copy of the teacher's configuration and of
//! the one checkpoint distilled, so the run stays whole when the teacher's
//! folder moves, and `tacl eval --run <out>/teacher` evaluates the teacher
//! itself), `metrics.jsonl`, `tb/` and `checkpoints/`; [`DistillConfig`] as
//! the run core's [`RunFile`].

use std::fs;
use std::path::{Path, PathBuf};

use tacl_train::core::checkpoint::{Checkpoints, folder_name};
use tacl_train::core::folder::{RunFile, RunKind, RunLayout};
use tacl_train::core::settings::Runner;
use tacl_train::error::{Result, TrainError};
use tacl_train::export::{LoadedRun, load_run};

use crate::config::{DistillConfig, DistillRunnerKind};

impl RunFile for DistillConfig {
    type Kind = DistillRunnerKind;
    const KIND: RunKind = RunKind::Distillation;

    fn runner(&self) -> &Runner<DistillRunnerKind> {
        &self.runner
    }

    fn runner_mut(&mut self) -> &mut Runner<DistillRunnerKind> {
        &mut self.runner
    }

    fn load(path: &Path) -> Result<Self> {
        DistillConfig::load(path)
    }

    /// The teacher named relative to the folder: a committed distillation
    /// reads back from any clone.
    fn write(&self, dir: &Path) -> Result<()> {
        let path = RunLayout::new(dir).config(RunKind::Distillation);
        let mut kept = self.clone();
        kept.teacher.run = kept
            .teacher
            .run
            .map(|t| tacl_train::paths::relative_to(&t, dir));
        let text = toml::to_string(&kept).map_err(|e| TrainError::io(&path, e))?;
        tacl_terrain::io::write_bytes_atomic(
            &path,
            format!(
                "# Effective configuration of this distillation (every field, defaults \
                 included).\n{text}"
            )
            .as_bytes(),
        )?;
        Ok(())
    }

    fn check_start(&self, _saved: Option<&Path>) -> Result<()> {
        Ok(())
    }

    /// A resume's configuration names no teacher: the run's is in its folder.
    fn comparable(&self, run: &Self) -> (Self, Self) {
        let mut a = self.clone();
        a.teacher = run.teacher.clone();
        (a, run.clone())
    }

    fn start(&self, dir: &Path) -> Result<Self> {
        let teacher = self.teacher.run.clone().ok_or_else(|| {
            TrainError::config(
                "teacher.run",
                "a new distillation needs the teacher (--teacher <run>)",
            )
        })?;
        if RunKind::of(&teacher) == Some(RunKind::Distillation) {
            return Err(TrainError::Checkpoint {
                path: teacher,
                reason: format!(
                    "is a distillation ({}), not a training run: a teacher must be a training \
                     run (this distillation's own teacher is its `{}/` folder)",
                    RunLayout::DISTILL_CONFIG,
                    RunLayout::TEACHER
                ),
            });
        }
        // Loading it first checks the run and the checkpoint before anything is written.
        let loaded = load_run(&teacher, self.teacher.checkpoint)?;
        copy_teacher(&teacher, &loaded, &RunLayout::new(dir).teacher())?;
        let mut run = self.clone();
        run.teacher.run = Some(std::path::absolute(&teacher).unwrap_or(teacher));
        run.teacher.checkpoint = Some(loaded.iteration);
        Ok(run)
    }
}

/// Copies the teacher's `config.toml`, robot file and checkpoint (without
/// its optimiser and environment state) into `dst`, a run folder of its own.
fn copy_teacher(src: &Path, loaded: &LoadedRun, dst: &Path) -> Result<()> {
    let ckpt = RunLayout::new(dst)
        .checkpoints()
        .join(folder_name(loaded.iteration));
    fs::create_dir_all(&ckpt).map_err(|e| TrainError::io(&ckpt, e))?;
    // Rewritten, not copied: its paths are relative to its folder.
    tacl_train::run_dir::copy_config(src, dst)?;
    copy_tree(
        &loaded.checkpoint,
        &ckpt,
        &[RunLayout::OPTIMIZER, RunLayout::ENV_STATE],
    )
}

fn copy_tree(src: &Path, dst: &Path, skip: &[&str]) -> Result<()> {
    fs::create_dir_all(dst).map_err(|e| TrainError::io(dst, e))?;
    for e in fs::read_dir(src).map_err(|e| TrainError::io(src, e))? {
        let e = e.map_err(|e| TrainError::io(src, e))?;
        let name = e.file_name();
        if skip.iter().any(|s| name == *s) {
            continue;
        }
        let (from, to): (PathBuf, PathBuf) = (e.path(), dst.join(&name));
        if from.is_dir() {
            copy_tree(&from, &to, &[])?;
        } else {
            fs::copy(&from, &to).map_err(|e| TrainError::io(&from, e))?;
        }
    }
    Ok(())
}

/// The teacher of the distillation in `out`, from its copy.
pub fn load_teacher(out: &Path) -> Result<LoadedRun> {
    let dir = RunLayout::new(out).teacher();
    let latest = Checkpoints::new(&dir).latest().map(|c| c.0);
    load_run(&dir, latest)
}
