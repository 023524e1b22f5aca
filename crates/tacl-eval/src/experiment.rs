//! `tacl experiment`: several methods trained on the same map with the same
//! environment-step budget and seeds, their checkpoints evaluated along the
//! way, and a report. Every part is a file; a part whose file exists is not
//! redone, so a killed experiment resumes where it stopped.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tacl_train::checkpoint::Checkpoints;
use tacl_train::{TrainConfig, TrainOptions};

use crate::error::{EvalError, Result};
use crate::eval::{EvalOptions, EvalReport, evaluate};
use crate::protocol::{Protocol, ProtocolConfig};

/// An experiment file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// Title of the report.
    pub title: String,
    /// Methods to train: `tacl`, `randst`, `hcl`, `tacl-nocvae`.
    pub methods: Vec<String>,
    /// One run per method and seed (the run's `seed`).
    pub seeds: Vec<u64>,
    /// Environment steps of every run: the equal budget. Range [1, 10^13].
    pub env_steps: u64,
    /// Checkpoints at multiples of this many iterations are evaluated (also
    /// the runs' `runner.save_interval`, so a run killed between two of them
    /// redoes up to this many iterations). Not saved more often: the runner
    /// restarts every environment at each checkpoint, which is what makes a
    /// resumed run equal an uninterrupted one, and restarts every few
    /// iterations would cut most episodes short (a tiny experiment saving
    /// every iteration made no curriculum update at all). Range [1, 10^6].
    pub eval_every_iterations: u64,
    /// Protocols run on every evaluated checkpoint.
    pub protocols: Vec<Protocol>,
    /// The study's headline protocol (summary.json); the first of `protocols`
    /// when unset.
    pub headline: Option<Protocol>,
    /// Parallel environments of the evaluations.
    pub eval_envs: usize,
    /// Seed of the evaluation trials (the same for every run).
    pub eval_seed: u64,
    /// Protocol sizes.
    pub protocol: ProtocolConfig,
    /// A training configuration file the runs start from (relative to the
    /// experiment file); `[train]` then overrides its fields.
    pub base_config: Option<PathBuf>,
    /// Training configuration (the base for every run; `seed`,
    /// `tasks.source`, `runner.max_env_steps`, `runner.max_iterations` (the
    /// budget's iterations), `runner.save_interval` and
    /// `runner.keep_checkpoints` (all kept) are set per run).
    pub train: toml::Table,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            title: "tacl experiment".into(),
            methods: vec!["tacl".into(), "randst".into()],
            seeds: vec![1, 2],
            env_steps: 10_000_000,
            eval_every_iterations: 200,
            protocols: vec![Protocol::MapAClimb],
            headline: None,
            eval_envs: 256,
            eval_seed: 1,
            protocol: ProtocolConfig::default(),
            base_config: None,
            train: toml::Table::new(),
        }
    }
}

const METHODS: [&str; 4] = ["tacl", "randst", "hcl", "tacl-nocvae"];

fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// One training run of an experiment.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// `<method>-seed<seed>`.
    pub name: String,
    /// The method.
    pub method: String,
    /// The seed.
    pub seed: u64,
    /// Its full training configuration.
    pub config: TrainConfig,
}

