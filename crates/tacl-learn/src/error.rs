//! Errors of the learning crate.

/// What can go wrong in the learner.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A configuration field out of range.
    #[error("learner configuration: field `{field}`: {reason}")]
    Config {
        /// Dotted field name.
        field: String,
        /// What is wrong, with the range.
        reason: String,
    },
    /// A checkpoint file that cannot be used.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// libtorch reported an error.
    #[error("libtorch: {0}")]
    Torch(String),
}

/// Result alias of the learning crate.
pub type Result<T, E = LearnError> = std::result::Result<T, E>;

/// libtorch's message without its C++ stack: the text before
/// "Exception raised from", on one line.
pub fn plain_torch(msg: &str) -> String {
    let head = msg.split("Exception raised from").next().unwrap_or(msg);
    head.split_whitespace().collect::<Vec<_>>().join(" ")
}
