//! The run folder: a new run needs a folder without a run in it and gets
//! its effective `config.toml`; a resume reads the configuration the run was
//! started with, letting only the stopping rules and the display change.

use std::path::{Path, PathBuf};

use crate::config::{RUN_INIT_POLICY_FILE, RUN_ROBOT_FILE, TrainConfig};
use crate::error::{Result, TrainError};

/// Prepares the run folder: a new run needs a folder without a run in it,
/// and gets the effective configuration; a resume reads the configuration
/// the run was started with. Returns the configuration to use.
pub fn prepare_run_dir(cfg: Option<&TrainConfig>, out: &Path, resume: bool) -> Result<TrainConfig> {
    let saved = out.join("config.toml");
    if resume {
        if !saved.is_file() {
            return Err(TrainError::Checkpoint {
                path: out.to_path_buf(),
                reason: "no run to resume here (config.toml is missing)".into(),
            });
        }
        let run_cfg = TrainConfig::load(&saved)?;
        if let Some(c) = cfg {
            // Paths compare as the files they name (`out/../x` is `x`).
            let mut a = c.with_canonical_paths();
            let mut b = run_cfg.with_canonical_paths();
            // Only the stopping rules and the display may change on a resume.
            a.runner.max_iterations = 0;
            b.runner.max_iterations = 0;
            a.runner.max_wall_s = 0.0;
            b.runner.max_wall_s = 0.0;
            a.runner.max_env_steps = 0;
            b.runner.max_env_steps = 0;
            a.runner.progress = b.runner.progress;
            // The robot and the initial policy are the run's copies: the
            // same when the files given hold the same bytes.
            if same_bytes(&a.robot.mjcf, &b.robot.mjcf) {
                a.robot = b.robot.clone();
            }
            if same_bytes(&a.runner.init_policy, &b.runner.init_policy) {
                a.runner.init_policy = b.runner.init_policy.clone();
            }
            if a != b {
                return Err(TrainError::Config {
                    file: Some(saved),
                    field: "(whole file)".into(),
                    reason: "the configuration given differs from the run's beyond its stopping \
                             rules; resume without --config, or start a new run"
                        .into(),
                });
            }
            let mut merged = run_cfg;
            merged.runner.max_iterations = c.runner.max_iterations;
            merged.runner.max_wall_s = c.runner.max_wall_s;
            merged.runner.max_env_steps = c.runner.max_env_steps;
            merged.runner.progress = c.runner.progress;
            return Ok(merged);
        }
        return Ok(run_cfg);
    }
    let cfg = cfg.expect("a new run needs a configuration");
    if saved.exists() {
        return Err(TrainError::io(
            out,
            "already holds a run (config.toml); pass --resume to continue it or choose another --out",
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| TrainError::io(out, e))?;
    let mut run_cfg = cfg.clone();
    keep_own_files(&mut run_cfg, out)?;
    write_config(&run_cfg, out)?;
    Ok(run_cfg)
}

/// Writes `cfg` as `dir`'s `config.toml`, its paths relative to `dir`: a run
/// folder committed inside a repository names the same files from any clone.
pub fn write_config(cfg: &TrainConfig, dir: &Path) -> Result<()> {
    let saved = dir.join("config.toml");
    let text =
        toml::to_string(&cfg.with_paths_relative_to(dir)).map_err(|e| TrainError::io(&saved, e))?;
    tacl_terrain::io::write_bytes_atomic(
        &saved,
        format!("# Effective configuration of this run (every field, defaults included).\n{text}")
            .as_bytes(),
    )?;
    Ok(())
}

/// Copies the robot and initial policy `cfg` names into the folder `dir`
/// and points `cfg` at the copies: evaluation, export and resumption need
/// nothing outside a run folder.
fn keep_own_files(cfg: &mut TrainConfig, dir: &Path) -> Result<()> {
    for (p, name) in [
        (&mut cfg.robot.mjcf, RUN_ROBOT_FILE),
        (&mut cfg.runner.init_policy, RUN_INIT_POLICY_FILE),
    ] {
        if let Some(p) = p {
            let bytes = std::fs::read(&*p).map_err(|e| TrainError::io(&*p, e))?;
            let copy = dir.join(name);
            tacl_terrain::io::write_bytes_atomic(&copy, &bytes)?;
            *p = std::path::absolute(&copy).unwrap_or(copy);
        }
    }
    Ok(())
}

/// Copies a run's configuration and its own files (robot, initial policy)
/// from the run folder `src` into the folder `dst`, its paths rewritten for
/// the new place.
pub fn copy_config(src: &Path, dst: &Path) -> Result<()> {
    let mut cfg = TrainConfig::load(&src.join("config.toml"))?;
    std::fs::create_dir_all(dst).map_err(|e| TrainError::io(dst, e))?;
    // The copy gets its own (also when the run named a file elsewhere, as
    // runs started before runs kept their initial policy did).
    keep_own_files(&mut cfg, dst)?;
    write_config(&cfg, dst)
}

/// Whether two paths both name files with the same bytes (or both none).
fn same_bytes(a: &Option<PathBuf>, b: &Option<PathBuf>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => match (std::fs::read(x), std::fs::read(y)) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        },
        _ => false,
    }
}

/// Undoes a start that failed: created armed for a new run, it records what
/// the folder held; dropped while still armed (an error or a panic before
/// the run's first checkpoint), it removes what the start added, the folder
/// itself when the start made it. So a corrected rerun finds the folder as
/// it was.
pub struct StartGuard {
    dir: std::path::PathBuf,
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
