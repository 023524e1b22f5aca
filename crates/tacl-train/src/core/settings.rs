//! The `[runner]` table every run kind shares: loop sizes, stopping rules,
//! checkpoints, logging window, device and display, declared once. A kind
//! (training, distillation) adds its own fields, flattened into the same
//! table, and its own defaults for the shared ones.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};
use tacl_terrain::range::check;

/// Defaults of the shared fields that differ between run kinds.
#[derive(Clone, Copy, Debug)]
pub struct LoopDefaults {
    /// `num_envs`.
    pub num_envs: usize,
    /// `steps_per_env`.
    pub steps_per_env: usize,
    /// `max_iterations`.
    pub max_iterations: u64,
    /// `keep_checkpoints`.
    pub keep_checkpoints: usize,
    /// `episode_window`.
    pub episode_window: usize,
}

/// The fields a run kind adds to `[runner]`, with its shared defaults.
pub trait RunnerKind: Clone + Default + PartialEq + std::fmt::Debug {
    /// The kind's defaults of the shared fields.
    const DEFAULTS: LoopDefaults;
}

/// The `[runner]` table of a run of kind `K`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    default,
    bound = "K: RunnerKind + Serialize + serde::de::DeserializeOwned"
)]
pub struct Runner<K: RunnerKind> {
    /// Parallel environments in all (over every MPI rank). Training:
    /// reference 6144 on a GPU, default 256 (the CPU profile). Distillation
    /// (one depth camera each): reference 192, default 64. Range [1, 65536].
    pub num_envs: usize,
    /// Simulation (and camera) threads, and libtorch's. Default 2. Range
    /// [1, 256].
    pub num_threads: usize,
    /// Policy steps per environment per iteration. Training: reference and
    /// default 24. Distillation: one update each, with backpropagation
    /// through the GRU over the iteration's frames; reference and default
    /// 120 (24 frames). Range [1, 10000].
    pub steps_per_env: usize,
    /// Iterations to run. Training: reference 50 000, default 1500 (the CPU
    /// profile runs what fits). Distillation: reference 5 000 to 10 000,
    /// default 500. Range [1, 10^9].
    pub max_iterations: u64,
    /// Stop after this many seconds of wall time, whatever the iteration
    /// (0: no limit). The stop writes a checkpoint. Range [0, 10^9].
    pub max_wall_s: f64,
    /// Environment steps to run at most (0: no limit): the equal budget of
    /// a comparison. Range [0, 10^15].
    pub max_env_steps: u64,
    /// A checkpoint every this many iterations (reference: 100 early on).
    /// A training checkpoint keeps the environments' state, so it changes
    /// nothing in training and any checkpoint resumes exactly. A
    /// distillation's checkpoint is an episode boundary: its environments,
    /// cameras and GRU states restart from seeds of (seed, iteration), as do
    /// those of training runs begun before checkpoints kept that state.
    /// Default 50. Range [1, 10^6].
    pub save_interval: u64,
    /// Also write a checkpoint before the first iteration (iteration 0:
    /// the initial policy and the environments it starts from), so that
    /// the starting policy can be evaluated beside the trained ones.
    /// `tacl experiment` sets it for its runs. Default false.
    pub save_initial: bool,
    /// Checkpoints kept on disk (older ones are deleted; 0 keeps all).
    /// Training default 5; distillation default 3 (a distillation's
    /// checkpoint is about 100 MB: weights and Adam moments of 8.9 M
    /// parameters).
    pub keep_checkpoints: usize,
    /// Episodes averaged in the logged episode statistics. Training default
    /// 100 (rsl_rl's), distillation 200. Range [1, 100000].
    pub episode_window: usize,
    /// Compute device: `auto` (CUDA when present), `cpu`, `cuda` or `cuda:N`.
    pub device: String,
    /// Show the progress bar (also off when stderr is not a terminal).
    pub progress: bool,
    /// The kind's own fields (in the same table).
    #[serde(flatten)]
    pub kind: K,
    /// Keys neither the shared nor the kind's fields know: refused by
    /// [`Runner::check`] (flattened tables cannot deny unknown fields).
    #[serde(flatten, skip_serializing)]
    pub unknown: BTreeMap<String, toml::Value>,
}

impl<K: RunnerKind> Default for Runner<K> {
    fn default() -> Self {
        let d = K::DEFAULTS;
        Self {
            num_envs: d.num_envs,
            num_threads: 2,
            steps_per_env: d.steps_per_env,
            max_iterations: d.max_iterations,
            max_wall_s: 0.0,
            max_env_steps: 0,
            save_interval: 50,
            save_initial: false,
            keep_checkpoints: d.keep_checkpoints,
            episode_window: d.episode_window,
            device: "auto".into(),
            progress: true,
            kind: K::default(),
            unknown: BTreeMap::new(),
        }
    }
}

