//! The planner's parameters, validated, with defaults after Nav2's DWB reference
//! configuration (20 x 20 velocity samples, a 1.7 s horizon, 0.05 m steps) and the
//! joining task's tighter goal tolerances.

use crate::error::{DwaError, Result};

/// The robot's velocity and acceleration limits (unicycle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Fastest forward speed, m/s (default `0.6`, a walking-pace wheelchair or guide robot).
    pub max_v: f64,
    /// Fastest backward speed as a non-positive number, m/s (default `-0.1`).
    pub min_v: f64,
    /// Fastest turn rate, rad/s (default `1.5`).
    pub max_w: f64,
    /// Linear acceleration, m/s² (default `1.0`).
    pub acc_v: f64,
    /// Linear braking deceleration used for admissibility, m/s² (default `1.0`).
    pub dec_v: f64,
    /// Angular acceleration, rad/s² (default `3.0`).
    pub acc_w: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self { max_v: 0.6, min_v: -0.1, max_w: 1.5, acc_v: 1.0, dec_v: 1.0, acc_w: 3.0 }
    }
}

/// The weight of each critic; `0` switches a critic off (a weight of a hard rule only
/// scales its soft part).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticScales {
    /// Obstacle clearance along the rollout (DWB BaseObstacle / ObstacleFootprint).
    pub obstacle: f64,
    /// Remaining navigation distance to the goal from the rollout's end (GoalDist).
    pub goal_dist: f64,
    /// Distance of the rollout's end from the global path (PathDist).
    pub path_dist: f64,
    /// Heading at the end against the path ahead (PathAlign / GoalAlign).
    pub path_align: f64,
    /// Reversing the turn direction just chosen (Oscillation).
    pub oscillation: f64,
    /// Driving backwards (PreferForward).
    pub prefer_forward: f64,
    /// Turning fast (Twirling).
    pub twirling: f64,
    /// Asymmetric personal space of every person, larger in front (people-aware).
    pub personal_space: f64,
}

impl Default for CriticScales {
    fn default() -> Self {
        Self {
            obstacle: 0.2,
            goal_dist: 3.0,
            path_dist: 1.0,
            path_align: 0.4,
            oscillation: 0.5,
            prefer_forward: 2.0,
            twirling: 0.05,
            personal_space: 2.0,
        }
    }
}

/// Everything that shapes the planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwaConfig {
    /// Velocity and acceleration limits.
    pub limits: Limits,
    /// Linear velocity samples across the dynamic window (default `20`).
    pub samples_v: usize,
    /// Angular velocity samples across the dynamic window (default `20`).
    pub samples_w: usize,
    /// Rollout horizon, s (default `1.7`).
    pub sim_time: f64,
    /// Largest translation between two rollout poses, m (default `0.05`).
    pub granularity: f64,
    /// Largest rotation between two rollout poses, rad (default `0.1`).
    pub angular_granularity: f64,
    /// The control period: the dynamic window spans what is reachable within it, s
    /// (default `0.1`).
    pub control_period: f64,
    /// Position tolerance at which the goal position is latched, m (default `0.08`).
    /// Tighter than DWB's 0.25 m: a joining pose's valid band is often only tens of
    /// centimetres deep.
    pub xy_tolerance: f64,
    /// The latch is released only beyond `xy_tolerance * unlatch_factor` (default `3`).
    pub unlatch_factor: f64,
    /// Heading tolerance of the stop rule, rad (default `0.1`).
    pub yaw_tolerance: f64,
    /// Speed under which the robot counts as at rest, m/s (default `0.02`).
    pub rest_v: f64,
    /// Turn rate under which the robot counts as at rest, rad/s (default `0.05`).
    pub rest_w: f64,
    /// The robot's footprint radius, m (default `0.3`).
    pub robot_radius: f64,
    /// A rollout whose footprint comes within this of a person's centre, beyond the
    /// footprint, is rejected, m (default `0.2`: the metrics' collision distance is the
    /// radius + 0.1, and a tracker's positions are a few centimetres off).
    pub person_margin: f64,
    /// Even a robot already inside `person_margin` never moves its footprint closer than
    /// this to a person's centre, m (default `0.15`): "no closer than now" alone lets
    /// perception noise ratchet the robot in, frame after frame.
    pub person_floor: f64,
    /// Personal space in front of a person, the Gaussian's sigma, m (default `0.9`).
    pub personal_front: f64,
    /// Personal space behind and beside a person, m (default `0.45`).
    pub personal_side: f64,
    /// Clearance to obstacles beyond the footprint under which the obstacle critic
    /// charges, m (default `0.4`).
    pub inflation: f64,
    /// Cell size of the global path's grid, m (default `0.1`).
    pub path_resolution: f64,
    /// The most cells of the global path's grid (default `250_000`).
    pub path_cell_budget: usize,
    /// People's motion is predicted and the personal-space critic and keep-outs apply
    /// (default `true`); `false` is DWB's critics alone, people as obstacles where they
    /// stand.
    pub people_aware: bool,
    /// Critic weights.
    pub scales: CriticScales,
}

