//! `tacl bench curriculum`: the curriculum checked against a known answer.
//! The policy is replaced by [`CapabilityModel`], whose failure probability
//! of every segment is known, so the evaluator's accuracy can be set against
//! the Bayes-optimal one, the sampler's calibration against the truth, and the
//! sampled terrain against the capability.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, SegmentRef, describe, segments_of};
use tacl_tasks::{HardEnergy, RandomFeasibleSampler, SamplerConfig, Trajectory};
use tch::Device;

use crate::Result;
use crate::models::{
    CvaeEvaluator, DifficultyModel, ModelConfig, NoCvaeEvaluator, prior_logit_shift,
    shift_probabilities,
};
use crate::queues::BalancedQueues;
use crate::sampler::{self, McmcConfig, Sampled};
use crate::synthetic::CapabilityModel;

/// Repetitions of the timed sampler run (the median is reported).
pub const SAMPLER_TIMING_RUNS: usize = 5;

/// Sizes of the benchmark.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Random feasible trajectories labelled for training.
    pub train_trajectories: usize,
    /// Random feasible trajectories labelled for the held-out set.
    pub test_trajectories: usize,
    /// Queue capacity per class.
    pub queue_size: usize,
    /// Capabilities of the sweep, m (increasing).
    pub capabilities_m: Vec<f32>,
    /// Descriptor geometry.
    pub descriptors: DescriptorConfig,
    /// Models.
    pub model: ModelConfig,
    /// Sampler.
    pub sampler: McmcConfig,
    /// Seed.
    pub seed: u64,
    /// Correct the evaluators to the labels' failure rate (as the loop does).
    pub prior_correction: bool,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            train_trajectories: 16000,
            test_trajectories: 3000,
            queue_size: 4096,
            capabilities_m: vec![0.15, 0.3, 0.45],
            descriptors: DescriptorConfig::default(),
            model: ModelConfig::default(),
            sampler: McmcConfig::default(),
            seed: 1,
            prior_correction: true,
        }
    }
}

/// The figures of the benchmark (the JSON of `tacl bench curriculum`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct CurriculumBench {
    /// Accuracy of the CVAE evaluator on held-out balanced labels.
    pub evaluator_accuracy: f64,
    /// Accuracy of the Bayes classifier (known probabilities) on the same set.
    pub bayes_accuracy: f64,
    /// Accuracy of the no-CVAE evaluator on the same set.
    pub evaluator_accuracy_nocvae: f64,
    /// Mean over target bins of |true failure rate of the sampled segments - target|.
    pub calibration_error: f64,
    /// Per bin: (mean target, true failure rate, segments).
    pub calibration_bins: Vec<(f64, f64, usize)>,
    /// Capabilities of the sweep, m.
    pub capabilities_m: Vec<f32>,
    /// Mean height a sampled segment asks the robot to cross, per capability,
    /// m: its largest climb over the model's window, or its largest drop
    /// weighted as the model weighs drops (the model's difficulty without the
    /// turn), so that a drop and a climb count as the model finds them hard.
    pub mean_crossed_height_by_capability: Vec<f64>,
    /// The same for uniformly random feasible segments, m (reference).
    pub random_crossed_height_m: f64,
    /// Mean largest absolute height change (drops counted fully) of a sampled
    /// segment, per capability, m.
    pub mean_abs_height_change_by_capability: Vec<f64>,
    /// Descriptors per second (batched, this machine's threads).
    pub descriptors_per_s: f64,
    /// Segment evaluations (descriptor + score) per second inside the sampler:
    /// its evaluations over the median of `sampler_seconds_runs`.
    pub sampler_segment_evals_per_s: f64,
    /// Wall seconds of the same sampler run (same seed, same result) repeated
    /// [`SAMPLER_TIMING_RUNS`] times: a shared machine's timings scatter by a
    /// third from one run to the next.
    pub sampler_seconds_runs: Vec<f64>,
    /// Seconds of one full curriculum update at the default sizes (refit of
    /// the CVAE and evaluator on full queues, then the sampler).
    pub update_seconds: f64,
    /// Of which the refit.
    pub fit_seconds: f64,
    /// Of which the sampler (the median run).
    pub sampler_seconds: f64,
    /// Of the sampler, seconds of the greedy start.
    pub sampler_construct_seconds: f64,
    /// Of the sampler's MH iterations, seconds sampling patches.
    pub sampler_patch_seconds: f64,
    /// Of the sampler's MH iterations, seconds scoring.
    pub sampler_score_seconds: f64,
    /// Sampler acceptance rate.
    pub acceptance: f64,
    /// Mean target d_tar of the chains.
    pub mean_target: f64,
    /// Mean predicted (prior-corrected) difficulty of the sampled segments:
    /// how close the sampler came to its targets.
    pub sampled_mean_predicted_difficulty: f64,
    /// Mean true failure probability of the sampled segments.
    pub sampled_mean_true_failure: f64,
    /// Failure rate of the training labels (the prior of the correction).
    pub label_failure_rate: f64,
    /// Held-out segments.
    pub test_segments: usize,
    /// `calibration_error` at every capability of the sweep.
    pub calibration_error_by_capability: Vec<f64>,
    /// The calibration error of the same sampler run with the known answer as
    /// its scorer, per capability: what the search reaches with a perfect
    /// evaluator (the rest of `calibration_error` is the evaluator's).
    pub oracle_calibration_error_by_capability: Vec<f64>,
}

