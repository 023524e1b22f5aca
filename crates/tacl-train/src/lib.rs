//! The training runner of tacl: vectorised Go2 environments (tacl-sim), the
//! PPO learner (tacl-learn) and a task source in one loop.
//!
//! * [`config`]: the TOML configuration of a run, every field documented;
//! * [`method`]: the methods; [`sources`]: the task source each builds;
//! * [`terrain`]: the run's map, layers and samplers;
//! * [`core`]: the run core every run kind shares (settings, run folder,
//!   the loop in phases, checkpoints and resume, logs, progress);
//! * [`runner`]: PPO as the core's algorithm; [`run_dir`]: a training
//!   run's folder; [`seeds`]: the derived seeds;
//! * [`tasks`]: the [`TrainingTasks`] interface, with RandST and file-based
//!   sources; [`curriculum`]: TACL and HCL-E as task sources;
//! * [`metrics`]: what a training iteration logs;
//! * [`policy`]: the observation layout and the learner of a run;
//! * [`export`]: a checkpoint's learner and its ONNX export.
//! * [`bench`]: `tacl bench train`, the loop timed by phase;
//! * [`bench_learn`]: `tacl bench learn`, steps to each completion
//!   milestone on several seeds;
//! * [`environment`]: the environments and task source without the learner
//!   (the Python package, `tacl rollout`).
//!
//! A run folder holds `config.toml` (the effective configuration),
//! `metrics.jsonl`, `tb/` and `checkpoints/ckpt_<iteration>/`.

#![warn(missing_docs)]

pub mod bench;
pub mod bench_learn;
pub mod config;
pub mod core;
pub mod curriculum;
pub mod dist;
pub mod env_state;
pub mod environment;
pub mod error;
pub mod export;
pub mod faults;
pub mod method;
pub mod metrics;
pub mod paths;
pub mod policy;
pub mod run_dir;
pub mod runner;
pub mod seeds;
pub mod sources;
pub mod tasks;
pub mod terrain;

pub use config::TrainConfig;
pub use error::{Result, TrainError};
pub use method::Method;
pub use runner::{TrainOptions, TrainSummary, train, train_with};
pub use tasks::TrainingTasks;
