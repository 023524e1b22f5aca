//! The environments' state in a training checkpoint, one file per rank
//! (`env/rank-<r>.json.gz`): every environment's MuJoCo state and buffers
//! ([`EnvSnapshot`]) and the task source's draws. A run resumed from it
//! goes on exactly as if it had not stopped, without restarting any
//! environment, so that checkpoints leave training undisturbed.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tacl_sim::EnvSnapshot;

use crate::core::folder::RunLayout;
use crate::environment::Environment;
use crate::error::{Result, TrainError};

/// One rank's environments and task draws between two iterations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RankEnvState {
    /// The rank that wrote it.
    pub rank: usize,
    /// Every environment of the rank.
    pub env: EnvSnapshot,
    /// The task source's draws, in its own serde type.
    pub draws: serde_json::Value,
}

impl RankEnvState {
    /// What `e` holds now; refused when a number in it is not finite.
    pub fn of(e: &Environment, rank: usize) -> Result<Self> {
        Ok(Self {
            rank,
            env: e.env.snapshot()?,
            draws: e.tasks.draws()?,
        })
    }

    /// Continues `e` (built as the run's environments are, its task source
    /// loaded from the same checkpoint) from this state.
    pub fn restore(self, e: &mut Environment) -> Result<()> {
        e.env.restore(&self.env)?;
        e.tasks.set_draws(self.draws)
    }

    /// The file of rank `rank` in checkpoint folder `dir`.
    pub fn path(dir: &Path, rank: usize) -> PathBuf {
        dir.join(RunLayout::ENV_STATE)
            .join(format!("rank-{rank}.json.gz"))
    }

    /// The gzip-compressed JSON of this state (fast compression: a
    /// checkpoint should not hold training up).
    pub fn encode(&self) -> Result<Vec<u8>> {
        let json = serde_json::to_vec(self).map_err(|e| TrainError::config("env state", e))?;
        let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        z.write_all(&json)
            .and_then(|()| z.finish())
            .map_err(|e| TrainError::config("env state", e))
    }

    /// Reads the file of rank `rank` in checkpoint folder `dir`.
    pub fn read(dir: &Path, rank: usize) -> Result<Self> {
        let p = Self::path(dir, rank);
        let bad = |reason: String| TrainError::Checkpoint {
            path: p.clone(),
            reason,
        };
        let file = std::fs::File::open(&p).map_err(|e| bad(e.to_string()))?;
        let mut json = Vec::new();
        flate2::read::GzDecoder::new(file)
            .read_to_end(&mut json)
            .map_err(|e| bad(format!("not gzip-compressed JSON: {e}")))?;
        let s: Self = serde_json::from_slice(&json).map_err(|e| bad(format!("corrupt: {e}")))?;
        if s.rank != rank {
            return Err(bad(format!("written by rank {}, not {rank}", s.rank)));
        }
        Ok(s)
    }

    /// How many ranks' files checkpoint folder `dir` holds.
    pub fn ranks_in(dir: &Path) -> Result<usize> {
        let d = dir.join(RunLayout::ENV_STATE);
        let rd = std::fs::read_dir(&d).map_err(|e| TrainError::io(&d, e))?;
        let mut n = 0;
        for e in rd {
            let e = e.map_err(|e| TrainError::io(&d, e))?;
            let name = e.file_name();
            let name = name.to_string_lossy();
            n += usize::from(name.starts_with("rank-") && name.ends_with(".json.gz"));
        }
        Ok(n)
    }

    /// Writes every rank's encoded state (in rank order) into checkpoint
    /// folder `dir`.
    pub fn write_all(dir: &Path, encoded: &[Vec<u8>]) -> Result<()> {
        let d = dir.join(RunLayout::ENV_STATE);
        std::fs::create_dir_all(&d).map_err(|e| TrainError::io(&d, e))?;
        for (rank, bytes) in encoded.iter().enumerate() {
            let p = Self::path(dir, rank);
            let mut f = std::fs::File::create(&p).map_err(|e| TrainError::io(&p, e))?;
            f.write_all(bytes)
                .and_then(|()| f.sync_all())
                .map_err(|e| TrainError::io(&p, e))?;
        }
        Ok(())
    }
}