/// Scores segments with a boxed model, prior-corrected as the loop does.
struct ModelScorer<'a>(&'a dyn DifficultyModel, f32);

impl sampler::SegmentScorer for ModelScorer<'_> {
    fn score(&self, batch: &DescriptorBatch) -> Vec<f32> {
        let mut p = self.0.predict(batch);
        shift_probabilities(&mut p, self.1);
        p
    }
}

/// The known answer as a scorer, read from the descriptors themselves (the
/// sampler hands its scorer patches, not segments): the largest height change
/// along the patch's two central columns over about the model's window, drops
/// weighted, plus the turn. Only the benchmark's oracle run uses it.
struct PatchOracle {
    model: CapabilityModel,
    desc: DescriptorConfig,
}

impl sampler::SegmentScorer for PatchOracle {
    fn score(&self, b: &DescriptorBatch) -> Vec<f32> {
        let (rows, cols) = (self.desc.rows, self.desc.cols);
        let w = ((self.model.window_m / self.desc.row_step_m).round() as usize).max(1);
        let c0 = (cols.max(2) - 2) / 2;
        let centre = |p: &[f32], r: usize| {
            let c1 = (c0 + 1).min(cols - 1);
            0.5 * (p[r * cols + c0] + p[r * cols + c1])
        };
        (0..b.len)
            .map(|i| {
                let h = &b.h_c[i * b.cells..(i + 1) * b.cells];
                let m = &b.m_c[i * b.cells..(i + 1) * b.cells];
                let n = (0..rows).filter(|&r| m[r * cols] > 0.5).count();
                let mut worst = 0.0f32;
                for r in 0..n.saturating_sub(w) {
                    let d = centre(h, r + w) - centre(h, r);
                    worst = worst.max(d).max(-d * self.model.drop_weight);
                }
                let x = self.model.sharpness_per_m
                    * (worst + self.model.turn_weight_m_per_rad * b.yaw[i].abs()
                        - self.model.capability_m);
                1.0 / (1.0 + (-x).exp())
            })
            .collect()
    }
}

