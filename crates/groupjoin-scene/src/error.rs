//! The crate's error type: every variant names the file and, where there is one, the
//! field, so that a user with a hundred scenes knows which line to fix.

use std::path::PathBuf;

use groupjoin_geometry::GeometryError;

/// Everything that can go wrong reading, validating or writing scene and result files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file could not be read or written.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid JSON, or a field has the wrong type or is missing.
    /// `field` is the JSON path where parsing stopped (`people[2].x`), or `.` for the
    /// document itself.
    #[error("{}: {field}: {source}", file.display())]
    Json {
        /// The file.
        file: PathBuf,
        /// JSON path of the failure.
        field: String,
        /// The parser's message (it carries line and column).
        #[source]
        source: serde_json::Error,
    },
    /// The `schema` field names a format this version does not read.
    #[error("{}: schema: expected \"{expected}\", found {found}", file.display())]
    Schema {
        /// The file.
        file: PathBuf,
        /// The schema this reader understands.
        expected: &'static str,
        /// What the file says (JSON-encoded, `missing` when absent).
        found: String,
    },
    /// A field is present and well-typed but its value breaks a rule of the format.
    #[error("{}: {field}: {reason}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// JSON path of the offending field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// An image named by the scene does not exist.
    #[error("{}: {field}: image file {} not found", file.display(), path.display())]
    MissingImage {
        /// The scene file.
        file: PathBuf,
        /// `rgb` or `depth`.
        field: &'static str,
        /// The resolved image path.
        path: PathBuf,
    },
    /// An image could not be decoded.
    #[error("{}: {field}: cannot decode {}: {source}", file.display(), path.display())]
    Image {
        /// The scene file.
        file: PathBuf,
        /// `rgb` or `depth`.
        field: &'static str,
        /// The resolved image path.
        path: PathBuf,
        /// The decoder's error (boxed: it is large and rare).
        #[source]
        source: Box<image::ImageError>,
    },
    /// A person could not be placed from their box and the depth image.
    #[error("{}: {field}: {source}", file.display())]
    Placement {
        /// The scene file.
        file: PathBuf,
        /// `people[i].bbox`.
        field: String,
        /// Why.
        #[source]
        source: GeometryError,
    },
    /// The social rules of a scene's truth cannot be built (an audience without its focal
    /// point, a one-person queue of unknown facing).
    #[error("{}: {field}: {source}", file.display())]
    Rules {
        /// The scene file (or the scene's name).
        file: PathBuf,
        /// The field at fault: `truth.focal`, `truth.group`.
        field: &'static str,
        /// Why.
        #[source]
        source: groupjoin_social::SocialError,
    },
}

/// `Result` with [`SceneError`].
pub type Result<T, E = SceneError> = std::result::Result<T, E>;

/// A rule broken by a value, before it is tied to a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    /// JSON path of the offending field.
    pub field: String,
    /// What is wrong.
    pub reason: String,
}

impl FieldError {
    pub(crate) fn new(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self { field: field.into(), reason: reason.into() }
    }

    /// Ties the error to a file.
    pub fn in_file(self, file: impl Into<PathBuf>) -> SceneError {
        SceneError::Invalid { file: file.into(), field: self.field, reason: self.reason }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.reason)
    }
}

impl std::error::Error for FieldError {}
