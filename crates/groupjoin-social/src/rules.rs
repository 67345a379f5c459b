//! Joining-pose validity, exactly as `metrics.md` writes the rules (the paper's section
//! "Experiments": position, orientation and pose validity per topology).
//!
//! A [`Judge`] is built once per [`JoinContext`] and answers [`Verdict`]s for candidate
//! poses. Bounds are inclusive (`0.5 <= d <= 1.2`, "at most 60", "within
//! 30"); distances in metres, angles in degrees, as in `metrics.md`.

use groupjoin_geometry::math::{Point2, Vector2, angle_between, heading_of};
use groupjoin_geometry::{Obstacle, Pose2};

use crate::group::{centroid, mean_radius, queue_direction, segment_distance};
use crate::{JoinContext, Result, SocialError, Topology};

/// Minimum clearance from every person.
pub const PERSON_CLEARANCE: f64 = 0.4;
/// Nearest-member distance band (queue: to the tail).
pub const JOIN_DISTANCE: (f64, f64) = (0.5, 1.2);
/// Largest angle between `p - tail` and the backward queue direction, degrees.
pub const QUEUE_BEHIND_DEG: f64 = 60.0;
/// Largest heading error, degrees.
pub const HEADING_DEG: f64 = 30.0;
/// A conversation's o-space: `|p - c| >= O_SPACE_FACTOR * R`.
pub const O_SPACE_FACTOR: f64 = 0.8;
/// A member within this distance of the segment p -> c is in the way.
pub const LINE_OF_SIGHT: f64 = 0.3;
/// A viewer's line of sight to the focal point must stay this far from the pose.
pub const VIEW_CLEARANCE: f64 = 0.35;

/// Whether a robot of `robot_radius` centred at `p` keeps clear of every obstacle and
/// stays [`PERSON_CLEARANCE`] from everyone in `people`: the free-space part of the rules,
/// which the handcrafted joiner and the goal decoder's final check use as well.
pub fn is_clear(
    p: &Point2,
    obstacles: &[Obstacle],
    robot_radius: f64,
    people: impl IntoIterator<Item = Point2>,
) -> bool {
    obstacles.iter().all(|o| o.distance(p) >= robot_radius)
        && people.into_iter().all(|q| (q - p).norm() >= PERSON_CLEARANCE)
}

/// Which rule a pose broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum Rule {
    /// Inside an obstacle or closer than the robot radius to one.
    Obstacle,
    /// Closer than 0.4 m to a person.
    PersonClearance,
    /// Distance to the tail (queue) or nearest member outside [0.5, 1.2].
    Distance,
    /// Queue: not behind the tail (more than 60 degrees off the backward direction).
    NotBehind,
    /// Conversation: inside the o-space (`|p - c| < 0.8 R`).
    InsideOSpace,
    /// Conversation: a member stands between the pose and the centroid.
    Occluded,
    /// Audience: in front of the first row (`|p - f| < r1`).
    InFront,
    /// Audience: blocks a viewer behind.
    BlocksView,
    /// Heading more than 30 degrees off.
    Heading,
}

impl Rule {
    /// The rule's name in snake case, as it serialises (`"person_clearance"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Obstacle => "obstacle",
            Self::PersonClearance => "person_clearance",
            Self::Distance => "distance",
            Self::NotBehind => "not_behind",
            Self::InsideOSpace => "inside_o_space",
            Self::Occluded => "occluded",
            Self::InFront => "in_front",
            Self::BlocksView => "blocks_view",
            Self::Heading => "heading",
        }
    }
}

/// The judgement of one pose.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Verdict {
    /// Every rule broken (empty for a valid pose).
    pub broken: Vec<Rule>,
}

impl Verdict {
    /// Position valid: no positional rule broken.
    pub fn position(&self) -> bool {
        self.broken.iter().all(|r| *r == Rule::Heading)
    }

    /// Orientation valid.
    pub fn orientation(&self) -> bool {
        !self.broken.contains(&Rule::Heading)
    }

    /// Pose valid: position and orientation.
    pub fn pose(&self) -> bool {
        self.broken.is_empty()
    }
}

#[derive(Debug, Clone)]
enum Shape {
    Queue { tail: Point2, dir: Vector2 },
    Conversation { centroid: Point2, radius: f64 },
    Audience { focal: Point2, r1: f64 },
}

/// The validity rules of one scene, ready to judge poses.
#[derive(Debug, Clone)]
pub struct Judge {
    topology: Topology,
    members: Vec<Point2>,
    people: Vec<Point2>,
    obstacles: Vec<Obstacle>,
    robot_radius: f64,
    shape: Shape,
}

