//! Errors of the simulation crate.

use std::path::PathBuf;

/// Everything that can go wrong building or running the environment.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A configuration field is out of range.
    #[error("environment configuration: field `{field}`: {reason}")]
    Config {
        /// Dotted field name.
        field: String,
        /// What is wrong, with the valid range.
        reason: String,
    },
    /// A file could not be read or parsed.
    #[error("{path}: {reason}")]
    File {
        /// File concerned.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The robot model does not compile or lacks what the environment needs.
    #[error("robot model {source_name}: {reason}")]
    Model {
        /// The MJCF file (or "built-in Go2").
        source_name: String,
        /// What is wrong.
        reason: String,
    },
    /// The height map cannot be used as terrain.
    #[error("terrain: {0}")]
    Terrain(String),
    /// A task (waypoint trajectory) cannot be run.
    #[error("trajectory {id} for environment {env}: {reason}")]
    Task {
        /// Trajectory id.
        id: u64,
        /// Environment index.
        env: usize,
        /// What is wrong.
        reason: String,
    },
    /// Inputs of the wrong size.
    #[error("{0}")]
    Shape(String),
}

/// Result alias of the simulation crate.
pub type Result<T, E = SimError> = std::result::Result<T, E>;

impl From<tacl_terrain::range::RangeError> for SimError {
    fn from(e: tacl_terrain::range::RangeError) -> Self {
        SimError::Config {
            field: e.field,
            reason: e.reason,
        }
    }
}
