//! A distillation's checkpoint files besides the run core's: the student's
//! weights (`student.safetensors`) and Adam's state with the count of
//! skipped updates (`optimizer.safetensors`); the core writes them
//! atomically with the task source's state and the counters.

use std::path::Path;

use tacl_learn::optim::Adam;
use tacl_learn::tch::Tensor;
use tacl_train::core::folder::RunLayout;
use tacl_train::error::{Result, TrainError};

use tacl_student::student::Student;

/// Writes the student's weights and the optimiser's state into `dir`.
pub(crate) fn save(student: &Student, opt: &Adam, skipped: u64, dir: &Path) -> Result<()> {
    let w = dir.join(RunLayout::STUDENT);
    student.vs.save(&w).map_err(|e| TrainError::io(&w, e))?;
    let path = dir.join(RunLayout::OPTIMIZER);
    let mut t = opt.state("student");
    t.push((
        "skipped_updates".into(),
        Tensor::from_slice(&[skipped as i64]),
    ));
    Tensor::write_safetensors(&t, &path).map_err(|e| TrainError::io(&path, e))
}

/// Loads what [`save`] wrote into `dir`; returns the skipped updates.
pub(crate) fn load(student: &Student, opt: &mut Adam, dir: &Path) -> Result<u64> {
    tacl_learn::load_weights(&student.vs, &dir.join(RunLayout::STUDENT))?;
    let p = dir.join(RunLayout::OPTIMIZER);
    let t = tacl_learn::read_checked(&p)?;
    opt.load_state("student", &t)
        .map_err(|reason| TrainError::Checkpoint {
            path: p.clone(),
            reason,
        })?;
    Ok(t.get("skipped_updates")
        .map_or(0, |x| x.int64_value(&[0]) as u64))
}
