//! `tacl bench learn`: how fast a learner gets there, per seed. Trains one
//! configuration on several seeds to an equal budget of environment steps
//! (each seed's run folder resumable), reads each run's waypoint-completion
//! curve (`episode.waypoint_completion` against `env_steps`), and the steps
//! at which each curve first reaches the milestones (20, 40, 60 %). Other
//! learners' curves (rsl_rl's, from `examples/rsl_rl_flat.py`) come in as
//! [`CurvePoint`] lines, so that every later change to the learner is judged
//! by the same numbers.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::core::folder::{RunKind, RunLayout};
use crate::core::runner::RunOptions;
use crate::error::{Result, TrainError};
use crate::metrics::MetricsRecord;

/// The milestones of waypoint completion, percent.
pub const MILESTONES: [u32; 3] = [20, 40, 60];

/// One point of a learning curve: the format of a reference learner's
/// `curve.jsonl` (other keys of a line are ignored).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Environment steps so far (all environments).
    pub env_steps: u64,
    /// Mean waypoint completion of the recent finished episodes, in [0, 1].
    pub waypoint_completion: f64,
}

/// Per learner, per milestone (`"20"`, `"40"`, `"60"`), the steps at which
/// each seed's curve first reached it (`null`: never): what `--json` writes
/// (docs/bench/learning-vs-rsl_rl.json).
pub type Milestones = BTreeMap<String, BTreeMap<String, Vec<Option<u64>>>>;

/// The first environment step count at which `curve` reaches `level`.
pub fn steps_to(curve: &[CurvePoint], level: f64) -> Option<u64> {
    curve
        .iter()
        .find(|p| p.waypoint_completion >= level)
        .map(|p| p.env_steps)
}

/// The median of per-seed step counts, a seed that never got there counted
/// as after every other (`None` when the median seed never got there).
pub fn median(steps: &[Option<u64>]) -> Option<u64> {
    let mut v: Vec<u64> = steps.iter().map(|s| s.unwrap_or(u64::MAX)).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_unstable();
    let n = v.len();
    let m = if n % 2 == 1 {
        v[n / 2]
    } else {
        let (a, b) = (v[n / 2 - 1], v[n / 2]);
        if b == u64::MAX {
            return None;
        }
        a / 2 + b / 2 + (a % 2 + b % 2) / 2
    };
    (m != u64::MAX).then_some(m)
}

/// The milestones of every curve of one learner.
pub fn milestones(curves: &[Vec<CurvePoint>]) -> BTreeMap<String, Vec<Option<u64>>> {
    MILESTONES
        .iter()
        .map(|&m| {
            let at = curves
                .iter()
                .map(|c| steps_to(c, m as f64 / 100.0))
                .collect();
            (m.to_string(), at)
        })
        .collect()
}

/// The completion curve of the training run in `dir` (its metrics log,
/// plain or compressed); iterations without a finished episode yet are
/// left out.
pub fn run_curve(dir: &Path) -> Result<Vec<CurvePoint>> {
    let layout = RunLayout::new(dir);
    let text = layout.read_metrics()?;
    let mut curve = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let r: MetricsRecord = serde_json::from_str(line)
            .map_err(|e| TrainError::io(&layout.metrics(), format!("line {}: {e}", i + 1)))?;
        if let Some(c) = r.episode.waypoint_completion {
            curve.push(CurvePoint {
                env_steps: r.env_steps,
                waypoint_completion: c,
            });
        }
    }
    Ok(curve)
}

/// A reference learner's curve file (`curve.jsonl`, one [`CurvePoint`] a
/// line).
pub fn read_curve(path: &Path) -> Result<Vec<CurvePoint>> {
    let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let p: CurvePoint = serde_json::from_str(l)
                .map_err(|e| TrainError::io(path, format!("line {}: {e}", i + 1)))?;
            if !p.waypoint_completion.is_finite() {
                return Err(TrainError::io(
                    path,
                    format!("line {}: waypoint_completion is not finite", i + 1),
                ));
            }
            Ok(p)
        })
        .collect()
}

/// A reference learner's curve of one seed: `dir/curve.jsonl` (another
/// learner's, as examples/rsl_rl_flat.py writes it), or else the metrics log
/// of a tacl run in `dir` (another configuration's `bench learn` folder).
pub fn reference_curve(dir: &Path) -> Result<Vec<CurvePoint>> {
    let file = dir.join("curve.jsonl");
    if file.is_file() || !RunLayout::new(dir).has_metrics() {
        return read_curve(&file);
    }
    run_curve(dir)
}

/// The run folder of `seed` under `out`.
pub fn seed_dir(out: &Path, seed: u64) -> PathBuf {
    out.join(format!("seed-{seed}"))
}

/// Trains `cfg` with `seed` to `env_steps` environment steps in
/// `seed_dir(out, seed)`: a new run, or the resume of one that stopped
/// before (a run already there is never restarted).
pub fn train_seed(cfg: &TrainConfig, seed: u64, env_steps: u64, out: &Path) -> Result<()> {
    let dir = seed_dir(out, seed);
    let mut c = cfg.clone();
    c.seed = seed;
    c.runner.max_env_steps = env_steps;
    let per_iteration = (c.runner.num_envs * c.runner.steps_per_env) as u64;
    c.runner.max_iterations = env_steps.div_ceil(per_iteration).max(1);
    // Equal steps, whatever the time: the configuration's wall budget would
    // stop a slow seed short.
    c.runner.max_wall_s = 0.0;
    let resume = RunKind::of(&dir) == Some(RunKind::Training);
    let opts = RunOptions {
        resume,
        ..Default::default()
    };
    let end = crate::train(Some(&c), &dir, &opts)?;
    if end.env_steps < env_steps {
        return Err(crate::TrainError::config(
            "--env-steps",
            format!(
                "seed {seed} stopped at {} of {env_steps} env steps ({})",
                end.env_steps, end.stopped_by
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(v: &[(u64, f64)]) -> Vec<CurvePoint> {
        v.iter()
            .map(|&(env_steps, waypoint_completion)| CurvePoint {
                env_steps,
                waypoint_completion,
            })
            .collect()
    }

    #[test]
    fn milestones_are_the_first_crossings_and_the_median_counts_misses_last() {
        let a = curve(&[(10, 0.1), (20, 0.25), (30, 0.2), (40, 0.45)]);
        let b = curve(&[(10, 0.3), (20, 0.1)]);
        let m = milestones(&[a, b]);
        assert_eq!(m["20"], [Some(20), Some(10)]);
        assert_eq!(m["40"], [Some(40), None]);
        assert_eq!(m["60"], [None, None]);
        assert_eq!(median(&[Some(5), None, Some(3)]), Some(5));
        assert_eq!(median(&[None, None, Some(3)]), None);
        assert_eq!(median(&[Some(4), Some(7)]), Some(5));
        assert_eq!(median(&[Some(4), None]), None);
        assert_eq!(median(&[]), None);
    }
}
