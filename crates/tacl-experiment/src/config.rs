//! The experiment file: methods x seeds at one environment-step budget, the
//! protocols to evaluate, and the training configuration every run starts
//! from.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tacl_eval::{EvalError, Protocol, ProtocolConfig};

use crate::clips::ClipConfig;
use crate::error::{ExperimentError, Result};
use tacl_train::{Method, TrainConfig};

/// An experiment file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// Title of the report.
    pub title: String,
    /// Methods to train: `tacl`, `randst`, `hcl`, `tacl-nocvae`.
    pub methods: Vec<Method>,
    /// Named variants of a method with their own training settings
    /// (`[[variants]]`: `name`, `method`, `train`), compared beside the
    /// methods as one more arm each: an ablation of settings at equal budget.
    pub variants: Vec<Variant>,
    /// One run per method and seed (the run's `seed`).
    pub seeds: Vec<u64>,
    /// Environment steps of every run: the equal budget. Range [1, 10^13].
    pub env_steps: u64,
    /// Checkpoints at multiples of this many iterations are evaluated (also
    /// the runs' `runner.save_interval`, so a run killed between two of them
    /// redoes up to this many iterations; see `checkpoint_every_iterations`).
    /// Range [1, 10^6].
    pub eval_every_iterations: u64,
    /// Save more often than evaluate: the runs' `runner.save_interval` when
    /// set (`eval_every_iterations` otherwise), so that a long study
    /// evaluated every few thousand iterations loses at most this many when
    /// its machine goes; only the multiples of `eval_every_iterations` (and
    /// the last checkpoint) are evaluated. Range [1, 10^6], a divisor of
    /// `eval_every_iterations`. A checkpoint keeps the environments' state
    /// and changes nothing in training (runs begun before checkpoints kept
    /// it restart their environments at each one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub checkpoint_every_iterations: Option<u64>,
    /// Protocols run on every evaluated checkpoint.
    pub protocols: Vec<Protocol>,
    /// Protocols run on each run's last checkpoint only (the paper's
    /// robustness tests, e.g. `approach`, on the trained policies); none by
    /// default. One also in `protocols` runs on every checkpoint.
    pub final_protocols: Vec<Protocol>,
    /// The study's headline protocol (summary.json); the first of `protocols`
    /// when unset.
    pub headline: Option<Protocol>,
    /// Parallel environments of the evaluations.
    pub eval_envs: usize,
    /// Seed of the evaluation trials (the same for every run).
    pub eval_seed: u64,
    /// Protocol sizes.
    pub protocol: ProtocolConfig,
    /// Render a clip per method for the report (trial 0 of the headline
    /// protocol at the first seed's last checkpoint, `figures/videos/`).
    /// Without the rendering libraries the report says so and goes on.
    pub videos: bool,
    /// Size and frame rate of the clips (`[clips]`).
    pub clips: ClipConfig,
    /// The height range, m, above which a segment of a task set counts as
    /// crossing an obstacle in the report's arms table. The default suits
    /// smooth ground (map-a); on map-hcl the roughness alone spans up to
    /// 0.12 m (amplitude 0.06 m either way), so its studies set more.
    /// Range (0, 2] m.
    pub obstacle_crossing_m: f32,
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
            methods: vec![Method::Tacl, Method::Randst],
            variants: Vec::new(),
            seeds: vec![1, 2],
            env_steps: 10_000_000,
            eval_every_iterations: 200,
            checkpoint_every_iterations: None,
            protocols: vec![Protocol::MapAClimb],
            final_protocols: Vec::new(),
            headline: None,
            eval_envs: 256,
            eval_seed: 1,
            protocol: ProtocolConfig::default(),
            videos: true,
            clips: ClipConfig::default(),
            obstacle_crossing_m: tacl_eval::eval::FLAT_CROSSING_M,
            base_config: None,
            train: toml::Table::new(),
        }
    }
}

/// A method with settings of its own: an arm of the experiment named
/// `name`, its runs `<name>-seed<seed>`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// The arm's name: lower-case letters, digits and `-`, unlike any
    /// method's name and any other variant's.
    pub name: String,
    /// Its method.
    pub method: Method,
    /// What it is, for the report (optional).
    #[serde(default)]
    pub about: String,
    /// Training settings over the experiment's `[train]` (same layout).
    #[serde(default)]
    pub train: toml::Table,
}

