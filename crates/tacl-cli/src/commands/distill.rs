//! `tacl distill`: a depth student distilled from a trained teacher.

use std::path::PathBuf;

use anyhow::Result;
use tacl_distill::DistillOptions;
use tacl_student::DistillConfig;

/// Arguments of `tacl distill`.
#[derive(clap::Args, Debug)]
pub struct DistillArgs {
    /// The teacher's run folder (a new distillation needs it).
    #[arg(long)]
    pub teacher: Option<PathBuf>,
    /// The teacher's checkpoint (iterations); default its newest.
    #[arg(long)]
    pub teacher_checkpoint: Option<u64>,
    /// Distillation configuration (TOML, every field optional; see
    /// configs/distill-cpu.toml). With --resume it may be left out.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Run folder: distill.toml, teacher/, metrics.jsonl, tb/, checkpoints/.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the distillation in --out from its newest checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Override runner.max_iterations (also on a resume).
    #[arg(long)]
    pub max_iterations: Option<u64>,
    /// Override runner.max_wall_s (also on a resume).
    #[arg(long)]
    pub max_wall_s: Option<f64>,
}

/// Runs `tacl distill`.
pub fn run(a: &DistillArgs) -> Result<()> {
    let saved = a
        .out
        .join(tacl_train::core::folder::RunLayout::DISTILL_CONFIG);
    let mut cfg = match &a.config {
        Some(p) => Some(DistillConfig::load(p)?),
        None if a.resume => saved
            .is_file()
            .then(|| DistillConfig::load(&saved))
            .transpose()?,
        None => Some(DistillConfig::default()),
    };
    if let Some(c) = &mut cfg {
        if !a.resume {
            anyhow::ensure!(
                a.teacher.is_some() || c.teacher.run.is_some(),
                "a new distillation needs its teacher: --teacher <run folder>"
            );
        }
        if let Some(t) = &a.teacher {
            c.teacher.run = Some(t.clone());
        }
        if a.teacher_checkpoint.is_some() {
            c.teacher.checkpoint = a.teacher_checkpoint;
        }
        if let Some(n) = a.max_iterations {
            c.runner.max_iterations = n;
        }
        if let Some(s) = a.max_wall_s {
            c.runner.max_wall_s = s;
        }
        c.validate()?;
    }
    // The student runs on its teacher's kernels: a new distillation's
    // teacher is the run named, a resumed one's is its own copy.
    match cfg
        .as_ref()
        .and_then(|c| c.teacher.run.as_ref())
        .filter(|_| !a.resume)
    {
        Some(t) => crate::kernels::ensure_for_run(t)?,
        None => crate::kernels::ensure_for_run(&a.out)?,
    }
    let opts = DistillOptions {
        resume: a.resume,
        ..Default::default()
    };
    let s = tacl_distill::distill(cfg.as_ref(), &a.out, &opts)?;
    println!("iterations          {}", s.run.iterations);
    println!("env steps           {}", s.run.env_steps);
    println!("wall time           {:.1} s", s.run.wall_s);
    println!("action loss         {:.4} (last update)", s.action_loss);
    println!(
        "waypoint completion {:.1} % (the student's last episode window)",
        100.0 * s.run.waypoint_completion
    );
    println!("checkpoint          {}", s.run.checkpoint.display());
    Ok(())
}
