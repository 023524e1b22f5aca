//! `tacl experiment`: methods trained at equal budget, evaluated, reported.

use std::path::PathBuf;

use anyhow::Result;
use tacl_eval::experiment::{self, ExperimentConfig};

/// Arguments of `tacl experiment`.
#[derive(clap::Args, Debug)]
pub struct ExperimentArgs {
    /// Experiment file (TOML; see configs/experiments/).
    #[arg(long)]
    pub config: PathBuf,
    /// Output folder (runs/, evals/, figures/, report.md, summary.json);
    /// running again resumes and skips finished parts.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `tacl experiment`.
pub fn run(a: &ExperimentArgs) -> Result<()> {
    let cfg = ExperimentConfig::load(&a.config)?;
    let s = experiment::run(&cfg, &a.out, true)?;
    for (m, r) in &s.methods {
        println!(
            "{m}: {} success {:.1} % [{:.1}, {:.1}] ({} trials, {} env steps, {:.0} s)",
            s.protocol,
            100.0 * r.success,
            100.0 * r.ci_low,
            100.0 * r.ci_high,
            r.trials,
            r.env_steps,
            r.wall_s
        );
    }
    println!("report: {}", a.out.join("report.md").display());
    Ok(())
}
