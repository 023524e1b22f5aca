//! `tacl bench ppo`: one PPO update against the same update in PyTorch.

use std::path::PathBuf;

use anyhow::{Context, Result};

#[derive(clap::Args, Debug)]
pub struct PpoArgs {
    /// Environments of the synthetic batch.
    #[arg(long, default_value_t = 4096)]
    envs: usize,
    /// Steps per environment (batch = envs x steps).
    #[arg(long, default_value_t = 24)]
    steps: usize,
    /// libtorch threads, for both sides.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Python with the full torch 2.13.0 wheel (`TACL_TORCH_FULL=1 make setup`).
    #[arg(long, default_value = ".venv/bin/python")]
    python: PathBuf,
    /// The PyTorch side.
    #[arg(long, default_value = "bench/ppo_torch.py")]
    script: PathBuf,
    /// Write the figures here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Timed updates per side after the warm-up; each side reports its
    /// median (single updates vary by 10 % from run to run).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// The learner's device on both sides: cpu, cuda or cuda:N.
    #[arg(long, default_value = "cpu")]
    device: String,
}

#[derive(serde::Serialize)]
struct PpoFigures {
    envs: usize,
    steps: usize,
    threads: usize,
    tacl_samples_per_s: f64,
    torch_samples_per_s: f64,
    ratio: f64,
    peak_gflops: f64,
    gflops: f64,
    tacl_update_s: f64,
    torch_update_s: f64,
    repeats: usize,
    /// `OMP_WAIT_POLICY` of both sides (unset unless the user set it).
    omp_wait_policy: String,
    /// `GOMP_SPINCOUNT` of both sides (the program's bounded spin unless the
    /// user chose a policy or a count).
    gomp_spincount: String,
    /// The learner's device.
    device: String,
}

pub fn run(a: &PpoArgs) -> Result<()> {
    // The training configuration's own ranges (runner.num_envs,
    // runner.steps_per_env, runner.num_threads).
    anyhow::ensure!(
        (1..=tacl_sim::MAX_ENVS).contains(&a.envs),
        "--envs {} is outside [1, {}]",
        a.envs,
        tacl_sim::MAX_ENVS
    );
    anyhow::ensure!(
        (1..=10_000).contains(&a.steps),
        "--steps {} is outside [1, 10000]",
        a.steps
    );
    super::check_threads(&[a.threads])?;
    anyhow::ensure!(
        (1..=100).contains(&a.repeats),
        "--repeats {} is outside [1, 100]",
        a.repeats
    );
    eprintln!(
        "bench ppo: batch {} x {} on {} threads ...",
        a.steps, a.envs, a.threads
    );
    let r = tacl_learn::bench::ppo_update(
        tacl_train::policy::obs_layout(),
        a.envs,
        a.steps,
        a.threads,
        a.seed,
        a.repeats,
        tacl_train::config::device(&a.device)?,
    )?;
    let peak = tacl_learn::bench::matmul_peak_gflops(2048, a.threads);
    let out = std::process::Command::new(&a.python)
        .arg(&a.script)
        .args([
            "--envs",
            &a.envs.to_string(),
            "--steps",
            &a.steps.to_string(),
        ])
        .args([
            "--threads",
            &a.threads.to_string(),
            "--seed",
            &a.seed.to_string(),
            "--repeats",
            &a.repeats.to_string(),
            "--device",
            &a.device,
        ])
        .output()
        .with_context(|| format!("{}: cannot run", a.python.display()))?;
    if !out.status.success() {
        anyhow::bail!(
            "{} {} failed (a Python-importable torch needs `TACL_TORCH_FULL=1 make setup`):\n{}",
            a.python.display(),
            a.script.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let torch: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("PyTorch side printed no JSON")?;
    let torch_sps = torch["samples_per_s"]
        .as_f64()
        .context("PyTorch side: no samples_per_s")?;
    let f = PpoFigures {
        envs: a.envs,
        steps: a.steps,
        threads: a.threads,
        tacl_samples_per_s: r.samples_per_s,
        torch_samples_per_s: torch_sps,
        ratio: r.samples_per_s / torch_sps,
        peak_gflops: peak,
        gflops: r.gflops,
        tacl_update_s: r.seconds,
        torch_update_s: torch["seconds"].as_f64().unwrap_or(f64::NAN),
        repeats: a.repeats,
        omp_wait_policy: std::env::var("OMP_WAIT_POLICY").unwrap_or_default(),
        gomp_spincount: std::env::var("GOMP_SPINCOUNT").unwrap_or_default(),
        device: a.device.clone(),
    };
    let text = serde_json::to_string_pretty(&f)?;
    println!("{text}");
    if let Some(p) = &a.json {
        tacl_terrain::io::write_atomic(p, |w| std::io::Write::write_all(w, text.as_bytes()))
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    Ok(())
}
