//! A curriculum update: the trigger, the refit of the evaluator on balanced
//! labels (accuracy measured on a held-out part before and after), the prior
//! correction, and the sampler's new task set (or the old one kept when the
//! evaluator is not trusted yet).

use std::time::Instant;

use rand::Rng;
use tacl_descriptors::{SegmentRef, segments_of};

use super::Tacl;
use crate::evaluator::Evaluator;
use crate::models::prior_logit_shift;
use crate::records::{Refit, Trigger, UpdateLog, UpdateRecord};
use crate::sampler::{self, SamplerStats};
use crate::{Result, config_err};

/// Accuracy (failure predicted above 0.5) and expected calibration error
/// over 10 bins of the evaluator's own probabilities on labelled segments.
fn accuracy_of(e: &Evaluator, t: &Tacl, labelled: &[(SegmentRef, bool)]) -> (f64, f64) {
    let segs: Vec<SegmentRef> = labelled.iter().map(|x| x.0).collect();
    let p = e.predict_balanced(&t.describe(&segs));
    let n = labelled.len().max(1) as f64;
    let acc = p
        .iter()
        .zip(labelled)
        .filter(|(p, x)| (**p > 0.5) == x.1)
        .count() as f64
        / n;
    let mut bins = [(0.0f64, 0.0f64, 0usize); 10];
    for (p, x) in p.iter().zip(labelled) {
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
        / n;
    (acc, ece)
}

impl Tacl {
    /// What triggers an update after `iteration`, if anything.
    fn trigger(&self, iteration: u64) -> Option<Trigger> {
        let since = iteration.saturating_sub(self.last_update);
        let full_window = self.completions.len() >= self.cfg.completion_window.min(32);
        if since >= self.cfg.update_every_iterations {
            Some(Trigger::Schedule)
        } else if since >= self.cfg.min_update_gap_iterations
            && full_window
            && self.completion() >= self.cfg.kappa_wp as f64
        {
            Some(Trigger::Completion)
        } else {
            None
        }
    }

    /// The sampler's new task set from the current one, infeasible final
    /// states replaced by random feasible trajectories.
    fn resample(&mut self) -> Result<(SamplerStats, Vec<Vec<f32>>)> {
        let seed = self.rng.random();
        let sampled = sampler::run(
            &self.energy,
            &self.cfg.descriptors,
            &self.evaluator,
            &self.tasks,
            &self.cfg.sampler,
            seed,
        )?;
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
        Ok((sampled.stats, sampled.difficulties))
    }

    /// Called after policy iteration `iteration`: updates when triggered and
    /// enough labels are held, and returns the update's record.
    pub fn maybe_update(&mut self, iteration: u64) -> Result<Option<UpdateRecord>> {
        let completion = self.completion();
        let Some(trigger) = self.trigger(iteration) else {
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
        let accuracy_before =
            (self.fitted && !hold.is_empty()).then(|| accuracy_of(&self.evaluator, self, hold).0);
        let segs: Vec<SegmentRef> = train.iter().map(|x| x.0).collect();
        let y: Vec<f32> = train.iter().map(|x| f32::from(u8::from(x.1))).collect();
        let batch = self.describe(&segs);
        self.evaluator.fit(&batch, &y, &mut self.rng);
        self.fitted = true;
        let (accuracy, calibration_error) = if hold.is_empty() {
            (None, None)
        } else {
            let (a, e) = accuracy_of(&self.evaluator, self, hold);
            (Some(a), Some(e))
        };
        let label_failure_rate =
            self.labels.iter().filter(|x| x.1).count() as f64 / self.labels.len().max(1) as f64;
        self.evaluator.set_shift(if self.cfg.prior_correction {
            prior_logit_shift(label_failure_rate)
        } else {
            0.0
        });
        let min_acc = f64::from(self.cfg.min_adopt_accuracy);
        let adopted = min_acc <= 0.0 || accuracy.is_some_and(|a| a >= min_acc);
        let (stats, difficulties) = if adopted {
            self.resample()?
        } else {
            // The evaluator is not trusted yet: the set stays, scored by the
            // refitted model for the log.
            let d = self
                .tasks
                .iter()
                .map(|t| self.predict_segments(&segments_of(std::slice::from_ref(t))))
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
        Ok(Some(UpdateRecord {
            log: UpdateLog {
                update: self.updates,
                iteration,
                trigger,
                adopted,
                refit: Some(Refit {
                    completion,
                    train_labels: train.len(),
                    accuracy_before,
                    accuracy,
                    calibration_error,
                    sampler: stats,
                    mean_predicted_difficulty: mean_d,
                    label_failure_rate,
                    prior_logit_shift: self.evaluator.shift(),
                    seconds: t0.elapsed().as_secs_f64(),
                }),
            },
            trajectories: self.tasks.clone(),
            difficulties,
        }))
    }
}
