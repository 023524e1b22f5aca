//! A training run's folder: [`TrainConfig`] as the run core's [`RunFile`]
//! (its start copies the robot and the initial policy into the folder and
//! records the CPU kernels; a resume checks the kernels), and the copy of a
//! run's configuration into another folder.

use std::path::{Path, PathBuf};

use crate::config::TrainConfig;
use crate::config::TrainRunner;
use crate::core::folder::{RunFile, RunKind, RunLayout};
use crate::core::settings::Runner;
use crate::error::{Result, TrainError};

impl RunFile for TrainConfig {
    type Kind = TrainRunner;
    const KIND: RunKind = RunKind::Training;

    fn runner(&self) -> &Runner<TrainRunner> {
        &self.runner
    }

    fn runner_mut(&mut self) -> &mut Runner<TrainRunner> {
        &mut self.runner
    }

    fn load(path: &Path) -> Result<Self> {
        TrainConfig::load(path)
    }

    fn write(&self, dir: &Path) -> Result<()> {
        write_config(self, dir)
    }

    fn check_start(&self, saved: Option<&Path>) -> Result<()> {
        check_kernels(self, saved)
    }

    fn comparable(&self, run: &Self) -> (Self, Self) {
        // Paths compare as the files they name (`out/../x` is `x`).
        let mut a = self.with_canonical_paths();
        let b = run.with_canonical_paths();
        a.cpu = b.cpu.clone();
        // The robot and the initial policy are the run's copies: the same
        // when the files given hold the same bytes.
        if same_bytes(&a.robot.mjcf, &b.robot.mjcf) {
            a.robot = b.robot.clone();
        }
        if same_bytes(&a.runner.kind.init_policy, &b.runner.kind.init_policy) {
            a.runner.kind.init_policy = b.runner.kind.init_policy.clone();
        }
        (a, b)
    }

    fn start(&self, dir: &Path) -> Result<Self> {
        let mut run = self.clone();
        run.cpu = tacl_learn::CpuRecord::current();
        keep_own_files(&mut run, dir)?;
        Ok(run)
    }

    fn on_resume(&self, dir: &Path) {
        warn_other_kernels(&self.cpu, dir);
    }
}

/// Refuses `runner.cpu_kernels = "portable"` in a process that did not
/// start with its environment: libtorch has read its variables by now.
fn check_kernels(cfg: &TrainConfig, file: Option<&Path>) -> Result<()> {
    let missing = cfg.runner.kind.cpu_kernels.missing_env();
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
             one the first machine would compute (runner.kind.cpu_kernels = \"portable\" repeats \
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
    let saved = RunLayout::new(dir).config(RunKind::Training);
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
        (&mut cfg.robot.mjcf, RunLayout::ROBOT),
        (&mut cfg.runner.kind.init_policy, RunLayout::INIT_POLICY),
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
    let mut cfg = TrainConfig::load(&RunLayout::new(src).config(RunKind::Training))?;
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
