//! Errors of evaluation and experiments.

/// Why an evaluation or an experiment could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A setting is unknown or out of range; names the field and the range.
    #[error("{field}: {reason}")]
    Config {
        /// The field (or the protocol name).
        field: String,
        /// What is wrong and what would be valid.
        reason: String,
    },
    /// The protocol cannot run on this run's map.
    #[error("protocol {protocol}: {reason}")]
    MapMismatch {
        /// The protocol.
        protocol: String,
        /// What the protocol needs and what the run has.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// Loading the run or its map failed.
    #[error(transparent)]
    Train(#[from] tacl_train::TrainError),
    /// A checkpoint's curriculum could not be read.
    #[error(transparent)]
    Curriculum(#[from] tacl_curriculum::CurriculumError),
    /// The simulator refused.
    #[error(transparent)]
    Sim(#[from] tacl_sim::SimError),
    /// A map could not be built.
    #[error(transparent)]
    Terrain(#[from] tacl_terrain::TerrainError),
    /// A trajectory could not be drawn.
    #[error(transparent)]
    Tasks(#[from] tacl_tasks::TaskError),
}

impl EvalError {
    /// A configuration error on `field`.
    pub fn config(field: &str, reason: impl std::fmt::Display) -> Self {
        Self::Config {
            field: field.into(),
            reason: reason.to_string(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, reason: impl std::fmt::Display) -> Self {
        Self::Io {
            path: path.display().to_string(),
            reason: reason.to_string(),
        }
    }
}

/// Result of this crate.
pub type Result<T> = std::result::Result<T, EvalError>;
