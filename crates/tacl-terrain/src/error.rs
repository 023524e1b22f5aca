//! The one error type of the terrain crate. Every variant names what was wrong and,
//! where there is one, the file it came from.

use std::path::PathBuf;

/// Errors from loading, validating, generating or saving terrain.
#[derive(Debug, thiserror::Error)]
pub enum TerrainError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// File concerned.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The file exists but its content is not what the format requires.
    #[error("{path}: {reason}")]
    Format {
        /// File concerned.
        path: PathBuf,
        /// What is wrong, in words.
        reason: String,
    },
    /// A field of a sidecar or a configuration is missing, unknown or out of range.
    #[error("{source_name}: field `{field}`: {reason}")]
    Field {
        /// The file (or "configuration") the field belongs to.
        source_name: String,
        /// Field name as it appears in the file.
        field: String,
        /// What is wrong, with the expected range.
        reason: String,
    },
    /// Height values that no map may hold (NaN, infinite, empty grid).
    #[error("{what}: {reason}")]
    InvalidMap {
        /// Where the values came from (a file name or "height map").
        what: String,
        /// What is wrong.
        reason: String,
    },
}

impl TerrainError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn format(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Self::Format {
            path: path.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn field(
        source_name: impl Into<String>,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self::Field {
            source_name: source_name.into(),
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// Result alias of the terrain crate.
pub type Result<T, E = TerrainError> = std::result::Result<T, E>;
