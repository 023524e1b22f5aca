//! `tacl bench`: benchmarks that print their figures (never run as tests).

use std::sync::Arc;

use anyhow::Result;
use tacl_tasks::{FeasibilityConfig, HardEnergy};
use tacl_terrain::generate::map_a::{self, MapAConfig};
use tacl_terrain::{HeightMap, TerrainLayers, TraversabilityConfig};

mod curriculum;
mod depth;
mod distill;
mod learn;
mod ppo;
mod sim;
mod train;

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
    Sim(sim::SimArgs),
    /// One PPO update (5 epochs x 4 minibatches) at the reference network
    /// sizes, against the same update in PyTorch from Python (bench/ppo_torch.py).
    Ppo(ppo::PpoArgs),
    /// The curriculum against a known answer: a synthetic capability model
    /// (not a policy) with known failure probabilities replaces the robot, on
    /// map-a (seed 1).
    Curriculum(curriculum::CurriculumArgs),
    /// The training loop end to end (rollout, update, the method's task
    /// source and curriculum updates; no checkpoint writes), by phase, against
    /// the bare mj_step rate of the same threads, model and terrain.
    Train(train::TrainArgs),
    /// The student's depth camera: rays/s and frames/s of walking robots'
    /// cameras on map-a (seed 1), rays against the height map and the legs.
    Depth(depth::DepthArgs),
    /// The depth student's DAgger loop (`tacl distill`) end to end, by phase:
    /// environment steps per second with cameras, encoder, teacher labels
    /// and the update.
    Distill(distill::DistillArgs),
    /// Learning per sample: one configuration trained on several seeds to
    /// equal environment steps; the steps to 20 / 40 / 60 % waypoint
    /// completion per seed and their median, beside reference learners'
    /// curves (rsl_rl's, from examples/rsl_rl_flat.py).
    Learn(learn::LearnArgs),
}

/// Runs `tacl bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.what {
        BenchKind::Sim(a) => sim::run(a),
        BenchKind::Ppo(a) => ppo::run(a),
        BenchKind::Curriculum(a) => curriculum::run(a),
        BenchKind::Train(a) => train::run(a),
        BenchKind::Depth(a) => depth::run(a),
        BenchKind::Distill(a) => distill::run(a),
        BenchKind::Learn(a) => learn::run(a),
    }
}

/// The built-in map-a (seed 1) the simulator and curriculum benchmarks run
/// on, with its feasibility energy.
fn map_a_energy() -> Result<(Arc<HeightMap>, HardEnergy)> {
    let map = Arc::new(map_a::generate(&MapAConfig::default(), 1)?.map);
    let layers = TerrainLayers::compute(&map, &TraversabilityConfig::default())?;
    let energy = HardEnergy::new(
        map.clone(),
        layers.traversable.clone(),
        FeasibilityConfig::default(),
    )?;
    Ok((map, energy))
}

/// Refuses `--seconds` outside (0, 3600] and `--envs` outside [1, MAX_ENVS].
fn check_seconds_and_envs(seconds: f64, envs: usize) -> Result<()> {
    anyhow::ensure!(
        seconds > 0.0 && seconds <= 3600.0,
        "--seconds {seconds} is outside (0, 3600]"
    );
    anyhow::ensure!(
        (1..=tacl_sim::MAX_ENVS).contains(&envs),
        "--envs {envs} is outside [1, {}]",
        tacl_sim::MAX_ENVS
    );
    Ok(())
}

/// Refuses a `--threads` list with a count outside [1, 256].
fn check_threads(threads: &[usize]) -> Result<()> {
    let max = tacl_sim::MAX_THREADS;
    if let Some(&t) = threads.iter().find(|&&t| !(1..=max).contains(&t)) {
        anyhow::bail!("--threads {t} is outside [1, {max}]");
    }
    Ok(())
}
