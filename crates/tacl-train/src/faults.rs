//! Fault injection for the tests of exact resume and of MPI runs, read once
//! at a run's start (nothing else in the program reads these variables):
//!
//! * `TACL_ABORT_DURING_CHECKPOINT=<iteration>`: die like a killed process
//!   while that iteration's checkpoint is half written;
//! * `TACL_ABORT_DURING_PRUNE=1`: die between an old checkpoint's rename
//!   and its removal;
//! * `TACL_ABORT_RANK=<rank>:<iteration>`: that rank dies after the
//!   iteration, as a node that fails;
//! * `TACL_RANK_WEIGHTS_DIR=<dir>`: every rank writes its parameters after
//!   each iteration (`<dir>/rank-<r>.safetensors`), to compare them.

use std::path::PathBuf;

/// The faults the environment asks this process (rank `rank`) to inject.
#[derive(Clone, Debug, Default)]
pub struct Faults {
    /// Abort while this iteration's checkpoint is being written.
    pub abort_during_checkpoint: Option<u64>,
    /// Abort half-way through removing an old checkpoint.
    pub abort_during_prune: bool,
    /// Abort this rank after this iteration.
    pub abort_rank_after: Option<u64>,
    /// Write this rank's parameters here after every iteration.
    pub rank_weights: Option<PathBuf>,
}

impl Faults {
    /// The faults the environment sets for rank `rank`.
    pub fn from_env(rank: usize) -> Self {
        let var = |k: &str| std::env::var(k).ok();
        Self {
            abort_during_checkpoint: var("TACL_ABORT_DURING_CHECKPOINT")
                .and_then(|v| v.parse().ok()),
            abort_during_prune: var("TACL_ABORT_DURING_PRUNE").is_some_and(|v| v == "1"),
            abort_rank_after: var("TACL_ABORT_RANK").and_then(|v| {
                let (r, it) = v.split_once(':')?;
                (r.parse::<usize>().ok()? == rank).then_some(it.parse().ok()?)
            }),
            rank_weights: std::env::var_os("TACL_RANK_WEIGHTS_DIR")
                .map(|d| PathBuf::from(d).join(format!("rank-{rank}.safetensors"))),
        }
    }

    /// Dies like a killed process when `hit`.
    pub fn abort_if(hit: bool) {
        if hit {
            std::process::abort();
        }
    }
}
