//! The training configuration: one TOML file with a table per part. Every
//! field has a default (the references' values, or the CPU profile where the
//! reference's scale cannot run here, as noted) and a documented range;
//! unknown fields are refused.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tacl_learn::tch::{self, Device};
use tacl_learn::{PolicyConfig, PpoConfig};
use tacl_sim::EnvConfig;
use tacl_tasks::{FeasibilityConfig, SamplerConfig};
use tacl_terrain::TraversabilityConfig;

use tacl_terrain::range::check;

use crate::core::settings::{LoopDefaults, Runner, RunnerKind};
use crate::error::{Result, TrainError};
use crate::method::Method;

/// Everything `tacl train` reads.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Seed of every random draw of the run (environments, tasks, minibatch
    /// permutations, action noise). Reference: 1.
    pub seed: u64,
    /// The terrain.
    pub map: MapConfig,
    /// Loop sizes and bookkeeping.
    pub runner: RunnerConfig,
    /// Where the training trajectories come from.
    pub tasks: TasksConfig,
    /// The environment (reference defaults; see tacl-sim).
    pub env: EnvConfig,
    /// Network sizes (reference defaults).
    pub policy: PolicyConfig,
    /// PPO, estimator and DAgger hyper-parameters (reference defaults).
    pub ppo: PpoConfig,
    /// The TACL loop (`tasks.source = "tacl"` or `"tacl-nocvae"`).
    pub curriculum: tacl_curriculum::tacl::TaclConfig,
    /// The robot (the built-in Go2 by default).
    pub robot: RobotConfig,
    /// Written by the run at its start (a value given is replaced): the CPU
    /// kernels libtorch ran, so that a user can see why two runs differ.
    pub cpu: tacl_learn::CpuRecord,
}

/// The robot of a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// An MJCF file of the robot, relative to the configuration file; none:
    /// the built-in Go2. It needs the Go2's joint, actuator, foot and body
    /// names and must be self-contained (primitive geoms, or assets by
    /// absolute path). A new run copies it into its folder as `robot.xml`
    /// and reads that copy from then on, so the run stays self-contained;
    /// training, evaluation and export all use it.
    pub mjcf: Option<PathBuf>,
}

/// Which height map to train on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// A built-in map: `flat`, `map-a` or `map-hcl` (ignored when `dir` is set).
    pub preset: String,
    /// Generator seed of the preset (test maps: another seed).
    pub seed: u64,
    /// A folder written by `tacl map` (heightmap.png + sidecar, or heightmap.npy),
    /// or a height-map file itself; relative to the configuration file.
    pub dir: Option<PathBuf>,
    /// Side lengths of the `flat` preset, m. Range [4, 1000] each.
    pub flat_size_m: [f32; 2],
    /// Waypoint traversability rule (cliff edges, pits, border).
    pub traversability: TraversabilityConfig,
    /// Generator settings of the `map-a` preset (the paper's map by default;
    /// `tacl demo` uses a smaller one). See tacl-terrain's `MapAConfig`.
    pub map_a: tacl_terrain::generate::map_a::MapAConfig,
    /// Generator settings of the `map-hcl` preset (the reference's by
    /// default). See tacl-terrain's `HclConfig`.
    pub map_hcl: tacl_terrain::generate::hcl::HclConfig,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            preset: "flat".into(),
            seed: 1,
            dir: None,
            flat_size_m: [24.0, 24.0],
            traversability: TraversabilityConfig::default(),
            map_a: Default::default(),
            map_hcl: Default::default(),
        }
    }
}

/// The `[runner]` table of a training run: the shared loop settings
/// ([`Runner`]) and training's own fields ([`TrainRunner`]).
pub type RunnerConfig = Runner<TrainRunner>;

/// Training's own fields of `[runner]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainRunner {
    /// Start episodes at a random step on every restart (reference train.py
    /// passes `init_at_random_ep_len=True`); overrides
    /// `env.episode.init_at_random_episode_length`.
    pub init_at_random_episode_length: bool,
    /// The action delay of one policy step starts at this iteration (reference:
    /// delay 0 for the first 8000 iterations, then 1). 0 disables the delay.
    pub action_delay_from_iteration: u64,
    /// CPU kernels of the tensor operations: `native` (the fastest this CPU
    /// has; a run repeats on CPUs of the same kind only) or `portable` (one
    /// path every x86-64 CPU runs, so a run repeats on any of them, at the
    /// speed cost in docs/BENCHMARKS.md). `tacl` starts itself again with
    /// the variables portable needs; a program using the library sets them
    /// before its first tensor operation (docs/learning.md).
    pub cpu_kernels: tacl_learn::CpuKernels,
    /// Start a new run from these policy weights (a checkpoint's
    /// `policy.safetensors` of the same network shape; relative to the
    /// configuration file) instead of a random initialisation; the optimiser
    /// starts afresh. Ignored on `--resume`. A new run keeps a copy in its
    /// folder (`initial-policy.safetensors`), which its `config.toml` names.
    /// `tacl demo` starts from the flat walking policy in assets/policies/.
    pub init_policy: Option<PathBuf>,
}

