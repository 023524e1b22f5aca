//! `tacl bench sim`: the environment against a bare `mj_step` loop.

use std::path::PathBuf;

use anyhow::{Context, Result};
use tacl_sim::bench;
use tacl_sim::{EnvConfig, RobotSpec};
use tacl_tasks::{RandomFeasibleSampler, SamplerConfig};
use tacl_train::tasks::RandomFeasibleTasks;

#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// Environments. Range [1, 65536].
    #[arg(long, default_value_t = 64)]
    envs: usize,
    /// Thread counts (comma-separated), each run in turn. Range [1, 256].
    #[arg(long, value_delimiter = ',', default_value = "1")]
    threads: Vec<usize>,
    /// Seconds of environment stepping to measure (the bare loop replays them).
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Environment configuration (TOML); defaults are the reference's.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Robot MJCF (same joint, foot and base names as the built-in Go2).
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// What `tacl bench sim --json` writes.
#[derive(serde::Serialize)]
struct SimScaling {
    /// One entry per thread count, in the order given.
    results: Vec<bench::SimBench>,
    /// Each entry's policy steps/s over the first entry's.
    speedup: Vec<f64>,
}

/// Runs `tacl bench sim`.
pub fn run(a: &SimArgs) -> Result<()> {
    super::check_seconds_and_envs(a.seconds, a.envs)?;
    super::check_threads(&a.threads)?;
    let cfg = match &a.config {
        Some(p) => EnvConfig::load(p)?,
        None => EnvConfig::default(),
    };
    let robot = match &a.robot {
        Some(p) => RobotSpec::from_file(p)?,
        None => RobotSpec::go2(),
    };
    let (map, energy) = super::map_a_energy()?;
    let mut tasks = RandomFeasibleTasks::new(
        RandomFeasibleSampler::new(energy, SamplerConfig::default())?,
        a.seed,
    );
    let mut results = Vec::new();
    for &threads in &a.threads {
        eprintln!(
            "bench sim: {} envs on {threads} threads, {} s of stepping ...",
            a.envs, a.seconds
        );
        let r = bench::run(
            cfg.clone(),
            &robot,
            map.clone(),
            &mut tasks,
            a.envs,
            threads,
            a.seconds,
            a.seed,
        )?;
        println!("{}", serde_json::to_string_pretty(&r)?);
        results.push(r);
    }
    let first = results[0].policy_steps_per_s;
    let speedup: Vec<f64> = results
        .iter()
        .map(|r| r.policy_steps_per_s / first)
        .collect();
    if results.len() > 1 {
        for (r, s) in results.iter().zip(&speedup) {
            println!(
                "threads {:>4}: {:>9.0} policy steps/s  x{s:.2}",
                r.threads, r.policy_steps_per_s
            );
        }
    }
    let text = serde_json::to_string_pretty(&SimScaling { results, speedup })?;
    if let Some(p) = &a.json {
        tacl_terrain::io::write_atomic(p, |w| std::io::Write::write_all(w, text.as_bytes()))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    Ok(())
}
