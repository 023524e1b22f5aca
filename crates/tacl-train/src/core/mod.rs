//! The run core every run kind shares, rsl_rl's shape: one runner over
//! pluggable algorithms. PPO training (this crate's `runner` module) and
//! DAgger distillation (tacl-distill) each implement [`runner::Algorithm`]
//! and get the same configuration table, stopping rules, run folder,
//! resume, progress display, checkpoints and metrics log.
//!
//! * [`settings`]: the shared `[runner]` table, [`settings::Runner`];
//! * [`folder`]: the run folder's layout, kind, start and resume;
//! * [`runner`]: the loop in its phases, and the stopping rule;
//! * [`checkpoint`]: atomic checkpoints and their resume points;
//! * [`logger`]: `metrics.jsonl` and TensorBoard event files;
//! * [`ranks`]: what the loop shares across MPI ranks;
//! * [`progress`]: the progress bar or line.

pub mod checkpoint;
pub mod folder;
pub mod logger;
pub mod progress;
pub mod ranks;
pub mod runner;
pub mod settings;
