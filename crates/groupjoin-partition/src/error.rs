//! The crate's error type.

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
    /// A person is unusable (not finite, out of range, a repeated id).
    #[error(transparent)]
    People(#[from] groupjoin_geometry::GeometryError),
    /// The eigensolver did not converge (not seen in practice for these small, symmetric,
    /// well-scaled matrices).
    #[error("eigendecomposition of the {size}x{size} Laplacian failed: {cause:?}")]
    Eigen {
        /// Size of the node set.
        size: usize,
        /// faer's reason.
        cause: faer::linalg::evd::EvdError,
    },
}

/// `Result` with [`PartitionError`].
pub type Result<T, E = PartitionError> = std::result::Result<T, E>;
