//! The crate's error type.

use groupjoin_geometry::PersonId;

/// Everything that can go wrong generating hypotheses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PartitionError {
    /// A parameter is out of range; the message says which and why.
    #[error("parameter {name}: {reason}")]
    InvalidParam {
        /// The parameter.
        name: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// A person's position or facing is NaN or infinite.
    #[error("person {id}: {field} is not finite")]
    NonFinite {
        /// The person.
        id: PersonId,
        /// `position` or `yaw`.
        field: &'static str,
    },
    /// Two people share an id, so hypotheses would be ambiguous.
    #[error("person id {0} appears twice")]
    DuplicateId(PersonId),
    /// The eigensolver did not converge (not seen in practice for these small, symmetric,
    /// well-scaled matrices).
    #[error("eigendecomposition of the {size}x{size} Laplacian failed")]
    Eigen {
        /// Size of the node set.
        size: usize,
    },
}

/// `Result` with [`PartitionError`].
pub type Result<T, E = PartitionError> = std::result::Result<T, E>;
