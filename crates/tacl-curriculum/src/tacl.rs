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

use std::collections::{HashMap, VecDeque};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, SegmentRef, describe};
use tacl_learn::tch::Device;
use tacl_tasks::{HardEnergy, RandomFeasibleSampler, SamplerConfig, Trajectory};

use crate::models::{
    CvaeEvaluator, DifficultyModel, ModelConfig, NoCvaeEvaluator, prior_logit_shift,
    shift_probabilities,
};
use crate::queues::BalancedQueues;
use crate::sampler::{self, McmcConfig, SamplerStats, SegmentScorer};
use crate::{Result, config_err};

/// Settings of the loop. The paper leaves them open; the defaults are sized
/// for the CPU profile (see docs/curriculum.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaclConfig {
    /// Update when the mean waypoint completion on the current tasks reaches
    /// this (kappa_wp). Range (0, 1].
    pub kappa_wp: f32,
    /// ... or when this many policy iterations have passed (K_upd). Range [1, 10^6].
    pub update_every_iterations: u64,
    /// No update sooner than this many iterations after the last. Range [1, K_upd].
    pub min_update_gap_iterations: u64,
    /// Episodes on curriculum tasks averaged for the completion trigger. Range [1, 10^6].
    pub completion_window: usize,
    /// Fraction of the environments running evaluation rollouts. Range (0, 1).
    pub eval_fraction: f32,
    /// Capacity of each label queue. Range [1, 10^7].
    pub queue_size: usize,
    /// Labels of each class needed before the first update. Range [1, queue_size].
    pub min_labels_per_class: usize,
    /// Fraction of the balanced set held out to measure the evaluator. Range [0, 0.5].
    pub holdout_fraction: f32,
    /// Descriptor geometry.
    pub descriptors: DescriptorConfig,
    /// Model sizes and training.
    pub model: ModelConfig,
    /// The sampler.
    pub sampler: McmcConfig,
    /// Correct the evaluator, trained on balanced queues, to the failure rate
    /// of the recent evaluation labels before the sampler reads it, so that a
    /// target d_tar means that failure probability under the current policy
    /// (the paper reads D_k directly; with balanced classes that overstates
    /// difficulty whenever the policy fails less than half its segments).
    pub prior_correction: bool,
    /// Before the first adopted update, curriculum environments run random
    /// feasible trajectories each of whose segments crosses a height range
    /// of at most this, m; 0 draws any (the paper's random start). An easy
    /// start, as legged_gym starts its robots on the lowest levels. Where the
    /// map has too little such ground, the flattest of a few hundred draws.
    /// Range [0, 10].
    pub initial_max_crossed_m: f32,
    /// An update keeps the current task set when the refitted evaluator's
    /// held-out accuracy is below this (an evaluator at chance would steer
    /// the sampler by noise); the model is refitted either way. 0 adopts
    /// every update (the paper). Range [0, 1); above 0 needs
    /// `holdout_fraction` above 0.
    pub min_adopt_accuracy: f32,
}

impl Default for TaclConfig {
    fn default() -> Self {
        Self {
            kappa_wp: 0.8,
            update_every_iterations: 200,
            min_update_gap_iterations: 20,
            completion_window: 200,
            eval_fraction: 0.25,
            queue_size: 4096,
            min_labels_per_class: 128,
            holdout_fraction: 0.1,
            descriptors: DescriptorConfig::default(),
            model: ModelConfig::default(),
            sampler: McmcConfig::default(),
            prior_correction: true,
            initial_max_crossed_m: 0.0,
            min_adopt_accuracy: 0.0,
        }
    }
}

