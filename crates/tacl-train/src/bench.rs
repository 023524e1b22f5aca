//! `tacl bench train`: the real training loop (rollout, PPO update, the
//! method's task source with its curriculum updates; checkpoint writes off)
//! timed end to end and per phase, against the bare `mj_step` rate of the same
//! threads, model and terrain.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::method::Method;
use crate::metrics::MetricsRecord;
use crate::runner::{TrainOptions, train};
use crate::tasks::RandomFeasibleTasks;
use crate::terrain::load_terrain;

/// What to time.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Timed iterations of each repeat. Range [1, 10^6].
    pub iterations: u64,
    /// Untimed iterations before them (page faults, first allocations,
    /// libtorch's first calls). Range [0, 10^6].
    pub warmup: u64,
    /// Repeats (each a fresh run from the same seed); the figures are the
    /// median repeat's. Range [1, 100].
    pub repeats: usize,
    /// Seconds of the bare `mj_step` measurement. Range (0, 3600].
    pub sim_seconds: f64,
}

impl BenchOptions {
    fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: String| Err(TrainError::config(field, reason));
        if !(1..=1_000_000).contains(&self.iterations) {
            return bad(
                "--iterations",
                format!("{} is outside [1, 1000000]", self.iterations),
            );
        }
        if self.warmup > 1_000_000 {
            return bad(
                "--warmup",
                format!("{} is outside [0, 1000000]", self.warmup),
            );
        }
        if !(1..=100).contains(&self.repeats) {
            return bad("--repeats", format!("{} is outside [1, 100]", self.repeats));
        }
        if !(self.sim_seconds > 0.0 && self.sim_seconds <= 3600.0) {
            return bad(
                "--sim-seconds",
                format!("{} is outside (0, 3600]", self.sim_seconds),
            );
        }
        Ok(())
    }
}

/// Mean seconds of one timed iteration, by phase.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseSeconds {
    /// The rollout: policy inference and environment steps.
    pub rollout_s: f64,
    /// The PPO (and DAgger) update.
    pub update_s: f64,
    /// The task source's end of iteration (curriculum updates).
    pub curriculum_s: f64,
    /// Everything else of the iteration (logging, restarts, bookkeeping).
    pub other_s: f64,
    /// The whole iteration.
    pub total_s: f64,
}

/// One curriculum update made during a timed iteration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateTiming {
    /// The iteration it followed.
    pub iteration: u64,
    /// Seconds of the whole update.
    pub update_s: f64,
    /// Of which the sampler's run.
    pub sampler_s: f64,
}

/// What the benchmark prints and writes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainBench {
    /// The method (task source).
    pub method: Method,
    /// Environments.
    pub envs: usize,
    /// Threads (simulation and libtorch).
    pub threads: usize,
    /// The learner's device.
    pub device: String,
    /// Environment steps of one iteration.
    pub steps_per_iteration: usize,
    /// Timed iterations of each repeat.
    pub iterations: u64,
    /// Untimed iterations before them.
    pub warmup_iterations: u64,
    /// Environment steps per second over the timed iterations, end to end
    /// (the median repeat).
    pub env_steps_per_s: f64,
    /// The same figure of every repeat, in order.
    pub env_steps_per_s_runs: Vec<f64>,
    /// The median repeat's seconds per iteration, by phase.
    pub seconds_per_iteration: PhaseSeconds,
    /// The median repeat's curriculum updates.
    pub curriculum_updates: Vec<UpdateTiming>,
    /// Iterations between two curriculum updates (`curriculum.update_every_iterations`
    /// for the curriculum methods, else 0).
    pub iterations_between_updates: u64,
    /// Mean update seconds over the training seconds between two updates
    /// (iterations between updates times the rollout and update seconds of
    /// one iteration); 0 without updates.
    pub curriculum_share: f64,
    /// Policy steps per second the bare `mj_step` loop allows on the same
    /// threads, model and terrain (physics steps per second over the
    /// decimation; `tacl bench sim`'s replay, random actions).
    pub sim_limit_policy_steps_per_s: f64,
    /// `env_steps_per_s / sim_limit_policy_steps_per_s`.
    pub ratio_to_sim_limit: f64,
}

/// Per-repeat figures.
struct Repeat {
    steps_per_s: f64,
    phases: PhaseSeconds,
    updates: Vec<UpdateTiming>,
}

