//! The planner's one error type.

/// Everything the planner can refuse.
#[derive(Debug, thiserror::Error)]
pub enum DwaError {
    /// A configuration value outside its documented range.
    #[error("planner config: {field} = {value} is invalid: {reason}")]
    Config {
        /// The field, as named in [`crate::DwaConfig`] (`limits.max_v`).
        field: &'static str,
        /// The value given.
        value: f64,
        /// What the field must be.
        reason: &'static str,
    },
    /// A non-finite or out-of-range input to one planning cycle.
    #[error("planner input: {field} is {value}, which is not finite")]
    Input {
        /// Which input (`state.pose`, `goal`, `people[3].velocity`).
        field: String,
        /// The offending value.
        value: f64,
    },
    /// The local world is too large to rasterise within the cell budget.
    #[error("planner world: {cells} cells exceed the budget of {budget}; enlarge path_resolution or crop the world")]
    WorldTooLarge {
        /// Cells the grid would need.
        cells: usize,
        /// The most cells allowed.
        budget: usize,
    },
    /// A grid could not be built.
    #[error("planner grid")]
    Grid(#[source] groupjoin_geometry::GeometryError),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, DwaError>;
