//! What the runner does differently on several ranks (`mpirun -np R tacl
//! train`, rsl_rl's multi-GPU scheme on MPI): each rank steps
//! `runner.num_envs / R` environments with its own seed streams, the learner
//! averages every minibatch's gradients over the ranks, rank 0 alone writes
//! the run folder (configuration, metrics, checkpoints), and the episode
//! statistics and rollout sums of every rank meet on rank 0 for its logs.

use tacl_dist::Comm;

use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::metrics::EpisodeStat;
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

/// Rank 0's value of `v` on every rank (the stopping rules must agree).
pub fn root_value(comm: &dyn Comm, v: f64) -> f64 {
    if comm.size() == 1 {
        return v;
    }
    let mut b = [if comm.is_root() { v } else { 0.0 }];
    comm.sum_f64(&mut b);
    b[0]
}

/// Replaces this rank's finished episodes with every rank's, in rank order,
/// on rank 0 (each rank keeps its own elsewhere).
pub fn gather_episodes(comm: &dyn Comm, episodes: &mut Vec<EpisodeStat>) {
    if comm.size() == 1 {
        return;
    }
    let bytes = serde_json::to_vec(&*episodes).expect("episode statistics serialise");
    let all = comm.gather(0, &bytes);
    if comm.is_root() {
        episodes.clear();
        for b in &all {
            episodes.extend(serde_json::from_slice::<Vec<EpisodeStat>>(b).expect("sent by a rank"));
        }
    }
}

/// The MPI tests' hooks, read once: `TACL_RANK_WEIGHTS_DIR=<dir>` has every
/// rank write its parameters after each iteration
/// (`<dir>/rank-<r>.safetensors`, to compare them); `TACL_ABORT_RANK=<rank>:
/// <iteration>` kills that rank there, as a node that dies.
pub struct RankHooks {
    weights: Option<std::path::PathBuf>,
    abort_at: Option<u64>,
}

impl RankHooks {
    /// The hooks the environment sets for `rank`.
    pub fn from_env(rank: usize) -> Self {
        let abort_at = std::env::var("TACL_ABORT_RANK").ok().and_then(|v| {
            let (r, it) = v.split_once(':')?;
            (r.parse::<usize>().ok()? == rank).then_some(it.parse().ok()?)
        });
        let weights = std::env::var_os("TACL_RANK_WEIGHTS_DIR")
            .map(|d| std::path::Path::new(&d).join(format!("rank-{rank}.safetensors")));
        Self { weights, abort_at }
    }

    /// Runs them after iteration `it`.
    pub fn after_iteration(&self, it: u64, ppo: &tacl_learn::Ppo) -> Result<()> {
        if self.abort_at == Some(it) {
            std::process::abort();
        }
        if let Some(p) = &self.weights {
            ppo.vs.save(p).map_err(|e| TrainError::io(p, e))?;
        }
        Ok(())
    }
}