/// Times `cfg` (its runner's budget replaced by the benchmark's iterations;
/// checkpoints, progress bar and wall limit off) in fresh run folders under
/// `scratch`, which is removed afterwards.
pub fn run(cfg: &TrainConfig, opts: &BenchOptions, scratch: &Path) -> Result<TrainBench> {
    opts.validate()?;
    let mut cfg = cfg.clone();
    cfg.runner.max_iterations = opts.warmup + opts.iterations;
    cfg.runner.max_env_steps = 0;
    cfg.runner.max_wall_s = 0.0;
    cfg.runner.progress = false;
    cfg.validate()?;
    let steps = cfg.runner.num_envs * cfg.runner.steps_per_env;
    let mut repeats = Vec::with_capacity(opts.repeats);
    for k in 0..opts.repeats {
        let dir = scratch.join(format!("repeat-{k}"));
        let topts = TrainOptions {
            no_checkpoints: true,
            ..Default::default()
        };
        train(Some(&cfg), &dir, &topts)?;
        let r = read_repeat(
            &dir.join(crate::core::folder::RunLayout::METRICS),
            opts.warmup,
            steps,
        )?;
        eprintln!(
            "bench train: repeat {}/{}: {:.0} env steps/s",
            k + 1,
            opts.repeats,
            r.steps_per_s
        );
        repeats.push(r);
        std::fs::remove_dir_all(&dir).map_err(|e| TrainError::io(&dir, e))?;
    }
    let runs: Vec<f64> = repeats.iter().map(|r| r.steps_per_s).collect();
    let mut order: Vec<usize> = (0..repeats.len()).collect();
    order.sort_by(|&a, &b| runs[a].total_cmp(&runs[b]));
    let median = repeats.swap_remove(order[order.len() / 2]);
    let between = if cfg.tasks.source.is_tacl() {
        cfg.curriculum.update_every_iterations
    } else {
        0
    };
    let curriculum_share = if median.updates.is_empty() || between == 0 {
        0.0
    } else {
        let mean_update =
            median.updates.iter().map(|u| u.update_s).sum::<f64>() / median.updates.len() as f64;
        mean_update / (between as f64 * (median.phases.rollout_s + median.phases.update_s))
    };
    let sim_limit = sim_limit(&cfg, opts.sim_seconds)?;
    Ok(TrainBench {
        method: cfg.tasks.source,
        envs: cfg.runner.num_envs,
        threads: cfg.runner.num_threads,
        device: cfg.runner.device.clone(),
        steps_per_iteration: steps,
        iterations: opts.iterations,
        warmup_iterations: opts.warmup,
        env_steps_per_s: median.steps_per_s,
        env_steps_per_s_runs: runs,
        seconds_per_iteration: median.phases,
        curriculum_updates: median.updates,
        iterations_between_updates: between,
        curriculum_share,
        sim_limit_policy_steps_per_s: sim_limit,
        ratio_to_sim_limit: median.steps_per_s / sim_limit,
    })
}

/// The timed iterations of one repeat, read back from its metrics.
fn read_repeat(path: &Path, warmup: u64, steps: usize) -> Result<Repeat> {
    let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
    let mut records = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let r: MetricsRecord = serde_json::from_str(line)
            .map_err(|e| TrainError::io(path, format!("line {}: {e}", n + 1)))?;
        records.push(r);
    }
    // The warm-up's last record gives the wall clock the timed part starts at.
    let start_wall = match warmup {
        0 => 0.0,
        w => records
            .iter()
            .find(|r| r.iteration == w)
            .map(|r| r.wall_s)
            .ok_or_else(|| TrainError::io(path, format!("no record of iteration {w}")))?,
    };
    let timed: Vec<&MetricsRecord> = records.iter().filter(|r| r.iteration > warmup).collect();
    let last = timed
        .last()
        .ok_or_else(|| TrainError::io(path, "no timed iteration".to_string()))?;
    let wall = last.wall_s - start_wall;
    let n = timed.len() as f64;
    let mean = |f: fn(&MetricsRecord) -> f64| timed.iter().map(|r| f(r)).sum::<f64>() / n;
    let rollout_s = mean(|r| r.perf.collect_s);
    let update_s = mean(|r| r.perf.learn_s);
    let curriculum_s = mean(|r| r.perf.curriculum_s);
    let total_s = wall / n;
    let updates = timed
        .iter()
        .filter_map(|r| {
            let log = r.curriculum.as_ref()?;
            let refit = log.refit.as_ref()?;
            Some(UpdateTiming {
                iteration: r.iteration,
                update_s: refit.seconds,
                sampler_s: refit.sampler.seconds,
            })
        })
        .collect();
    Ok(Repeat {
        steps_per_s: steps as f64 * n / wall,
        phases: PhaseSeconds {
            rollout_s,
            update_s,
            curriculum_s,
            other_s: (total_s - rollout_s - update_s - curriculum_s).max(0.0),
            total_s,
        },
        updates,
    })
}

/// The bare `mj_step` rate on the run's threads, model and terrain, in policy
/// steps per second.
fn sim_limit(cfg: &TrainConfig, seconds: f64) -> Result<f64> {
    let terrain = load_terrain(cfg)?;
    let mut tasks = RandomFeasibleTasks::new(terrain.random_feasible(cfg)?, cfg.seed);
    let env = cfg.effective_env();
    let decimation = env.control.decimation as f64;
    let r = tacl_sim::bench::run(
        env,
        &cfg.robot_spec()?,
        terrain.map.clone(),
        &mut tasks,
        cfg.runner.num_envs,
        cfg.runner.num_threads,
        seconds,
        cfg.seed,
    )?;
    Ok(r.raw_physics_steps_per_s / decimation)
}
