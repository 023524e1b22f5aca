//! Replaying one trial of a run's deterministic policy (the deployed one, as
//! `tacl eval` runs it) on one environment, drawn or not: the same trial and
//! seed replay the same episode. A distillation's run folder (`tacl
//! distill`) replays its depth student on the teacher's map.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use tacl_eval::protocol::Trial;
use tacl_eval::rollout::{TeacherPolicy, TrialPolicy};
use tacl_eval::{EvalOptions, Protocol, ProtocolConfig};
use tacl_sim::camera::DepthCameraConfig;
use tacl_sim::{EpisodeInfo, SegmentEnd, TaskSource, Trajectory, VecEnv};
use tacl_student::policy::StudentPolicy;
use tacl_student::student::Student;
use tacl_terrain::HeightMap;
use tacl_train::export::LoadedRun;

use crate::error::{RenderError, Result};

/// Hands the one trial to the environment, every time it asks.
struct OneTrial(Vec<[f32; 2]>);

impl TaskSource for OneTrial {
    fn next_task(&mut self, _env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        task.id = 0;
        task.level = None;
        task.waypoints_m.clear();
        task.waypoints_m.extend_from_slice(&self.0);
        Ok(())
    }
}

/// A distillation's student and its camera.
pub(crate) struct StudentParts {
    pub(crate) student: Student,
    pub(crate) camera: DepthCameraConfig,
    pub(crate) learn: tacl_student::config::LearnConfig,
    pub(crate) iteration: u64,
}

/// A run's checkpoint and a set of trials to replay one at a time, each on
/// one environment with the deterministic policy: the same trial and seed
/// replay the same episode, drawn or not.
pub struct Replay {
    pub(crate) run: LoadedRun,
    pub(crate) student: Option<StudentParts>,
    pub(crate) run_dir: PathBuf,
    pub(crate) map: Arc<HeightMap>,
    trials: Vec<Trial>,
    /// How the overlay names trial k: "<what> k".
    pub(crate) what: String,
    seed: u64,
    /// The environment of the trials (the run's, with the protocol's time
    /// limit).
    pub(crate) env: tacl_sim::EnvConfig,
}

impl Replay {
    /// The trials of `protocol` (sized by `protocol_config`) on the run's checkpoint (the newest that
    /// loads when `checkpoint` is none), or of a trajectory file on the run's
    /// own map.
    pub fn open(
        run_dir: &Path,
        checkpoint: Option<u64>,
        protocol: Protocol,
        protocol_config: &ProtocolConfig,
        trajectory: Option<&Path>,
        seed: u64,
    ) -> Result<Self> {
        let (run, student, action_delay) =
            if tacl_train::core::folder::RunKind::is_distillation(run_dir) {
                let s = tacl_student::eval::load_student(run_dir, checkpoint)?;
                let delay = s.config.action_delay(&s.teacher);
                let parts = StudentParts {
                    student: s.student,
                    camera: s.config.camera,
                    learn: s.config.learn,
                    iteration: s.state.iteration,
                };
                (s.teacher, Some(parts), delay)
            } else {
                let run = tacl_train::export::load_run(run_dir, checkpoint)?;
                let delay = run.config.trained_action_delay(run.iteration);
                (run, None, delay)
            };
        let terrain = tacl_train::terrain::load_terrain(&run.config)?;
        let (map, trials, what) = match trajectory {
            None => {
                let opts = EvalOptions {
                    protocol: protocol_config.clone(),
                    num_envs: 1,
                    num_threads: 1,
                    seed,
                    progress: false,
                    action_delay_steps: None,
                    stochastic: false,
                };
                let (map, trials) = tacl_eval::eval::build_trials(protocol, &run, &terrain, &opts)?;
                (map, trials, format!("{protocol} trial"))
            }
            Some(file) => {
                let all = tacl_tasks::io::load(file).map_err(|e| RenderError::Config {
                    field: "--trajectory".into(),
                    reason: e.to_string(),
                })?;
                let mut trials = Vec::with_capacity(all.len());
                for (k, t) in all.into_iter().enumerate() {
                    t.check_on(&terrain.map).map_err(|r| RenderError::Config {
                        field: "--trajectory".into(),
                        reason: format!("{}: trajectory {k}: {r}", file.display()),
                    })?;
                    trials.push(Trial {
                        waypoints_m: t.waypoints_m,
                        labels: Default::default(),
                    });
                }
                let name = file.file_name().unwrap_or_default().to_string_lossy();
                (terrain.map.clone(), trials, format!("{name} trajectory"))
            }
        };
        let mut env = protocol_config.trial_env(run.config.effective_env());
        // The delay the checkpoint last trained with, as `tacl eval` uses.
        env.control.action_delay_steps = action_delay;
        Ok(Self {
            run,
            student,
            run_dir: run_dir.to_path_buf(),
            map,
            trials,
            what,
            seed,
            env,
        })
    }

