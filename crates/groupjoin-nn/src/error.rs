//! The crate's error type, which the model crates wrap.

use std::path::PathBuf;

/// What can go wrong loading, saving or training a model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NnError {
    /// A file could not be read or written.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// `config.json` is malformed.
    #[error("{}: {source}", file.display())]
    Config {
        /// The file.
        file: PathBuf,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A weights file could not be read (a tensor missing or misshapen, typically).
    #[error("{}: {source}", file.display())]
    Weights {
        /// The file.
        file: PathBuf,
        /// candle's error.
        #[source]
        source: candle_core::Error,
    },
    /// A tensor operation failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// A training option is out of range.
    #[error("training option {option}: {reason}")]
    Option {
        /// The option.
        option: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// Two model directories that were to be blended are not of one architecture.
    #[error("{} and {} do not match: {what}", from.display(), to.display())]
    Mismatch {
        /// The first directory.
        from: PathBuf,
        /// The second directory.
        to: PathBuf,
        /// What differs (the configuration, or a tensor's name or shape).
        what: String,
    },
}

/// `Result` with [`NnError`].
pub type Result<T, E = NnError> = std::result::Result<T, E>;

impl NnError {
    pub(crate) fn io(file: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let file = file.into();
        move |source| Self::Io { file, source }
    }
}
