//! A people-aware Dynamic Window Approach local planner: step 5 of "Where Should I
//! Join?" (the paper's section "Navigation": drive to the predicted joining pose with a
//! DWA local planner), after Fox, Burgard & Thrun (1997) and ROS 2 Nav2's DWB.
//!
//! - [`DynamicWindow`]: the velocities reachable within one control period, and
//!   Fox's admissibility (the robot can brake before the first contact);
//! - [`Rollout`]: unicycle arcs at bounded translation and rotation steps;
//! - [`Critic`]: DWB-style critics summed as scale x cost (BaseObstacle, GoalDist,
//!   PathDist, PathAlign, Oscillation, PreferForward, Twirling), plus
//!   [`critics::PersonalSpaceCritic`], the asymmetric personal space DWB lacks;
//! - hard rules that no weight can trade: no rollout comes within the collision margin
//!   of anyone, where they stand or on their constant-velocity prediction, or enters a
//!   [`Keepout`] (a
//!   conversation's o-space, the gap between two people in a queue);
//! - [`GlobalPath`]: a Dijkstra navigation function over the inflated occupancy with a
//!   people cost (the `pathfinding` crate), which the path critics follow;
//! - [`Planner`]: one cycle per call, with a near-goal mode that latches the position
//!   with hysteresis and turns in place to the goal heading, and the stop rule
//!   ([`Mode::Arrived`]).
//!
//! The crate sits on `groupjoin-geometry` only: groups become keep-outs in the caller.
//!
//! ```
//! use groupjoin_dwa::{Agent, DwaConfig, LocalWorld, Mode, Planner, RobotState, rollout::unicycle};
//! use groupjoin_geometry::{math::Point2, Pose2};
//!
//! let mut planner = Planner::new(DwaConfig::default())?;
//! let world = LocalWorld::new(Vec::new()).with_people(vec![Agent::standing(Point2::new(1.5, 0.0), Some(3.14))]);
//! let goal = Pose2::new(3.0, 1.0, 0.0);
//! let mut state = RobotState::at_rest(Pose2::new(0.0, 0.0, 0.0));
//! for _ in 0..400 {
//!     let cmd = planner.plan(&state, &goal, &world)?;
//!     if cmd.mode == Mode::Arrived {
//!         break;
//!     }
//!     state = RobotState { pose: unicycle(&state.pose, cmd.v, cmd.w, 0.1), v: cmd.v, w: cmd.w };
//! }
//! assert!((state.pose.position() - goal.position()).norm() < 0.1);
//! # Ok::<(), groupjoin_dwa::DwaError>(())
//! ```

pub mod config;
pub mod critics;
mod error;
pub mod path;
pub mod planner;
pub mod rollout;
pub mod window;
pub mod world;

pub use config::{CriticScales, DwaConfig, Limits};
pub use critics::{Critic, CriticContext};
pub use error::{DwaError, Result};
pub use path::GlobalPath;
pub use planner::{Command, Mode, Planner, RobotState};
pub use rollout::Rollout;
pub use window::{DynamicWindow, admissible};
pub use world::{Agent, Keepout, LocalWorld, personal_space};

/// The README's example runs as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
