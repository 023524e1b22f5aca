//! Loading a run's learner from a checkpoint, and exporting its actor.

use std::path::{Path, PathBuf};

use tacl_learn::Ppo;
use tacl_learn::tch::Device;
use tacl_sim::obs;

use crate::config::TrainConfig;
use crate::core::checkpoint::Checkpoints;
use crate::error::{Result, TrainError};

/// A run's configuration and the learner of one of its checkpoints.
pub struct LoadedRun {
    /// The run's configuration.
    pub config: TrainConfig,
    /// The learner with the checkpoint's weights.
    pub ppo: Ppo,
    /// Iterations done at the checkpoint.
    pub iteration: u64,
    /// The checkpoint folder.
    pub checkpoint: PathBuf,
}

/// Loads the checkpoint after `iteration` iterations of the run in `run_dir`
/// (the newest when `None`) on the CPU.
pub fn load_run(run_dir: &Path, iteration: Option<u64>) -> Result<LoadedRun> {
    let cfg_path = run_dir.join(crate::core::folder::RunLayout::TRAIN_CONFIG);
    if !cfg_path.is_file() {
        let reason = if !run_dir.exists() {
            "no such folder"
        } else if !run_dir.is_dir() {
            "not a folder (a run is a folder holding config.toml)"
        } else {
            "not a run folder (config.toml is missing)"
        };
        return Err(TrainError::Checkpoint {
            path: run_dir.to_path_buf(),
            reason: reason.into(),
        });
    }
    let config = TrainConfig::load(&cfg_path)?;
    let ckpts = Checkpoints::new(run_dir);
    let mut ppo = crate::policy::new_learner(&config, Device::Cpu)?;
    let load = |dir: &Path, ppo: &mut Ppo| -> Result<u64> {
        let state = Checkpoints::read_state(dir)?;
        ppo.load_weights(&dir.join(crate::core::folder::RunLayout::POLICY))?;
        Ok(state.iteration)
    };
    if let Some(i) = iteration {
        let dir = ckpts.at(i)?;
        let it = load(&dir, &mut ppo).map_err(|e| {
            let others: Vec<u64> = ckpts
                .list()
                .iter()
                .map(|c| c.0)
                .filter(|&c| c != i)
                .collect();
            let hint = if others.is_empty() {
                "the run has no other checkpoint".to_string()
            } else {
                format!("the run's other checkpoints: {others:?} (pass --checkpoint N)")
            };
            TrainError::Checkpoint {
                path: dir.clone(),
                reason: format!("{e}; {hint}"),
            }
        })?;
        return Ok(LoadedRun {
            config,
            ppo,
            iteration: it,
            checkpoint: dir,
        });
    }
    // The newest checkpoint that loads; newer ones that do not are named.
    let mut bad: Vec<(PathBuf, String)> = Vec::new();
    for (_, dir) in ckpts.list().into_iter().rev() {
        match load(&dir, &mut ppo) {
            Ok(it) => {
                for (p, e) in &bad {
                    eprintln!("warning: skipping checkpoint {}: {e}", p.display());
                }
                if !bad.is_empty() {
                    eprintln!(
                        "warning: using the newest checkpoint that loads, {}",
                        dir.display()
                    );
                }
                return Ok(LoadedRun {
                    config,
                    ppo,
                    iteration: it,
                    checkpoint: dir,
                });
            }
            Err(e) => bad.push((dir, e.to_string())),
        }
    }
    Err(TrainError::Checkpoint {
        path: ckpts.dir().to_path_buf(),
        reason: if bad.is_empty() {
            "the run has no complete checkpoint yet".into()
        } else {
            format!(
                "no checkpoint loads ({})",
                crate::core::checkpoint::describe(&bad)
            )
        },
    })
}

/// Writes the actor of a run's checkpoint to `out` as ONNX (temporary file,
/// then rename).
pub fn export_onnx(run_dir: &Path, iteration: Option<u64>, out: &Path) -> Result<LoadedRun> {
    let run = load_run(run_dir, iteration)?;
    let source = vec![
        ("tacl.run".to_string(), run_dir.display().to_string()),
        ("tacl.iteration".to_string(), run.iteration.to_string()),
    ];
    write_onnx(&run.ppo, &run.config, source, out)?;
    Ok(run)
}

/// Writes `ppo`'s deployed actor (of a run configured by `c`) to `out` as
/// ONNX, with `source` (key, value) first in its metadata, then the
/// control settings a deployment needs.
pub fn write_onnx(
    ppo: &Ppo,
    c: &TrainConfig,
    mut meta: Vec<(String, String)>,
    out: &Path,
) -> Result<()> {
    meta.extend([
        (
            "tacl.action_scale".to_string(),
            c.env.control.action_scale.to_string(),
        ),
        (
            "tacl.default_joint_rad".to_string(),
            format!("{:?}", c.env.control.default_joint_rad),
        ),
        ("tacl.policy_dt_s".to_string(), c.env.policy_dt_s().to_string()),
        (
            "tacl.joint_order".to_string(),
            "FR_hip FR_thigh FR_calf FL_hip FL_thigh FL_calf RR_hip RR_thigh RR_calf RL_hip RL_thigh RL_calf"
                .to_string(),
        ),
        // The observation entry by entry, as docs/simulation.md lists it.
        (
            "tacl.proprio_entries".to_string(),
            obs::proprio_names().join(" "),
        ),
        (
            "tacl.height_scan".to_string(),
            format!(
                "clip(base_z - 0.3 - h, -1, 1) at base-yaw-frame points, x outer: x_m {:?} y_m {:?}",
                obs::SCAN_X_M,
                obs::SCAN_Y_M
            ),
        ),
        (
            "tacl.history".to_string(),
            format!(
                "{} proprio frames, oldest first, delta yaws zeroed",
                obs::HISTORY_LEN
            ),
        ),
        ("tacl.obs_clip".to_string(), obs::CLIP_OBS.to_string()),
    ]);
    let bytes = tacl_learn::export::actor_onnx(ppo, &meta)?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    }
    tacl_terrain::io::write_bytes_atomic(out, &bytes)?;
    Ok(())
}
