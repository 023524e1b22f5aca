//! The training runner of tacl: vectorised Go2 environments (tacl-sim), the
//! PPO learner (tacl-learn) and a task source in one loop.
//!
//! * [`config`]: the TOML configuration of a run, every field documented;
//! * [`runner`]: the loop, the terrain and the default task sources;
//! * [`tasks`]: the [`TrainingTasks`] interface a curriculum implements, with
//!   RandST and file-based sources;
//! * [`checkpoint`]: atomic checkpoints and resume;
//! * [`logger`]: `metrics.jsonl` and TensorBoard event files.
//!
//! A run folder holds `config.toml` (the effective configuration),
//! `metrics.jsonl`, `tb/` and `checkpoints/ckpt_<iteration>/`.

#![warn(missing_docs)]

pub mod checkpoint;
pub mod config;
pub mod curriculum;
pub mod error;
pub mod export;
pub mod logger;
pub mod runner;
pub mod tasks;

pub use config::TrainConfig;
pub use error::{Result, TrainError};
pub use runner::{TrainOptions, TrainSummary, train, train_with};
pub use tasks::TrainingTasks;
