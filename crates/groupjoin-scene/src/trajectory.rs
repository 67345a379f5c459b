//! The `groupjoin.trajectory/1` document (`scene-format.md`, "Trajectory"): one
//! closed-loop trial of `groupjoin navigate`, and the time-dependent reading of a scene
//! whose people carry a `path` ("Moving people").

use std::path::Path;

use groupjoin_geometry::PersonId;
use groupjoin_geometry::math::{Point2, angle_diff, normalize_angle};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::load::parse_versioned;
use crate::scene::{PersonSpec, PoseSpec, Scene, Topology, Truth};

/// The schema string of a trajectory.
pub const TRAJECTORY_SCHEMA: &str = "groupjoin.trajectory/1";

/// A goal the robot adopted, with why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalUpdate {
    /// When, s.
    pub t: f64,
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub yaw: f64,
    /// `initial`, `membership`, `drift`, ...
    pub reason: String,
}

/// The robot at one control step and the command applied during it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateRecord {
    /// Time, s.
    pub t: f64,
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub yaw: f64,
    /// Linear velocity command, m/s.
    pub v: f64,
    /// Angular velocity command, rad/s.
    pub w: f64,
}

/// Timings of a trial, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct NavTiming {
    /// Median planning cycle.
    pub plan_p50: f64,
    /// 99th percentile planning cycle.
    pub plan_p99: f64,
    /// Median perception (grounding and goal prediction) query.
    pub perceive_p50: f64,
}

/// One closed-loop trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Always [`TRAJECTORY_SCHEMA`].
    pub schema: String,
    /// The scene's name.
    pub scene: String,
    /// The group as grounded at the end.
    pub group: Vec<PersonId>,
    /// Its topology; `null` when unknown.
    pub topology: Option<Topology>,
    /// Every goal adopted, in order.
    pub goal_updates: Vec<GoalUpdate>,
    /// The robot at every control step.
    pub states: Vec<StateRecord>,
    /// Where the robot ended.
    #[serde(rename = "final")]
    pub final_pose: PoseSpec,
    /// The robot came to rest at its goal by its own stop rule.
    pub stopped: bool,
    /// Trial length, s.
    pub time_s: f64,
    /// Timings.
    pub timing_ms: NavTiming,
}

impl Trajectory {
    /// Parses one JSON line, checking the schema; `file` names the source in errors.
    ///
    /// # Errors
    /// As the other readers: the JSON path of the failure, or a wrong schema.
    pub fn from_json(file: &Path, text: &str) -> Result<Self> {
        parse_versioned(file, text, TRAJECTORY_SCHEMA)
    }

    /// One JSON line.
    pub fn to_json_line(&self) -> String {
        serde_json::to_string(self).expect("a trajectory always serialises")
    }
}

impl PersonSpec {
    /// Where the person is at time `t` of a trial, and which way they face: standing at
    /// the file's `x`, `y`, `yaw` before the first waypoint, then along their `path`
    /// linearly interpolated (yaw along the shorter arc), the last waypoint held
    /// afterwards. `None` without a position.
    pub fn at_time(&self, t: f64) -> Option<(Point2, Option<f64>)> {
        let start = (self.position()?, self.yaw);
        let Some(first) = self.path.first() else { return Some(start) };
        if t < first.t {
            return Some(start);
        }
        for pair in self.path.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            if t <= b.t {
                let s = if b.t > a.t { ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0) } else { 1.0 };
                let p = Point2::new(a.x + (b.x - a.x) * s, a.y + (b.y - a.y) * s);
                return Some((p, Some(normalize_angle(a.yaw + angle_diff(b.yaw, a.yaw) * s))));
            }
        }
        let last = self.path.last()?;
        Some((Point2::new(last.x, last.y), Some(last.yaw)))
    }
}

impl Scene {
    /// True when someone carries a `path`.
    pub fn has_motion(&self) -> bool {
        self.people.iter().any(|p| !p.path.is_empty())
    }

    /// The scene as it is at time `t` of a trial: everyone where their `path` puts them,
    /// paths dropped, and `truth_final` as the truth when `end` is set.
    pub fn at_time(&self, t: f64, end: bool) -> Scene {
        let mut s = self.clone();
        for p in &mut s.people {
            if let Some((pos, yaw)) = p.at_time(t) {
                p.x = Some(pos.x);
                p.y = Some(pos.y);
                p.yaw = yaw;
            }
            p.path.clear();
        }
        if end && let Some(t) = &self.truth_final {
            s.truth = Some(t.clone());
        }
        s.truth_final = None;
        s
    }

    /// The truth at the end of a trial: `truth_final`, else `truth`.
    pub fn final_truth(&self) -> Option<&Truth> {
        self.truth_final.as_ref().or(self.truth.as_ref())
    }
}
