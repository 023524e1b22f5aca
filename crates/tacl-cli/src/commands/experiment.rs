//! `tacl experiment`: methods trained at equal budget, evaluated, reported;
//! parts of it (some runs, only the evaluations), or a snapshot of it.

use std::path::PathBuf;

use anyhow::{Result, bail};
use tacl_experiment::{ExperimentConfig, RunOptions};
use tacl_train::Method;

/// Arguments of `tacl experiment`.
#[derive(clap::Args, Debug)]
pub struct ExperimentArgs {
    /// Experiment file (TOML; see configs/experiments/). May be left out when
    /// --out already holds an experiment (its experiment.toml is read).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output folder (runs/, evals/, figures/, report.md, summary.json);
    /// running again resumes and skips finished parts.
    #[arg(long)]
    pub out: PathBuf,
    /// Only the runs of these methods, their variants included (comma-separated); no report is written.
    /// Several processes can share one experiment folder this way.
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// Only the runs of these seeds (comma-separated); no report is written.
    #[arg(long, value_delimiter = ',')]
    pub seeds: Option<Vec<u64>>,
    /// Train nothing: evaluate the checkpoints the runs have so far (beside a
    /// training process), writing the files the experiment would.
    #[arg(long)]
    pub eval_only: bool,
    /// With --eval-only: look again every this many seconds until every run
    /// is trained and evaluated.
    #[arg(long)]
    pub watch: Option<f64>,
    /// Train and evaluate nothing: write the report (figures, summary.json)
    /// from the folder as it is, e.g. a committed study redrawn by a newer build.
    #[arg(long)]
    pub report_only: bool,
    /// Threads of the evaluations (default: each run's runner.num_threads).
    #[arg(long)]
    pub eval_threads: Option<usize>,
    /// Write a snapshot of --out here instead of running: what resuming and
    /// the report need (see docs/evaluation.md), to carry to the next machine.
    #[arg(long)]
    pub snapshot: Option<PathBuf>,
}

/// Runs `tacl experiment`.
pub fn run(a: &ExperimentArgs) -> Result<()> {
    let saved = a.out.join("experiment.toml");
    let cfg = match &a.config {
        Some(p) => ExperimentConfig::load(p)?,
        None if saved.is_file() => ExperimentConfig::load(&saved)?,
        None => bail!(
            "{}: not an experiment folder (no experiment.toml); pass --config",
            a.out.display()
        ),
    };
    crate::kernels::ensure(cfg.cpu_kernels()?)?;
    let comm = tacl_dist::world();
    if let Some(n) = tacl_dist::launched_by_mpi()
        && comm.size() == 1
    {
        bail!(
            "started as one of {n} MPI ranks, but this tacl was built without the `mpi` feature \
             (build with `make build-mpi`)"
        );
    }
    if comm.size() > 1
        && (a.snapshot.is_some() || a.watch.is_some() || a.eval_only || a.report_only)
    {
        bail!(
            "--snapshot, --watch, --eval-only and --report-only run in one process (without mpirun): only \
             training is split over MPI ranks"
        );
    }
    if let Some(dst) = &a.snapshot {
        for r in tacl_experiment::snapshot::snapshot(&cfg, &a.out, dst)? {
            println!("{}: checkpoints {:?}", r.name, r.checkpoints);
        }
        println!("snapshot: {}", dst.display());
        return Ok(());
    }
    if a.watch.is_some() && !a.eval_only {
        bail!("--watch goes with --eval-only");
    }
    if let Some(w) = a.watch
        && !(w.is_finite() && (1.0..=86400.0).contains(&w))
    {
        bail!("--watch: {w} is outside the range [1, 86400] s");
    }
    let opts = RunOptions {
        methods: a
            .methods
            .as_ref()
            .map(|m| {
                m.iter()
                    .map(|n| {
                        Method::parse(n).map_err(|_| {
                            anyhow::anyhow!(
                                "--methods: `{n}` is not a method (randst, file, tacl, tacl-nocvae, hcl)"
                            )
                        })
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .transpose()?,
        seeds: a.seeds.clone(),
        eval_only: a.eval_only,
        report_only: a.report_only,
        eval_threads: a.eval_threads,
        progress: true,
    };
    loop {
        let summary = tacl_experiment::run_with(&cfg, &a.out, &opts)?;
        if !comm.is_root() {
            return Ok(());
        }
        if let Some(s) = summary {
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
            return Ok(());
        }
        let Some(w) = a.watch else {
            println!("no report (only part of the experiment was asked for)");
            return Ok(());
        };
        if tacl_experiment::all_evaluated(&cfg, &a.out, &opts)? {
            println!("every run trained and evaluated");
            return Ok(());
        }
        std::thread::sleep(std::time::Duration::from_secs_f64(w));
    }
}
