//! `tacl bench depth`: the student's depth camera on walking robots.

use std::path::PathBuf;

use anyhow::{Context, Result};
use tacl_sim::camera::{DepthCameraConfig, bench};
use tacl_sim::{EnvConfig, RobotSpec};
use tacl_tasks::{RandomFeasibleSampler, SamplerConfig};
use tacl_train::tasks::RandomFeasibleTasks;

#[derive(clap::Args, Debug)]
pub struct DepthArgs {
    /// Environments (one camera each). Range [1, 65536].
    #[arg(long, default_value_t = 64)]
    envs: usize,
    /// Thread counts (comma-separated), each run in turn. Range [1, 256].
    #[arg(long, value_delimiter = ',', default_value = "1")]
    threads: Vec<usize>,
    /// Seconds of rendering to measure per thread count.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Rays against the height map only (the robot's legs not drawn).
    #[arg(long)]
    without_robot: bool,
}

/// Runs `tacl bench depth`.
pub fn run(a: &DepthArgs) -> Result<()> {
    super::check_seconds_and_envs(a.seconds, a.envs)?;
    super::check_threads(&a.threads)?;
    let (map, energy) = super::map_a_energy()?;
    let mut results = Vec::new();
    for &threads in &a.threads {
        // The same states at every thread count.
        let mut tasks = RandomFeasibleTasks::new(
            RandomFeasibleSampler::new(energy.clone(), SamplerConfig::default())?,
            a.seed,
        );
        eprintln!(
            "bench depth: {} cameras on {threads} threads, {} s of rendering ...",
            a.envs, a.seconds
        );
        let r = bench::run(
            EnvConfig::default(),
            DepthCameraConfig {
                see_robot: !a.without_robot,
                ..Default::default()
            },
            &RobotSpec::go2(),
            map.clone(),
            &mut tasks,
            a.envs,
            threads,
            a.seconds,
            a.seed,
        )?;
        println!(
            "threads {:>3}: {:>11.0} rays/s  {:>7.0} frames/s  ({} rays a frame, {:.0} % hit)",
            r.threads,
            r.rays_per_s,
            r.frames_per_s,
            r.rays_per_frame,
            100.0 * r.hit_fraction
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
