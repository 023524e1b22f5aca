//! Errors of the runner.

use std::path::PathBuf;

/// What can go wrong in a training run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A configuration field that is unknown, malformed or out of range.
    #[error("{}field `{field}`: {reason}", file.as_ref().map(|f| format!("{}: ", f.display())).unwrap_or_default())]
    Config {
        /// The configuration file, when there is one.
        file: Option<PathBuf>,
        /// Dotted field name.
        field: String,
        /// What is wrong, with the valid range.
        reason: String,
    },
    /// A file that cannot be read or written.
    #[error("{}: {reason}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// A checkpoint that cannot be used.
    #[error("checkpoint {}: {reason}", path.display())]
    Checkpoint {
        /// The checkpoint folder or file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] tacl_sim::SimError),
    /// The learner failed.
    #[error(transparent)]
    Learn(#[from] tacl_learn::LearnError),
    /// Tasks could not be made.
    #[error(transparent)]
    Task(#[from] tacl_tasks::TaskError),
    /// The terrain could not be made or read.
    #[error(transparent)]
    Terrain(#[from] tacl_terrain::TerrainError),
}

impl TrainError {
    /// A configuration error of the part `field` from that part's own error.
    pub fn config(field: &str, e: impl std::fmt::Display) -> Self {
        TrainError::Config {
            file: None,
            field: field.into(),
            reason: e.to_string(),
        }
    }

    /// The same error, naming `path` as the configuration file.
    pub fn in_file(self, path: &std::path::Path) -> Self {
        match self {
            TrainError::Config { field, reason, .. } => TrainError::Config {
                file: Some(path.to_path_buf()),
                field,
                reason,
            },
            e => e,
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        TrainError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        }
    }
}

/// Result alias of the runner.
pub type Result<T, E = TrainError> = std::result::Result<T, E>;

impl From<tacl_terrain::range::RangeError> for TrainError {
    fn from(e: tacl_terrain::range::RangeError) -> Self {
        TrainError::Config {
            file: None,
            field: e.field,
            reason: e.reason,
        }
    }
}
