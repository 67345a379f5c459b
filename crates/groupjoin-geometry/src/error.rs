//! The crate's error type.

use crate::depth::BBox;
use crate::math::Real;
use crate::pose::PersonId;

/// Everything that can go wrong in `groupjoin-geometry`.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum GeometryError {
    /// A camera parameter is out of range (non-positive size or focal length, or not
    /// finite). Fix the calibration.
    #[error("camera: {field} = {value} is not valid")]
    InvalidCamera {
        /// The offending field (`fx`, `mount.pitch`, ...).
        field: &'static str,
        /// Its value.
        value: Real,
    },
    /// A depth buffer does not hold `width * height` values.
    #[error("depth image: expected {expected} values, found {found}")]
    DepthBufferSize {
        /// `width * height`.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// The depth scale is not a positive finite number.
    #[error("depth scale {0} is not a positive finite number")]
    InvalidDepthScale(Real),
    /// The depth image and the camera intrinsics disagree on the image size.
    #[error("depth image is {}x{} but the camera is {}x{}", depth.0, depth.1, camera.0, camera.1)]
    DepthSizeMismatch {
        /// Camera `(width, height)`.
        camera: (u32, u32),
        /// Depth image `(width, height)`.
        depth: (u32, u32),
    },
    /// A person's bounding box is empty, not finite, or not inside the image.
    #[error("person {person}: bbox [{}, {}, {}, {}] is not inside the image", bbox.u0, bbox.v0, bbox.u1, bbox.v1)]
    BBoxOutsideImage {
        /// The person.
        person: PersonId,
        /// Their box.
        bbox: BBox,
    },
    /// Too few depth readings in a person's torso window to place them. Give the person
    /// a position from another sensor, or a tighter box.
    #[error("person {person}: no usable depth in the bbox ({valid} readings, need {needed})")]
    NoDepth {
        /// The person.
        person: PersonId,
        /// Valid readings found.
        valid: usize,
        /// Readings required.
        needed: usize,
    },
    /// A grid's origin, resolution or size is invalid.
    #[error("grid: {reason}")]
    InvalidGrid {
        /// What is wrong.
        reason: &'static str,
    },
    /// An obstacle is degenerate.
    #[error("obstacle: {reason}")]
    InvalidObstacle {
        /// What is wrong.
        reason: &'static str,
    },
    /// A person in a list breaks [`crate::pose::validate_people`]'s rules.
    #[error("people[{index}] (id {id}): {problem}")]
    Person {
        /// Position in the list.
        index: usize,
        /// The person's id.
        id: PersonId,
        /// What is wrong.
        problem: PersonProblem,
    },
}

/// What is wrong with one person of a list.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PersonProblem {
    /// The position or the facing is NaN or infinite.
    #[error("{field} is not a finite number")]
    NotFinite {
        /// `position` or `yaw`.
        field: &'static str,
    },
    /// A coordinate lies beyond [`crate::pose::MAX_COORDINATE`] metres.
    #[error(
        "coordinate {value} lies beyond +-{} m; positions are metres in a local frame",
        crate::pose::MAX_COORDINATE
    )]
    OutOfRange {
        /// The coordinate.
        value: Real,
    },
    /// The facing lies beyond +-[`crate::pose::MAX_YAW`] radians: almost surely degrees.
    #[error("yaw {value} lies beyond +-{:.2} rad; facings are radians (degrees given?)", crate::pose::MAX_YAW)]
    YawOutOfRange {
        /// The facing.
        value: Real,
    },
    /// The id was already used by an earlier person.
    #[error("the id is also used by people[{first}]")]
    DuplicateId {
        /// The earlier person's index.
        first: usize,
    },
}

/// `Result` with [`GeometryError`].
pub type Result<T, E = GeometryError> = std::result::Result<T, E>;