impl Default for TrainRunner {
    fn default() -> Self {
        Self {
            init_at_random_episode_length: true,
            action_delay_from_iteration: 8000,
            cpu_kernels: tacl_learn::CpuKernels::Native,
            init_policy: None,
        }
    }
}

impl RunnerKind for TrainRunner {
    const DEFAULTS: LoopDefaults = LoopDefaults {
        num_envs: 256,
        steps_per_env: 24,
        max_iterations: 1500,
        keep_checkpoints: 5,
        episode_window: 100,
    };
}

/// Where training trajectories come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TasksConfig {
    /// The method: `randst` (uniformly random feasible trajectories), `file`
    /// (the trajectories of `file`, drawn at random), `tacl` (the curriculum),
    /// `tacl-nocvae` (its ablation) or `hcl` (HCL-E on map-hcl).
    pub source: Method,
    /// Trajectory file for `source = "file"` (relative to the configuration
    /// file); for a `tacl map` folder, its trajectories.json is the default.
    pub file: Option<PathBuf>,
    /// Random trajectories: waypoints per trajectory and retries.
    pub sampler: SamplerConfig,
    /// Segment limits and penalties of E_hard.
    pub feasibility: FeasibilityConfig,
}

impl Default for TasksConfig {
    fn default() -> Self {
        Self {
            source: Method::Randst,
            file: None,
            sampler: SamplerConfig::default(),
            feasibility: FeasibilityConfig::default(),
        }
    }
}

/// The device `name` (`auto`, `cpu`, `cuda`) of `runner.device` stands for.
pub fn device(name: &str) -> Result<Device> {
    let no_cuda = |what: &str| {
        TrainError::config(
            "runner.device",
            format!(
                "`{what}` was asked for, but libtorch sees {} CUDA device(s) (for CUDA, install \
                 the full libtorch: TACL_TORCH_FULL=1 make setup)",
                tch::Cuda::device_count()
            ),
        )
    };
    match name {
        "cpu" => Ok(Device::Cpu),
        "auto" => Ok(Device::cuda_if_available()),
        "cuda" if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
        "cuda" => Err(no_cuda(name)),
        _ => match name.strip_prefix("cuda:").map(str::parse::<usize>) {
            Some(Ok(i)) if (i as i64) < tch::Cuda::device_count() => Ok(Device::Cuda(i)),
            Some(Ok(_)) => Err(no_cuda(name)),
            _ => Err(TrainError::config(
                "runner.device",
                format!("`{name}` is not one of auto, cpu, cuda, cuda:N"),
            )),
        },
    }
}

