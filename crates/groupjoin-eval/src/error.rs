//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong loading evaluation data or running an evaluation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A file could not be read.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file is not valid JSON or lacks a field; `field` is the JSON path.
    #[error("{}: {field}: {source}", file.display())]
    Json {
        /// The file.
        file: PathBuf,
        /// JSON path of the failure.
        field: String,
        /// The parser's message.
        #[source]
        source: serde_json::Error,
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
    /// A scene's truth cannot be judged (no truth, no focal point, a person without a
    /// position).
    #[error(transparent)]
    Scene(#[from] groupjoin_scene::SceneError),
    /// The hypothesis generator failed.
    #[error(transparent)]
    Partition(#[from] groupjoin_partition::PartitionError),
}

/// `Result` with [`EvalError`].
pub type Result<T, E = EvalError> = std::result::Result<T, E>;
