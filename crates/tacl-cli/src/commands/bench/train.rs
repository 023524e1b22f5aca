//! `tacl bench train`: the training loop timed end to end and by phase.

use std::path::PathBuf;

use anyhow::{Context, Result};
use serde::Serialize;
use tacl_train::bench::{BenchOptions, TrainBench};
use tacl_train::{Method, TrainConfig};

/// Arguments of `tacl bench train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Training configuration (TOML, as `tacl train --config`).
    #[arg(long, conflicts_with = "experiment")]
    config: Option<PathBuf>,
    /// An experiment file instead: its first seed's run of --method (of its
    /// first method when left out; a method the experiment does not train
    /// runs on its first run's configuration).
    #[arg(long)]
    experiment: Option<PathBuf>,
    /// The method (sets tasks.source): randst, file, tacl, tacl-nocvae or hcl.
    #[arg(long)]
    method: Option<String>,
    /// Timed iterations of each repeat.
    #[arg(long, default_value_t = 30)]
    iterations: u64,
    /// Untimed iterations before them.
    #[arg(long, default_value_t = 5)]
    warmup: u64,
    /// Repeats; the figures are the median repeat's.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Thread counts to run (comma-separated; each overrides
    /// runner.num_threads); the run's own when left out. Range [1, 256].
    #[arg(long, value_delimiter = ',')]
    threads: Vec<usize>,
    /// Override runner.device (cpu, cuda, cuda:N).
    #[arg(long)]
    device: Option<String>,
    /// Seconds of the bare mj_step measurement.
    #[arg(long, default_value_t = 5.0)]
    sim_seconds: f64,
    /// Folder for the repeats' run folders (removed afterwards).
    #[arg(long)]
    scratch: Option<PathBuf>,
    /// Write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// What `tacl bench train --json` writes.
#[derive(Serialize)]
struct Report {
    /// The configuration file benchmarked.
    config: PathBuf,
    /// The CPU kernels libtorch ran (`runner.cpu_kernels`).
    cpu: tacl_learn::CpuRecord,
    /// One entry per thread count, in the order given.
    results: Vec<TrainBench>,
    /// Each entry's env_steps_per_s over the first entry's.
    speedup: Vec<f64>,
}

fn load(a: &TrainArgs) -> Result<(TrainConfig, PathBuf)> {
    let method = a.method.as_deref().map(Method::parse).transpose()?;
    let (mut cfg, path) = match (&a.config, &a.experiment) {
        (Some(p), _) => (TrainConfig::load(p)?, p.clone()),
        (None, Some(p)) => {
            let mut runs = tacl_experiment::ExperimentConfig::load(p)?.runs()?;
            // The run of that method, or the first run with its method replaced.
            let pick = runs
                .iter()
                .position(|r| method.is_none_or(|m| r.method == m))
                .unwrap_or(0);
            anyhow::ensure!(
                !runs.is_empty(),
                "{}: the experiment has no run",
                p.display()
            );
            (runs.swap_remove(pick).config, p.clone())
        }
        (None, None) => anyhow::bail!("give --config <run.toml> or --experiment <experiment.toml>"),
    };
    if let Some(m) = method {
        cfg.tasks.source = m;
    }
    if let Some(d) = &a.device {
        cfg.runner.device = d.clone();
    }
    Ok((cfg, path))
}

/// Runs `tacl bench train`.
pub fn run(a: &TrainArgs) -> Result<()> {
    let (cfg, path) = load(a)?;
    crate::kernels::ensure(cfg.runner.kind.cpu_kernels)?;
    super::check_threads(&a.threads)?;
    let threads = if a.threads.is_empty() {
        vec![cfg.runner.num_threads]
    } else {
        a.threads.clone()
    };
    let opts = BenchOptions {
        iterations: a.iterations,
        warmup: a.warmup,
        repeats: a.repeats,
        sim_seconds: a.sim_seconds,
    };
    let scratch = match &a.scratch {
        Some(p) => tempfile::Builder::new()
            .prefix("bench-train-")
            .tempdir_in(p),
        None => tempfile::Builder::new()
            .prefix("tacl-bench-train-")
            .tempdir(),
    }
    .with_context(|| match &a.scratch {
        Some(p) => format!(
            "cannot create a scratch folder in --scratch {}",
            p.display()
        ),
        None => "cannot create a scratch folder in the system's temporary folder".into(),
    })?;
    let cpu = tacl_learn::CpuRecord::current();
    eprintln!("cpu kernels: {}", cpu.summary());
    let mut results = Vec::new();
    for &t in &threads {
        let mut c = cfg.clone();
        c.runner.num_threads = t;
        eprintln!(
            "bench train: {} ({}), {} envs, {t} threads, {} repeats of {} + {} iterations ...",
            path.display(),
            c.tasks.source,
            c.runner.num_envs,
            a.repeats,
            a.warmup,
            a.iterations
        );
        let r = tacl_train::bench::run(&c, &opts, scratch.path())?;
        print_one(&r);
        results.push(r);
    }
    let first = results[0].env_steps_per_s;
    let report = Report {
        config: path,
        cpu,
        speedup: results.iter().map(|r| r.env_steps_per_s / first).collect(),
        results,
    };
    if report.results.len() > 1 {
        for (r, s) in report.results.iter().zip(&report.speedup) {
            println!(
                "threads {:>4}: {:>8.0} env steps/s  x{s:.2}",
                r.threads, r.env_steps_per_s
            );
        }
    }
    if let Some(p) = &a.json {
        let text = serde_json::to_string_pretty(&report)?;
        tacl_terrain::io::write_atomic(p, |w| std::io::Write::write_all(w, text.as_bytes()))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    Ok(())
}

fn print_one(r: &TrainBench) {
    let p = &r.seconds_per_iteration;
    println!(
        "env steps/s          {:.0} (repeats {:.0?})",
        r.env_steps_per_s, r.env_steps_per_s_runs
    );
    println!(
        "s per iteration      {:.3}: rollout {:.3}, update {:.3}, curriculum {:.3}, other {:.3}",
        p.total_s, p.rollout_s, p.update_s, p.curriculum_s, p.other_s
    );
    for u in &r.curriculum_updates {
        println!(
            "curriculum update    after iteration {}: {:.2} s (sampler {:.2} s)",
            u.iteration, u.update_s, u.sampler_s
        );
    }
    if r.iterations_between_updates > 0 && !r.curriculum_updates.is_empty() {
        println!(
            "curriculum share     {:.1} % of the {} iterations between two updates",
            100.0 * r.curriculum_share,
            r.iterations_between_updates
        );
    }
    println!(
        "sim limit            {:.0} policy steps/s (bare mj_step), ratio {:.3}",
        r.sim_limit_policy_steps_per_s, r.ratio_to_sim_limit
    );
}
