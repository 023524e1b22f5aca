//! Errors of an experiment: those of its parts. A bad setting of the
//! experiment file is an evaluation configuration error naming the field.

use tacl_eval::EvalError;

/// Why an experiment could not run or report.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A setting, a file or an evaluation.
    #[error(transparent)]
    Eval(#[from] EvalError),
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
        Self::Eval(EvalError::config(field, reason))
    }

    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, reason: impl std::fmt::Display) -> Self {
        Self::Eval(EvalError::io(path, reason))
    }
}

/// Result of this crate.
pub type Result<T> = std::result::Result<T, ExperimentError>;
