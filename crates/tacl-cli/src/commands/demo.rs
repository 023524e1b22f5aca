//! `tacl demo`: the main job on its embedded default: a short TACL run on a
//! small built-in map (configs/experiments/demo.toml, compiled in), its
//! checkpoints evaluated, and a report whose figures show where the
//! curriculum sent the robot.

use std::path::PathBuf;

use anyhow::Result;
use tacl_experiment::ExperimentConfig;

/// The embedded default.
const DEMO: &str = include_str!("../../../../configs/experiments/demo.toml");
/// Its initial policy (the flat-ground walker of docs/learning.md).
const POLICY: &[u8] = include_bytes!("../../../../assets/policies/go2-flat-cpu.safetensors");

/// Arguments of `tacl demo`.
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Output folder (report.md, figures/, runs/, evals/).
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Override the training budget, environment steps (a quicker look).
    #[arg(long)]
    pub env_steps: Option<u64>,
}

/// Runs `tacl demo`.
pub fn run(a: &DemoArgs) -> Result<()> {
    // The embedded initial policy goes beside the report; the file's own
    // `init_policy` (for `tacl experiment`) is replaced by it. Until the
    // configuration is known good, a failure takes back what was written.
    let mut guard = tacl_train::core::folder::StartGuard::new(&a.out, true);
    std::fs::create_dir_all(&a.out)?;
    let policy = a.out.join("initial-policy.safetensors");
    tacl_terrain::io::write_bytes_atomic(&policy, POLICY)?;
    let mut cfg =
        ExperimentConfig::parse_with_init_policy(DEMO, &a.out, &std::path::absolute(&policy)?)?;
    crate::kernels::ensure(cfg.cpu_kernels()?)?;
    if let Some(s) = a.env_steps {
        cfg.env_steps = s;
        cfg.validate()?;
    }
    guard.disarm();
    let s = tacl_experiment::run(&cfg, &a.out, true)?;
    for (m, r) in &s.methods {
        println!(
            "{m}: {} success {:.1} % [{:.1}, {:.1}] after {} env steps ({:.0} s of training)",
            s.protocol,
            100.0 * r.success,
            100.0 * r.ci_low,
            100.0 * r.ci_high,
            r.env_steps,
            r.wall_s
        );
    }
    println!("report: {}", a.out.join("report.md").display());
    Ok(())
}
