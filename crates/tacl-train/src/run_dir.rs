//! The run folder: a new run needs a folder without a run in it and gets
//! its effective `config.toml`; a resume reads the configuration the run was
//! started with, letting only the stopping rules and the display change.

use std::path::Path;

use crate::config::TrainConfig;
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
            let mut a = c.clone();
            let mut b = run_cfg.clone();
            // Only the stopping rules and the display may change on a resume.
            a.runner.max_iterations = 0;
            b.runner.max_iterations = 0;
            a.runner.max_wall_s = 0.0;
            b.runner.max_wall_s = 0.0;
            a.runner.max_env_steps = 0;
            b.runner.max_env_steps = 0;
            a.runner.progress = b.runner.progress;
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
    let text = toml::to_string(cfg).map_err(|e| TrainError::io(&saved, e))?;
    tacl_terrain::io::write_bytes_atomic(
        &saved,
        format!("# Effective configuration of this run (every field, defaults included).\n{text}")
            .as_bytes(),
    )?;
    Ok(cfg.clone())
}