/// One arm of an experiment: a method with the experiment's settings (named
/// as the method) or a variant.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm {
    /// The method's name or the variant's.
    pub name: String,
    /// The method.
    pub method: Method,
    /// Whether it is a plain method (the paper's figures apply).
    pub plain: bool,
}

/// The methods an experiment compares (every method but `file`).
const METHODS: [Method; 4] = [
    Method::Tacl,
    Method::Randst,
    Method::Hcl,
    Method::TaclNoCvae,
];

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

/// Makes the file paths of a training configuration table (`init_policy`,
/// `map.dir`, `tasks.file`, `robot.mjcf`) absolute, relative ones taken from `base_dir`.
fn resolve_paths(train: &mut toml::Table, base_dir: &Path) {
    tacl_train::paths::map_table_paths(train, |p| base_dir.join(p));
}

/// One training run of an experiment.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// `<method>-seed<seed>`.
    pub name: String,
    /// The method.
    pub method: Method,
    /// Its arm's name (the method's, or its variant's).
    pub arm: String,
    /// The seed.
    pub seed: u64,
    /// Its full training configuration.
    pub config: TrainConfig,
}

impl ExperimentConfig {
    /// Reads and checks an experiment file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::io(path, e))?;
        let base = tacl_train::config::absolute_dir(path.parent());
        Self::parse(&text, &base).map_err(|e| match e {
            ExperimentError::Eval(EvalError::Config { field, reason }) => {
                ExperimentError::config(&format!("{}: {field}", path.display()), reason)
            }
            e => e,
        })
    }

    /// Parses an experiment from TOML text; relative paths are taken from
    /// `base_dir`.
    pub fn parse(text: &str, base_dir: &Path) -> Result<Self> {
        let cfg = Self::parse_unchecked(text, base_dir)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Parses an experiment as [`Self::parse`] does, with every run's
    /// initial policy replaced by `policy` before the check.
    pub fn parse_with_init_policy(text: &str, base_dir: &Path, policy: &Path) -> Result<Self> {
        let mut cfg = Self::parse_unchecked(text, base_dir)?;
        tacl_train::paths::set_table_init_policy(&mut cfg.train, policy);
        cfg.validate()?;
        Ok(cfg)
    }

    fn parse_unchecked(text: &str, base_dir: &Path) -> Result<Self> {
        let mut cfg: Self = toml::from_str(text).map_err(|e| {
            ExperimentError::config(&tacl_train::config::toml_location(text, &e), e.message())
        })?;
        if let Some(b) = &mut cfg.base_config
            && b.is_relative()
        {
            *b = base_dir.join(&*b);
        }
        // Paths inside [train] are relative to the experiment file too.
        resolve_paths(&mut cfg.train, base_dir);
        for v in &mut cfg.variants {
            resolve_paths(&mut v.train, base_dir);
        }
        Ok(cfg)
    }

    /// This experiment with its file paths (`base_config`, and those of
    /// `[train]` and the variants) relative to `dir`, the folder its
    /// `experiment.toml` is written in: a study folder committed inside a
    /// repository reads back the same from any clone.
    pub fn with_paths_relative_to(&self, dir: &Path) -> Self {
        let rel = |p: &Path| tacl_train::paths::relative_to(p, dir);
        let mut c = self.clone();
        if let Some(b) = &mut c.base_config {
            *b = rel(b);
        }
        tacl_train::paths::map_table_paths(&mut c.train, rel);
        for v in &mut c.variants {
            tacl_train::paths::map_table_paths(&mut v.train, rel);
        }
        c
    }

    /// Writes `dir/experiment.toml`, its paths relative to `dir`.
    pub fn write_to(&self, dir: &Path) -> Result<()> {
        let file = dir.join("experiment.toml");
        let text = toml::to_string(&self.with_paths_relative_to(dir))
            .map_err(|e| ExperimentError::io(&file, e))?;
        tacl_terrain::io::write_bytes_atomic(&file, text.as_bytes())?;
        Ok(())
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if self.methods.is_empty() && self.variants.is_empty() {
            return Err(ExperimentError::config(
                "methods",
                "at least one method or variant",
            ));
        }
        for (i, v) in self.variants.iter().enumerate() {
            let field = format!("variants[{i}].name");
            let ok = !v.name.is_empty()
                && v.name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
            if !ok {
                return Err(ExperimentError::config(
                    &field,
                    format!("`{}`: use lower-case letters, digits and `-`", v.name),
                ));
            }
            if Method::ALL.iter().any(|m| m.name() == v.name)
                || self.variants[..i].iter().any(|o| o.name == v.name)
            {
                return Err(ExperimentError::config(
                    &field,
                    format!(
                        "`{}` is taken (a method's or another variant's name)",
                        v.name
                    ),
                ));
            }
            if !METHODS.contains(&v.method) {
                return Err(ExperimentError::config(
                    &format!("variants[{i}].method"),
                    format!(
                        "unknown method `{}`; valid: {}",
                        v.method,
                        METHODS.map(Method::name).join(", ")
                    ),
                ));
            }
        }
        for (i, m) in self.methods.iter().enumerate() {
            // A repeat would train one run and pool its trials twice.
            if self.methods[..i].contains(m) {
                return Err(ExperimentError::config(
                    "methods",
                    format!("`{m}` is listed twice; list each method once"),
                ));
            }
            if !METHODS.contains(m) {
                return Err(ExperimentError::config(
                    "methods",
                    format!(
                        "unknown method `{m}`; valid: {}",
                        METHODS.map(Method::name).join(", ")
                    ),
                ));
            }
        }
        if self.seeds.is_empty() {
            return Err(ExperimentError::config("seeds", "at least one seed"));
        }
        for (i, s) in self.seeds.iter().enumerate() {
            if self.seeds[..i].contains(s) {
                return Err(ExperimentError::config(
                    "seeds",
                    format!("seed {s} is listed twice; list each seed once"),
                ));
            }
        }
        if !(1..=10_000_000_000_000).contains(&self.env_steps) {
            return Err(ExperimentError::config(
                "env_steps",
                format!(
                    "{} is out of range; the range is [1, 10^13]",
                    self.env_steps
                ),
            ));
        }
        if !(1..=1_000_000).contains(&self.eval_every_iterations) {
            return Err(ExperimentError::config(
                "eval_every_iterations",
                format!(
                    "{} is out of range; the range is [1, 10^6]",
                    self.eval_every_iterations
                ),
            ));
        }
        if let Some(c) = self.checkpoint_every_iterations {
            if !(1..=1_000_000).contains(&c) {
                return Err(ExperimentError::config(
                    "checkpoint_every_iterations",
                    format!("{c} is out of range; the range is [1, 10^6]"),
                ));
            }
            if !self.eval_every_iterations.is_multiple_of(c) {
                return Err(ExperimentError::config(
                    "checkpoint_every_iterations",
                    format!(
                        "{c} does not divide eval_every_iterations ({}): every evaluated \
                         iteration must be a checkpoint",
                        self.eval_every_iterations
                    ),
                ));
            }
        }
        if self.protocols.is_empty() {
            return Err(ExperimentError::config(
                "protocols",
                "at least one protocol",
            ));
        }
        if let Some(h) = self.headline
            && !self.protocols.contains(&h)
        {
            return Err(ExperimentError::config(
                "headline",
                format!("`{h}` is not one of `protocols`"),
            ));
        }
        if !(1..=tacl_sim::MAX_ENVS).contains(&self.eval_envs) {
            return Err(ExperimentError::config(
                "eval_envs",
                format!(
                    "{} is out of range; the range is [1, {}]",
                    self.eval_envs,
                    tacl_sim::MAX_ENVS
                ),
            ));
        }
        if !(self.obstacle_crossing_m > 0.0 && self.obstacle_crossing_m <= 2.0) {
            return Err(ExperimentError::config(
                "obstacle_crossing_m",
                format!(
                    "{} is out of range; the range is (0, 2] m",
                    self.obstacle_crossing_m
                ),
            ));
        }
        self.protocol.validate()?;
        self.clips.validate()?;
        for r in self.runs()? {
            r.config
                .validate()
                .map_err(|e| ExperimentError::config(&format!("train (run {})", r.name), e))?;
        }
        Ok(())
    }

    /// The headline protocol.
    pub fn headline(&self) -> Protocol {
        self.headline.unwrap_or(self.protocols[0])
    }

    /// The runs' save interval: `checkpoint_every_iterations`, else
    /// `eval_every_iterations`.
    pub fn save_every_iterations(&self) -> u64 {
        self.checkpoint_every_iterations
            .unwrap_or(self.eval_every_iterations)
    }

    /// Every protocol the report shows: `protocols`, then the
    /// `final_protocols` not among them.
    pub fn all_protocols(&self) -> Vec<Protocol> {
        let mut v = self.protocols.clone();
        for p in &self.final_protocols {
            if !v.contains(p) {
                v.push(*p);
            }
        }
        v
    }

    /// The arms: the methods, then the variants.
    pub fn arms(&self) -> Vec<Arm> {
        let plain = self.methods.iter().map(|m| Arm {
            name: m.name().to_string(),
            method: *m,
            plain: true,
        });
        let variants = self.variants.iter().map(|v| Arm {
            name: v.name.clone(),
            method: v.method,
            plain: false,
        });
        plain.chain(variants).collect()
    }

    /// The CPU kernels of the runs (`runner.cpu_kernels`): one process runs
    /// one kind, so every arm must name the same.
    pub fn cpu_kernels(&self) -> Result<tacl_learn::CpuKernels> {
        let runs = self.runs()?;
        let first = runs.first().map(|r| r.config.runner.kind.cpu_kernels);
        for r in &runs {
            if Some(r.config.runner.kind.cpu_kernels) != first {
                return Err(ExperimentError::config(
                    "train.runner.cpu_kernels",
                    format!(
                        "`{}` runs {} kernels, `{}` {}: one experiment runs one kind",
                        runs[0].name,
                        runs[0].config.runner.kind.cpu_kernels.name(),
                        r.name,
                        r.config.runner.kind.cpu_kernels.name()
                    ),
                ));
            }
        }
        Ok(first.unwrap_or_default())
    }

    /// The runs, in seed then arm order: a study cut short still compares
    /// every arm on its first seeds.
    pub fn runs(&self) -> Result<Vec<RunSpec>> {
        let mut base = match &self.base_config {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| ExperimentError::io(p, e))?;
                let mut t =
                    toml::from_str::<toml::Table>(&text).map_err(|e| ExperimentError::io(p, e))?;
                // A training configuration's paths are relative to its file.
                resolve_paths(&mut t, &tacl_train::config::absolute_dir(p.parent()));
                t
            }
            None => toml::Table::new(),
        };
        merge(&mut base, &self.train);
        let mut out = Vec::new();
        for &seed in &self.seeds {
            for arm in self.arms() {
                let m = arm.method;
                let mut t = base.clone();
                if let Some(v) = self.variants.iter().find(|v| v.name == arm.name) {
                    merge(&mut t, &v.train);
                }
                t.insert("seed".into(), toml::Value::Integer(seed as i64));
                let mut tasks = toml::Table::new();
                tasks.insert("source".into(), toml::Value::String(m.name().into()));
                // The iterations the budget takes (the progress bar's length).
                let per_it = {
                    let c: TrainConfig = toml::Value::Table(t.clone()).try_into().map_err(
                        |e: toml::de::Error| ExperimentError::config("train", e.message()),
                    )?;
                    (c.runner.num_envs * c.runner.steps_per_env).max(1) as u64
                };
                let iterations = self.env_steps.div_ceil(per_it).clamp(1, 1_000_000_000);
                let mut runner = toml::Table::new();
                // The starting policy is evaluated too (the curves' first point).
                runner.insert("save_initial".into(), toml::Value::Boolean(true));
                for (k, v) in [
                    ("max_env_steps", self.env_steps as i64),
                    ("save_interval", self.save_every_iterations() as i64),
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
                    .map_err(|e: toml::de::Error| ExperimentError::config("train", e.message()))?;
                out.push(RunSpec {
                    name: format!("{}-seed{seed}", arm.name),
                    method: m,
                    arm: arm.name,
                    seed,
                    config,
                });
            }
        }
        Ok(out)
    }
}
