//! Running trials through the vectorised environments with a trained actor.

use std::sync::Arc;

use indicatif::ProgressBar;
use tacl_learn::Ppo;
use tacl_sim::{EnvConfig, RobotSpec, SegmentOutcome, SimError, TaskSource, Trajectory, VecEnv};
use tacl_terrain::HeightMap;

use crate::error::Result;
use crate::protocol::Trial;

/// Task id of the filler an environment runs once every trial is handed out.
const FILLER: u64 = u64::MAX;

/// How a trial ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrialOutcome {
    /// Every waypoint reached.
    pub success: bool,
    /// Waypoints reached (the start excluded).
    pub goals_reached: u32,
    /// Waypoints to reach.
    pub num_goals: u32,
    /// The episode ended in a fall.
    pub fell: bool,
}

/// Rollout sizes.
#[derive(Clone, Debug)]
pub struct RolloutConfig {
    /// Parallel environments (at most the number of trials are used).
    pub num_envs: usize,
    /// Simulation threads.
    pub num_threads: usize,
    /// Seed of the environments' draws.
    pub seed: u64,
    /// The robot (the run's own).
    pub robot: RobotSpec,
}

/// What acts in the trials: the teacher's deployed actor ([`TeacherPolicy`])
/// or a policy with state of its own (the depth student, with its cameras).
pub trait TrialPolicy {
    /// Called once the environments exist and are reset.
    fn start(&mut self, env: &VecEnv) -> Result<()>;
    /// The actions (`num_envs x 12`) for the environments' observations.
    fn act(&mut self, env: &VecEnv) -> Result<Vec<f32>>;
    /// Called after every step of the environments.
    fn stepped(&mut self, env: &VecEnv) -> Result<()>;
}

/// The deterministic actor of a learner: the deployed teacher (estimator
/// where the run has one, no action noise).
pub struct TeacherPolicy<'a>(pub &'a Ppo);

impl TrialPolicy for TeacherPolicy<'_> {
    fn start(&mut self, _env: &VecEnv) -> Result<()> {
        Ok(())
    }

    fn act(&mut self, env: &VecEnv) -> Result<Vec<f32>> {
        Ok(self.0.act_deterministic(env.observations()))
    }

    fn stepped(&mut self, _env: &VecEnv) -> Result<()> {
        Ok(())
    }
}

/// The policy that collects a training rollout: actions sampled around the
/// mean with the learned std, from libtorch's generator seeded at the start.
pub struct TrainingPolicy<'a> {
    ppo: &'a Ppo,
    seed: u64,
}

impl<'a> TrainingPolicy<'a> {
    /// `ppo`'s training policy, its draws seeded from `seed`.
    pub fn new(ppo: &'a Ppo, seed: u64) -> Self {
        Self { ppo, seed }
    }
}

impl TrialPolicy for TrainingPolicy<'_> {
    fn start(&mut self, _env: &VecEnv) -> Result<()> {
        tacl_learn::tch::manual_seed((self.seed & i64::MAX as u64) as i64);
        Ok(())
    }

    fn act(&mut self, env: &VecEnv) -> Result<Vec<f32>> {
        Ok(self.ppo.act(env.observations(), false).actions)
    }

    fn stepped(&mut self, _env: &VecEnv) -> Result<()> {
        Ok(())
    }
}

/// Hands out the trials in order, task id = trial index, then fillers.
struct TrialQueue<'a> {
    trials: &'a [Trial],
    next: usize,
}

impl TaskSource for TrialQueue<'_> {
    fn next_task(&mut self, _env: usize, task: &mut Trajectory) -> tacl_sim::Result<()> {
        let i = self.next.min(self.trials.len() - 1);
        task.id = if self.next < self.trials.len() {
            self.next as u64
        } else {
            FILLER
        };
        self.next += 1;
        task.level = None;
        task.waypoints_m.clear();
        task.waypoints_m
            .extend_from_slice(&self.trials[i].waypoints_m);
        Ok(())
    }
}

/// Runs every trial once with `policy` and returns its outcome, in trial
/// order, and the labelled segments of the trials (trajectory id = trial
/// index).
pub fn run_trials(
    policy: &mut dyn TrialPolicy,
    env_cfg: &EnvConfig,
    map: Arc<HeightMap>,
    trials: &[Trial],
    rc: &RolloutConfig,
    bar: Option<&ProgressBar>,
) -> Result<(Vec<TrialOutcome>, Vec<SegmentOutcome>)> {
    if trials.is_empty() {
        return Ok((Vec::new(), Vec::new()));
    }
    let mut cfg = env_cfg.clone();
    // Full episodes from the start: no random initial episode counter.
    cfg.episode.init_at_random_episode_length = false;
    let n_envs = rc.num_envs.min(trials.len()).max(1);
    for t in trials {
        tacl_tasks::check_waypoints(&t.waypoints_m, &map).map_err(|reason| SimError::Task {
            id: 0,
            env: 0,
            reason,
        })?;
    }
    let mut env = VecEnv::new(cfg, &rc.robot, map, n_envs, rc.num_threads, rc.seed)?;
    let mut queue = TrialQueue { trials, next: 0 };
    env.reset(&mut queue)?;
    policy.start(&env)?;
    let mut outcomes: Vec<Option<TrialOutcome>> = vec![None; trials.len()];
    let mut segments = Vec::new();
    let mut done = 0usize;
    while done < trials.len() {
        let actions = policy.act(&env)?;
        env.step(&actions, &mut queue)?;
        policy.stepped(&env)?;
        segments.extend(
            env.segment_outcomes()
                .iter()
                .filter(|s| s.trajectory_id != FILLER)
                .cloned(),
        );
        for e in env.finished_episodes() {
            if e.trajectory_id == FILLER {
                continue;
            }
            let slot = &mut outcomes[e.trajectory_id as usize];
            if slot.is_none() {
                *slot = Some(TrialOutcome {
                    success: e.success,
                    goals_reached: e.goals_reached,
                    num_goals: e.num_goals,
                    fell: e.fell,
                });
                done += 1;
                if let Some(b) = bar {
                    b.inc(1);
                }
            }
        }
    }
    Ok((
        outcomes
            .into_iter()
            .map(|o| o.unwrap_or_default())
            .collect(),
        segments,
    ))
}
