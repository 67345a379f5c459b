//! The facade's error type: every input problem is an [`JoinError::Observation`] that
//! names the field, whichever stage would have found it.

use std::path::PathBuf;

use groupjoin_geometry::{GeometryError, PersonId, PersonProblem};

/// Everything that can go wrong joining a group.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JoinError {
    /// A model could not be loaded.
    #[error("loading the {model} from {}: {source}", dir.display())]
    Load {
        /// Which model.
        model: &'static str,
        /// Its directory.
        dir: PathBuf,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A scene file could not be read.
    #[error(transparent)]
    Scene(Box<groupjoin_scene::SceneError>),
    /// The observation or the instruction cannot be answered; `field` names the part
    /// (`people[3]`, `landmarks[0].outline`, `robot_radius`, `instruction`).
    #[error("observation: {field}: {problem}")]
    Observation {
        /// The offending field.
        field: String,
        /// What is wrong.
        #[source]
        problem: ObservationProblem,
    },
    /// Candidate generation failed on valid input (the eigensolver).
    #[error("hypotheses: {0}")]
    Partition(Box<groupjoin_partition::PartitionError>),
    /// The text encoder failed on valid input.
    #[error("instruction: {0}")]
    Text(Box<groupjoin_text::TextError>),
    /// Ranking failed on valid input.
    #[error("ranking: {0}")]
    Ranker(Box<groupjoin_ranker::RankerError>),
    /// Goal prediction failed on valid input.
    #[error("goal: {0}")]
    Goal(Box<groupjoin_goal::GoalError>),
    /// A picture could not be drawn or written (feature `eval`).
    #[cfg(feature = "eval")]
    #[error("picture: {0}")]
    Picture(Box<groupjoin_eval::EvalError>),
    /// The local planner refused its parameters or input.
    #[error("planner: {0}")]
    Planner(Box<groupjoin_dwa::DwaError>),
    /// A session or trial parameter is out of range.
    #[error("config: {field} = {value} is invalid: {reason}")]
    Config {
        /// The parameter (`session.keep_radius`, `trial.step`).
        field: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
}

// The stages' errors are boxed: they are large and rare, and every `Result` of the
// facade stays small.
macro_rules! boxed_from {
    ($($variant:ident: $source:ty),* $(,)?) => {
        $(impl From<$source> for JoinError {
            fn from(e: $source) -> Self {
                Self::$variant(Box::new(e))
            }
        })*
    };
}

#[cfg(feature = "eval")]
boxed_from!(Picture: groupjoin_eval::EvalError);

boxed_from!(
    Scene: groupjoin_scene::SceneError,
    Partition: groupjoin_partition::PartitionError,
    Text: groupjoin_text::TextError,
    Ranker: groupjoin_ranker::RankerError,
    Goal: groupjoin_goal::GoalError,
    Planner: groupjoin_dwa::DwaError,
);

/// What is wrong with one field of an observation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ObservationProblem {
    /// A pose or number is NaN or infinite.
    #[error("is not a finite number")]
    NotFinite,
    /// The robot radius is not a positive number.
    #[error("{value} is not a positive number of metres")]
    NotPositive {
        /// The value.
        value: f64,
    },
    /// A person is unusable.
    #[error("{0}")]
    Person(PersonProblem),
    /// A box could not be placed from depth (boxed: it is large and rare).
    #[error("{0}")]
    Placement(Box<GeometryError>),
    /// A box was given but the observation has no RGB-D frame.
    #[error("is a box but the observation has no RGB-D frame")]
    NoRgbd,
    /// The colour image does not have one pixel per depth pixel.
    #[error("has {found} pixels; the depth image has {expected}")]
    ImageSize {
        /// The depth image's pixel count.
        expected: usize,
        /// The colour image's.
        found: usize,
    },
    /// Fewer than two people: no group to join.
    #[error("{count} people in view: a group needs two")]
    TooFewPeople {
        /// How many.
        count: usize,
    },
    /// More people within [`crate::GROUNDING_RANGE`] than the pipeline answers for (see
    /// [`crate::MAX_PEOPLE`]).
    #[error("{count} people within {range} m of the robot; at most {max} are answered", range = crate::GROUNDING_RANGE)]
    TooManyPeople {
        /// How many.
        count: usize,
        /// The bound.
        max: usize,
    },
    /// Nobody stands within [`crate::MAX_NEIGHBOUR_SPACING`] of anyone else: no group
    /// can be formed, and positions given in centimetres look exactly like this.
    #[error(
        "nobody stands within {} m of anyone else (nearest pair {nearest:.1} m apart); positions must be metres",
        crate::MAX_NEIGHBOUR_SPACING
    )]
    Spacing {
        /// The smallest distance between two people, metres.
        nearest: f64,
    },
    /// A label or the instruction is blank.
    #[error("is blank")]
    Blank,
    /// A landmark outline is empty or not finite.
    #[error("is empty or not finite")]
    Outline,
    /// The group to join has no members.
    #[error("is empty")]
    EmptyGroup,
    /// A member of the group to join is not among the people observed.
    #[error("member {id} is not among the people observed")]
    UnknownMember {
        /// The id.
        id: PersonId,
    },
}

impl JoinError {
    pub(crate) fn observation(field: impl Into<String>, problem: ObservationProblem) -> Self {
        Self::Observation { field: field.into(), problem }
    }
}

/// `Result` with [`JoinError`].
pub type Result<T, E = JoinError> = std::result::Result<T, E>;
