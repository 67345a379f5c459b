//! The crate's error type.

/// What can go wrong building data or running an oracle-group predictor.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// A scene cannot be read as the rules need it (no truth, no position, no focal).
    #[error(transparent)]
    Scene(#[from] groupjoin_scene::SceneError),
    /// A text could not be encoded.
    #[error("text encoder: {0}")]
    Text(#[from] groupjoin_text::TextError),
    /// The goal decoder failed.
    #[error("goal decoder: {0}")]
    Goal(#[from] groupjoin_goal::GoalError),
    /// The ranker failed.
    #[error("ranker: {0}")]
    Ranker(#[from] groupjoin_ranker::RankerError),
    /// The simulator failed.
    #[error("simulator: {0}")]
    Sim(#[from] groupjoin_sim::SimError),
    /// Candidate generation failed.
    #[error("hypotheses: {0}")]
    Partition(#[from] groupjoin_partition::PartitionError),
    /// The social rules of a group cannot be built.
    #[error("rules: {0}")]
    Social(#[from] groupjoin_social::SocialError),
}

/// `Result` with [`DataError`].
pub type Result<T, E = DataError> = std::result::Result<T, E>;