impl<K: RunnerKind> Runner<K> {
    /// Checks the shared fields against their ranges, and that no key is
    /// unknown.
    pub fn check(&self) -> Result<()>
    where
        K: Serialize + serde::de::DeserializeOwned,
    {
        if let Some(k) = self.unknown.keys().next() {
            // The known keys, as serde would list them for a plain table.
            let known = toml::Table::try_from(Self::default())
                .map(|t| t.keys().cloned().collect::<Vec<_>>().join(", "))
                .unwrap_or_default();
            return Err(TrainError::config(
                &format!("runner.{k}"),
                format!("unknown field `{k}`, expected one of: {known}"),
            ));
        }
        check(
            "runner.num_envs",
            (1..=tacl_sim::MAX_ENVS).contains(&self.num_envs),
            &format!("[1, {}]", tacl_sim::MAX_ENVS),
            self.num_envs,
        )?;
        check(
            "runner.num_threads",
            (1..=tacl_sim::MAX_THREADS).contains(&self.num_threads),
            &format!("[1, {}]", tacl_sim::MAX_THREADS),
            self.num_threads,
        )?;
        check(
            "runner.steps_per_env",
            (1..=10000).contains(&self.steps_per_env),
            "[1, 10000]",
            self.steps_per_env,
        )?;
        check(
            "runner.max_iterations",
            (1..=1_000_000_000).contains(&self.max_iterations),
            "[1, 10^9]",
            self.max_iterations,
        )?;
        check(
            "runner.max_wall_s",
            self.max_wall_s.is_finite() && (0.0..=1e9).contains(&self.max_wall_s),
            "[0, 10^9]",
            self.max_wall_s,
        )?;
        check(
            "runner.max_env_steps",
            self.max_env_steps <= 1_000_000_000_000_000,
            "[0, 10^15]",
            self.max_env_steps,
        )?;
        check(
            "runner.save_interval",
            (1..=1_000_000).contains(&self.save_interval),
            "[1, 10^6]",
            self.save_interval,
        )?;
        check(
            "runner.episode_window",
            (1..=100_000).contains(&self.episode_window),
            "[1, 100000]",
            self.episode_window,
        )?;
        check(
            "runner.device",
            ["auto", "cpu", "cuda"].contains(&self.device.as_str())
                || (self.device.strip_prefix("cuda:")).is_some_and(|n| n.parse::<u8>().is_ok()),
            "{auto, cpu, cuda, cuda:N}",
            &self.device,
        )?;
        Ok(())
    }

    /// The table with the stopping rules, the display and the initial save
    /// (a new run's only) cleared: what a resume may not change.
    pub fn without_stopping_rules(&self) -> Self {
        Self {
            max_iterations: 0,
            max_wall_s: 0.0,
            max_env_steps: 0,
            progress: true,
            save_initial: false,
            ..self.clone()
        }
    }

    /// This table with the stopping rules and the display of `given`.
    pub fn with_stopping_rules_of(&self, given: &Self) -> Self {
        Self {
            max_iterations: given.max_iterations,
            max_wall_s: given.max_wall_s,
            max_env_steps: given.max_env_steps,
            progress: given.progress,
            ..self.clone()
        }
    }
}

impl<K: RunnerKind + serde::de::DeserializeOwned> Runner<K> {
    /// The kind's field a parse error of the configuration `text` is
    /// about, with the reason: an error inside a flattened table names the
    /// table only, so each of the kind's keys is read alone to find it.
    pub fn locate_error(text: &str) -> Option<(String, String)> {
        let doc: toml::Table = toml::from_str(text).ok()?;
        let runner = doc.get("runner")?.as_table()?;
        for name in field_names::<K>() {
            if let Some(v) = runner.get(*name) {
                let one = toml::Table::from_iter([(name.to_string(), v.clone())]);
                if let Err(e) = K::deserialize(toml::Value::Table(one)) {
                    return Some((format!("runner.{name}"), e.message().to_string()));
                }
            }
        }
        None
    }
}

/// The field names serde knows of the struct `T`.
fn field_names<T: serde::de::DeserializeOwned>() -> &'static [&'static str] {
    let mut names: &'static [&'static str] = &[];
    let _ = T::deserialize(FieldProbe(&mut names));
    names
}

/// A deserializer that only records the fields a struct asks for.
struct FieldProbe<'a>(&'a mut &'static [&'static str]);

impl<'de> serde::Deserializer<'de> for FieldProbe<'_> {
    type Error = serde::de::value::Error;

    fn deserialize_any<V: serde::de::Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(serde::de::Error::custom("not a struct"))
    }

    fn deserialize_struct<V: serde::de::Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, Self::Error> {
        *self.0 = fields;
        Err(serde::de::Error::custom("fields recorded"))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map enum identifier ignored_any
    }
}
