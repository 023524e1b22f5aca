//! Stage 2 of the paper's deployment (Extreme Parkour's pipeline): a trained
//! teacher (height scan, privileged state) is distilled by DAgger into a
//! student that sees proprioception and a depth camera (tacl-student), as
//! an algorithm of tacl-train's run core.
//!
//! * [`runner`]: the DAgger algorithm and `tacl distill`;
//! * [`checkpoint`]: the student's and the optimiser's checkpoint files;
//! * [`tasks`]: the task source (the teacher's, frozen, by default);
//! * [`metrics`]: what each iteration logs.

#![warn(missing_docs)]

pub mod checkpoint;
pub mod metrics;
pub mod runner;
pub mod tasks;

pub use runner::{DistillOptions, DistillSummary, distill};