impl ExperimentConfig {
    /// Reads and checks an experiment file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| EvalError::io(path, e))?;
        let base = tacl_train::config::absolute_dir(path.parent());
        Self::parse(&text, &base).map_err(|e| match e {
            EvalError::Config { field, reason } => EvalError::Config {
                field: format!("{}: {field}", path.display()),
                reason,
            },
            e => e,
        })
    }

    /// Parses an experiment from TOML text; relative paths are taken from
    /// `base_dir`.
    pub fn parse(text: &str, base_dir: &Path) -> Result<Self> {
        let mut cfg: Self = toml::from_str(text).map_err(|e| {
            EvalError::config(
                &e.span()
                    .map(|s| format!("at byte {}", s.start))
                    .unwrap_or_default(),
                e.message(),
            )
        })?;
        if let Some(b) = &mut cfg.base_config
            && b.is_relative()
        {
            *b = base_dir.join(&*b);
        }
        // Paths inside [train] are relative to the experiment file too.
        for (table, key) in [("runner", "init_policy"), ("map", "dir"), ("tasks", "file")] {
            if let Some(toml::Value::Table(t)) = cfg.train.get_mut(table)
                && let Some(toml::Value::String(p)) = t.get_mut(key)
                && Path::new(p.as_str()).is_relative()
            {
                *p = base_dir.join(p.as_str()).display().to_string();
            }
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if self.methods.is_empty() {
            return Err(EvalError::config("methods", "at least one method"));
        }
        for m in &self.methods {
            if !METHODS.contains(&m.as_str()) {
                return Err(EvalError::config(
                    "methods",
                    format!("unknown method `{m}`; valid: {}", METHODS.join(", ")),
                ));
            }
        }
        if self.seeds.is_empty() {
            return Err(EvalError::config("seeds", "at least one seed"));
        }
        if !(1..=10_000_000_000_000).contains(&self.env_steps) {
            return Err(EvalError::config(
                "env_steps",
                format!(
                    "{} is out of range; the range is [1, 10^13]",
                    self.env_steps
                ),
            ));
        }
        if !(1..=1_000_000).contains(&self.eval_every_iterations) {
            return Err(EvalError::config(
                "eval_every_iterations",
                format!(
                    "{} is out of range; the range is [1, 10^6]",
                    self.eval_every_iterations
                ),
            ));
        }
        if self.protocols.is_empty() {
            return Err(EvalError::config("protocols", "at least one protocol"));
        }
        if let Some(h) = self.headline
            && !self.protocols.contains(&h)
        {
            return Err(EvalError::config(
                "headline",
                format!("`{h}` is not one of `protocols`"),
            ));
        }
        if !(1..=65536).contains(&self.eval_envs) {
            return Err(EvalError::config(
                "eval_envs",
                format!(
                    "{} is out of range; the range is [1, 65536]",
                    self.eval_envs
                ),
            ));
        }
        self.protocol.validate()?;
        for r in self.runs()? {
            r.config
                .validate()
                .map_err(|e| EvalError::config(&format!("train (run {})", r.name), e))?;
        }
        Ok(())
    }

    /// The headline protocol.
    pub fn headline(&self) -> Protocol {
        self.headline.unwrap_or(self.protocols[0])
    }

    /// The runs, in seed then method order: a study cut short still compares
    /// every method on its first seeds.
    pub fn runs(&self) -> Result<Vec<RunSpec>> {
        let mut base = match &self.base_config {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| EvalError::io(p, e))?;
                toml::from_str::<toml::Table>(&text).map_err(|e| EvalError::io(p, e))?
            }
            None => toml::Table::new(),
        };
        merge(&mut base, &self.train);
        let mut out = Vec::new();
        for &seed in &self.seeds {
            for m in &self.methods {
                let mut t = base.clone();
                t.insert("seed".into(), toml::Value::Integer(seed as i64));
                let mut tasks = toml::Table::new();
                tasks.insert("source".into(), toml::Value::String(m.clone()));
                // The iterations the budget takes (the progress bar's length).
                let per_it = {
                    let c: TrainConfig = toml::Value::Table(t.clone())
                        .try_into()
                        .map_err(|e: toml::de::Error| EvalError::config("train", e.message()))?;
                    (c.runner.num_envs * c.runner.steps_per_env).max(1) as u64
                };
                let iterations = self.env_steps.div_ceil(per_it).clamp(1, 1_000_000_000);
                let mut runner = toml::Table::new();
                for (k, v) in [
                    ("max_env_steps", self.env_steps as i64),
                    ("save_interval", self.eval_every_iterations as i64),
                    ("keep_checkpoints", 0),
                    ("max_iterations", iterations as i64),
                ] {
                    runner.insert(k.into(), toml::Value::Integer(v));
                }
                let mut over = toml::Table::new();
                over.insert("tasks".into(), toml::Value::Table(tasks));
                over.insert("runner".into(), toml::Value::Table(runner));
                merge(&mut t, &over);
                let config: TrainConfig = toml::Value::Table(t)
                    .try_into()
                    .map_err(|e: toml::de::Error| EvalError::config("train", e.message()))?;
                out.push(RunSpec {
                    name: format!("{m}-seed{seed}"),
                    method: m.clone(),
                    seed,
                    config,
                });
            }
        }
        Ok(out)
    }
}

