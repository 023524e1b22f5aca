//! A distillation's checkpoints: the student's weights
//! (`student.safetensors`), Adam's state (`optimizer.safetensors`, with the
//! count of skipped updates), the task source's state (`tasks/`) and the
//! counters (`state.json`), written atomically by tacl-train's
//! [`Checkpoints`]; and the resume from the newest one that loads.

use std::path::Path;

use tacl_learn::optim::Adam;
use tacl_learn::tch::Tensor;
use tacl_train::checkpoint::{Checkpoints, RunnerState};
use tacl_train::error::{Result, TrainError};

use crate::student::Student;

/// The student's weights in a checkpoint.
pub const WEIGHTS_FILE: &str = "student.safetensors";
/// The optimiser's state in a checkpoint.
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";

pub(crate) fn save_optimizer(opt: &Adam, skipped: u64, path: &Path) -> Result<()> {
    let mut t = opt.state("student");
    t.push((
        "skipped_updates".into(),
        Tensor::from_slice(&[skipped as i64]),
    ));
    Tensor::write_safetensors(&t, path).map_err(|e| TrainError::io(path, e))
}

/// Loads the newest resume point that loads; `None` when there is none.
pub(crate) fn resume(
    ckpts: &Checkpoints,
    save_interval: u64,
    student: &Student,
    opt: &mut Adam,
    skipped: &mut u64,
    tasks: &mut dyn tacl_train::TrainingTasks,
) -> Result<Option<RunnerState>> {
    let loaded = ckpts.load_resume_point(save_interval, |dir| {
        tacl_learn::load_weights(&student.vs, &dir.join(WEIGHTS_FILE))?;
        let p = dir.join(OPTIMIZER_FILE);
        let t = tacl_learn::read_checked(&p)?;
        opt.load_state("student", &t)
            .map_err(|reason| TrainError::Checkpoint {
                path: p.clone(),
                reason,
            })?;
        *skipped = t
            .get("skipped_updates")
            .map_or(0, |x| x.int64_value(&[0]) as u64);
        tasks.load(&dir.join("tasks"))
    })?;
    Ok(loaded.map(|(_, dir, state)| {
        eprintln!(
            "resuming {} from {} ({} iterations, {} env steps)",
            ckpts.dir().display(),
            dir.display(),
            state.iteration,
            state.env_steps
        );
        state
    }))
}