/// Per target bin (0.1 wide over [0.2, 0.8]): mean target, true failure rate
/// of the sampled segments under `model`, segments.
fn calibration_bins(
    map: &tacl_terrain::HeightMap,
    model: &CapabilityModel,
    sampled: &Sampled,
) -> Vec<(f64, f64, usize)> {
    let edges = [0.2f32, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
    let mut bins = Vec::new();
    for w in edges.windows(2) {
        let (mut ts, mut ps, mut k) = (0.0, 0.0, 0usize);
        for (c, t) in sampled.trajectories.iter().enumerate() {
            let tar = sampled.targets[c];
            if tar < w[0] || tar >= w[1] && w[1] < 0.8 {
                continue;
            }
            for i in 0..t.num_segments() {
                ts += tar as f64;
                ps += model.failure_probability(map, &SegmentRef::of(t, i)) as f64;
                k += 1;
            }
        }
        if k > 0 {
            bins.push((ts / k as f64, ps / k as f64, k));
        }
    }
    bins
}

/// Mean over bins of |target - true failure rate|.
fn calibration_error(bins: &[(f64, f64, usize)]) -> f64 {
    bins.iter().map(|(t, p, _)| (t - p).abs()).sum::<f64>() / bins.len().max(1) as f64
}

/// Sampled trajectories of one (method, capability) for the figures.
pub struct BenchSample {
    /// `cvae` or `nocvae`.
    pub method: &'static str,
    /// Capability, m.
    pub capability_m: f32,
    /// The sampler's output.
    pub sampled: Sampled,
}

/// Labels the segments of `trajs` under `model` (a failure ends a
/// trajectory's labels, as in a rollout). Returns (segment, failed, true p).
fn label(
    map: &tacl_terrain::HeightMap,
    model: &CapabilityModel,
    trajs: &[Trajectory],
    rng: &mut ChaCha8Rng,
) -> Vec<(SegmentRef, bool, f32)> {
    let mut out = Vec::new();
    for t in trajs {
        for i in 0..t.num_segments() {
            let s = SegmentRef::of(t, i);
            let p = model.failure_probability(map, &s);
            let failed = rng.random::<f32>() < p;
            out.push((s, failed, p));
            if failed {
                break;
            }
        }
    }
    out
}

/// A balanced subset of labelled segments (equal failures and successes).
fn balance(v: &[(SegmentRef, bool, f32)]) -> Vec<(SegmentRef, bool, f32)> {
    let f: Vec<_> = v.iter().filter(|x| x.1).cloned().collect();
    let s: Vec<_> = v.iter().filter(|x| !x.1).cloned().collect();
    let n = f.len().min(s.len());
    f.into_iter().take(n).chain(s.into_iter().take(n)).collect()
}

fn batch_of(
    map: &tacl_terrain::HeightMap,
    cfg: &DescriptorConfig,
    segs: &[SegmentRef],
) -> DescriptorBatch {
    let mut b = DescriptorBatch::new(cfg.cells());
    describe(map, cfg, segs, &mut b);
    b
}

fn accuracy(pred: &[f32], labels: &[bool]) -> f64 {
    let ok = pred
        .iter()
        .zip(labels)
        .filter(|(p, l)| (**p > 0.5) == **l)
        .count();
    ok as f64 / labels.len().max(1) as f64
}

/// Height to cross along a segment, m: the largest climb over the model's
/// window or the largest drop times `drop_weight` (1 for the absolute change).
fn crossed_height(map: &tacl_terrain::HeightMap, s: &SegmentRef, drop_weight: f32) -> f64 {
    let m = CapabilityModel {
        drop_weight,
        turn_weight_m_per_rad: 0.0,
        ..Default::default()
    };
    m.difficulty_m(map, s) as f64
}

/// Trains a model of `kind` on the queues filled from `train`.
fn fit_model(
    kind: &str,
    cfg: &BenchConfig,
    map: &tacl_terrain::HeightMap,
    train: &[(SegmentRef, bool, f32)],
    rng: &mut ChaCha8Rng,
) -> Result<(Box<dyn DifficultyModel>, f64)> {
    let mut q = BalancedQueues::new(cfg.queue_size)?;
    for (s, f, _) in train {
        q.push(*s, *f);
    }
    let set = q.balanced();
    let segs: Vec<SegmentRef> = set.iter().map(|x| x.0).collect();
    let y: Vec<f32> = set.iter().map(|x| f32::from(u8::from(x.1))).collect();
    let b = batch_of(map, &cfg.descriptors, &segs);
    let mut m: Box<dyn DifficultyModel> = if kind == "cvae" {
        Box::new(CvaeEvaluator::new(
            cfg.descriptors.cells(),
            cfg.model.clone(),
            Device::Cpu,
        )?)
    } else {
        Box::new(NoCvaeEvaluator::new(
            cfg.descriptors.rows,
            cfg.descriptors.cols,
            cfg.model.clone(),
            Device::Cpu,
        )?)
    };
    let t = Instant::now();
    m.fit(&b, &y, rng);
    Ok((m, t.elapsed().as_secs_f64()))
}

/// The middle capability's evaluator accuracy of the model `kind` on the
/// balanced test segments `test` (and, for the CVAE, the Bayes accuracy and
/// the fit's seconds).
fn record_accuracy(
    out: &mut CurriculumBench,
    kind: &str,
    m: &dyn DifficultyModel,
    fit_s: f64,
    map: &tacl_terrain::HeightMap,
    cfg: &BenchConfig,
    test: &[(SegmentRef, bool, f32)],
) {
    let segs: Vec<SegmentRef> = test.iter().map(|x| x.0).collect();
    let labels: Vec<bool> = test.iter().map(|x| x.1).collect();
    let pred = m.predict(&batch_of(map, &cfg.descriptors, &segs));
    let acc = accuracy(&pred, &labels);
    if kind == "cvae" {
        out.evaluator_accuracy = acc;
        out.bayes_accuracy =
            test.iter().map(|x| x.2.max(1.0 - x.2) as f64).sum::<f64>() / test.len().max(1) as f64;
        out.test_segments = test.len();
        out.fit_seconds = fit_s;
    } else {
        out.evaluator_accuracy_nocvae = acc;
    }
}

/// The middle capability's sampler figures: the median of the timed `runs`,
/// the rates and phases of `sampled`, and what it reached against the truth
/// (the gap behind a calibration error) over its segments `segs`.
fn record_sampler(
    out: &mut CurriculumBench,
    runs: Vec<f64>,
    sampled: &crate::sampler::Sampled,
    map: &tacl_terrain::HeightMap,
    model: &CapabilityModel,
    segs: &[SegmentRef],
) {
    let mut sorted = runs.clone();
    sorted.sort_by(f64::total_cmp);
    out.sampler_seconds = sorted[sorted.len() / 2];
    out.sampler_seconds_runs = runs;
    out.sampler_segment_evals_per_s = sampled.stats.segment_evals as f64 / out.sampler_seconds;
    out.acceptance = sampled.stats.acceptance;
    out.sampler_patch_seconds = sampled.stats.patch_seconds;
    out.sampler_construct_seconds = sampled.stats.construct_seconds;
    out.sampler_score_seconds = sampled.stats.score_seconds;
    out.update_seconds = out.fit_seconds + out.sampler_seconds;
    // What the sampler reached against the truth (the gap
    // behind a calibration error).
    let k = segs.len().max(1) as f64;
    out.sampled_mean_predicted_difficulty = sampled
        .difficulties
        .iter()
        .flatten()
        .map(|&x| x as f64)
        .sum::<f64>()
        / k;
    out.sampled_mean_true_failure = segs
        .iter()
        .map(|s| model.failure_probability(map, s) as f64)
        .sum::<f64>()
        / k;
    out.mean_target = sampled.targets.iter().map(|&x| x as f64).sum::<f64>()
        / sampled.targets.len().max(1) as f64;
    out.calibration_bins = calibration_bins(map, model, sampled);
    out.calibration_error = calibration_error(&out.calibration_bins);
}

/// Runs the benchmark on `energy`'s map; also returns the sampled
/// trajectories of every (method, capability) for the figures.
pub fn run(energy: &HardEnergy, cfg: &BenchConfig) -> Result<(CurriculumBench, Vec<BenchSample>)> {
    cfg.sampler.validate()?;
    cfg.descriptors
        .validate()
        .map_err(|e| crate::config_err("descriptors", e.to_string()))?;
    let map = energy.map();
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut rs = RandomFeasibleSampler::new(energy.clone(), SamplerConfig::default())
        .map_err(|e| crate::config_err("map", e.to_string()))?;
    let mut draw = |n: usize, rng: &mut ChaCha8Rng| -> Result<Vec<Trajectory>> {
        (0..n)
            .map(|_| {
                rs.sample(rng)
                    .map_err(|e| crate::config_err("map", e.to_string()))
            })
            .collect()
    };
    let train_t = draw(cfg.train_trajectories, &mut rng)?;
    let test_t = draw(cfg.test_trajectories, &mut rng)?;
    let init_t = draw(cfg.sampler.chains, &mut rng)?;
    let mut out = CurriculumBench {
        capabilities_m: cfg.capabilities_m.clone(),
        ..Default::default()
    };

    // Throughput of the descriptors alone.
    let all = segments_of(&train_t);
    let t = Instant::now();
    let _ = batch_of(map, &cfg.descriptors, &all);
    out.descriptors_per_s = all.len() as f64 / t.elapsed().as_secs_f64();
    let drop_w = CapabilityModel::default().drop_weight;
    out.random_crossed_height_m = all
        .iter()
        .map(|s| crossed_height(map, s, drop_w))
        .sum::<f64>()
        / all.len() as f64;

    let mut samples = Vec::new();
    let mid = cfg.capabilities_m.len() / 2;
    for (ci, &cap) in cfg.capabilities_m.iter().enumerate() {
        let model = CapabilityModel {
            capability_m: cap,
            ..Default::default()
        };
        let train = label(map, &model, &train_t, &mut rng);
        let failure_rate = train.iter().filter(|x| x.1).count() as f64 / train.len().max(1) as f64;
        let shift = if cfg.prior_correction {
            prior_logit_shift(failure_rate)
        } else {
            0.0
        };
        for kind in ["cvae", "nocvae"] {
            // The accuracy figures and timings come from the middle capability;
            // the sweep (crossed heights) reads the CVAE; both methods get a
            // figure at every capability.
            let (m, fit_s) = fit_model(kind, cfg, map, &train, &mut rng)?;
            if ci == mid {
                let test = balance(&label(map, &model, &test_t, &mut rng));
                record_accuracy(&mut out, kind, m.as_ref(), fit_s, map, cfg, &test);
            }
            let sample = || {
                sampler::run(
                    energy,
                    &cfg.descriptors,
                    &ModelScorer(m.as_ref(), shift),
                    &init_t,
                    &cfg.sampler,
                    cfg.seed + ci as u64,
                )
            };
            let sampled = sample()?;
            if kind == "cvae" {
                let segs = segments_of(&sampled.trajectories);
                let mean_h = |w: f32| {
                    segs.iter().map(|s| crossed_height(map, s, w)).sum::<f64>()
                        / segs.len().max(1) as f64
                };
                out.mean_crossed_height_by_capability.push(mean_h(drop_w));
                out.mean_abs_height_change_by_capability.push(mean_h(1.0));
                out.calibration_error_by_capability
                    .push(calibration_error(&calibration_bins(map, &model, &sampled)));
                // The same search with the known answer as its scorer: what
                // the sampler reaches when the evaluator is perfect.
                let oracle = sampler::run(
                    energy,
                    &cfg.descriptors,
                    &PatchOracle {
                        model: model.clone(),
                        desc: cfg.descriptors.clone(),
                    },
                    &init_t,
                    &cfg.sampler,
                    cfg.seed + ci as u64,
                )?;
                out.oracle_calibration_error_by_capability
                    .push(calibration_error(&calibration_bins(map, &model, &oracle)));
                if ci == mid {
                    let mut runs = vec![sampled.stats.seconds];
                    for _ in 1..SAMPLER_TIMING_RUNS {
                        runs.push(sample()?.stats.seconds);
                    }
                    record_sampler(&mut out, runs, &sampled, map, &model, &segs);
                    out.label_failure_rate = failure_rate;
                }
            }
            samples.push(BenchSample {
                method: if kind == "cvae" {
                    "tacl"
                } else {
                    "tacl-nocvae"
                },
                capability_m: cap,
                sampled,
            });
        }
    }
    Ok((out, samples))
}
