//! Running an experiment: every run trained (resuming unfinished ones), its
//! checkpoints evaluated, the report written. Every part is a file; a part
//! whose file exists is not redone, so a killed experiment resumes where it
//! stopped, and several processes may share one experiment folder, each
//! taking some of its runs (`--methods`, `--seeds`) or only its evaluations
//! (`--eval-only`).

use std::path::Path;

use tacl_eval::{EvalOptions, evaluate, write_json};
use tacl_train::core::checkpoint::Checkpoints;
use tacl_train::{Method, TrainOptions};

use crate::config::{ExperimentConfig, RunSpec};
use crate::error::{ExperimentError, Result};
use crate::layout::Layout;
use crate::report::Summary;

/// Which parts of an experiment one call does.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Only the runs of these methods, their variants included (all when
    /// `None`).
    pub methods: Option<Vec<Method>>,
    /// Only the runs of these seeds (all when `None`).
    pub seeds: Option<Vec<u64>>,
    /// Train nothing: evaluate the checkpoints there are (a run's last one
    /// only once it is trained) and write no report.
    pub eval_only: bool,
    /// Train and evaluate nothing: write the report from the folder as it
    /// is (a finished study's figures redrawn by a newer build, from a
    /// committed folder that kept only its evaluations and last checkpoints).
    pub report_only: bool,
    /// Evaluation threads (default: each run's `runner.num_threads`).
    pub eval_threads: Option<usize>,
    /// Progress bars.
    pub progress: bool,
}

impl RunOptions {
    /// Every part, with progress bars when `progress`.
    pub fn all(progress: bool) -> Self {
        Self {
            progress,
            ..Default::default()
        }
    }

    /// Whether the call does every run (and so writes the report).
    pub fn whole(&self) -> bool {
        self.methods.is_none() && self.seeds.is_none() && !self.eval_only
    }

    fn takes(&self, r: &RunSpec) -> bool {
        self.methods.as_ref().is_none_or(|m| m.contains(&r.method))
            && self.seeds.as_ref().is_none_or(|s| s.contains(&r.seed))
    }

    /// Checks the filters against the experiment's methods and seeds.
    pub fn validate(&self, cfg: &ExperimentConfig) -> Result<()> {
        if let Some(m) = self
            .methods
            .iter()
            .flatten()
            .find(|m| !cfg.arms().iter().any(|a| a.method == **m))
        {
            return Err(ExperimentError::config(
                "--methods",
                format!("`{m}` is not the method of any of the experiment's arms"),
            ));
        }
        if let Some(s) = self.seeds.iter().flatten().find(|s| !cfg.seeds.contains(s)) {
            return Err(ExperimentError::config(
                "--seeds",
                format!("{s} is not one of the experiment's seeds {:?}", cfg.seeds),
            ));
        }
        if self.report_only && !self.whole() {
            return Err(ExperimentError::config(
                "--report-only",
                "writes the whole report: not with --methods, --seeds or --eval-only",
            ));
        }
        if let Some(t) = self.eval_threads
            && !(1..=tacl_sim::MAX_THREADS).contains(&t)
        {
            return Err(ExperimentError::config(
                "--eval-threads",
                format!("{t} is outside the range [1, {}]", tacl_sim::MAX_THREADS),
            ));
        }
        Ok(())
    }
}

/// Trains every run (resuming unfinished ones), evaluates every checkpoint at
/// `eval_every_iterations` and the last one, and writes the report.
pub fn run(cfg: &ExperimentConfig, out: &Path, progress: bool) -> Result<Summary> {
    run_with(cfg, out, &RunOptions::all(progress))?
        .ok_or_else(|| ExperimentError::config("report", "not written"))
}

/// Does the parts `opts` asks for; returns the summary when it wrote the
/// report (every run, training included).
///
/// On several MPI ranks (`mpirun -np R tacl experiment`) every rank trains
/// each run together ([`tacl_train`]'s data-parallel loop); rank 0 alone
/// writes the experiment folder, evaluates and writes the report, while the
/// others wait for the next run (and return `None`).
pub fn run_with(cfg: &ExperimentConfig, out: &Path, opts: &RunOptions) -> Result<Option<Summary>> {
    opts.validate(cfg)?;
    let comm = tacl_dist::world();
    let layout = Layout {
        root: out.to_path_buf(),
    };
    if comm.is_root() {
        std::fs::create_dir_all(out).map_err(|e| ExperimentError::io(out, e))?;
        cfg.write_to(out)?;
    }
    let runs = cfg.runs()?;
    let parts: &[RunSpec] = if opts.report_only {
        whole_runs(&layout, &runs)?;
        &[]
    } else {
        &runs
    };
    for r in parts.iter().filter(|r| opts.takes(r)) {
        if !opts.eval_only {
            train_run(cfg, &layout, r, opts.progress, &*comm)?;
        }
        if comm.is_root() {
            evaluate_run(cfg, &layout, r, opts)?;
        }
        comm.barrier();
    }
    if !opts.whole() || !comm.is_root() {
        return Ok(None);
    }
    crate::report::write(cfg, &layout, &runs).map(Some)
}

