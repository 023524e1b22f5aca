//! The depth student of stage 2 (Extreme Parkour's deployment pipeline):
//! what a distillation trains and what evaluation, rendering, export and
//! the Python package replay, without the DAgger loop (tacl-distill).
//!
//! * [`config`]: `distill.toml`, every field documented;
//! * [`run_dir`]: a distillation's run folder and its copy of the teacher;
//! * [`student`]: the encoder and the actor copied from the teacher;
//! * [`policy`]: the deployed student for the evaluation protocols;
//! * [`eval`]: loading a distillation's student, and `tacl eval` on it;
//! * [`export`]: the student's encoder and actor as ONNX.

#![warn(missing_docs)]

pub mod config;
pub mod eval;
pub mod export;
pub mod policy;
pub mod run_dir;
pub mod student;

pub use config::DistillConfig;
