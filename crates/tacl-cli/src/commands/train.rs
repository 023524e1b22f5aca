//! `tacl train`: one training run into a run folder.

use std::path::PathBuf;

use anyhow::Result;
use tacl_train::{TrainConfig, TrainOptions};

/// Arguments of `tacl train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Run configuration (TOML; every field optional, see configs/). With
    /// --resume it may be left out: the run's own config.toml is used.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Run folder: config.toml, metrics.jsonl, tb/, checkpoints/.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out from its newest checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Override runner.max_iterations (also on a resume).
    #[arg(long)]
    pub max_iterations: Option<u64>,
    /// Override runner.max_wall_s (also on a resume).
    #[arg(long)]
    pub max_wall_s: Option<f64>,
    /// The method (sets tasks.source): randst, file, tacl, tacl-nocvae or hcl.
    #[arg(long)]
    pub method: Option<String>,
    /// Override runner.num_threads (a new run only: a resume keeps the
    /// run's own, since the thread count is part of what a seed repeats).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `tacl train`.
pub fn run(a: &TrainArgs) -> Result<()> {
    let mut cfg = match &a.config {
        Some(p) => Some(TrainConfig::load(p)?),
        None if a.resume => {
            let saved = a
                .out
                .join(tacl_train::core::folder::RunLayout::TRAIN_CONFIG);
            saved
                .is_file()
                .then(|| TrainConfig::load(&saved))
                .transpose()?
        }
        None => Some(TrainConfig::default()),
    };
    if let Some(c) = &mut cfg {
        if let Some(n) = a.max_iterations {
            c.runner.max_iterations = n;
        }
        if let Some(s) = a.max_wall_s {
            c.runner.max_wall_s = s;
        }
        if let Some(t) = a.threads {
            anyhow::ensure!(
                !a.resume,
                "--threads: a resume keeps the run's own runner.num_threads = {} (the same seed \
                 repeats its results on the same thread count)",
                c.runner.num_threads
            );
            c.runner.num_threads = t;
        }
        if let Some(m) = &a.method {
            c.tasks.source = tacl_train::Method::parse(m)?;
        }
        c.validate()?;
        crate::kernels::ensure(c.runner.kind.cpu_kernels)?;
    }
    let comm = tacl_dist::world();
    if let Some(n) = tacl_dist::launched_by_mpi()
        && comm.size() == 1
    {
        anyhow::bail!(
            "started as one of {n} MPI ranks, but this tacl was built without the `mpi` feature: \
             each copy would train alone into the same folder (build with `make build-mpi` or \
             `cargo build --release --features mpi`)"
        );
    }
    let opts = TrainOptions {
        resume: a.resume,
        stop_after: 0,
        ..Default::default()
    };
    let s = tacl_train::train(cfg.as_ref(), &a.out, &opts)?;
    if !comm.is_root() {
        return Ok(());
    }
    if comm.size() > 1 {
        println!("ranks               {}", comm.size());
    }
    println!("iterations          {}", s.iterations);
    println!("env steps           {}", s.env_steps);
    println!("wall time           {:.1} s", s.wall_s);
    println!(
        "waypoint completion {:.1} % (last episode window)",
        100.0 * s.waypoint_completion
    );
    println!("checkpoint          {}", s.checkpoint.display());
    if s.iterations_this_call == 0 {
        println!(
            "stopped by          {} before any iteration: the run's budget was already spent \
             (raise it with --max-iterations or --max-wall-s)",
            s.stopped_by
        );
    } else {
        println!("stopped by          {}", s.stopped_by);
    }
    Ok(())
}
