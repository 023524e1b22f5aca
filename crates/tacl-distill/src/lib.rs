//! Stage 2 of the paper's deployment (Extreme Parkour's pipeline): a trained
//! teacher (height scan, privileged state) is distilled by DAgger into a
//! student that sees proprioception and a depth camera.
//!
//! * [`config`]: `distill.toml`, every field documented;
//! * [`run_dir`]: the run folder and its copy of the teacher;
//! * [`student`]: the encoder and the actor copied from the teacher;
//! * [`tasks`]: the task source (the teacher's, frozen, by default);
//! * [`runner`]: the DAgger loop; [`checkpoint`]: its checkpoints and resume;
//! * [`metrics`]: what each iteration logs;
//! * [`policy`]: the deployed student for the evaluation protocols;
//! * [`eval`]: `tacl eval` on a distillation run;
//! * [`export`]: the student's encoder and actor as ONNX.

#![warn(missing_docs)]

pub mod checkpoint;
pub mod config;
pub mod eval;
pub mod export;
pub mod metrics;
pub mod policy;
mod progress;
pub mod run_dir;
pub mod runner;
pub mod student;
pub mod tasks;

pub use config::DistillConfig;
pub use runner::{DistillOptions, DistillSummary, distill};
