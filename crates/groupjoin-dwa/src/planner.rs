//! One planning cycle: the dynamic window, the rollouts, the hard rules, the critics,
//! and the near-goal mode that latches the position with hysteresis and then turns in
//! place to the goal heading, so that the robot does not oscillate at the goal (Nav2
//! users' most frequent complaint about DWB).

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::angle_diff;

use crate::config::DwaConfig;
use crate::critics::{Critic, CriticContext, default_critics};
use crate::error::{DwaError, Result};
use crate::path::GlobalPath;
use crate::rollout::Rollout;
use crate::window::{DynamicWindow, admissible};
use crate::world::{Agent, LocalWorld, personal_space};

/// Around the goal the keep-outs are not enforced: a joining pose lies beside the group.
const GOAL_FREE: f64 = 0.3;

/// The robot's pose and current velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// Pose in the world frame.
    pub pose: Pose2,
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
}

impl RobotState {
    /// At rest at `pose`.
    pub fn at_rest(pose: Pose2) -> Self {
        Self { pose, v: 0.0, w: 0.0 }
    }
}

/// What the planner is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Driving towards the goal position.
    Approach,
    /// Position latched; turning in place to the goal heading.
    Rotate,
    /// At the goal, at rest: the stop rule holds.
    Arrived,
    /// No admissible command: braking.
    Blocked,
}

/// The command of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
    /// The mode that chose it.
    pub mode: Mode,
    /// The winning rollout's total cost (approach mode).
    pub cost: Option<f64>,
    /// How many rollouts passed the hard rules.
    pub admissible: usize,
}

/// A DWA local planner with DWB-style critics.
#[derive(Debug)]
pub struct Planner {
    config: DwaConfig,
    critics: Vec<(f64, Box<dyn Critic>)>,
    latched: bool,
    goal: Option<Pose2>,
    path: Option<GlobalPath>,
    previous: Option<(f64, f64)>,
    rollout: Rollout,
}

impl Planner {
    /// A planner with `config`'s critics.
    ///
    /// # Errors
    /// [`DwaError::Config`] naming an invalid field.
    pub fn new(config: DwaConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            critics: default_critics(&config),
            config,
            latched: false,
            goal: None,
            path: None,
            previous: None,
            rollout: Rollout::default(),
        })
    }

    /// With one more critic.
    pub fn with_critic(mut self, scale: f64, critic: Box<dyn Critic>) -> Self {
        self.critics.push((scale, critic));
        self
    }

    /// The parameters.
    pub fn config(&self) -> &DwaConfig {
        &self.config
    }

    /// The critics' names, in evaluation order.
    pub fn critic_names(&self) -> Vec<&'static str> {
        self.critics.iter().map(|(_, c)| c.name()).collect()
    }

    /// True while the goal position is latched (turning in place or arrived).
    pub fn is_latched(&self) -> bool {
        self.latched
    }

    /// The path being followed.
    pub fn path(&self) -> Option<&GlobalPath> {
        self.path.as_ref()
    }

    /// Searches a new path from `start` to the current or given goal through `world`
    /// (call it when people have moved; [`Planner::plan`] does on a new goal).
    ///
    /// # Errors
    /// As [`GlobalPath::plan`].
    pub fn replan(&mut self, world: &LocalWorld, state: &RobotState, goal: &Pose2) -> Result<()> {
        self.path = Some(GlobalPath::plan(world, state.pose.position(), goal.position(), &self.config)?);
        Ok(())
    }

    /// Forgets the latch, the path and the previous command.
    pub fn reset(&mut self) {
        self.latched = false;
        self.goal = None;
        self.path = None;
        self.previous = None;
    }

    /// One cycle: the command to apply for the next control period.
    ///
    /// # Errors
    /// [`DwaError::Input`] for a non-finite state, goal or person.
    pub fn plan(&mut self, state: &RobotState, goal: &Pose2, world: &LocalWorld) -> Result<Command> {
        check_inputs(state, goal, world)?;
        let c = self.config;
        let moved = self.goal.is_none_or(|g| (g.position() - goal.position()).norm() > c.xy_tolerance);
        if moved || self.path.is_none() {
            self.latched = false;
            self.replan(world, state, goal)?;
        }
        self.goal = Some(*goal);
        let dist = (state.pose.position() - goal.position()).norm();
        if self.latched && dist > c.xy_tolerance * c.unlatch_factor {
            self.latched = false;
        } else if !self.latched && dist <= c.xy_tolerance {
            self.latched = true;
        }
        let mut window = DynamicWindow::new(&c.limits, state.v, state.w, c.control_period);
        let command = if self.latched {
            self.rotate(state, goal, &window)
        } else {
            // V_a for the goal itself: never faster than what can stop at it.
            window.cap_v(admissible_speed(dist, c.limits.dec_v));
            self.approach(state, goal, world, &window)
        };
        self.previous = Some((command.v, command.w));
        Ok(command)
    }

    fn rotate(&self, state: &RobotState, goal: &Pose2, window: &DynamicWindow) -> Command {
        let c = &self.config;
        let err = angle_diff(goal.yaw, state.pose.yaw);
        let at_rest = state.v.abs() < c.rest_v && state.w.abs() < c.rest_w;
        if err.abs() <= c.yaw_tolerance {
            let (v, w) = window.clamp(0.0, 0.0);
            let mode = if at_rest { Mode::Arrived } else { Mode::Rotate };
            return Command { v, w, mode, cost: None, admissible: 1 };
        }
        // The fastest turn that can still stop at the heading: no overshoot, no dither.
        let speed = c.limits.max_w.min((2.0 * c.limits.acc_w * err.abs()).sqrt()).min(err.abs() / c.control_period);
        let (v, w) = window.clamp(0.0, speed.copysign(err));
        Command { v, w, mode: Mode::Rotate, cost: None, admissible: 1 }
    }

    fn approach(&mut self, state: &RobotState, goal: &Pose2, world: &LocalWorld, window: &DynamicWindow) -> Command {
        let c = self.config;
        let reach = c.limits.max_v.max(-c.limits.min_v) * c.sim_time + c.robot_radius + 3.0 * c.personal_front;
        let start = state.pose.position();
        let people: Vec<Agent> = world
            .people
            .iter()
            .filter(|a| (a.position - start).norm() < reach + a.velocity.norm() * c.sim_time)
            .copied()
            .collect();
        let goal_personal = if c.people_aware {
            let g = goal.position();
            people.iter().map(|a| personal_space(a, &g, 0.0, c.personal_front, c.personal_side)).sum()
        } else {
            0.0
        };
        let Some(path) = self.path.as_ref() else {
            return brake(window, 0);
        };
        let ctx = CriticContext {
            state,
            goal,
            path,
            world,
            people: &people,
            config: &self.config,
            previous: self.previous,
            goal_personal,
        };
        let mut best: Option<(f64, f64, f64)> = None;
        let mut count = 0;
        let mut rollout = std::mem::take(&mut self.rollout);
        for (v, w) in window.samples(c.samples_v, c.samples_w) {
            rollout.refill(&state.pose, v, w, c.sim_time, c.granularity, c.angular_granularity);
            if !screen(&mut rollout, &ctx) {
                continue;
            }
            let Some(total) = score(&self.critics, &rollout, &ctx) else { continue };
            count += 1;
            if best.is_none_or(|(b, _, _)| total < b) {
                best = Some((total, v, w));
            }
        }
        self.rollout = rollout;
        match best {
            Some((cost, v, w)) => Command { v, w, mode: Mode::Approach, cost: Some(cost), admissible: count },
            None => brake(window, 0),
        }
    }
}

