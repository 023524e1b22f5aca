//! `tacl bench distill`: the DAgger loop's environment steps per second
//! (physics, cameras, encoder and actor forward, teacher labels, the
//! update), by phase, into a temporary folder.

use std::path::PathBuf;

use anyhow::{Context, Result};
use serde::Serialize;
use tacl_distill::DistillOptions;
use tacl_distill::metrics::DistillRecord;
use tacl_student::DistillConfig;

#[derive(clap::Args, Debug)]
pub struct DistillArgs {
    /// The teacher's run folder.
    #[arg(long)]
    teacher: PathBuf,
    /// Distillation configuration (default: the built-in defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Iterations measured after one of warm-up. Range [1, 1000].
    #[arg(long, default_value_t = 5)]
    iterations: u64,
    /// Thread counts (comma-separated), each run in turn. Range [1, 256].
    #[arg(long, value_delimiter = ',')]
    threads: Vec<usize>,
    /// Write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// The figures of one thread count (medians over the measured iterations).
#[derive(Debug, Serialize)]
struct DistillBench {
    threads: usize,
    num_envs: usize,
    steps_per_env: usize,
    iterations: u64,
    env_steps_per_s: f64,
    collect_s: f64,
    render_s: f64,
    learn_s: f64,
    iteration_s: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `tacl bench distill`.
pub fn run(a: &DistillArgs) -> Result<()> {
    anyhow::ensure!(
        (1..=1000).contains(&a.iterations),
        "--iterations {} is outside [1, 1000]",
        a.iterations
    );
    super::check_threads(&a.threads)?;
    let base = match &a.config {
        Some(p) => DistillConfig::load(p)?,
        None => DistillConfig::default(),
    };
    let threads = if a.threads.is_empty() {
        vec![base.runner.num_threads]
    } else {
        a.threads.clone()
    };
    let mut results = Vec::new();
    for &t in &threads {
        let mut cfg = base.clone();
        cfg.teacher.run = Some(a.teacher.clone());
        cfg.runner.num_threads = t;
        cfg.runner.max_iterations = a.iterations + 1;
        cfg.runner.save_interval = 1_000_000;
        cfg.runner.progress = false;
        cfg.validate()?;
        let tmp = tempfile::tempdir().context("a temporary folder")?;
        let out = tmp.path().join("bench");
        eprintln!(
            "bench distill: {} environments x {} steps, {t} threads, {} iterations ...",
            cfg.runner.num_envs, cfg.runner.steps_per_env, a.iterations
        );
        tacl_distill::distill(Some(&cfg), &out, &DistillOptions::default())?;
        let text = std::fs::read_to_string(out.join(tacl_train::core::folder::RunLayout::METRICS))?;
        let recs: Vec<DistillRecord> = text
            .lines()
            .skip(1)
            .map(serde_json::from_str)
            .collect::<std::result::Result<_, _>>()?;
        let m = |f: &dyn Fn(&DistillRecord) -> f64| median(recs.iter().map(f).collect());
        let r = DistillBench {
            threads: t,
            num_envs: cfg.runner.num_envs,
            steps_per_env: cfg.runner.steps_per_env,
            iterations: a.iterations,
            env_steps_per_s: m(&|r| r.perf.steps_per_s),
            collect_s: m(&|r| r.perf.collect_s),
            render_s: m(&|r| r.perf.render_s),
            learn_s: m(&|r| r.perf.learn_s),
            iteration_s: m(&|r| r.perf.collect_s + r.perf.learn_s),
        };
        println!(
            "threads {:>3}: {:>7.0} env steps/s  iteration {:.2} s = rollout {:.2} s (cameras \
             {:.2} s) + update {:.2} s",
            r.threads, r.env_steps_per_s, r.iteration_s, r.collect_s, r.render_s, r.learn_s
        );
        results.push(r);
    }
    if let Some(p) = &a.json {
        let text = serde_json::to_string_pretty(&results)?;
        tacl_terrain::io::write_atomic(p, |w| std::io::Write::write_all(w, text.as_bytes()))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    Ok(())
}
