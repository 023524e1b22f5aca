//! The distillation's run folder: `distill.toml` (the effective
//! configuration), `teacher/` (a copy of the teacher's configuration and of
//! the one checkpoint distilled, so the run stays whole when the teacher's
//! folder moves, and `tacl eval --run <out>/teacher` evaluates the teacher
//! itself), `metrics.jsonl`, `tb/` and `checkpoints/`.

use std::fs;
use std::path::{Path, PathBuf};

use tacl_train::checkpoint::{Checkpoints, folder_name};
use tacl_train::error::{Result, TrainError};
use tacl_train::export::{LoadedRun, load_run};

use crate::config::DistillConfig;

/// The effective configuration's file name.
pub const CONFIG_FILE: &str = "distill.toml";
/// The teacher copy's folder name.
pub const TEACHER_DIR: &str = "teacher";

/// Whether `dir` holds a distillation run.
pub fn is_distill_run(dir: &Path) -> bool {
    dir.join(CONFIG_FILE).is_file()
}

/// Prepares `out`: a new run needs `cfg` with `teacher.run` set and a folder
/// without a run; it gets the teacher copy and `distill.toml`. A resume
/// reads the saved configuration; only the stopping rules and the display
/// of `cfg` may differ from it. Returns the configuration in force.
pub fn prepare(cfg: Option<&DistillConfig>, out: &Path, resume: bool) -> Result<DistillConfig> {
    let saved = out.join(CONFIG_FILE);
    if resume {
        if !saved.is_file() {
            return Err(TrainError::Checkpoint {
                path: out.to_path_buf(),
                reason: format!("no distillation to resume here ({CONFIG_FILE} is missing)"),
            });
        }
        let run = DistillConfig::load(&saved)?;
        let Some(c) = cfg else {
            return Ok(run);
        };
        let stopping = |x: &DistillConfig| {
            let mut x = x.clone();
            x.runner.max_iterations = 0;
            x.runner.max_env_steps = 0;
            x.runner.max_wall_s = 0.0;
            x.runner.progress = true;
            x.teacher = Default::default();
            x
        };
        if stopping(c) != stopping(&run) {
            return Err(TrainError::Config {
                file: Some(saved),
                field: "(whole file)".into(),
                reason: "the configuration given differs from the run's beyond its stopping \
                         rules; resume without --config, or start a new run"
                    .into(),
            });
        }
        let mut merged = run;
        merged.runner.max_iterations = c.runner.max_iterations;
        merged.runner.max_env_steps = c.runner.max_env_steps;
        merged.runner.max_wall_s = c.runner.max_wall_s;
        merged.runner.progress = c.runner.progress;
        return Ok(merged);
    }
    let cfg = cfg.expect("a new run needs a configuration");
    if saved.exists() {
        return Err(TrainError::io(
            out,
            "already holds a distillation (distill.toml); pass --resume to continue it or choose \
             another --out",
        ));
    }
    let teacher = cfg.teacher.run.clone().ok_or_else(|| {
        TrainError::config(
            "teacher.run",
            "a new distillation needs the teacher (--teacher <run>)",
        )
    })?;
    if is_distill_run(&teacher) {
        return Err(TrainError::Checkpoint {
            path: teacher,
            reason: format!(
                "is a distillation ({CONFIG_FILE}), not a training run: a teacher must be a \
                 training run (this distillation's own teacher is its `{TEACHER_DIR}/` folder)"
            ),
        });
    }
    // Loading it first checks the run and the checkpoint before anything is written.
    let loaded = load_run(&teacher, cfg.teacher.checkpoint)?;
    fs::create_dir_all(out).map_err(|e| TrainError::io(out, e))?;
    copy_teacher(&teacher, &loaded, &out.join(TEACHER_DIR))?;
    let mut run_cfg = cfg.clone();
    // Relative to the run folder, as a run's config.toml names its files:
    // a committed distillation reads back from any clone.
    run_cfg.teacher.run = Some(tacl_train::paths::relative_to(&teacher, out));
    run_cfg.teacher.checkpoint = Some(loaded.iteration);
    write_config(&run_cfg, &saved)?;
    Ok(run_cfg)
}

/// Saves a resume's stopping rules in the distillation's configuration, as a
/// start's are, so that a later resume without them goes on under these.
/// Called once the resume point has loaded: a refused resume leaves the run
/// as it was.
pub fn record_resume_rules(cfg: &DistillConfig, out: &Path) -> Result<()> {
    let saved = out.join(CONFIG_FILE);
    if DistillConfig::load(&saved)? != *cfg {
        // The teacher stays named relative to the folder, as at the start.
        let mut kept = cfg.clone();
        kept.teacher.run = kept
            .teacher
            .run
            .map(|t| tacl_train::paths::relative_to(&t, out));
        write_config(&kept, &saved)?;
    }
    Ok(())
}

/// Writes `cfg` as the distillation's effective configuration `path`.
fn write_config(cfg: &DistillConfig, path: &Path) -> Result<()> {
    let text = toml::to_string(cfg).map_err(|e| TrainError::io(path, e))?;
    tacl_terrain::io::write_bytes_atomic(
        path,
        format!("# Effective configuration of this distillation (every field, defaults included).\n{text}")
            .as_bytes(),
    )?;
    Ok(())
}

/// Copies the teacher's `config.toml`, robot file and checkpoint (without
/// its optimiser state) into `dst`, a run folder of its own.
fn copy_teacher(src: &Path, loaded: &LoadedRun, dst: &Path) -> Result<()> {
    let ckpt = dst.join("checkpoints").join(folder_name(loaded.iteration));
    fs::create_dir_all(&ckpt).map_err(|e| TrainError::io(&ckpt, e))?;
    // Rewritten, not copied: its paths are relative to its folder.
    tacl_train::run_dir::copy_config(src, dst)?;
    copy_tree(&loaded.checkpoint, &ckpt, &["optimizer.safetensors"])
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
    let dir = out.join(TEACHER_DIR);
    let latest = Checkpoints::new(&dir).latest().map(|c| c.0);
    load_run(&dir, latest)
}