fn admissible_speed(distance: f64, dec: f64) -> f64 {
    (2.0 * dec * distance).sqrt()
}

fn brake(window: &DynamicWindow, admissible: usize) -> Command {
    let (v, w) = window.clamp(0.0, 0.0);
    Command { v, w, mode: Mode::Blocked, cost: None, admissible }
}

fn score(critics: &[(f64, Box<dyn Critic>)], rollout: &Rollout, ctx: &CriticContext<'_>) -> Option<f64> {
    let mut total = 0.0;
    for (scale, critic) in critics {
        total += scale * critic.cost(rollout, ctx)?;
    }
    Some(total)
}

/// The hard rules. People: a rollout that brings the footprint within the margin of
/// anyone's predicted position is rejected, unless the robot already is that close and
/// the rollout brings it neither closer nor within the floor. Keep-outs: no pose may enter one (or go deeper
/// when starting inside), except next to the goal. Obstacles: Fox's admissibility; the
/// rollout is cut at the first contact and kept only if the robot can brake before it.
fn screen(r: &mut Rollout, ctx: &CriticContext<'_>) -> bool {
    let c = ctx.config;
    let start = ctx.state.pose.position();
    let limit = c.robot_radius + c.person_margin;
    let floor = c.robot_radius + c.person_floor;
    let goal = ctx.goal.position();
    let start_keepout = ctx.world.keepout_depth(&start);
    let start_clear = ctx.world.clearance(&start);
    for (k, pose) in r.poses.iter().enumerate() {
        let p = pose.position();
        let t = r.time(k);
        // DWB sees people as obstacles where they are; the people-aware planner predicts.
        let t_pred = if c.people_aware { t } else { 0.0 };
        for a in ctx.people {
            // Where they are and where they are predicted to be: a velocity misread from
            // noise must not open a way through someone standing still.
            let d = (p - a.position).norm().min((p - a.at(t_pred)).norm());
            if d < limit && (d < floor || d < (start - a.position).norm() - 1e-9) {
                return false;
            }
        }
        if c.people_aware && (p - goal).norm() > GOAL_FREE {
            let depth = ctx.world.keepout_depth(&p);
            if depth > 0.0 && depth > start_keepout - 1e-9 {
                return false;
            }
        }
        let clear = ctx.world.clearance(&p);
        if clear < c.robot_radius && clear < start_clear - 1e-9 {
            let free = r.v.abs() * r.dt * k as f64;
            if !admissible(r.v, free, c.limits.dec_v) || k == 0 {
                return false;
            }
            r.poses.truncate(k);
            return true;
        }
    }
    true
}

fn check_inputs(state: &RobotState, goal: &Pose2, world: &LocalWorld) -> Result<()> {
    let bad = |field: String, value: f64| Err(DwaError::Input { field, value });
    for (field, v) in [
        ("state.pose.x", state.pose.x),
        ("state.pose.y", state.pose.y),
        ("state.pose.yaw", state.pose.yaw),
        ("state.v", state.v),
        ("state.w", state.w),
        ("goal.x", goal.x),
        ("goal.y", goal.y),
        ("goal.yaw", goal.yaw),
    ] {
        if !v.is_finite() {
            return bad(field.to_owned(), v);
        }
    }
    for (i, a) in world.people.iter().enumerate() {
        for (name, v) in [
            ("position.x", a.position.x),
            ("position.y", a.position.y),
            ("velocity.x", a.velocity.x),
            ("velocity.y", a.velocity.y),
        ] {
            if !v.is_finite() {
                return bad(format!("people[{i}].{name}"), v);
            }
        }
    }
    Ok(())
}