    /// A distillation's student reads the yaw errors of `yaw` (its run's
    /// `learn.yaw_source` until this is called); no effect on a teacher.
    pub fn set_student_yaw(&mut self, yaw: tacl_student::config::YawSource) {
        if let Some(s) = &mut self.student {
            s.learn.yaw_source = yaw;
        }
    }

    /// Replays with an action delay of `steps` policy steps instead of the
    /// checkpoint's own; range [0, 7].
    pub fn set_action_delay(&mut self, steps: usize) -> Result<()> {
        if steps > 7 {
            return Err(RenderError::Config {
                field: "--action-delay".into(),
                reason: format!("{steps} steps is outside [0, 7]"),
            });
        }
        self.env.control.action_delay_steps = steps;
        Ok(())
    }

    /// The action delay of the replay, policy steps.
    pub fn action_delay_steps(&self) -> usize {
        self.env.control.action_delay_steps
    }

    /// The trials, as `tacl eval` numbers them.
    pub fn trials(&self) -> &[Trial] {
        &self.trials
    }

    /// The checkpoint's iteration (the student's, for a distillation).
    pub fn iteration(&self) -> u64 {
        self.student
            .as_ref()
            .map_or(self.run.iteration, |s| s.iteration)
    }

    /// The map the trials run on.
    pub fn map(&self) -> &Arc<HeightMap> {
        &self.map
    }

    /// The run's robot.
    pub fn robot(&self) -> Result<tacl_sim::RobotSpec> {
        Ok(self.run.config.robot_spec()?)
    }

    /// Seconds of one policy step.
    pub fn policy_dt_s(&self) -> f64 {
        self.env.policy_dt_s()
    }

    /// How the overlay names a trial ("<protocol> trial", "<file> trajectory").
    pub fn what(&self) -> &str {
        &self.what
    }

    pub(crate) fn trial(&self, k: usize) -> Result<&Trial> {
        self.trials.get(k).ok_or_else(|| RenderError::Config {
            field: "--trial".into(),
            reason: format!(
                "--trial {k} is outside [0, {}) (the {}s of this run)",
                self.trials.len(),
                self.what
            ),
        })
    }

    /// Runs trial `k` to its end, calling `each` before every step and once
    /// more at the end (with the episode's outcome, and the depth frame a
    /// student sees).
    pub(crate) fn episode(
        &self,
        k: usize,
        mut each: impl FnMut(
            &VecEnv,
            u64,
            &[Option<SegmentEnd>],
            Option<&EpisodeInfo>,
            Option<&[f32]>,
        ) -> Result<()>,
    ) -> Result<EpisodeInfo> {
        let trial = self.trial(k)?;
        let mut cfg = self.env.clone();
        cfg.episode.init_at_random_episode_length = false;
        let robot = self.run.config.robot_spec()?;
        let mut env = VecEnv::new(cfg, &robot, self.map.clone(), 1, 1, self.seed)?;
        let mut source = OneTrial(trial.waypoints_m.clone());
        env.reset(&mut source)?;
        let mut teacher = TeacherPolicy(&self.run.ppo);
        let mut student = self.student.as_ref().map(|s| {
            StudentPolicy::new(
                &s.student,
                s.camera.clone(),
                s.learn.yaw_source,
                s.learn.wrap_yaw,
                1,
                self.seed,
            )
        });
        let policy: &mut dyn TrialPolicy = match student.as_mut() {
            Some(s) => s,
            None => &mut teacher,
        };
        policy.start(&env)?;
        let mut ends: Vec<Option<SegmentEnd>> = vec![None; trial.waypoints_m.len() - 1];
        let mut step = 0u64;
        loop {
            let policy: &mut dyn TrialPolicy = match student.as_mut() {
                Some(s) => s,
                None => &mut teacher,
            };
            let actions = policy.act(&env)?;
            let depth = student.as_ref().and_then(|s| s.frame(0));
            if let Some(e) = env.finished_episodes().first().cloned() {
                each(&env, step, &ends, Some(&e), depth)?;
                return Ok(e);
            }
            each(&env, step, &ends, None, depth)?;
            env.step(&actions, &mut source)?;
            let policy: &mut dyn TrialPolicy = match student.as_mut() {
                Some(s) => s,
                None => &mut teacher,
            };
            policy.stepped(&env)?;
            step += 1;
            for s in env.segment_outcomes() {
                if let Some(e) = ends.get_mut(s.segment as usize) {
                    *e = Some(s.end);
                }
            }
        }
    }

    /// How trial `k` ends when replayed (not drawn).
    pub fn outcome(&self, k: usize) -> Result<EpisodeInfo> {
        self.episode(k, |_, _, _, _, _| Ok(()))
    }
}
