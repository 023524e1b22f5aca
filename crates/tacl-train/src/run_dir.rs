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
    if let Some(c) = cfg {
        check_kernels(c, None)?;
    }
    if resume {
        if !saved.is_file() {
            return Err(TrainError::Checkpoint {
                path: out.to_path_buf(),
                reason: "no run to resume here (config.toml is missing)".into(),
            });
        }
        let run_cfg = TrainConfig::load(&saved)?;
        check_kernels(&run_cfg, Some(&saved))?;
        warn_other_kernels(&run_cfg.cpu, out);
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
            a.cpu = b.cpu.clone();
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
    run_cfg.cpu = tacl_learn::CpuRecord::current();
    keep_own_files(&mut run_cfg, out)?;
    write_config(&run_cfg, out)?;
    Ok(run_cfg)
}

/// Saves a resume's stopping rules in the run's config.toml, as a start's
/// are, so that a later resume without them keeps them. Called once the
/// resume point has loaded: a refused resume leaves the run as it was.
pub fn record_resume_rules(cfg: &TrainConfig, out: &Path) -> Result<()> {
    let saved = TrainConfig::load(&out.join("config.toml"))?;
    if saved != *cfg {
        write_config(cfg, out)?;
    }
    Ok(())
}

/// Refuses `runner.cpu_kernels = "portable"` in a process that did not
/// start with its environment: libtorch has read its variables by now.
fn check_kernels(cfg: &TrainConfig, file: Option<&Path>) -> Result<()> {
    let missing = cfg.runner.cpu_kernels.missing_env();
    if missing.is_empty() {
        return Ok(());
    }
    let vars: Vec<String> = missing.iter().map(|(k, v)| format!("{k}={v}")).collect();
    Err(TrainError::Config {
        file: file.map(Path::to_path_buf),
        field: "runner.cpu_kernels".into(),
        reason: format!(
            "\"portable\" needs the process to start with {} (the tacl program sets them \
             itself; a program using the library must set them before its first tensor \
             operation)",
            vars.join(" ")
        ),
    })
}

/// Says so when a resume runs other CPU kernels than the run's start did:
/// the resumed part then differs from what the first machine would compute.
fn warn_other_kernels(started: &tacl_learn::CpuRecord, out: &Path) {
    if started.cpu_capability.is_empty() {
        return;
    }
    let now = tacl_learn::CpuRecord::current();
    if !now.same_kernels(started) {
        eprintln!(
            "warning: {} started on {}; this machine runs {}: from here on the run is not the \
             one the first machine would compute (runner.cpu_kernels = \"portable\" repeats \
             across CPUs)",
            out.display(),
            started.summary(),
            now.summary()
        );
    }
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
