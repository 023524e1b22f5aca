//! The experiment report: `report.md`, its PNG figures and `summary.json`,
//! written section by section from the evaluation files and run folders.

mod ablation;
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

use crate::error::{ExperimentError, Result};
use tacl_train::Method;

use crate::config::{ExperimentConfig, RunSpec};
use crate::layout::Layout;

/// One method's headline figures (pooled over seeds at each run's last
/// evaluated checkpoint).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MethodSummary {
    /// Success on the headline protocol, pooled over seeds.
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
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// The experiment's title.
    pub title: String,
    /// The headline protocol.
    pub protocol: Protocol,
    /// By method.
    pub methods: BTreeMap<String, MethodSummary>,
}

/// What every section reads.
pub(crate) struct Ctx<'a> {
    pub cfg: &'a ExperimentConfig,
    pub layout: &'a Layout,
    pub runs: &'a [RunSpec],
    pub fig: PathBuf,
    pub methods: Vec<Method>,
}

impl<'a> Ctx<'a> {
    /// The runs of method `m`, in seed order.
    pub fn runs_of(&self, m: Method) -> impl Iterator<Item = &'a RunSpec> + use<'a> {
        self.runs.iter().filter(move |r| r.method == m)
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
        methods: cfg.methods.clone(),
    };
    let mut md = String::new();
    let _ = writeln!(md, "# {}\n", cfg.title);
    let _ = writeln!(
        md,
        "Methods {} x seeds {:?}, {} environment steps each, checkpoints evaluated every {} iterations. \
         Every success is trajectory-level (every waypoint reached), with its 95 % Wilson interval; \
         rates pool the seeds' trials.\n",
        cfg.methods
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(", "),
        cfg.seeds,
        cfg.env_steps,
        cfg.eval_every_iterations
    );
    let summary = results::headline(&ctx, &mut md)?;
    curves::learning_curves(&ctx, &mut md)?;
    curves::protocol_figures(&ctx, &mut md)?;
    curriculum::section(&ctx, &mut md)?;
    ablation::section(&ctx, &mut md);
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
