//! groupjoin: language-guided robot group joining, after "Where Should I Join? Robot
//! Group Joining via Language-Guided Goal Prediction" (2026).
//!
//! [`Pipeline`] runs the whole method: [`Pipeline::from_dir`] loads the models once,
//! [`Pipeline::join_goal`] grounds the group an instruction names in an [`Observation`]
//! and predicts where to join it ([`JoinGoal`]); [`Pipeline::join_group`] skips grounding
//! when the members are known. [`JoinSession`] keeps the goal current over time with the
//! paper's online rule and drives the local planner; [`navigation`] runs closed-loop
//! trials. The facade also re-exports the workspace's crates under
//! short names and gathers their preludes. Each crate is usable on its own:
//!
//! - [`geometry`]: poses, people, cameras, depth placement, grids and occupancy;
//! - [`dwa`]: the people-aware DWA local planner;
//! - [`scene`]: the `groupjoin.scene/1` and `groupjoin.result/1` formats and loader;
//! - [`goal`]: the goal decoder (energy-orientation map of joining poses);
//! - [`partition`]: candidate groups by recursive spectral bisection;
//! - [`ranker`]: the GeoEncoder that ranks candidate groups against the instruction;
//! - [`social`]: the social rules: topologies, pose validity, group geometry, the
//!   handcrafted joiner;
//! - `eval` (feature `eval`): the metrics of `metrics.md` and the F-formation datasets;
//! - `sim` (feature `sim`): simulated queues, conversations and audiences with
//!   instructions;
//! - [`text`]: sentence embeddings of instructions (frozen all-MiniLM-L6-v2).
//!
//! ```
//! use groupjoin::prelude::*;
//!
//! let loaded = LoadedScene::load("examples/scenes/queue_coffee_rgbd.json")?;
//! let people = loaded.place_people(&PlacementParams::default())?;
//! assert_eq!(people.len(), 5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod answer;
mod error;
pub mod navigation;
mod observation;
#[cfg(feature = "eval")]
mod picture;
mod pipeline;
mod session;

pub use answer::{JoinGoal, JoinOptions, StageTimes};
pub use error::{JoinError, ObservationProblem, Result};
pub use observation::{Detection, GROUNDING_RANGE, Landmark, MAX_NEIGHBOUR_SPACING, MAX_PEOPLE, Observation, Rgbd};
pub use pipeline::{Pipeline, default_weights_dir, join_goal};
pub use session::{GoalSwitch, JoinSession, OnlineRule, SessionConfig, SwitchReason, keepouts_of};

pub use groupjoin_dwa as dwa;
#[cfg(feature = "eval")]
pub use groupjoin_eval as eval;
pub use groupjoin_geometry as geometry;
pub use groupjoin_goal as goal;
pub use groupjoin_partition as partition;
pub use groupjoin_ranker as ranker;
pub use groupjoin_scene as scene;
#[cfg(feature = "siglip")]
pub use groupjoin_siglip as siglip;
#[cfg(feature = "sim")]
pub use groupjoin_sim as sim;
pub use groupjoin_social as social;
pub use groupjoin_text as text;

/// The types most users need, from every crate.
pub mod prelude {
    #[doc(no_inline)]
    pub use crate::{
        Detection, JoinError, JoinGoal, JoinOptions, JoinSession, Observation, ObservationProblem, Pipeline,
        SessionConfig, join_goal,
    };
    #[doc(no_inline)]
    pub use groupjoin_geometry::MapFrame;
    #[doc(no_inline)]
    pub use groupjoin_geometry::prelude::*;
    #[doc(no_inline)]
    pub use groupjoin_goal::{EnergyMap, MapChannels, PoseCheck, ScoredPose};
    #[doc(no_inline)]
    pub use groupjoin_partition::prelude::*;
    #[doc(no_inline)]
    pub use groupjoin_scene::RankedHypothesis;
    #[doc(no_inline)]
    pub use groupjoin_scene::prelude::*;
    #[doc(no_inline)]
    pub use groupjoin_social::{Group, JoinContext, Judge, Topology};
}

/// The README's library example runs as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
