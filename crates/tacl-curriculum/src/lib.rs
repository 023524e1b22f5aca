//! The trajectory-level automatic curriculum of TACL, independent of the
//! simulator: it sees trajectories, segment labels and a height map.
//!
//! * [`queues`]: balanced FIFO queues of labelled segments;
//! * [`models`]: the CVAE over transition descriptors, the difficulty
//!   evaluator on its latent mean, and the no-CVAE evaluator of the ablation;
//! * [`evaluator`]: a model with its descriptors and prior correction, as the
//!   sampler and an evaluation read it;
//! * [`sampler`]: the Metropolis-Hastings trajectory sampler;
//! * [`tacl`]: the loop (settings, state, updates);
//! * [`records`]: its files (update records, checkpoint state);
//! * [`hcl`]: the Extreme Parkour level rule (HCL-E);
//! * [`synthetic`]: a known-answer capability model, only for checking the
//!   curriculum (never a policy); [`known_answer`]: the loop closed on it.

#![warn(missing_docs)]

pub mod bench;
mod cpu_forward;
pub mod evaluator;
pub mod hcl;
pub mod known_answer;
pub mod models;
pub mod queues;
pub mod records;
pub mod sampler;
pub mod synthetic;
pub mod tacl;

/// Errors of the curriculum.
#[derive(Debug, thiserror::Error)]
pub enum CurriculumError {
    /// A configuration field out of range.
    #[error("curriculum configuration: field `{field}`: {reason}")]
    Config {
        /// Field name.
        field: String,
        /// What is wrong, with the range.
        reason: String,
    },
    /// A weights file that cannot be used.
    #[error("{path}: {reason}")]
    Weights {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// A checkpoint's curriculum state that cannot be read or written.
    #[error("checkpoint {}: {reason}", path.display())]
    Checkpoint {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An update record that cannot be written.
    #[error("{}: {reason}", path.display())]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be written atomically.
    #[error(transparent)]
    Terrain(#[from] tacl_terrain::TerrainError),
}

/// Result alias of the curriculum.
pub type Result<T, E = CurriculumError> = std::result::Result<T, E>;

pub(crate) fn config_err(field: &str, reason: String) -> CurriculumError {
    CurriculumError::Config {
        field: field.into(),
        reason,
    }
}
