//! Carrying an unfinished experiment to the next machine: a copy of its
//! folder with what resuming and the report need, and nothing else.
//!
//! Kept: `experiment.toml`, `evals/`, and for every run its `config.toml`
//! (both with their paths rewritten for the new place) and robot file,
//! `metrics.jsonl` compressed (`metrics.jsonl.gz`; a resume unpacks it),
//! `curriculum/`, the newest checkpoint (the resume point) and, without
//! their optimiser state, the checkpoints at `eval_every_iterations` that
//! still lack an evaluation. Dropped: `tb/`
//! (a resumed run starts a new event file), the report and figures (rewritten),
//! evaluated checkpoints, runs without a checkpoint (they start over).

use std::path::Path;

use tacl_train::core::checkpoint::Checkpoints;
use tacl_train::core::folder::RunLayout;

use crate::config::ExperimentConfig;
use crate::error::{ExperimentError, Result};
use crate::layout::Layout;

/// What a snapshot kept of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapshotRun {
    /// The run.
    pub name: String,
    /// Checkpoints kept (iterations).
    pub checkpoints: Vec<u64>,
}

/// Writes the snapshot of the experiment in `out` to `dst` (replaced whole,
/// through a staging folder beside it).
pub fn snapshot(cfg: &ExperimentConfig, out: &Path, dst: &Path) -> Result<Vec<SnapshotRun>> {
    let layout = Layout {
        root: out.to_path_buf(),
    };
    let name = dst
        .file_name()
        .ok_or_else(|| ExperimentError::io(dst, "not a folder name"))?;
    let tmp = dst.with_file_name(format!("{}.tmp", name.to_string_lossy()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| ExperimentError::io(&tmp, e))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| ExperimentError::io(&tmp, e))?;
    // Written for its new place: its paths are relative to its folder.
    cfg.write_to(&tmp)?;
    copy(&out.join("evals"), &tmp.join("evals"))?;
    let mut kept = Vec::new();
    for r in cfg.runs()? {
        let ckpts = Checkpoints::new(&layout.run_dir(&r.name)).list();
        if ckpts.is_empty() {
            continue;
        }
        let src = layout.run_dir(&r.name);
        let run_dst = tmp.join("runs").join(&r.name);
        std::fs::create_dir_all(&run_dst).map_err(|e| ExperimentError::io(&run_dst, e))?;
        tacl_train::run_dir::copy_config(&src, &run_dst)?;
        let run_layout = RunLayout::new(&src);
        if run_layout.has_metrics() {
            run_layout.compress_metrics_into(&run_dst)?;
        }
        copy(&src.join("curriculum"), &run_dst.join("curriculum"))?;
        let mut its = Vec::new();
        for (i, (it, dir)) in ckpts.iter().enumerate() {
            let waiting = it.is_multiple_of(cfg.eval_every_iterations)
                && cfg
                    .protocols
                    .iter()
                    .any(|&p| !layout.eval_file(&r.name, p, *it).is_file());
            let newest = i + 1 == ckpts.len();
            if newest || waiting {
                let name = dir.file_name().expect("a checkpoint folder");
                let to = run_dst.join(RunLayout::CHECKPOINTS).join(name);
                copy(dir, &to)?;
                if !newest {
                    // Only the newest is a resume point (optimiser and
                    // environment state); the others wait for their
                    // evaluation, which reads the weights.
                    remove_file(&to.join(RunLayout::OPTIMIZER))?;
                    let env = to.join(RunLayout::ENV_STATE);
                    if env.is_dir() {
                        std::fs::remove_dir_all(&env).map_err(|e| ExperimentError::io(&env, e))?;
                    }
                }
                its.push(*it);
            }
        }
        kept.push(SnapshotRun {
            name: r.name.clone(),
            checkpoints: its,
        });
    }
    if dst.exists() {
        std::fs::remove_dir_all(dst).map_err(|e| ExperimentError::io(dst, e))?;
    }
    std::fs::rename(&tmp, dst).map_err(|e| ExperimentError::io(dst, e))?;
    Ok(kept)
}

/// Removes the file `p` if it is there.
fn remove_file(p: &Path) -> Result<()> {
    match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(ExperimentError::io(p, e)),
        _ => Ok(()),
    }
}

/// Copies a file or a folder (recursively); nothing when `from` is missing.
fn copy(from: &Path, to: &Path) -> Result<()> {
    let err = |e: std::io::Error| ExperimentError::io(from, e);
    if from.is_file() {
        if let Some(d) = to.parent() {
            std::fs::create_dir_all(d).map_err(err)?;
        }
        std::fs::copy(from, to).map_err(err)?;
    } else if from.is_dir() {
        std::fs::create_dir_all(to).map_err(err)?;
        for e in std::fs::read_dir(from).map_err(err)? {
            let e = e.map_err(err)?;
            copy(&e.path(), &to.join(e.file_name()))?;
        }
    }
    Ok(())
}
