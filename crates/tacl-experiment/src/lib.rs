//! Experiments (`tacl experiment`, `tacl demo`): several methods trained on
//! the same map with the same environment-step budget and seeds, their
//! checkpoints evaluated along the way with tacl-eval's protocols, and a
//! report.
//!
//! * [`config`]: the experiment file and the runs it defines ([`clips`]: its
//!   `[clips]` table); [`error`]: what can go wrong;
//! * [`layout`]: where runs, evaluations and figures live;
//! * [`run`]: training and evaluating every run, resumably;
//! * [`snapshot`]: an unfinished experiment carried to the next machine;
//! * [`report`]: `report.md`, its figures and `summary.json`, by section.

#![warn(missing_docs)]

pub mod clips;
pub mod config;
pub mod error;
pub mod layout;
pub mod report;
pub mod run;
pub mod snapshot;

pub use config::{ExperimentConfig, RunSpec};
pub use error::{ExperimentError, Result};
pub use layout::Layout;
pub use report::{AblationSummary, MethodSummary, Summary};
pub use run::{RunOptions, all_evaluated, run, run_with};