impl Default for DwaConfig {
    fn default() -> Self {
        Self {
            limits: Limits::default(),
            samples_v: 20,
            samples_w: 20,
            sim_time: 1.7,
            granularity: 0.05,
            angular_granularity: 0.1,
            control_period: 0.1,
            xy_tolerance: 0.08,
            unlatch_factor: 3.0,
            yaw_tolerance: 0.1,
            rest_v: 0.02,
            rest_w: 0.05,
            robot_radius: 0.3,
            person_margin: 0.2,
            person_floor: 0.15,
            personal_front: 0.9,
            personal_side: 0.45,
            inflation: 0.4,
            path_resolution: 0.1,
            path_cell_budget: 250_000,
            people_aware: true,
            scales: CriticScales::default(),
        }
    }
}

fn check(field: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<()> {
    if ok && value.is_finite() { Ok(()) } else { Err(DwaError::Config { field, value, reason }) }
}

impl DwaConfig {
    /// DWB's critics only: people are obstacles where they stand now (no prediction),
    /// with no personal space and no formation keep-outs. The baseline the people-aware
    /// planner is compared with.
    pub fn dwb_only(mut self) -> Self {
        self.people_aware = false;
        self
    }

    /// Checks every field; the first invalid one is named.
    ///
    /// # Errors
    /// [`DwaError::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let l = &self.limits;
        check("limits.max_v", l.max_v, l.max_v > 0.0, "must be > 0")?;
        check("limits.min_v", l.min_v, l.min_v <= 0.0, "must be <= 0")?;
        check("limits.max_w", l.max_w, l.max_w > 0.0, "must be > 0")?;
        check("limits.acc_v", l.acc_v, l.acc_v > 0.0, "must be > 0")?;
        check("limits.dec_v", l.dec_v, l.dec_v > 0.0, "must be > 0")?;
        check("limits.acc_w", l.acc_w, l.acc_w > 0.0, "must be > 0")?;
        let samples = |n: usize| (2..=200).contains(&n);
        check("samples_v", self.samples_v as f64, samples(self.samples_v), "must be 2..=200")?;
        check("samples_w", self.samples_w as f64, samples(self.samples_w), "must be 2..=200")?;
        check("sim_time", self.sim_time, self.sim_time > 0.0 && self.sim_time <= 10.0, "must be in (0, 10] s")?;
        check("granularity", self.granularity, self.granularity >= 0.005, "must be >= 0.005 m")?;
        check("angular_granularity", self.angular_granularity, self.angular_granularity >= 0.005, "must be >= 0.005")?;
        check("control_period", self.control_period, self.control_period > 0.0, "must be > 0")?;
        check("xy_tolerance", self.xy_tolerance, self.xy_tolerance > 0.0, "must be > 0")?;
        check("unlatch_factor", self.unlatch_factor, self.unlatch_factor >= 1.0, "must be >= 1")?;
        check("yaw_tolerance", self.yaw_tolerance, self.yaw_tolerance > 0.0, "must be > 0")?;
        check("rest_v", self.rest_v, self.rest_v > 0.0, "must be > 0")?;
        check("rest_w", self.rest_w, self.rest_w > 0.0, "must be > 0")?;
        check("robot_radius", self.robot_radius, self.robot_radius > 0.0, "must be > 0")?;
        check("person_margin", self.person_margin, self.person_margin >= 0.0, "must be >= 0")?;
        let floor = self.person_floor;
        check("person_floor", floor, floor >= 0.0 && floor <= self.person_margin, "must be in [0, person_margin]")?;
        check("personal_front", self.personal_front, self.personal_front > 0.0, "must be > 0")?;
        check("personal_side", self.personal_side, self.personal_side > 0.0, "must be > 0")?;
        check("inflation", self.inflation, self.inflation > 0.0, "must be > 0")?;
        check("path_resolution", self.path_resolution, self.path_resolution >= 0.01, "must be >= 0.01 m")?;
        let budget = self.path_cell_budget as f64;
        check("path_cell_budget", budget, self.path_cell_budget >= 100, "must be >= 100")?;
        let s = &self.scales;
        for (field, v) in [
            ("scales.obstacle", s.obstacle),
            ("scales.goal_dist", s.goal_dist),
            ("scales.path_dist", s.path_dist),
            ("scales.path_align", s.path_align),
            ("scales.oscillation", s.oscillation),
            ("scales.prefer_forward", s.prefer_forward),
            ("scales.twirling", s.twirling),
            ("scales.personal_space", s.personal_space),
        ] {
            check(field, v, v >= 0.0, "must be >= 0")?;
        }
        Ok(())
    }
}
