//! The distillation configuration (`tacl distill --config distill.toml`):
//! one TOML file, every field with a default (the reference's, or the CPU
//! profile's where the reference's scale cannot run here) and a documented
//! range; unknown fields are refused. The camera and the student's sizes
//! are tacl-sim's [`DepthCameraConfig`] and tacl-learn's [`StudentConfig`].

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tacl_learn::student::StudentConfig;
use tacl_sim::camera::DepthCameraConfig;
use tacl_train::Method;
use tacl_train::config::check;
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

/// Loop sizes of a distillation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistillRunner {
    /// Parallel environments, each with a camera. Reference 192 (on a GPU);
    /// CPU profile 64. Range [1, 65536].
    pub num_envs: usize,
    /// Simulation, camera and libtorch threads. Range [1, 256].
    pub num_threads: usize,
    /// Policy steps per environment per iteration: one update each, with
    /// backpropagation through the GRU over the iteration's frames.
    /// Reference 120 (24 frames). Range [1, 10000].
    pub steps_per_env: usize,
    /// Iterations to run (reference: 5 000 to 10 000). Range [1, 10^9].
    pub max_iterations: u64,
    /// Environment steps to run at most (0: no limit). Range [0, 10^15].
    pub max_env_steps: u64,
    /// Stop after this many seconds of wall time (0: no limit); the stop
    /// writes a checkpoint. Range [0, 10^9].
    pub max_wall_s: f64,
    /// A checkpoint every this many iterations; every checkpoint is an
    /// episode boundary (environments, cameras and GRU states restart from
    /// seeds of (seed, iteration)), so a resumed run continues exactly.
    /// Range [1, 10^6].
    pub save_interval: u64,
    /// Checkpoints kept (0: all). A checkpoint is about 100 MB (weights and
    /// Adam moments of 8.9 M parameters).
    pub keep_checkpoints: usize,
    /// Action delay in policy steps; none: the teacher's at its checkpoint
    /// (the reference distils with `--delay`, 1 step). Range [0, 1].
    pub action_delay_steps: Option<usize>,
    /// Episodes averaged in the logged episode statistics. Range [1, 100000].
    pub episode_window: usize,
    /// Compute device: `auto`, `cpu`, `cuda` or `cuda:N`.
    pub device: String,
    /// Show the progress bar (also off when stderr is not a terminal).
    pub progress: bool,
    /// Flush denormal floats to zero (FTZ and DAZ on x86-64, as
    /// `torch.set_flush_denormal(True)`), for the whole process from the
    /// start of the run: the student's gradients reach the denormal range
    /// within a few iterations and the update then runs about 2.5 times
    /// slower (docs/BENCHMARKS.md). false: IEEE denormals.
    pub flush_denormals: bool,
}

impl Default for DistillRunner {
    fn default() -> Self {
        Self {
            num_envs: 64,
            num_threads: 2,
            steps_per_env: 120,
            max_iterations: 500,
            max_env_steps: 0,
            max_wall_s: 0.0,
            save_interval: 50,
            keep_checkpoints: 3,
            action_delay_steps: None,
            episode_window: 200,
            device: "auto".into(),
            progress: true,
            flush_denormals: true,
        }
    }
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
        let mut cfg: Self = toml::from_str(text).map_err(|e| TrainError::Config {
            file: Some(what.to_path_buf()),
            field: tacl_train::config::toml_location(text, &e),
            reason: e.message().to_string(),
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
        check(
            "runner.num_envs",
            (1..=65536).contains(&r.num_envs),
            "[1, 65536]",
            r.num_envs,
        )?;
        check(
            "runner.num_threads",
            (1..=tacl_sim::MAX_THREADS).contains(&r.num_threads),
            "[1, 256]",
            r.num_threads,
        )?;
        check(
            "runner.steps_per_env",
            (1..=10000).contains(&r.steps_per_env),
            "[1, 10000]",
            r.steps_per_env,
        )?;
        check(
            "runner.max_iterations",
            (1..=1_000_000_000).contains(&r.max_iterations),
            "[1, 10^9]",
            r.max_iterations,
        )?;
        check(
            "runner.max_env_steps",
            r.max_env_steps <= 1_000_000_000_000_000,
            "[0, 10^15]",
            r.max_env_steps,
        )?;
        check(
            "runner.max_wall_s",
            r.max_wall_s.is_finite() && (0.0..=1e9).contains(&r.max_wall_s),
            "[0, 10^9]",
            r.max_wall_s,
        )?;
        check(
            "runner.save_interval",
            (1..=1_000_000).contains(&r.save_interval),
            "[1, 10^6]",
            r.save_interval,
        )?;
        if let Some(d) = r.action_delay_steps {
            check("runner.action_delay_steps", d <= 1, "[0, 1]", d)?;
        }
        check(
            "runner.episode_window",
            (1..=100_000).contains(&r.episode_window),
            "[1, 100000]",
            r.episode_window,
        )?;
        tacl_train::config::device(&r.device)?;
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