impl TaclConfig {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, r: String| Err(config_err(&format!("curriculum.{f}"), r));
        if !(self.kappa_wp > 0.0 && self.kappa_wp <= 1.0) {
            return bad(
                "kappa_wp",
                format!("{} is outside the range (0, 1]", self.kappa_wp),
            );
        }
        if !(1..=1_000_000).contains(&self.update_every_iterations) {
            return bad(
                "update_every_iterations",
                format!(
                    "{} is outside the range [1, 10^6]",
                    self.update_every_iterations
                ),
            );
        }
        if !(1..=self.update_every_iterations).contains(&self.min_update_gap_iterations) {
            return bad(
                "min_update_gap_iterations",
                format!(
                    "{} is outside the range [1, update_every_iterations]",
                    self.min_update_gap_iterations
                ),
            );
        }
        if !(1..=1_000_000).contains(&self.completion_window) {
            return bad(
                "completion_window",
                format!("{} is outside the range [1, 10^6]", self.completion_window),
            );
        }
        if !(self.eval_fraction > 0.0 && self.eval_fraction < 1.0) {
            return bad(
                "eval_fraction",
                format!("{} is outside the range (0, 1)", self.eval_fraction),
            );
        }
        if !(1..=10_000_000).contains(&self.queue_size) {
            return bad(
                "queue_size",
                format!("{} is outside the range [1, 10^7]", self.queue_size),
            );
        }
        if !(1..=self.queue_size).contains(&self.min_labels_per_class) {
            return bad(
                "min_labels_per_class",
                format!(
                    "{} is outside the range [1, queue_size]",
                    self.min_labels_per_class
                ),
            );
        }
        if !(0.0..=0.5).contains(&self.holdout_fraction) {
            return bad(
                "holdout_fraction",
                format!("{} is outside the range [0, 0.5]", self.holdout_fraction),
            );
        }
        if !(0.0..=10.0).contains(&self.initial_max_crossed_m) {
            return bad(
                "initial_max_crossed_m",
                format!(
                    "{} is outside the range [0, 10]",
                    self.initial_max_crossed_m
                ),
            );
        }
        if !(0.0..1.0).contains(&self.min_adopt_accuracy) {
            return bad(
                "min_adopt_accuracy",
                format!("{} is outside the range [0, 1)", self.min_adopt_accuracy),
            );
        }
        if self.min_adopt_accuracy > 0.0 && self.holdout_fraction <= 0.0 {
            return bad(
                "min_adopt_accuracy",
                format!(
                    "{} needs held-out labels, but holdout_fraction is 0",
                    self.min_adopt_accuracy
                ),
            );
        }
        self.descriptors
            .validate()
            .map_err(|e| config_err("curriculum.descriptors", e.to_string()))?;
        self.model.validate()?;
        self.sampler.validate()
    }
}

/// What one curriculum update did (logged, and saved with its trajectories).
#[derive(Clone, Debug, Default, Serialize)]
pub struct UpdateLog {
    /// Updates so far, this one included.
    pub update: u64,
    /// Policy iteration of the update.
    pub iteration: u64,
    /// Why: `completion` or `schedule`.
    pub trigger: String,
    /// Whether the sampled task set replaced the old one (false: the
    /// evaluator's held-out accuracy was below `min_adopt_accuracy`, the old
    /// set was kept and scored by the refitted model).
    pub adopted: bool,
    /// Mean waypoint completion on curriculum tasks at the trigger.
    pub completion: f64,
    /// Balanced training labels.
    pub train_labels: usize,
    /// Evaluator accuracy on held-out labels (before the refit: the previous
    /// model on new data; then after).
    pub accuracy_before: Option<f64>,
    /// Accuracy after the refit.
    pub accuracy: Option<f64>,
    /// Expected calibration error on the held-out labels (10 bins).
    pub calibration_error: Option<f64>,
    /// Sampler figures.
    pub sampler: SamplerStats,
    /// Mean predicted difficulty of the new tasks' segments.
    pub mean_predicted_difficulty: f64,
    /// Failure rate of the recent evaluation labels (the prior of the
    /// correction).
    pub label_failure_rate: f64,
    /// Logit shift applied to the evaluator (0 without prior correction).
    pub prior_logit_shift: f32,
    /// Seconds of the whole update.
    pub seconds: f64,
    /// The new task set.
    #[serde(skip)]
    pub trajectories: Vec<Trajectory>,
    /// Predicted difficulty per segment of the new tasks.
    #[serde(skip)]
    pub difficulties: Vec<Vec<f32>>,
}

const EVAL_BIT: u64 = 1 << 62;

/// The state of the loop that a checkpoint keeps.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TaclState {
    /// The current task set.
    pub tasks: Vec<Trajectory>,
    /// Labels: (segment, failed), oldest first.
    pub labels: Vec<(SegmentRef, bool)>,
    /// Iteration of the last update.
    pub last_update: u64,
    /// Updates so far.
    pub updates: u64,
    /// Whether a model has been fitted.
    pub fitted: bool,
    /// Recent completions on curriculum tasks.
    pub completions: Vec<f32>,
    /// Logit shift of the prior correction at the last update.
    #[serde(default)]
    pub prior_logit_shift: f32,
    /// The success queue, oldest first. Empty in checkpoints written before
    /// 2026-12-15, which rebuilt the queues from `labels`: that lost the
    /// failures older than the label window, so a resumed run fitted its next
    /// evaluator on other labels than an uninterrupted one.
    #[serde(default)]
    pub success_queue: Vec<SegmentRef>,
    /// The failure queue, oldest first.
    #[serde(default)]
    pub failure_queue: Vec<SegmentRef>,
    /// Id of the next trajectory handed out.
    #[serde(default)]
    pub next_id: u64,
}

