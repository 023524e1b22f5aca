//! `tacl export` on a distillation run: the student as two ONNX graphs, the
//! encoder with its GRU state as an explicit input and output
//! (`<stem>_encoder.onnx`, stepped at the camera's rate) and the actor
//! (`<stem>.onnx`: the observation with the predicted yaw errors written
//! into it, and the encoder's scan latent, in; the action mean out). Both
//! carry the camera's and the student's settings in their metadata.

use std::path::{Path, PathBuf};

use tacl_learn::export::student_actor_onnx;
use tacl_learn::export_student::encoder_onnx;
use tacl_train::TrainConfig;
use tacl_train::error::{Result, TrainError};

use crate::config::DistillConfig;
use crate::eval::{LoadedStudent, load_student};
use crate::student::Student;

/// The encoder's file beside the actor's `actor` (`x.onnx` -> `x_encoder.onnx`).
pub fn encoder_path(actor: &Path) -> PathBuf {
    let stem = actor
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "student".into());
    actor.with_file_name(format!("{stem}_encoder.onnx"))
}

/// Writes the student of the checkpoint `iteration` (the newest when
/// `None`) of the distillation in `run_dir`: the actor to `out`, the encoder
/// beside it ([`encoder_path`]). Each file is written to a temporary name
/// and renamed.
pub fn export_onnx(run_dir: &Path, iteration: Option<u64>, out: &Path) -> Result<LoadedStudent> {
    let s = load_student(run_dir, iteration)?;
    let source = vec![
        ("tacl.run".to_string(), run_dir.display().to_string()),
        ("tacl.iteration".to_string(), s.state.iteration.to_string()),
    ];
    write_onnx(&s.student, &s.teacher.config, &s.config, source, out)?;
    Ok(s)
}

/// Writes `student` (of a teacher trained with `teacher`, distilled with
/// `config`) as [`export_onnx`] does, with `source` (key, value) first in
/// the metadata.
pub fn write_onnx(
    student: &Student,
    teacher: &TrainConfig,
    config: &DistillConfig,
    source: Vec<(String, String)>,
    out: &Path,
) -> Result<()> {
    let (actor, enc) = graphs(student, &metadata(teacher, config, source))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    }
    tacl_terrain::io::write_bytes_atomic(&encoder_path(out), &enc)?;
    tacl_terrain::io::write_bytes_atomic(out, &actor)?;
    Ok(())
}

/// The ONNX bytes of the student's actor and encoder, both with `meta`.
pub fn graphs(student: &Student, meta: &[(String, String)]) -> Result<(Vec<u8>, Vec<u8>)> {
    let vars = student.vs.variables();
    let cfg = student.encoder.config();
    let n_proprio = student.actor.layout.n_proprio as i64;
    let enc = encoder_onnx(&student.encoder, &vars, "encoder", n_proprio, meta)?;
    let actor = student_actor_onnx(
        &student.actor,
        &vars,
        cfg.latent,
        student.has_estimator(),
        meta,
    )?;
    Ok((actor, enc))
}

/// `source`, then the control, camera and student settings a deployment
/// needs, and how to step the two graphs.
fn metadata(
    tc: &TrainConfig,
    config: &DistillConfig,
    mut meta: Vec<(String, String)>,
) -> Vec<(String, String)> {
    meta.extend([
        (
            "tacl.action_scale".to_string(),
            tc.env.control.action_scale.to_string(),
        ),
        (
            "tacl.default_joint_rad".to_string(),
            format!("{:?}", tc.env.control.default_joint_rad),
        ),
        (
            "tacl.policy_dt_s".to_string(),
            tc.env.policy_dt_s().to_string(),
        ),
        ("tacl.camera".to_string(), json(&config.camera)),
        ("tacl.student".to_string(), json(&config.student)),
        (
            "tacl.deployment".to_string(),
            "step the encoder on every new depth frame with the proprioception (obs[:, 0:53]) and \
             its GRU state; hold its scan_latent and yaw until the next frame; write yaw into \
             obs[:, 6:8] and run the actor on obs and scan_latent every policy step"
                .to_string(),
        ),
    ]);
    meta
}

/// Settings as JSON text for the metadata.
fn json(v: &impl serde::Serialize) -> String {
    serde_json::to_string(v).unwrap_or_default()
}