/// Refuses a report from a folder that kept only its evaluations (the
/// earliest committed studies): its wall times, curves and curriculum
/// sections would come out empty rather than as they were.
fn whole_runs(layout: &Layout, runs: &[RunSpec]) -> Result<()> {
    for r in runs {
        let dir = layout.run_dir(&r.name);
        use tacl_train::core::folder::RunLayout;
        let mut need = vec![RunLayout::TRAIN_CONFIG];
        if r.method.is_tacl() {
            need.push("curriculum");
        }
        if !RunLayout::new(&dir).has_metrics() {
            need.push(RunLayout::METRICS);
        }
        if let Some(f) = need.iter().find(|f| !dir.join(f).exists()) {
            return Err(ExperimentError::config(
                "--report-only",
                format!(
                    "{} is missing: the report's wall times, curves and curriculum come from the \
                     runs' files, and this folder does not keep them",
                    dir.join(f).display()
                ),
            ));
        }
    }
    Ok(())
}

/// Whether every run of `opts` is trained and every checkpoint it evaluates
/// has its evaluations (what `--watch` waits for).
pub fn all_evaluated(cfg: &ExperimentConfig, out: &Path, opts: &RunOptions) -> Result<bool> {
    let layout = Layout {
        root: out.to_path_buf(),
    };
    for r in cfg.runs()?.iter().filter(|r| opts.takes(r)) {
        if !layout.finished(&r.name, cfg.env_steps) || !pending(cfg, &layout, r, false).is_empty() {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Trains (or resumes) a run until its budget is spent.
fn train_run(
    cfg: &ExperimentConfig,
    layout: &Layout,
    r: &RunSpec,
    progress: bool,
    comm: &dyn tacl_dist::Comm,
) -> Result<()> {
    let dir = layout.run_dir(&r.name);
    // Rank 0 decides from the folder it writes; every rank does the same.
    let root_says =
        |b: bool| tacl_train::core::ranks::root_value(comm, f64::from(u8::from(b))) > 0.5;
    if root_says(layout.finished(&r.name, cfg.env_steps)) {
        eprintln!("{}: trained ({}), skipping", r.name, dir.display());
        return Ok(());
    }
    // A run killed before its first checkpoint left its folder (and
    // configuration) behind: resuming it starts it over.
    let resume = root_says(
        dir.join(tacl_train::core::folder::RunLayout::TRAIN_CONFIG)
            .is_file(),
    );
    let note = match Checkpoints::new(&dir).latest() {
        Some(_) => " (resuming)",
        None if resume => " (starting over: no checkpoint yet)",
        None => "",
    };
    eprintln!("{}: training {} env steps{note}", r.name, cfg.env_steps);
    let mut c = r.config.clone();
    c.runner.progress = progress;
    tacl_train::train(
        (!resume).then_some(&c),
        &dir,
        &TrainOptions {
            resume,
            stop_after: 0,
            ..Default::default()
        },
    )?;
    Ok(())
}

/// The (iteration, protocol) pairs of a run still to evaluate: checkpoints at
/// multiples of `eval_every_iterations`, and the last one when the run's
/// training is over (`trained`; otherwise once its budget is spent), which
/// also gets the `final_protocols`.
fn pending(
    cfg: &ExperimentConfig,
    layout: &Layout,
    r: &RunSpec,
    trained: bool,
) -> Vec<(u64, tacl_eval::Protocol)> {
    let ckpts = Checkpoints::new(&layout.run_dir(&r.name)).list();
    let last = ckpts
        .last()
        .map(|c| c.0)
        .filter(|_| trained || layout.finished(&r.name, cfg.env_steps));
    let mut out = Vec::new();
    for (it, _) in &ckpts {
        if !(it.is_multiple_of(cfg.eval_every_iterations) || Some(*it) == last) {
            continue;
        }
        let protocols = if Some(*it) == last {
            cfg.all_protocols()
        } else {
            cfg.protocols.clone()
        };
        for p in protocols {
            if !layout.eval_file(&r.name, p, *it).is_file() {
                out.push((*it, p));
            }
        }
    }
    out
}

/// Evaluates what [`pending`] lists.
fn evaluate_run(
    cfg: &ExperimentConfig,
    layout: &Layout,
    r: &RunSpec,
    opts: &RunOptions,
) -> Result<()> {
    let dir = layout.run_dir(&r.name);
    for (it, p) in pending(cfg, layout, r, !opts.eval_only) {
        let eval = EvalOptions {
            protocol: cfg.protocol.clone(),
            num_envs: cfg.eval_envs,
            num_threads: opts.eval_threads.unwrap_or(r.config.runner.num_threads),
            seed: cfg.eval_seed,
            progress: opts.progress,
            action_delay_steps: None,
            stochastic: false,
        };
        let rep = evaluate(&dir, Some(it), p, &eval)?;
        eprintln!(
            "{} @ {it}: {p} success {:.1} % [{:.1}, {:.1}] over {} trials",
            r.name,
            100.0 * rep.success.rate,
            100.0 * rep.success.ci_low,
            100.0 * rep.success.ci_high,
            rep.success.trials
        );
        write_json(&layout.eval_file(&r.name, p, it), &rep)?;
    }
    Ok(())
}
