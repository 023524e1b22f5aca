//! The experiment report: `report.md`, its PNG figures and `summary.json`,
//! written section by section from the evaluation files and run folders.

mod ablation;
mod arms;
mod common;
mod curriculum;
mod curves;
mod results;
mod videos;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use tacl_eval::{Protocol, write_json};

use crate::config::{Arm, ExperimentConfig, RunSpec};
use crate::error::{ExperimentError, Result};
use crate::layout::Layout;

/// One method's headline figures (pooled over seeds at each run's last
/// evaluated checkpoint).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MethodSummary {
    /// Success on the protocol, pooled over seeds.
    pub success: f64,
    /// Lower end of its 95 % Wilson interval.
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
    /// Trials pooled.
    pub trials: u64,
    /// Environment steps per run.
    pub env_steps: u64,
    /// Training wall time summed over the method's runs, s.
    pub wall_s: f64,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Success of each seed's run.
    pub per_seed: Vec<f64>,
    /// The iteration each seed's figure comes from (its last evaluated
    /// checkpoint).
    #[serde(default)]
    pub iterations: Vec<u64>,
}

/// One method's ablation figures (the paper's Table 4 columns), means over
/// seeds; `None` for a method without an evaluator (RandST, HCL-E).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct AblationSummary {
    /// Accuracy of the evaluator at each run's last checkpoint on the
    /// labelled segments of the random-feasible trials.
    pub evaluator_accuracy: Option<f64>,
    /// Held-out accuracy of the in-loop refits, mean over the adopted updates
    /// of the runs.
    pub in_loop_accuracy: Option<f64>,
    /// Final sampler energy of the last adopted update, mean over seeds.
    pub sampler_energy: Option<f64>,
    /// Random-feasible success, pooled over seeds.
    pub success: f64,
    /// Lower end of its 95 % Wilson interval.
    pub ci_low: f64,
    /// Upper end.
    pub ci_high: f64,
    /// Trials pooled.
    pub trials: u64,
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// The experiment's title.
    pub title: String,
    /// The headline protocol.
    pub protocol: Protocol,
    /// By method, on the headline protocol.
    pub methods: BTreeMap<String, MethodSummary>,
    /// By protocol (its name), then by method: every protocol of the report.
    #[serde(default)]
    pub by_protocol: BTreeMap<String, BTreeMap<String, MethodSummary>>,
    /// By method: the ablation figures (when the experiment evaluates
    /// random-feasible).
    #[serde(default)]
    pub ablation: BTreeMap<String, AblationSummary>,
}

/// What every section reads.
pub(crate) struct Ctx<'a> {
    pub cfg: &'a ExperimentConfig,
    pub layout: &'a Layout,
    pub runs: &'a [RunSpec],
    pub fig: PathBuf,
    pub arms: Vec<Arm>,
}

impl<'a> Ctx<'a> {
    /// The runs of the arm named `arm`, in seed order.
    pub fn runs_of<'b>(&self, arm: &'b str) -> impl Iterator<Item = &'a RunSpec> + use<'a, 'b> {
        self.runs.iter().filter(move |r| r.arm == arm)
    }
}

/// Which CPU kernels the runs trained with (each run's config.toml
/// `[cpu]`): runs on other kernels need not repeat these figures exactly.
fn kernels_line(ctx: &Ctx, md: &mut String) {
    let mut seen: Vec<(String, Vec<&str>)> = Vec::new();
    for r in ctx.runs {
        let Ok(c) = tacl_train::TrainConfig::load(
            &ctx.layout
                .run_dir(&r.name)
                .join(tacl_train::core::folder::RunLayout::TRAIN_CONFIG),
        ) else {
            continue;
        };
        let k = format!(
            "{} (`runner.cpu_kernels = \"{}\"`)",
            c.cpu.summary(),
            c.runner.kind.cpu_kernels.name()
        );
        match seen.iter_mut().find(|(s, _)| *s == k) {
            Some((_, names)) => names.push(&r.name),
            None => seen.push((k, vec![&r.name])),
        }
    }
    match seen.as_slice() {
        [] => {}
        [(k, _)] => {
            let _ = writeln!(md, "CPU kernels of the training: {k}.\n");
        }
        _ => {
            let _ = writeln!(md, "CPU kernels of the training:\n");
            for (k, names) in &seen {
                let _ = writeln!(md, "- {}: {k}", names.join(", "));
            }
            let _ = writeln!(md);
        }
    }
}

/// Writes `report.md`, the figures and `summary.json`.
pub fn write(cfg: &ExperimentConfig, layout: &Layout, runs: &[RunSpec]) -> Result<Summary> {
    let fig = layout.figures();
    std::fs::create_dir_all(&fig).map_err(|e| ExperimentError::io(&fig, e))?;
    let ctx = Ctx {
        cfg,
        layout,
        runs,
        fig,
        arms: cfg.arms(),
    };
    let mut md = String::new();
    let _ = writeln!(md, "# {}\n", cfg.title);
    let _ = writeln!(
        md,
        "Methods {} x seeds {:?}, {} environment steps each, checkpoints evaluated every {} iterations. \
         Every success is trajectory-level (every waypoint reached), with its 95 % Wilson interval; \
         rates pool the seeds' trials.\n",
        ctx.arms
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        cfg.seeds,
        cfg.env_steps,
        cfg.eval_every_iterations
    );
    kernels_line(&ctx, &mut md);
    if !cfg.variants.is_empty() {
        let _ = writeln!(
            md,
            "Variants (a method with settings over the experiment's `[train]`):\n"
        );
        for v in &cfg.variants {
            let over = toml::to_string(&v.train).unwrap_or_default();
            let over: Vec<&str> = over.lines().filter(|l| !l.trim().is_empty()).collect();
            let _ = writeln!(
                md,
                "- **{}** ({}){}: `{}`",
                v.name,
                v.method,
                if v.about.is_empty() {
                    String::new()
                } else {
                    format!(", {}", v.about)
                },
                over.join("; ")
            );
        }
        let _ = writeln!(md);
    }
    let mut summary = results::headline(&ctx, &mut md)?;
    arms::section(&ctx, &mut md)?;
    curves::learning_curves(&ctx, &mut md)?;
    curves::protocol_figures(&ctx, &mut md)?;
    curriculum::section(&ctx, &mut md)?;
    summary.ablation = ablation::section(&ctx, &mut md)?;
    if cfg.videos {
        videos::section(&ctx, &mut md);
    }
    let _ = writeln!(
        md,
        "Every number above comes from `evals/<run>/<protocol>-<iteration>.json`; runs are in `runs/`."
    );
    tacl_terrain::io::write_bytes_atomic(&layout.root.join("report.md"), md.as_bytes())?;
    write_json(&layout.root.join("summary.json"), &summary)?;
    Ok(summary)
}
