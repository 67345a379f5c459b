//! The crate's error type.

/// Why the rules of a context cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SocialError {
    /// The group has no members.
    #[error("the group has no members")]
    EmptyGroup,
    /// A queue's direction is undefined: one member of unknown facing, or the last two
    /// members at the same place.
    #[error("the queue direction is undefined (one member of unknown facing, or coincident members)")]
    QueueDirection,
    /// An audience needs the point it attends to.
    #[error("an audience needs its focal point")]
    MissingFocal,
    /// A coordinate, a facing or the robot radius is not a finite number (or the radius
    /// is negative).
    #[error("{what} is not a finite number (or is negative)")]
    NotFinite {
        /// Which value: `members[2]`, `others[0]`, `focal`, `robot_radius`.
        what: String,
    },
}

/// `Result` with [`SocialError`].
pub type Result<T, E = SocialError> = std::result::Result<T, E>;
