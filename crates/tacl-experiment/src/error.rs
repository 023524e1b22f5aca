//! Errors of an experiment.

/// Why an experiment could not run or report.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A setting of the experiment file is unknown or out of range; names the
    /// field and the range.
    #[error("{field}: {reason}")]
    Config {
        /// The field.
        field: String,
        /// What is wrong and what would be valid.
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
    /// An evaluation failed.
    #[error(transparent)]
    Eval(#[from] tacl_eval::EvalError),
    /// Training failed.
    #[error(transparent)]
    Train(#[from] tacl_train::TrainError),
    /// A map could not be built or a file written.
    #[error(transparent)]
    Terrain(#[from] tacl_terrain::TerrainError),
    /// A chart could not be drawn.
    #[error(transparent)]
    Plot(#[from] tacl_plot::PlotError),
}

impl ExperimentError {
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
pub type Result<T> = std::result::Result<T, ExperimentError>;