impl Judge {
    /// The rules of a context.
    ///
    /// # Errors
    /// [`SocialError::EmptyGroup`], [`SocialError::QueueDirection`] (a one-person queue
    /// of unknown facing), [`SocialError::MissingFocal`] (an audience without its focal
    /// point), [`SocialError::NotFinite`] naming the value.
    pub fn new(ctx: &JoinContext) -> Result<Self> {
        check_finite(ctx)?;
        let group = &ctx.group;
        let members = group.positions();
        if members.is_empty() {
            return Err(SocialError::EmptyGroup);
        }
        let shape = match group.topology {
            Topology::Queue => Shape::Queue {
                tail: *members.last().expect("checked non-empty"),
                dir: queue_direction(&group.members).ok_or(SocialError::QueueDirection)?,
            },
            Topology::Conversation => {
                Shape::Conversation { centroid: centroid(&members), radius: mean_radius(&members) }
            }
            Topology::Audience => {
                let focal = group.focal.ok_or(SocialError::MissingFocal)?;
                let r1 = members.iter().map(|m| (m - focal).norm()).fold(f64::INFINITY, f64::min);
                Shape::Audience { focal, r1 }
            }
        };
        Ok(Self {
            topology: group.topology,
            people: members.iter().copied().chain(ctx.others.iter().map(|o| o.position)).collect(),
            members,
            obstacles: ctx.obstacles.clone(),
            robot_radius: ctx.robot_radius,
            shape,
        })
    }

    /// The topology judged.
    pub fn topology(&self) -> Topology {
        self.topology
    }

    /// The members' positions, in truth order.
    pub fn members(&self) -> &[Point2] {
        &self.members
    }

    /// The heading the orientation rule asks for at `p`: along the queue, towards the
    /// conversation's centroid, towards the audience's focal point.
    pub fn target_heading(&self, p: &Point2) -> f64 {
        let dir = match &self.shape {
            Shape::Queue { dir, .. } => *dir,
            Shape::Conversation { centroid, .. } => centroid - p,
            Shape::Audience { focal, .. } => focal - p,
        };
        heading_of(&dir).unwrap_or(0.0)
    }

    /// Judges a pose.
    pub fn judge(&self, pose: &Pose2) -> Verdict {
        let p = pose.position();
        let mut broken = Vec::new();
        if self.obstacles.iter().any(|o| o.distance(&p) < self.robot_radius) {
            broken.push(Rule::Obstacle);
        }
        if self.people.iter().any(|q| (q - p).norm() < PERSON_CLEARANCE) {
            broken.push(Rule::PersonClearance);
        }
        let in_band = |d: f64| (JOIN_DISTANCE.0..=JOIN_DISTANCE.1).contains(&d);
        let nearest_member = self.members.iter().map(|m| (m - p).norm()).fold(f64::INFINITY, f64::min);
        let heading_ok =
            |target: Option<f64>| target.is_some_and(|t| angle_between(pose.yaw, t).to_degrees() <= HEADING_DEG);
        let heading_ok = match &self.shape {
            Shape::Queue { tail, dir } => {
                let back = p - tail;
                if !in_band(back.norm()) {
                    broken.push(Rule::Distance);
                }
                let behind = heading_of(&back).zip(heading_of(&-dir)).map(|(a, b)| angle_between(a, b).to_degrees());
                if behind.is_none_or(|deg| deg > QUEUE_BEHIND_DEG) {
                    broken.push(Rule::NotBehind);
                }
                heading_ok(heading_of(dir))
            }
            Shape::Conversation { centroid, radius } => {
                if !in_band(nearest_member) {
                    broken.push(Rule::Distance);
                }
                let to_c = (centroid - p).norm();
                if to_c < O_SPACE_FACTOR * radius {
                    broken.push(Rule::InsideOSpace);
                }
                let occluded = self.members.iter().any(|m| {
                    (m - p).norm() < to_c - LINE_OF_SIGHT && segment_distance(m, &p, centroid) <= LINE_OF_SIGHT
                });
                if occluded {
                    broken.push(Rule::Occluded);
                }
                heading_ok(heading_of(&(centroid - p)))
            }
            Shape::Audience { focal, r1 } => {
                if !in_band(nearest_member) {
                    broken.push(Rule::Distance);
                }
                let to_f = (focal - p).norm();
                if to_f < *r1 {
                    broken.push(Rule::InFront);
                }
                let blocks = self
                    .members
                    .iter()
                    .any(|m| (m - focal).norm() > to_f && segment_distance(&p, m, focal) < VIEW_CLEARANCE);
                if blocks {
                    broken.push(Rule::BlocksView);
                }
                heading_ok(heading_of(&(focal - p)))
            }
        };
        if !heading_ok {
            broken.push(Rule::Heading);
        }
        Verdict { broken }
    }
}

fn check_finite(ctx: &JoinContext) -> Result<()> {
    let bad = |what: String| Err(SocialError::NotFinite { what });
    for (i, m) in ctx.group.members.iter().enumerate() {
        if !(m.position.x.is_finite() && m.position.y.is_finite() && m.yaw.is_none_or(f64::is_finite)) {
            return bad(format!("members[{i}]"));
        }
    }
    if let Some(i) = ctx.others.iter().position(|p| !(p.position.x.is_finite() && p.position.y.is_finite())) {
        return bad(format!("others[{i}]"));
    }
    if ctx.group.focal.is_some_and(|f| !(f.x.is_finite() && f.y.is_finite())) {
        return bad("focal".into());
    }
    if !(ctx.robot_radius.is_finite() && ctx.robot_radius >= 0.0) {
        return bad("robot_radius".into());
    }
    Ok(())
}
