//! `tacl bench`: benchmarks that print their figures (never run as tests).

use anyhow::Result;

mod curriculum;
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
}

/// Runs `tacl bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.what {
        BenchKind::Sim(a) => sim::run(a),
        BenchKind::Ppo(a) => ppo::run(a),
        BenchKind::Curriculum(a) => curriculum::run(a),
        BenchKind::Train(a) => train::run(a),
    }
}
