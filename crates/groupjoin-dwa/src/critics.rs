//! DWB-style critics behind one small trait, each summed as scale x cost, and the
//! people-aware critic DWB lacks. Hard rules (collision with a person, entering a
//! keep-out, obstacle admissibility) are not critics: the planner applies them before
//! any critic runs, so that no weight can trade safety for progress.

use std::fmt::Debug;

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::{Point2, angle_diff};

use crate::config::DwaConfig;
use crate::path::GlobalPath;
use crate::planner::RobotState;
use crate::rollout::Rollout;
use crate::world::{Agent, LocalWorld, personal_space};

/// What every critic may read in one planning cycle.
#[derive(Debug, Clone, Copy)]
pub struct CriticContext<'a> {
    /// The robot now.
    pub state: &'a RobotState,
    /// The goal pose.
    pub goal: &'a Pose2,
    /// The path being followed.
    pub path: &'a GlobalPath,
    /// Obstacles, people, keep-outs.
    pub world: &'a LocalWorld,
    /// The people near enough to matter in this cycle (a subset of `world.people`).
    pub people: &'a [Agent],
    /// The planner's parameters.
    pub config: &'a DwaConfig,
    /// The command chosen in the previous cycle.
    pub previous: Option<(f64, f64)>,
    /// Everyone's personal-space cost at the goal: the part of it the goal itself
    /// requires is not charged (a joining pose lies close to people by design).
    pub goal_personal: f64,
}

/// One term of the objective.
pub trait Critic: Debug + Send + Sync {
    /// The critic's name (DWB's where it has one).
    fn name(&self) -> &'static str;
    /// The cost of `rollout`, `>= 0`; `None` rejects it.
    fn cost(&self, rollout: &Rollout, ctx: &CriticContext<'_>) -> Option<f64>;
}

/// Obstacle proximity along the rollout (BaseObstacle and ObstacleFootprint for a disc
/// footprint): 0 beyond the inflation distance, rising to 1 at contact.
#[derive(Debug, Clone, Copy, Default)]
pub struct ObstacleCritic;

impl Critic for ObstacleCritic {
    fn name(&self) -> &'static str {
        "BaseObstacle"
    }
    fn cost(&self, r: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
        let c = ctx.config;
        let worst = r.poses.iter().map(|p| ctx.world.clearance(&p.position())).fold(f64::INFINITY, f64::min);
        Some((1.0 - (worst - c.robot_radius) / c.inflation).clamp(0.0, 1.0))
    }
}

/// Navigation distance from the rollout's end to the goal (GoalDist).
#[derive(Debug, Clone, Copy, Default)]
pub struct GoalDistCritic;

impl Critic for GoalDistCritic {
    fn name(&self) -> &'static str {
        "GoalDist"
    }
    fn cost(&self, r: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
        let end = r.end()?;
        Some(ctx.path.distance_to_goal(&end.position()))
    }
}

/// Distance of the rollout's end from the path (PathDist).
#[derive(Debug, Clone, Copy, Default)]
pub struct PathDistCritic;

impl Critic for PathDistCritic {
    fn name(&self) -> &'static str {
        "PathDist"
    }
    fn cost(&self, r: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
        let end = r.end()?;
        Some(ctx.path.nearest(&end.position()).1)
    }
}

/// Heading at the rollout's end against the direction of the path half a metre ahead,
/// in units of pi (PathAlign / GoalAlign). Off within a metre of the goal, where the
/// near-goal mode turns to the goal's own heading.
#[derive(Debug, Clone, Copy, Default)]
pub struct PathAlignCritic;

impl Critic for PathAlignCritic {
    fn name(&self) -> &'static str {
        "PathAlign"
    }
    fn cost(&self, r: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
        let end = r.end()?;
        let p = end.position();
        if (p - ctx.goal.position()).norm() < 1.0 {
            return Some(0.0);
        }
        let (i, _) = ctx.path.nearest(&p);
        let target: Point2 = ctx.path.ahead(i, 0.5);
        let d = target - p;
        if d.norm() < 1e-6 {
            return Some(0.0);
        }
        Some(angle_diff(d.y.atan2(d.x), end.yaw).abs() / std::f64::consts::PI)
    }
}

/// Reversing the turn or drive direction chosen in the previous cycle (Oscillation).
#[derive(Debug, Clone, Copy, Default)]
pub struct OscillationCritic;

impl Critic for OscillationCritic {
    fn name(&self) -> &'static str {
        "Oscillation"
    }
    fn cost(&self, r: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
        let Some((pv, pw)) = ctx.previous else { return Some(0.0) };
        let flip = |a: f64, b: f64, eps: f64| a.abs() > eps && b.abs() > eps && a.signum() != b.signum();
        Some(f64::from(u8::from(flip(pv, r.v, 0.02)) + u8::from(flip(pw, r.w, 0.1))))
    }
}

/// Driving backwards (PreferForward).
#[derive(Debug, Clone, Copy, Default)]
pub struct PreferForwardCritic;

impl Critic for PreferForwardCritic {
    fn name(&self) -> &'static str {
        "PreferForward"
    }
    fn cost(&self, r: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
        Some((-r.v).max(0.0) / ctx.config.limits.max_v)
    }
}

/// Turning fast (Twirling).
#[derive(Debug, Clone, Copy, Default)]
pub struct TwirlingCritic;

impl Critic for TwirlingCritic {
    fn name(&self) -> &'static str {
        "Twirling"
    }
    fn cost(&self, r: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
        Some(r.w.abs() / ctx.config.limits.max_w)
    }
}

/// The people-aware term: the worst intrusion into anyone's predicted asymmetric
/// personal space along the rollout, beyond what the goal itself requires.
#[derive(Debug, Clone, Copy, Default)]
pub struct PersonalSpaceCritic;

impl Critic for PersonalSpaceCritic {
    fn name(&self) -> &'static str {
        "PersonalSpace"
    }
    fn cost(&self, r: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
        let c = ctx.config;
        let mut worst = 0.0_f64;
        for (k, pose) in r.poses.iter().enumerate() {
            let t = r.time(k);
            let p = pose.position();
            let g: f64 = ctx.people.iter().map(|a| personal_space(a, &p, t, c.personal_front, c.personal_side)).sum();
            worst = worst.max(g - ctx.goal_personal);
        }
        Some(worst.max(0.0))
    }
}

/// The critics of a configuration with their scales: DWB's set, plus the personal-space
/// critic when the configuration is people-aware. Zero-scaled critics are left out.
pub fn default_critics(config: &DwaConfig) -> Vec<(f64, Box<dyn Critic>)> {
    let s = &config.scales;
    let mut out: Vec<(f64, Box<dyn Critic>)> = vec![
        (s.obstacle, Box::new(ObstacleCritic)),
        (s.goal_dist, Box::new(GoalDistCritic)),
        (s.path_dist, Box::new(PathDistCritic)),
        (s.path_align, Box::new(PathAlignCritic)),
        (s.oscillation, Box::new(OscillationCritic)),
        (s.prefer_forward, Box::new(PreferForwardCritic)),
        (s.twirling, Box::new(TwirlingCritic)),
    ];
    if config.people_aware {
        out.push((s.personal_space, Box::new(PersonalSpaceCritic)));
    }
    out.retain(|(scale, _)| *scale > 0.0);
    out
}
