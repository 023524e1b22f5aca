//! `tacl eval` on a distillation run: every protocol with the deployed
//! student (depth camera, predicted yaw, history latent), on the teacher's
//! map, trials and seeds, so that the report sits beside the teacher's.

use std::path::Path;

use tacl_eval::eval::{Subject, check_options, evaluate_policy};
use tacl_eval::{EvalOptions, EvalReport, Protocol};
use tacl_learn::tch::Device;
use tacl_train::core::checkpoint::Checkpoints;
use tacl_train::error::TrainError;

use crate::config::{DistillConfig, YawSource};
use crate::policy::StudentPolicy;
use crate::run_dir::load_teacher;
use crate::student::Student;
use tacl_train::core::folder::{RunKind, RunLayout};

/// A distillation's student at one checkpoint, on the CPU.
pub struct LoadedStudent {
    /// The run's configuration.
    pub config: DistillConfig,
    /// The teacher (the run's copy).
    pub teacher: tacl_train::export::LoadedRun,
    /// The student with the checkpoint's weights.
    pub student: Student,
    /// Iterations and environment steps of the checkpoint.
    pub state: tacl_train::core::checkpoint::RunnerState,
}

/// Loads the checkpoint `iteration` (the newest when `None`) of the
/// distillation in `run_dir`.
pub fn load_student(run_dir: &Path, iteration: Option<u64>) -> tacl_train::Result<LoadedStudent> {
    let config = DistillConfig::load(&RunLayout::new(run_dir).config(RunKind::Distillation))?;
    let teacher = load_teacher(run_dir)?;
    let student = Student::new(
        &teacher.ppo,
        &teacher.config.policy,
        config.student.clone(),
        Device::Cpu,
    )?;
    let ckpts = Checkpoints::new(run_dir);
    let dir = match iteration {
        Some(i) => ckpts.at(i)?,
        None => {
            ckpts
                .latest()
                .ok_or_else(|| TrainError::Checkpoint {
                    path: ckpts.dir().to_path_buf(),
                    reason: "the distillation has no complete checkpoint yet".into(),
                })?
                .1
        }
    };
    let state = Checkpoints::read_state(&dir)?;
    tacl_learn::load_weights(&student.vs, &dir.join(RunLayout::STUDENT))?;
    Ok(LoadedStudent {
        config,
        teacher,
        student,
        state,
    })
}

/// Evaluates `protocol` with the student of the checkpoint `iteration` of
/// the distillation in `run_dir`, its actor on the yaw errors of `yaw` (the
/// run's `learn.yaw_source` when `None`).
pub fn evaluate(
    run_dir: &Path,
    iteration: Option<u64>,
    protocol: Protocol,
    opts: &EvalOptions,
    yaw: Option<YawSource>,
) -> tacl_eval::Result<EvalReport> {
    check_options(opts)?;
    if opts.stochastic {
        return Err(tacl_eval::EvalError::config(
            "--stochastic",
            "a distillation's student acts deterministically; the training policy is a \
             training run's",
        ));
    }
    // Before libtorch's workers start: they inherit it.
    let cfg = DistillConfig::load(&RunLayout::new(run_dir).config(RunKind::Distillation))?;
    let _denormals = tacl_learn::denormal::flush_denormals(cfg.runner.kind.flush_denormals);
    tacl_learn::tch::set_num_threads(opts.num_threads as i32);
    let s = load_student(run_dir, iteration)?;
    let mut policy = StudentPolicy::new(
        &s.student,
        s.config.camera.clone(),
        yaw.unwrap_or(s.config.learn.yaw_source),
        s.config.learn.wrap_yaw,
        opts.num_threads,
        opts.seed,
    );
    let subject = Subject {
        run: run_dir.display().to_string(),
        iteration: s.state.iteration,
        env_steps: s.state.env_steps,
        curriculum_of: None,
        trained_action_delay: s.config.action_delay(&s.teacher),
    };
    evaluate_policy(&s.teacher, &mut policy, &subject, protocol, opts)
}
