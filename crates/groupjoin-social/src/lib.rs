//! The social rules of joining a group, the project's definition of a good joining pose
//! (the paper's section "Experiments": position, orientation and pose validity per
//! topology; `metrics.md` writes the rules out).
//!
//! Everything that has to agree on what "joining well" means reads them from here: the
//! simulator rejects scenes with them, goal training derives its targets from them,
//! evaluation scores with them, and a local planner can ask them whether it has arrived.
//!
//! - [`Topology`]: queue, conversation, audience, the vocabulary that the scene format,
//!   the ranker and the rules share;
//! - [`JoinContext`]: a group with its topology, the other people, the obstacles and the
//!   robot's radius: what both the rules and the handcrafted joiner read;
//! - [`rules`]: the [`Judge`] of one context, its [`Verdict`]s and the [`Rule`]s;
//! - [`group`]: the geometry of formations: centroid, o-space radius, queue direction,
//!   the canonical group frame;
//! - [`handcrafted`](mod@handcrafted): the paper's handcrafted F-formation joiner, a rule-based fallback.
//!
//! ```
//! use groupjoin_geometry::{math::Point2, Person, Pose2};
//! use groupjoin_social::{Group, JoinContext, Judge, Rule, Topology};
//!
//! let queue: Vec<Person> = (0..3).map(|i| Person::new(i, Point2::new(-0.8 * i as f64, 0.0), Some(0.0))).collect();
//! let ctx = JoinContext::new(Group::new(Topology::Queue, queue));
//! let judge = Judge::new(&ctx)?;
//! assert!(judge.judge(&Pose2::new(-2.4, 0.0, 0.0)).pose()); // behind the tail, facing along
//! assert!(judge.judge(&Pose2::new(-1.2, 0.0, 0.0)).broken.contains(&Rule::PersonClearance)); // cutting in
//! # Ok::<(), groupjoin_social::SocialError>(())
//! ```

mod error;
pub mod group;
pub mod handcrafted;
pub mod rules;
mod topology;

use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Obstacle, Person};

pub use error::{Result, SocialError};
pub use handcrafted::handcrafted;
pub use rules::{Judge, Rule, Verdict};
pub use topology::Topology;

/// The robot radius [`JoinContext::new`] assumes, metres (the scene format's default).
pub const DEFAULT_ROBOT_RADIUS: f64 = 0.3;

/// A group to join: its topology and members.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// The attention topology.
    pub topology: Topology,
    /// The members; a queue's in line order, head first.
    pub members: Vec<Person>,
    /// The point an audience attends to (a stage, a screen), when known. The rules need
    /// it for an audience; the handcrafted joiner estimates it when it is absent.
    pub focal: Option<Point2>,
}

impl Group {
    /// A group without a known focal point.
    pub fn new(topology: Topology, members: Vec<Person>) -> Self {
        Self { topology, members, focal: None }
    }

    /// With this focal point.
    pub fn with_focal(mut self, focal: Point2) -> Self {
        self.focal = Some(focal);
        self
    }

    /// The members' positions, in order.
    pub fn positions(&self) -> Vec<Point2> {
        self.members.iter().map(|m| m.position).collect()
    }
}

/// A group in its surroundings: what the rules judge a pose against.
#[derive(Debug, Clone)]
pub struct JoinContext {
    /// The group.
    pub group: Group,
    /// Everyone else (their facing matters to the goal decoder, not to the rules).
    pub others: Vec<Person>,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// The robot's footprint radius, metres: the clearance a pose keeps from obstacles.
    pub robot_radius: f64,
}

impl JoinContext {
    /// A group alone: nobody else, no obstacles, a [`DEFAULT_ROBOT_RADIUS`] robot.
    pub fn new(group: Group) -> Self {
        Self { group, others: Vec::new(), obstacles: Vec::new(), robot_radius: DEFAULT_ROBOT_RADIUS }
    }

    /// With these other people.
    pub fn with_others(mut self, others: Vec<Person>) -> Self {
        self.others = others;
        self
    }

    /// With these obstacles.
    pub fn with_obstacles(mut self, obstacles: Vec<Obstacle>) -> Self {
        self.obstacles = obstacles;
        self
    }

    /// With this robot radius.
    pub fn with_robot_radius(mut self, radius: f64) -> Self {
        self.robot_radius = radius;
        self
    }

    /// Whether a robot at `p` keeps clear of every obstacle and every person.
    pub fn is_free(&self, p: &Point2) -> bool {
        let people = self.group.members.iter().chain(&self.others).map(|m| m.position);
        rules::is_clear(p, &self.obstacles, self.robot_radius, people)
    }
}
