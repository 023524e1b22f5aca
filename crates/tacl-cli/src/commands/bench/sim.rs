//! `tacl bench sim`: the environment against a bare `mj_step` loop.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use tacl_sim::bench;
use tacl_sim::{EnvConfig, RobotSpec};
use tacl_tasks::{FeasibilityConfig, HardEnergy, RandomFeasibleSampler, SamplerConfig};
use tacl_terrain::generate::map_a::{self, MapAConfig};
use tacl_terrain::{TerrainLayers, TraversabilityConfig};
use tacl_train::tasks::RandomFeasibleTasks;

#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// Environments.
    #[arg(long, default_value_t = 64)]
    envs: usize,
    /// Threads.
    #[arg(long, default_value_t = 1)]
    threads: usize,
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

/// Runs `tacl bench sim`.
pub fn run(a: &SimArgs) -> Result<()> {
    anyhow::ensure!(
        a.seconds > 0.0 && a.seconds <= 3600.0,
        "--seconds {} is outside (0, 3600]",
        a.seconds
    );
    let cfg = match &a.config {
        Some(p) => EnvConfig::load(p)?,
        None => EnvConfig::default(),
    };
    let robot = match &a.robot {
        Some(p) => RobotSpec::from_file(p)?,
        None => RobotSpec::go2(),
    };
    let map = Arc::new(map_a::generate(&MapAConfig::default(), 1)?.map);
    let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default())?;
    let energy = HardEnergy::new(
        map.clone(),
        layers.traversable.clone(),
        FeasibilityConfig::default(),
    )?;
    let mut tasks = RandomFeasibleTasks::new(
        RandomFeasibleSampler::new(energy, SamplerConfig::default())?,
        a.seed,
    );
    eprintln!(
        "bench sim: {} envs on {} threads, {} s of stepping ...",
        a.envs, a.threads, a.seconds
    );
    let r = bench::run(
        cfg,
        &robot,
        map.clone(),
        &mut tasks,
        a.envs,
        a.threads,
        a.seconds,
        a.seed,
    )?;
    let text = serde_json::to_string_pretty(&r)?;
    println!("{text}");
    if let Some(p) = &a.json {
        tacl_terrain::io::write_atomic(p, |w| std::io::Write::write_all(w, text.as_bytes()))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    Ok(())
}