impl TrainConfig {
    /// Reads `path` (TOML), resolves its relative paths against the file's
    /// folder and validates every field; errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| TrainError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Self::from_toml(&text, path, path.parent())
    }

    /// Parses `text` as if read from the file `what` (named in errors),
    /// resolving relative paths against `base` (the working folder if
    /// `None`), and validates every field.
    pub fn from_toml(text: &str, what: &Path, base: Option<&Path>) -> Result<Self> {
        let path = what;
        let mut cfg: Self = toml::from_str(text).map_err(|e| {
            let (field, reason) = RunnerConfig::locate_error(text)
                .unwrap_or_else(|| (toml_location(text, &e), e.message().to_string()));
            TrainError::Config {
                file: Some(path.to_path_buf()),
                field,
                reason,
            }
        })?;
        // Absolute, so that the effective configuration saved in a run folder
        // still names the same files when it is read back from there.
        let base = absolute_dir(base);
        for (_, _, p) in cfg.paths_mut() {
            if let Some(q) = p
                && q.is_relative()
            {
                *q = base.join(&*q);
            }
        }
        cfg.validate().map_err(|e| e.in_file(path))?;
        Ok(cfg)
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<()> {
        let r = &self.runner;
        r.check()?;
        let batch = r.num_envs * r.steps_per_env;
        if batch < self.ppo.mini_batches {
            return Err(TrainError::Config {
                file: None,
                field: "ppo.mini_batches".into(),
                reason: format!(
                    "{} minibatches from a batch of {batch} (num_envs x steps_per_env) transitions; \
                     the range is [1, {batch}]",
                    self.ppo.mini_batches
                ),
            });
        }
        check(
            "map.preset",
            self.map.dir.is_some()
                || ["flat", "map-a", "map-hcl"].contains(&self.map.preset.as_str()),
            "{flat, map-a, map-hcl}",
            &self.map.preset,
        )?;
        if let Some(p) = &self.robot.mjcf
            && !p.is_file()
        {
            return Err(TrainError::config(
                "robot.mjcf",
                format!("{}: no such file (an MJCF file of the robot)", p.display()),
            ));
        }
        if let Some(p) = &self.runner.kind.init_policy
            && !p.is_file()
        {
            return Err(TrainError::config(
                "runner.init_policy",
                format!(
                    "{}: no such file (a checkpoint's policy.safetensors)",
                    p.display()
                ),
            ));
        }
        self.map
            .map_a
            .validate()
            .map_err(|e| TrainError::config("map.map_a", e))?;
        self.map
            .map_hcl
            .validate()
            .map_err(|e| TrainError::config("map.map_hcl", e))?;
        let [fx, fy] = self.map.flat_size_m;
        check(
            "map.flat_size_m",
            (4.0..=1000.0).contains(&fx) && (4.0..=1000.0).contains(&fy),
            "[4, 1000] m each",
            format!("[{fx}, {fy}]"),
        )?;
        if self.tasks.source == Method::File && self.tasks.file.is_none() && self.map.dir.is_none()
        {
            return Err(TrainError::Config {
                file: None,
                field: "tasks.file".into(),
                reason: "`source = \"file\"` needs a trajectory file (or a map folder with trajectories.json)".into(),
            });
        }
        self.map
            .traversability
            .validate()
            .map_err(|e| TrainError::config("map.traversability", e))?;
        self.tasks
            .feasibility
            .validate()
            .map_err(|e| TrainError::config("tasks.feasibility", e))?;
        self.env
            .validate()
            .map_err(|e| TrainError::config("env", e))?;
        self.ppo.validate().map_err(|e| learner_field("ppo", e))?;
        self.policy
            .validate(&teacher_obs_layout(), tacl_sim::robot::NUM_JOINTS)
            .map_err(|e| learner_field("policy", e))?;
        self.curriculum
            .validate()
            .map_err(|e| TrainError::config("curriculum", e))?;
        if self.tasks.source == Method::Hcl
            && self.map.dir.is_none()
            && self.map.preset != "map-hcl"
        {
            return Err(TrainError::Config {
                file: None,
                field: "tasks.source".into(),
                reason: "`hcl` runs on map-hcl (map.preset = \"map-hcl\")".into(),
            });
        }
        Ok(())
    }

    /// The robot of the run: its MJCF file, or the built-in Go2.
    pub fn robot_spec(&self) -> Result<tacl_sim::RobotSpec> {
        match &self.robot.mjcf {
            None => Ok(tacl_sim::RobotSpec::go2()),
            Some(p) => {
                tacl_sim::RobotSpec::from_file(p).map_err(|e| TrainError::config("robot.mjcf", e))
            }
        }
    }

    /// The action delay, in policy steps, of the rollouts of iteration `it`
    /// (0-based): the configured `env.control.action_delay_steps`, and at
    /// least one step from `runner.action_delay_from_iteration` on.
    pub fn action_delay_at(&self, it: u64) -> usize {
        let from = self.runner.kind.action_delay_from_iteration;
        let configured = self.env.control.action_delay_steps;
        if from > 0 && it >= from {
            configured.max(1)
        } else {
            configured
        }
    }

    /// The action delay a checkpoint after `iterations` iterations last
    /// trained with (its last iteration's; the configured one before any):
    /// what evaluating, replaying or distilling it uses by default.
    pub fn trained_action_delay(&self, iterations: u64) -> usize {
        match iterations {
            0 => self.env.control.action_delay_steps,
            n => self.action_delay_at(n - 1),
        }
    }

    /// The environment configuration the runner actually uses.
    pub fn effective_env(&self) -> EnvConfig {
        let mut env = self.env.clone();
        env.episode.init_at_random_episode_length = self.runner.kind.init_at_random_episode_length;
        env
    }
}

/// The teacher observation as the simulator lays it out (tacl-sim's `obs`):
/// what the `[policy]` networks are checked against.
pub(crate) fn teacher_obs_layout() -> tacl_learn::ObsLayout {
    use tacl_sim::obs;
    tacl_learn::ObsLayout {
        n_proprio: obs::N_PROPRIO,
        n_scan: obs::N_SCAN,
        n_priv_explicit: obs::N_PRIV_EXPLICIT,
        n_priv_latent: obs::N_PRIV_LATENT,
        history_len: obs::HISTORY_LEN,
    }
}

/// A learner's range error as a configuration error naming the field under
/// its table `table`.
fn learner_field(table: &str, e: tacl_learn::LearnError) -> TrainError {
    match e {
        tacl_learn::LearnError::Config { field, reason } => TrainError::config(
            &if field.starts_with(&format!("{table}.")) {
                field
            } else {
                format!("{table}.{field}")
            },
            reason,
        ),
        e => TrainError::config(table, e),
    }
}

pub use tacl_terrain::io::toml_location;

/// `dir` as an absolute path (`.` for none or an empty one), for resolving the
/// relative paths of a configuration file.
pub fn absolute_dir(dir: Option<&Path>) -> PathBuf {
    let dir = match dir {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf())
}
