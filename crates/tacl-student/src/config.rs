//! The distillation configuration (`tacl distill --config distill.toml`):
//! one TOML file, every field with a default (the reference's, or the CPU
//! profile's where the reference's scale cannot run here) and a documented
//! range; unknown fields are refused. The camera and the student's sizes
//! are tacl-sim's [`DepthCameraConfig`] and tacl-learn's [`StudentConfig`].

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tacl_learn::student::StudentConfig;
use tacl_sim::camera::DepthCameraConfig;
use tacl_terrain::range::check;
use tacl_train::Method;
use tacl_train::core::settings::{LoopDefaults, Runner, RunnerKind};
use tacl_train::error::{Result, TrainError};

/// Everything `tacl distill` reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistillConfig {
    /// Seed of every draw (environments, tasks, camera pitches). Default 1.
    pub seed: u64,
    /// The teacher (set by `--teacher`; recorded in the run's `distill.toml`).
    pub teacher: TeacherRef,
    /// Loop sizes and bookkeeping.
    pub runner: DistillRunner,
    /// The DAgger update.
    pub learn: LearnConfig,
    /// Where the training trajectories come from.
    pub tasks: DistillTasks,
    /// The depth camera (the reference's by default).
    pub camera: DepthCameraConfig,
    /// The student's encoder sizes (the reference's by default).
    pub student: StudentConfig,
}

impl Default for DistillConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            teacher: TeacherRef::default(),
            runner: DistillRunner::default(),
            learn: LearnConfig::default(),
            tasks: DistillTasks::default(),
            camera: DepthCameraConfig::default(),
            student: StudentConfig::default(),
        }
    }
}

/// The teacher run and checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeacherRef {
    /// The teacher's run folder as given (the run keeps a copy in `teacher/`).
    pub run: Option<PathBuf>,
    /// The teacher checkpoint (iterations); none: its newest.
    pub checkpoint: Option<u64>,
}

/// The `[runner]` table of a distillation: the shared loop settings
/// ([`Runner`]) and the distillation's own fields ([`DistillRunnerKind`]).
pub type DistillRunner = Runner<DistillRunnerKind>;

/// The distillation's own fields of `[runner]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DistillRunnerKind {
    /// Action delay in policy steps; none: the teacher's at its checkpoint
    /// (the reference distils with `--delay`, 1 step). Range [0, 1].
    pub action_delay_steps: Option<usize>,
    /// Flush denormal floats to zero (FTZ and DAZ on x86-64, as
    /// `torch.set_flush_denormal(True)`), for the whole process from the
    /// start of the run: the student's gradients reach the denormal range
    /// within a few iterations and the update then runs about 2.5 times
    /// slower (docs/BENCHMARKS.md). false: IEEE denormals.
    pub flush_denormals: bool,
}

impl Default for DistillRunnerKind {
    fn default() -> Self {
        Self {
            action_delay_steps: None,
            flush_denormals: true,
        }
    }
}

impl RunnerKind for DistillRunnerKind {
    const DEFAULTS: LoopDefaults = LoopDefaults {
        num_envs: 64,
        steps_per_env: 120,
        max_iterations: 500,
        keep_checkpoints: 3,
        episode_window: 200,
    };
}

/// The DAgger update.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnConfig {
    /// Adam's learning rate over the encoder and the actor. Reference 1e-3.
    /// Range (0, 1].
    pub learning_rate: f64,
    /// Joint gradient norm clip over every trained parameter (the reference
    /// clips the actor's only, a listed quirk). Reference 1. Range (0, 1000].
    pub max_grad_norm: f64,
    /// The actor sees the predicted yaw errors where the prediction of the
    /// yaw to the current goal is within this of the truth, the true ones
    /// elsewhere (the paper's gate; the reference's code tests the signed
    /// true error instead). Reference 0.6 rad. Range [0, 10].
    pub yaw_tolerance_rad: f64,
    /// Wrap the yaw errors the student learns and the actor sees to
    /// [-pi, pi) (a teacher trained with `env.goals.wrap_yaw = false`, the
    /// reference's quirk, reads errors up to 2 pi that a head of reach
    /// `student.yaw_scale` cannot predict). The teacher's labels keep its
    /// own observation. false: the reference's unwrapped targets.
    pub wrap_yaw: bool,
    /// Where the actor's yaw errors (to the current and the next waypoint)
    /// come from: `predicted`, the encoder's prediction from depth and
    /// proprioception (the reference's; gated by `yaw_tolerance_rad` in
    /// training, always at deployment), or `commanded`, the true errors,
    /// as a waypoint follower computes them from the robot's localisation
    /// (a depth image does not show where the next waypoint of a trajectory
    /// is; the encoder still learns its yaw head). `tacl eval
    /// --student-yaw` evaluates either way.
    pub yaw_source: YawSource,
}

