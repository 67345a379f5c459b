//! The crate's error type. Each stage's error is boxed: they are large and rare, and a
//! `Result` of this crate stays one pointer wide.

/// What can go wrong building data or running an oracle-group predictor.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// A scene cannot be read as the rules need it (no truth, no position, no focal).
    #[error(transparent)]
    Scene(Box<groupjoin_scene::SceneError>),
    /// A text could not be encoded.
    #[error("text encoder: {0}")]
    Text(Box<groupjoin_text::TextError>),
    /// The goal decoder failed.
    #[error("goal decoder: {0}")]
    Goal(Box<groupjoin_goal::GoalError>),
    /// The ranker failed.
    #[error("ranker: {0}")]
    Ranker(Box<groupjoin_ranker::RankerError>),
    /// The simulator failed.
    #[error("simulator: {0}")]
    Sim(Box<groupjoin_sim::SimError>),
    /// Candidate generation failed.
    #[error("hypotheses: {0}")]
    Partition(Box<groupjoin_partition::PartitionError>),
    /// Rendering or reading a frame failed.
    #[error("geometry: {0}")]
    Geometry(Box<groupjoin_geometry::GeometryError>),
    /// The social rules of a group cannot be built.
    #[error("rules: {0}")]
    Social(Box<groupjoin_social::SocialError>),
}

macro_rules! boxed_from {
    ($($variant:ident: $source:ty),* $(,)?) => {
        $(impl From<$source> for DataError {
            fn from(e: $source) -> Self {
                Self::$variant(Box::new(e))
            }
        })*
    };
}

boxed_from!(
    Scene: groupjoin_scene::SceneError,
    Text: groupjoin_text::TextError,
    Goal: groupjoin_goal::GoalError,
    Ranker: groupjoin_ranker::RankerError,
    Sim: groupjoin_sim::SimError,
    Partition: groupjoin_partition::PartitionError,
    Social: groupjoin_social::SocialError,
    Geometry: groupjoin_geometry::GeometryError,
);

/// `Result` with [`DataError`].
pub type Result<T, E = DataError> = std::result::Result<T, E>;
