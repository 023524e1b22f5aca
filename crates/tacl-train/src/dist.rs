//! What the runner does differently on several ranks (`mpirun -np R tacl
//! train`, rsl_rl's multi-GPU scheme on MPI): each rank steps
//! `runner.num_envs / R` environments with its own seed streams, the learner
//! averages every minibatch's gradients over the ranks, rank 0 alone writes
//! the run folder (configuration, metrics, checkpoints), and the episode
//! statistics and rollout sums of every rank meet on rank 0 for its logs.

use tacl_dist::Comm;

use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::seeds::derive_seed;

/// Purpose of a rank's seed streams (see [`crate::seeds`]).
const RANK: u64 = 5;

/// Rank `rank`'s version of `seed`: rank 0 keeps it (a one-rank run is the
/// single-process run), every other rank gets its own stream.
pub fn rank_seed(seed: u64, rank: usize) -> u64 {
    if rank == 0 {
        seed
    } else {
        derive_seed(seed, RANK, rank as u64)
    }
}

/// This rank's environments: `runner.num_envs` split evenly over the ranks.
pub fn envs_of_rank(cfg: &TrainConfig, comm: &dyn Comm) -> Result<usize> {
    let (n, r) = (cfg.runner.num_envs, comm.size());
    if r == 1 {
        return Ok(n);
    }
    if n % r != 0 || n / r < 2 {
        return Err(TrainError::config(
            "runner.num_envs",
            format!(
                "{n} environments do not split evenly over {r} ranks with at least 2 each (it is \
                 the total of all ranks; use a multiple of {r})"
            ),
        ));
    }
    Ok(n / r)
}

/// Rank 0's run configuration on every rank: rank 0 prepares the run folder
/// (`prepare`), the others take what it runs, stopping rules included, so
/// that every rank makes the same collective calls.
pub fn root_config(
    comm: &dyn Comm,
    prepare: impl FnOnce() -> Result<TrainConfig>,
) -> Result<TrainConfig> {
    if comm.size() == 1 {
        return prepare();
    }
    let mut bytes = Vec::new();
    if comm.is_root() {
        let c = prepare()?;
        bytes = toml::to_string(&c)
            .map_err(|e| TrainError::config("(whole file)", e))?
            .into_bytes();
        comm.broadcast(0, &mut bytes);
        return Ok(c);
    }
    comm.broadcast(0, &mut bytes);
    let text = String::from_utf8(bytes).map_err(|e| TrainError::config("(whole file)", e))?;
    toml::from_str(&text).map_err(|e| TrainError::config("(whole file)", e))
}
