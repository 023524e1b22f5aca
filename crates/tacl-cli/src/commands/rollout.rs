//! `tacl rollout`: a run configuration's environments stepped with seeded
//! uniform random actions, every array saved as NPY. The reference the
//! Python package's environment is checked against, and a quick look at what
//! a configuration's environments observe.

use std::path::PathBuf;

use anyhow::{Context, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tacl_sim::obs::N_OBS;
use tacl_sim::robot::NUM_JOINTS;
use tacl_train::TrainConfig;
use tacl_train::environment::Environment;

#[derive(clap::Args, Debug)]
pub struct RolloutArgs {
    /// Run configuration (TOML), as for `tacl train`.
    #[arg(long)]
    config: PathBuf,
    /// Policy steps. Range [1, 100000].
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Seed of the actions (uniform in [-1, 1]).
    #[arg(long, default_value_t = 1)]
    action_seed: u64,
    /// Folder for actions.npy `(steps, envs, 12)`, observations.npy
    /// `(steps + 1, envs, obs)`, rewards.npy and dones.npy `(steps, envs)`.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: &RolloutArgs) -> Result<()> {
    anyhow::ensure!(
        (1..=100_000).contains(&a.steps),
        "--steps {} is outside [1, 100000]",
        a.steps
    );
    let cfg = TrainConfig::load(&a.config)?;
    let scratch = tempfile::tempdir()?;
    let mut env = Environment::new(cfg, scratch.path())?;
    let n = env.env.num_envs();
    let mut rng = ChaCha8Rng::seed_from_u64(a.action_seed);
    let mut actions = Vec::with_capacity(a.steps * n * NUM_JOINTS);
    let mut obs = Vec::with_capacity((a.steps + 1) * n * N_OBS);
    let (mut rewards, mut dones) = (Vec::new(), Vec::new());
    obs.extend_from_slice(env.env.observations());
    for _ in 0..a.steps {
        let act: Vec<f32> = (0..n * NUM_JOINTS)
            .map(|_| rng.random_range(-1.0f32..=1.0))
            .collect();
        env.step(&act)?;
        actions.extend_from_slice(&act);
        obs.extend_from_slice(env.env.observations());
        rewards.extend_from_slice(env.env.rewards());
        dones.extend(env.env.dones().iter().map(|&d| u8::from(d)));
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let (s, n, j, o) = (a.steps as u64, n as u64, NUM_JOINTS as u64, N_OBS as u64);
    use tacl_terrain::io::write_npy;
    write_npy(&a.out.join("actions.npy"), &[s, n, j], actions)?;
    write_npy(&a.out.join("observations.npy"), &[s + 1, n, o], obs)?;
    write_npy(&a.out.join("rewards.npy"), &[s, n], rewards)?;
    write_npy(&a.out.join("dones.npy"), &[s, n], dones)?;
    println!(
        "rollout: {} steps of {n} environments written to {}",
        a.steps,
        a.out.display()
    );
    Ok(())
}