/// Where the parts of an experiment live.
#[derive(Clone, Debug)]
pub struct Layout {
    /// The experiment folder.
    pub root: PathBuf,
}

impl Layout {
    /// The run folder of `run`.
    pub fn run_dir(&self, run: &str) -> PathBuf {
        self.root.join("runs").join(run)
    }
    /// The evaluation file of a run's checkpoint.
    pub fn eval_file(&self, run: &str, protocol: Protocol, iteration: u64) -> PathBuf {
        self.root
            .join("evals")
            .join(run)
            .join(format!("{}-{iteration:08}.json", protocol.name()))
    }
    /// Figures.
    pub fn figures(&self) -> PathBuf {
        self.root.join("figures")
    }
}

/// Whether a run has used its budget.
fn finished(dir: &Path, budget: u64) -> bool {
    Checkpoints::new(dir)
        .latest()
        .and_then(|(_, d)| Checkpoints::read_state(&d).ok())
        .is_some_and(|s| s.env_steps >= budget)
}

/// Trains every run (resuming unfinished ones), evaluates every checkpoint at
/// `eval_every_iterations` and the last one, and writes the report.
pub fn run(cfg: &ExperimentConfig, out: &Path, progress: bool) -> Result<crate::report::Summary> {
    std::fs::create_dir_all(out).map_err(|e| EvalError::io(out, e))?;
    let layout = Layout {
        root: out.to_path_buf(),
    };
    let text = toml::to_string(cfg).map_err(|e| EvalError::io(out, e))?;
    tacl_train::runner::write_atomic(&out.join("experiment.toml"), &text)?;
    let runs = cfg.runs()?;
    for r in &runs {
        let dir = layout.run_dir(&r.name);
        if finished(&dir, cfg.env_steps) {
            eprintln!("{}: trained ({}), skipping", r.name, dir.display());
        } else {
            // A run killed before its first checkpoint left its folder (and
            // configuration) behind: resuming it starts it over.
            let resume = dir.join("config.toml").is_file();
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
                },
            )?;
        }
        let ckpts = Checkpoints::new(&dir).list();
        let last = ckpts.last().map(|c| c.0);
        for (it, _) in &ckpts {
            if !(it.is_multiple_of(cfg.eval_every_iterations) || Some(*it) == last) {
                continue;
            }
            for &p in &cfg.protocols {
                let file = layout.eval_file(&r.name, p, *it);
                if file.is_file() {
                    continue;
                }
                let opts = EvalOptions {
                    protocol: cfg.protocol.clone(),
                    num_envs: cfg.eval_envs,
                    num_threads: r.config.runner.num_threads,
                    seed: cfg.eval_seed,
                    progress,
                };
                let rep = evaluate(&dir, Some(*it), p, &opts)?;
                eprintln!(
                    "{} @ {it}: {p} success {:.1} % [{:.1}, {:.1}] over {} trials",
                    r.name,
                    100.0 * rep.success.rate,
                    100.0 * rep.success.ci_low,
                    100.0 * rep.success.ci_high,
                    rep.success.trials
                );
                write_json(&file, &rep)?;
            }
        }
    }
    crate::report::write(cfg, &layout, &runs)
}

/// Writes `value` as pretty JSON through a temporary file.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| EvalError::io(d, e))?;
    }
    let body = serde_json::to_string_pretty(value).map_err(|e| EvalError::io(path, e))?;
    tacl_train::runner::write_atomic(path, &body)?;
    Ok(())
}

/// Reads every evaluation of a run for `protocol`, by iteration.
pub fn read_evals(layout: &Layout, run: &str, protocol: Protocol) -> Vec<EvalReport> {
    let dir = layout.root.join("evals").join(run);
    let mut v: Vec<EvalReport> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(&format!("{}-", protocol.name()))
        })
        .filter_map(|e| std::fs::read_to_string(e.path()).ok())
        .filter_map(|t| serde_json::from_str::<EvalReport>(&t).ok())
        .collect();
    v.sort_by_key(|r| r.iteration);
    v
}
