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
    /// `(steps + 1, envs, obs)`, rewards.npy and dones.npy `(steps, envs)`;
    /// without it nothing is kept and only the stepping rate is printed.
    #[arg(long)]
    out: Option<PathBuf>,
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
    let keep = a.out.is_some();
    let mut actions = Vec::new();
    let mut obs = Vec::new();
    let (mut rewards, mut dones) = (Vec::new(), Vec::new());
    if keep {
        obs.extend_from_slice(env.env.observations());
    }
    let mut act = vec![0.0f32; n * NUM_JOINTS];
    let mut stepping = std::time::Duration::ZERO;
    for _ in 0..a.steps {
        act.iter_mut()
            .for_each(|x| *x = rng.random_range(-1.0f32..=1.0));
        let t = std::time::Instant::now();
        env.step(&act)?;
        stepping += t.elapsed();
        if keep {
            actions.extend_from_slice(&act);
            obs.extend_from_slice(env.env.observations());
            rewards.extend_from_slice(env.env.rewards());
            dones.extend(env.env.dones().iter().map(|&d| u8::from(d)));
        }
    }
    let rate = (a.steps * n) as f64 / stepping.as_secs_f64();
    let Some(out) = &a.out else {
        println!(
            "rollout: {} steps of {n} environments, {rate:.0} policy steps/s (stepping only)",
            a.steps
        );
        return Ok(());
    };
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let (s, n, j, o) = (a.steps as u64, n as u64, NUM_JOINTS as u64, N_OBS as u64);
    use tacl_terrain::io::write_npy;
    write_npy(&out.join("actions.npy"), &[s, n, j], actions)?;
    write_npy(&out.join("observations.npy"), &[s + 1, n, o], obs)?;
    write_npy(&out.join("rewards.npy"), &[s, n], rewards)?;
    write_npy(&out.join("dones.npy"), &[s, n], dones)?;
    println!(
        "rollout: {} steps of {n} environments written to {} ({rate:.0} policy steps/s stepping)",
        a.steps,
        out.display()
    );
    Ok(())
}