/// Where the student's actor reads its yaw errors.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum YawSource {
    /// The encoder's prediction (the reference's).
    #[default]
    #[serde(rename = "predicted")]
    Predicted,
    /// The true errors, from the waypoints and the robot's pose.
    #[serde(rename = "commanded")]
    Commanded,
}

impl YawSource {
    /// `predicted` or `commanded`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "predicted" => Ok(Self::Predicted),
            "commanded" => Ok(Self::Commanded),
            _ => Err(TrainError::config(
                "yaw_source",
                format!("`{s}` is not one of predicted, commanded"),
            )),
        }
    }
}

impl Default for LearnConfig {
    fn default() -> Self {
        Self {
            learning_rate: 1e-3,
            max_grad_norm: 1.0,
            yaw_tolerance_rad: 0.6,
            wrap_yaw: true,
            yaw_source: YawSource::Predicted,
        }
    }
}

/// The task source of a distillation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistillTasks {
    /// A method's task source on the teacher's map (`randst`, `tacl`,
    /// `tacl-nocvae`, `hcl`, `file`); none: the teacher's own, with its
    /// state at the teacher checkpoint (a TACL teacher's last task set).
    pub source: Option<Method>,
    /// Keep the source as it was at the teacher checkpoint: no curriculum
    /// updates, no HCL-E level changes. Default true.
    pub frozen: bool,
}

impl Default for DistillTasks {
    fn default() -> Self {
        Self {
            source: None,
            frozen: true,
        }
    }
}

/// A configuration error on `field`.
fn invalid(field: &str, reason: impl std::fmt::Display) -> TrainError {
    TrainError::config(field, reason)
}

impl DistillConfig {
    /// The action delay the student acts with, policy steps: the configured
    /// `runner.action_delay_steps`, else the one the teacher's checkpoint
    /// last trained with.
    pub fn action_delay(&self, teacher: &tacl_train::export::LoadedRun) -> usize {
        self.runner
            .kind
            .action_delay_steps
            .unwrap_or(teacher.config.trained_action_delay(teacher.iteration))
    }

    /// Reads and validates `path`; errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
        Self::from_toml(&text, path, path.parent())
    }

    /// Reads and validates TOML `text`; errors name `what` (the file, or
    /// where the text came from) and the field. A relative `teacher.run`
    /// is resolved against `base` (the current folder when `None`).
    pub fn from_toml(text: &str, what: &Path, base: Option<&Path>) -> Result<Self> {
        let mut cfg: Self = toml::from_str(text).map_err(|e| {
            let (field, reason) = DistillRunner::locate_error(text).unwrap_or_else(|| {
                let at = tacl_train::config::toml_location(text, &e);
                (at, e.message().to_string())
            });
            TrainError::Config {
                file: Some(what.to_path_buf()),
                field,
                reason,
            }
        })?;
        if let Some(r) = &mut cfg.teacher.run
            && r.is_relative()
        {
            *r = tacl_train::config::absolute_dir(base).join(&*r);
        }
        cfg.validate().map_err(|e| e.in_file(what))?;
        Ok(cfg)
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let r = &self.runner;
        r.check()?;
        if let Some(d) = r.kind.action_delay_steps {
            check("runner.action_delay_steps", d <= 1, "[0, 1]", d)?;
        }
        let l = &self.learn;
        check(
            "learn.learning_rate",
            l.learning_rate > 0.0 && l.learning_rate <= 1.0,
            "(0, 1]",
            l.learning_rate,
        )?;
        check(
            "learn.max_grad_norm",
            l.max_grad_norm > 0.0 && l.max_grad_norm <= 1000.0,
            "(0, 1000]",
            l.max_grad_norm,
        )?;
        check(
            "learn.yaw_tolerance_rad",
            (0.0..=10.0).contains(&l.yaw_tolerance_rad),
            "[0, 10]",
            l.yaw_tolerance_rad,
        )?;
        self.camera.validate().map_err(|e| invalid("camera", e))?;
        self.student
            .validate(tacl_sim::obs::N_PROPRIO as i64)
            .map_err(|e| invalid("student", e))?;
        let [w, h] = self.camera.output_px;
        let [sh, sw] = self.student.image_px;
        if (h as i64, w as i64) != (sh, sw) {
            return Err(invalid(
                "student.image_px",
                format!(
                    "{sh} x {sw} (height x width) must equal the camera's output, \
                     camera.output_px = [{w}, {h}] (width, height)"
                ),
            ));
        }
        Ok(())
    }
}
