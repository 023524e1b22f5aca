//! The closed TACL loop (paper section "The loop"), without a simulator: it
//! hands out tasks, takes segment labels and episode results, and at each
//! trigger refits the difficulty model on balanced queues of labels and draws
//! the next task set with the MCMC sampler.
//!
//! Evaluation rollouts run alongside training: the first `eval_fraction` of the
//! environments always run uniformly random feasible trajectories (RandST's
//! sampler) and only their segments are labelled, so the labels measure the
//! current policy on the whole map, as the paper's evaluation rollouts do,
//! without a separate rollout phase.

mod config;
mod ranks;
mod update;

use std::collections::{HashMap, VecDeque};
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_descriptors::{DescriptorBatch, SegmentRef};
use tacl_tasks::{HardEnergy, RandomFeasibleSampler, SamplerConfig, Trajectory};

pub use crate::records::{Refit, TaclDraws, TaclState, Trigger, UpdateLog, UpdateRecord};
pub use config::TaclConfig;
pub use ranks::{RankLabels, TaskSet};

use crate::evaluator::Evaluator;
use crate::queues::BalancedQueues;
use crate::{Result, config_err};

const EVAL_BIT: u64 = 1 << 62;

/// The loop.
pub struct Tacl {
    cfg: TaclConfig,
    energy: HardEnergy,
    random: RandomFeasibleSampler,
    rng: ChaCha8Rng,
    evaluator: Evaluator,
    queues: BalancedQueues,
    labels: VecDeque<(SegmentRef, bool)>,
    tasks: Vec<Trajectory>,
    live: HashMap<u64, Trajectory>,
    next_id: u64,
    eval_envs: usize,
    last_update: u64,
    updates: u64,
    fitted: bool,
    completions: VecDeque<f32>,
    seed: u64,
    /// On a rank of several: what it labelled since rank 0 last collected.
    outbox: Option<RankLabels>,
}

impl Tacl {
    /// The loop for `num_envs` environments on `energy`'s map; `cvae` picks
    /// the paper's model, otherwise the no-CVAE ablation.
    pub fn new(
        cfg: TaclConfig,
        energy: HardEnergy,
        sampler_cfg: SamplerConfig,
        num_envs: usize,
        cvae: bool,
        seed: u64,
    ) -> Result<Self> {
        cfg.validate()?;
        let evaluator = Evaluator::new(&cfg.descriptors, &cfg.model, cvae)?;
        let random = RandomFeasibleSampler::new(energy.clone(), sampler_cfg)
            .map_err(|e| config_err("tasks", e.to_string()))?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut random = random;
        // Before the first update the task set is random feasible (the
        // evaluator knows nothing yet), over easy ground if asked.
        let tasks = (0..cfg.sampler.chains)
            .map(|_| initial_task(&mut random, &mut rng, &energy, cfg.initial_max_crossed_m))
            .collect::<Result<Vec<_>>>()?;
        let eval_envs =
            ((num_envs as f32 * cfg.eval_fraction).round() as usize).clamp(1, num_envs.max(2) - 1);
        Ok(Self {
            queues: BalancedQueues::new(cfg.queue_size)?,
            labels: VecDeque::new(),
            energy,
            random,
            rng,
            evaluator,
            tasks,
            live: HashMap::new(),
            next_id: 0,
            eval_envs,
            last_update: 0,
            updates: 0,
            fitted: false,
            completions: VecDeque::new(),
            seed,
            outbox: None,
            cfg,
        })
    }

    /// Environments `0 .. eval_envs()` run evaluation rollouts.
    pub fn eval_envs(&self) -> usize {
        self.eval_envs
    }

