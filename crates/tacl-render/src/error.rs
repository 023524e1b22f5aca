//! Errors of the renderer crate.

/// The Debian packages of headless rendering (Mesa's EGL, software when there
/// is no GPU).
pub const GL_PACKAGES: &str = "libegl1 libegl-mesa0 libgl1-mesa-dri";

/// What can go wrong while rendering.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No OpenGL context could be opened.
    #[error(
        "no offscreen OpenGL context ({reason}); install {GL_PACKAGES} (Debian/Ubuntu: \
         apt-get install {GL_PACKAGES}; `make setup` does it as root)"
    )]
    Gl {
        /// MuJoCo's or EGL's message.
        reason: String,
    },
    /// The encoder is missing or failed.
    #[error("{0}")]
    Encoder(String),
    /// A size or setting out of range.
    #[error("{field}: {reason}")]
    Config {
        /// The option.
        field: String,
        /// What is wrong, with the range.
        reason: String,
    },
    /// Rendering a frame failed.
    #[error("rendering failed: {0}")]
    Frame(String),
    /// The run, its checkpoint or its map.
    #[error(transparent)]
    Train(#[from] tacl_train::TrainError),
    /// The protocol's trials.
    #[error(transparent)]
    Eval(#[from] tacl_eval::EvalError),
    /// The simulator.
    #[error(transparent)]
    Sim(#[from] tacl_sim::SimError),
}

/// Result alias of the renderer crate.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;