/// The loop.
pub struct Tacl {
    cfg: TaclConfig,
    energy: HardEnergy,
    random: RandomFeasibleSampler,
    rng: ChaCha8Rng,
    model: Box<dyn DifficultyModel>,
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
    shift: f32,
}

/// The model as the sampler reads it: prior-corrected.
struct Scorer<'a>(&'a dyn DifficultyModel, f32);

impl SegmentScorer for Scorer<'_> {
    fn score(&self, b: &DescriptorBatch) -> Vec<f32> {
        let mut p = self.0.predict(b);
        shift_probabilities(&mut p, self.1);
        p
    }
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
        let d = &cfg.descriptors;
        let model: Box<dyn DifficultyModel> = if cvae {
            Box::new(CvaeEvaluator::new(
                d.cells(),
                cfg.model.clone(),
                Device::Cpu,
            )?)
        } else {
            Box::new(NoCvaeEvaluator::new(
                d.rows,
                d.cols,
                cfg.model.clone(),
                Device::Cpu,
            )?)
        };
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
            model,
            tasks,
            live: HashMap::new(),
            next_id: 0,
            eval_envs,
            last_update: 0,
            updates: 0,
            fitted: false,
            completions: VecDeque::new(),
            seed,
            shift: 0.0,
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
            self.queues.push(s, !success);
            self.labels.push_back((s, !success));
            if self.labels.len() > 2 * self.cfg.queue_size {
                self.labels.pop_front();
            }
        }
    }

    /// An episode ended: its trajectory is done; curriculum tasks feed the
    /// completion trigger.
    pub fn record_episode(&mut self, trajectory_id: u64, completion: f32) {
        if self.live.remove(&trajectory_id).is_some() && trajectory_id & EVAL_BIT == 0 {
            self.completions.push_back(completion);
            if self.completions.len() > self.cfg.completion_window {
                self.completions.pop_front();
            }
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
        let mut b = DescriptorBatch::new(self.cfg.descriptors.cells());
        describe(self.energy.map(), &self.cfg.descriptors, segs, &mut b);
        b
    }

    /// Called after policy iteration `iteration`: updates when triggered and
    /// enough labels are held.
    pub fn maybe_update(&mut self, iteration: u64) -> Result<Option<UpdateLog>> {
        let since = iteration.saturating_sub(self.last_update);
        let completion = self.completion();
        let full_window = self.completions.len() >= self.cfg.completion_window.min(32);
        let trigger = if since >= self.cfg.update_every_iterations {
            "schedule"
        } else if since >= self.cfg.min_update_gap_iterations
            && full_window
            && completion >= self.cfg.kappa_wp as f64
        {
            "completion"
        } else {
            return Ok(None);
        };
        let (ns, nf) = self.queues.lens();
        if ns.min(nf) < self.cfg.min_labels_per_class {
            return Ok(None);
        }
        let t0 = Instant::now();
        let mut set = self.queues.balanced();
        // Hold out a random part, the same for the models before and after.
        for i in (1..set.len()).rev() {
            let j = self.rng.random_range(0..=i);
            set.swap(i, j);
        }
        let n_hold = (set.len() as f32 * self.cfg.holdout_fraction) as usize;
        let (hold, train) = set.split_at(n_hold);
        let accuracy_of =
            |m: &dyn DifficultyModel, s: &[(SegmentRef, bool)], me: &Self| -> (f64, f64) {
                let segs: Vec<SegmentRef> = s.iter().map(|x| x.0).collect();
                let p = m.predict(&me.describe(&segs));
                let acc = p.iter().zip(s).filter(|(p, x)| (**p > 0.5) == x.1).count() as f64
                    / s.len().max(1) as f64;
                // Expected calibration error over 10 bins.
                let mut bins = [(0.0f64, 0.0f64, 0usize); 10];
                for (p, x) in p.iter().zip(s) {
                    let b = ((*p * 10.0) as usize).min(9);
                    bins[b].0 += *p as f64;
                    bins[b].1 += f64::from(u8::from(x.1));
                    bins[b].2 += 1;
                }
                let ece = bins
                    .iter()
                    .filter(|b| b.2 > 0)
                    .map(|b| (b.0 - b.1).abs())
                    .sum::<f64>()
                    / s.len().max(1) as f64;
                (acc, ece)
            };
        let accuracy_before = (self.fitted && !hold.is_empty())
            .then(|| accuracy_of(self.model.as_ref(), hold, self).0);
        let segs: Vec<SegmentRef> = train.iter().map(|x| x.0).collect();
        let y: Vec<f32> = train.iter().map(|x| f32::from(u8::from(x.1))).collect();
        let batch = self.describe(&segs);
        self.model.fit(&batch, &y, &mut self.rng);
        self.fitted = true;
        let (accuracy, calibration_error) = if hold.is_empty() {
            (None, None)
        } else {
            let (a, e) = accuracy_of(self.model.as_ref(), hold, self);
            (Some(a), Some(e))
        };
        let label_failure_rate =
            self.labels.iter().filter(|x| x.1).count() as f64 / self.labels.len().max(1) as f64;
        self.shift = if self.cfg.prior_correction {
            prior_logit_shift(label_failure_rate)
        } else {
            0.0
        };
        let min_acc = f64::from(self.cfg.min_adopt_accuracy);
        let adopted = min_acc <= 0.0 || accuracy.is_some_and(|a| a >= min_acc);
        let (stats, difficulties) = if adopted {
            let seed = self.rng.random();
            let sampled = sampler::run(
                &self.energy,
                &self.cfg.descriptors,
                &Scorer(self.model.as_ref(), self.shift),
                &self.tasks,
                &self.cfg.sampler,
                seed,
            )?;
            // Infeasible final states are replaced by random feasible ones.
            let mut tasks = sampled.trajectories;
            for t in tasks.iter_mut() {
                if !self.energy.is_feasible(t) {
                    *t = self
                        .random
                        .sample(&mut self.rng)
                        .map_err(|e| config_err("tasks", e.to_string()))?;
                }
            }
            self.tasks = tasks;
            (sampled.stats, sampled.difficulties)
        } else {
            // The evaluator is not trusted yet: the set stays, scored by the
            // refitted model for the log.
            let d = self
                .tasks
                .iter()
                .map(|t| {
                    let segs: Vec<SegmentRef> = (0..t.num_segments())
                        .map(|i| SegmentRef::of(t, i))
                        .collect();
                    self.predict_segments(&segs)
                })
                .collect();
            (SamplerStats::default(), d)
        };
        self.last_update = iteration;
        self.updates += 1;
        self.completions.clear();
        let n_seg: usize = difficulties.iter().map(Vec::len).sum();
        let mean_d = difficulties
            .iter()
            .flatten()
            .map(|&d| d as f64)
            .sum::<f64>()
            / n_seg.max(1) as f64;
        Ok(Some(UpdateLog {
            update: self.updates,
            iteration,
            trigger: trigger.into(),
            adopted,
            completion,
            train_labels: train.len(),
            accuracy_before,
            accuracy,
            calibration_error,
            sampler: stats,
            mean_predicted_difficulty: mean_d,
            label_failure_rate,
            prior_logit_shift: self.shift,
            seconds: t0.elapsed().as_secs_f64(),
            trajectories: self.tasks.clone(),
            difficulties,
        }))
    }

    /// The state a checkpoint keeps (the model weights go through
    /// [`Self::save_model`]).
    pub fn state(&self) -> TaclState {
        let (success_queue, failure_queue) = self.queues.contents();
        TaclState {
            tasks: self.tasks.clone(),
            labels: self.labels.iter().copied().collect(),
            last_update: self.last_update,
            updates: self.updates,
            fitted: self.fitted,
            completions: self.completions.iter().copied().collect(),
            prior_logit_shift: self.shift,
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
        self.shift = s.prior_logit_shift;
    }

    /// Writes the model's weights.
    pub fn save_model(&self, path: &std::path::Path) -> Result<()> {
        self.model.save(path)
    }

    /// Reads the model's weights.
    pub fn load_model(&mut self, path: &std::path::Path) -> Result<()> {
        self.model.load(path)
    }

    /// Predicted failure probability of each of `segments` under the current
    /// model, prior-corrected as the sampler reads it (evaluation of a
    /// checkpoint's evaluator on new labels).
    pub fn predict_segments(&self, segments: &[SegmentRef]) -> Vec<f32> {
        let mut p = self.model.predict(&self.describe(segments));
        shift_probabilities(&mut p, self.shift);
        p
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
        self.model.name()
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