    /// Reseeds the draws (at a restart every environment gets a new task, so
    /// the handed-out trajectories are forgotten).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.seed = seed;
        self.live.clear();
    }

    /// What a restart would reset of the draws: the random stream, the
    /// next id and the trajectories handed out (this rank's own, where
    /// [`TaclState`] is rank 0's).
    pub fn draws(&self) -> TaclDraws {
        let mut live: Vec<(u64, Trajectory)> =
            self.live.iter().map(|(k, t)| (*k, t.clone())).collect();
        live.sort_by_key(|x| x.0);
        TaclDraws {
            rng: tacl_tasks::rng_state::RngState::of(&self.rng),
            seed: self.seed,
            next_id: self.next_id,
            live,
        }
    }

    /// Continues the draws of [`Self::draws`].
    pub fn set_draws(&mut self, d: TaclDraws) {
        self.rng = d.rng.rng();
        self.seed = d.seed;
        self.next_id = d.next_id;
        self.live = d.live.into_iter().collect();
    }

    /// The next trajectory of environment `env`.
    pub fn next_task(&mut self, env: usize) -> Result<Trajectory> {
        let mut t = if env < self.eval_envs {
            let mut t = self
                .random
                .sample(&mut self.rng)
                .map_err(|e| config_err("tasks", e.to_string()))?;
            t.id = EVAL_BIT | self.next_id;
            t
        } else {
            let k = self.rng.random_range(0..self.tasks.len());
            let mut t = self.tasks[k].clone();
            t.id = self.next_id;
            t
        };
        self.next_id = (self.next_id + 1) % EVAL_BIT;
        t.level = None;
        self.live.insert(t.id, t.clone());
        Ok(t)
    }

    /// A segment label from the environment (only evaluation rollouts count).
    pub fn record_segment(&mut self, trajectory_id: u64, segment: usize, success: bool) {
        if trajectory_id & EVAL_BIT == 0 {
            return;
        }
        if let Some(t) = self.live.get(&trajectory_id)
            && segment < t.num_segments()
        {
            let s = SegmentRef::of(t, segment);
            self.push_label(s, !success);
        }
    }

    fn push_label(&mut self, s: SegmentRef, failed: bool) {
        self.queues.push(s, failed);
        self.labels.push_back((s, failed));
        if self.labels.len() > 2 * self.cfg.queue_size {
            self.labels.pop_front();
        }
        if let Some(o) = &mut self.outbox {
            o.labels.push((s, failed));
        }
    }

    /// An episode ended: its trajectory is done; curriculum tasks feed the
    /// completion trigger.
    pub fn record_episode(&mut self, trajectory_id: u64, completion: f32) {
        if self.live.remove(&trajectory_id).is_some() && trajectory_id & EVAL_BIT == 0 {
            self.push_completion(completion);
        }
    }

    fn push_completion(&mut self, completion: f32) {
        self.completions.push_back(completion);
        if self.completions.len() > self.cfg.completion_window {
            self.completions.pop_front();
        }
        if let Some(o) = &mut self.outbox {
            o.completions.push(completion);
        }
    }

    /// Labels held (successes, failures).
    pub fn label_counts(&self) -> (usize, usize) {
        self.queues.lens()
    }

    /// Mean waypoint completion on curriculum tasks.
    pub fn completion(&self) -> f64 {
        if self.completions.is_empty() {
            return 0.0;
        }
        self.completions.iter().map(|&c| c as f64).sum::<f64>() / self.completions.len() as f64
    }

    /// The current task set.
    pub fn tasks(&self) -> &[Trajectory] {
        &self.tasks
    }

    fn describe(&self, segs: &[SegmentRef]) -> DescriptorBatch {
        self.evaluator.describe(self.energy.map(), segs)
    }

    /// The state a checkpoint keeps (the model weights go through
    /// [`Self::save`] or [`Self::save_model`]).
    pub fn state(&self) -> TaclState {
        let (success_queue, failure_queue) = self.queues.contents();
        TaclState {
            tasks: self.tasks.clone(),
            labels: self.labels.iter().copied().collect(),
            last_update: self.last_update,
            updates: self.updates,
            fitted: self.fitted,
            completions: self.completions.iter().copied().collect(),
            prior_logit_shift: self.evaluator.shift(),
            success_queue,
            failure_queue,
            next_id: self.next_id,
        }
    }

    /// Restores [`Self::state`].
    pub fn restore(&mut self, s: TaclState) {
        self.tasks = s.tasks;
        self.queues = BalancedQueues::new(self.cfg.queue_size).expect("validated size");
        self.labels.clear();
        let saved_queues = !(s.success_queue.is_empty() && s.failure_queue.is_empty());
        for (seg, failed) in s.labels {
            if !saved_queues {
                self.queues.push(seg, failed);
            }
            self.labels.push_back((seg, failed));
        }
        for seg in s.success_queue {
            self.queues.push(seg, false);
        }
        for seg in s.failure_queue {
            self.queues.push(seg, true);
        }
        self.next_id = s.next_id;
        self.last_update = s.last_update;
        self.updates = s.updates;
        self.fitted = s.fitted;
        self.completions = s.completions.into_iter().collect();
        self.evaluator.set_shift(s.prior_logit_shift);
    }

    /// Writes the model's weights to `path`.
    pub fn save_model(&self, path: &Path) -> Result<()> {
        self.evaluator.save_file(path)
    }

    /// Reads the model's weights from `path`.
    pub fn load_model(&mut self, path: &Path) -> Result<()> {
        self.evaluator.load_file(path)
    }

    /// Writes the loop's part of a checkpoint into `dir` (its `tasks/`
    /// folder): the state and the evaluator's weights.
    pub fn save(&self, dir: &Path) -> Result<()> {
        self.state().write(dir)?;
        self.evaluator.save(dir)
    }

    /// Restores what [`Self::save`] wrote.
    pub fn load(&mut self, dir: &Path) -> Result<()> {
        let s = TaclState::read(dir)?;
        let fitted = s.fitted;
        self.restore(s);
        if fitted || self.evaluator.weights_path(dir).exists() {
            self.evaluator.load(dir)?;
        }
        Ok(())
    }

    /// Predicted failure probability of each of `segments` under the current
    /// model, prior-corrected as the sampler reads it.
    pub fn predict_segments(&self, segments: &[SegmentRef]) -> Vec<f32> {
        self.evaluator.predict(self.energy.map(), segments)
    }

    /// Curriculum updates so far (adopted or not).
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Whether a model has been fitted yet.
    pub fn is_fitted(&self) -> bool {
        self.fitted
    }

    /// The model's name.
    pub fn model_name(&self) -> &'static str {
        self.evaluator.model_name()
    }
}

/// A random feasible trajectory each of whose segments crosses at most
/// `max_crossed_m` (0: any); the flattest of the draws where none does.
fn initial_task(
    random: &mut RandomFeasibleSampler,
    rng: &mut ChaCha8Rng,
    energy: &HardEnergy,
    max_crossed_m: f32,
) -> Result<Trajectory> {
    const TRIES: usize = 256;
    let mut best: Option<(f32, Trajectory)> = None;
    for _ in 0..TRIES {
        let t = random
            .sample(rng)
            .map_err(|e| config_err("tasks", e.to_string()))?;
        if max_crossed_m <= 0.0 {
            return Ok(t);
        }
        let w = &t.waypoints_m;
        let crossed = w
            .windows(2)
            .map(|s| energy.map().range_along_m(s[0], s[1]))
            .fold(0.0f32, f32::max);
        if crossed <= max_crossed_m {
            return Ok(t);
        }
        if best.as_ref().is_none_or(|b| crossed < b.0) {
            best = Some((crossed, t));
        }
    }
    Ok(best.expect("at least one draw").1)
}
