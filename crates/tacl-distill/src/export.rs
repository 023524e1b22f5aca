//! `tacl export` on a distillation run: the student as two ONNX graphs, the
//! encoder with its GRU state as an explicit input and output
//! (`<stem>_encoder.onnx`, stepped at the camera's rate) and the actor
//! (`<stem>.onnx`: the observation with the predicted yaw errors written
//! into it, and the encoder's scan latent, in; the action mean out). Both
//! carry the camera's and the student's settings in their metadata.

use std::path::{Path, PathBuf};

use tacl_learn::export::student_actor_onnx;
use tacl_learn::export_student::encoder_onnx;
use tacl_train::error::{Result, TrainError};

use crate::eval::{LoadedStudent, load_student};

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
    let tc = &s.teacher.config;
    let meta =
        vec![
        ("tacl.run".to_string(), run_dir.display().to_string()),
        ("tacl.iteration".to_string(), s.state.iteration.to_string()),
        (
            "tacl.action_scale".to_string(),
            tc.env.control.action_scale.to_string(),
        ),
        (
            "tacl.default_joint_rad".to_string(),
            format!("{:?}", tc.env.control.default_joint_rad),
        ),
        ("tacl.policy_dt_s".to_string(), tc.env.policy_dt_s().to_string()),
        ("tacl.camera".to_string(), json(&s.config.camera)),
        ("tacl.student".to_string(), json(&s.config.student)),
        (
            "tacl.deployment".to_string(),
            "step the encoder on every new depth frame with the proprioception (obs[:, 0:53]) and \
             its GRU state; hold its scan_latent and yaw until the next frame; write yaw into \
             obs[:, 6:8] and run the actor on obs and scan_latent every policy step"
                .to_string(),
        ),
    ];
    let vars = s.student.vs.variables();
    let n_proprio = s.student.actor.layout.n_proprio as i64;
    let enc = encoder_onnx(&s.student.encoder, &vars, "encoder", n_proprio, &meta)?;
    let actor = student_actor_onnx(
        &s.student.actor,
        &vars,
        s.config.student.latent,
        s.teacher.ppo.estimator.is_some(),
        &meta,
    )?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    }
    tacl_terrain::io::write_bytes_atomic(&encoder_path(out), &enc)?;
    tacl_terrain::io::write_bytes_atomic(out, &actor)?;
    Ok(s)
}

/// Settings as JSON text for the metadata.
fn json(v: &impl serde::Serialize) -> String {
    serde_json::to_string(v).unwrap_or_default()
}
