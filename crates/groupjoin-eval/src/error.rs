//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong loading evaluation data or running an evaluation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A picture could not be written.
    #[error("{}: {source}", file.display())]
    Picture {
        /// The file.
        file: PathBuf,
        /// The drawing backend's, the encoder's or the file system's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A value breaks a rule of the format.
    #[error("{}: {field}: {reason}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// JSON path of the offending field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be read (`field` then names the JSON path), or a scene's truth
    /// cannot be judged (no truth, no focal point, a person without a position).
    #[error(transparent)]
    Scene(#[from] groupjoin_scene::SceneError),
    /// The hypothesis generator failed.
    #[error(transparent)]
    Partition(#[from] groupjoin_partition::PartitionError),
}

/// `Result` with [`EvalError`].
pub type Result<T, E = EvalError> = std::result::Result<T, E>;
