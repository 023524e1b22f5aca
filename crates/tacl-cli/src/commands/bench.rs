//! `tacl bench`: benchmarks that print their figures (never run as tests).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use rand::SeedableRng;
use tacl_sim::bench;
use tacl_tasks::{FeasibilityConfig, HardEnergy, RandomFeasibleSampler, SamplerConfig};
use tacl_terrain::{TerrainLayers, TraversabilityConfig};

use crate::tasks::RandomFeasibleTasks;
use tacl_sim::{EnvConfig, RobotSpec};
use tacl_terrain::generate::map_a::{self, MapAConfig};

/// Arguments of `tacl bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchKind,
}

#[derive(clap::Subcommand, Debug)]
enum BenchKind {
    /// The full environment under random actions against a bare mj_step loop
    /// on the same threads, model and terrain (built-in map-a, seed 1).
    Sim(SimArgs),
}

#[derive(clap::Args, Debug)]
struct SimArgs {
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

/// Runs `tacl bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.what {
        BenchKind::Sim(a) => {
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
            let energy = HardEnergy::new(&map, &layers.traversable, FeasibilityConfig::default())?;
            let mut tasks = RandomFeasibleTasks {
                sampler: RandomFeasibleSampler::new(energy, SamplerConfig::default())?,
                rng: rand_chacha::ChaCha8Rng::seed_from_u64(a.seed),
            };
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
                tacl_terrain::io::write_atomic(p, |w| {
                    std::io::Write::write_all(w, text.as_bytes())
                })
                .with_context(|| format!("{}: cannot write", p.display()))?;
            }
            Ok(())
        }
    }
}
