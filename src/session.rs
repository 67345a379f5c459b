//! The paper's online rule (its section "Navigation": goal updates while the group
//! changes), as a session that takes time-stamped observations and gives the current
//! goal and velocity commands:
//!
//! - the current goal is kept while the grounded membership is unchanged and it lies
//!   within 0.4 m of any of the top-5 new candidate poses; otherwise the new
//!   lowest-energy pose is taken (reason `drift`);
//! - a change of membership is adopted only once it has persisted for 3 consecutive
//!   frames (reason `membership`);
//! - the instruction's encoding is cached by the pipeline, so only the first frame pays
//!   for the text encoder.
//!
//! Between observations the session tracks people (positions from any tracker, the
//! velocity estimated from consecutive frames) and drives the [`groupjoin_dwa`]
//! planner: the grounded group's o-space and queue gaps become keep-outs.

use std::collections::{HashMap, VecDeque};

use groupjoin_dwa::{Agent, Command, DwaConfig, Keepout, LocalWorld, Planner, RobotState};
use groupjoin_geometry::math::{Point2, Vector2};
use groupjoin_geometry::{Obstacle, Person, PersonId, Pose2};
use groupjoin_social::Topology;
use groupjoin_social::group::{centroid, mean_radius};
use groupjoin_social::rules::O_SPACE_FACTOR;

use crate::answer::{JoinGoal, JoinOptions};
use crate::error::{JoinError, ObservationProblem, Result};
use crate::observation::{Detection, Observation};
use crate::pipeline::Pipeline;

/// The parameters of the online rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SessionConfig {
    /// A goal within this of any top candidate is kept, m (default `0.4`).
    pub keep_radius: f64,
    /// How many of the new lowest-energy poses count as candidates (default `5`).
    pub top_k: usize,
    /// Our addition to the paper's rule: the goal is also kept while the new map's
    /// energy there is within this of its lowest energy (default `0.1`). Without it the
    /// goal hops between equally good gaps of an audience's back row as perception noise
    /// reorders the modes, and the robot never arrives. A negative value applies the
    /// paper's rule alone.
    pub keep_energy: f32,
    /// Frames a membership change must persist before it is adopted (default `3`).
    pub persistence: usize,
    /// `false` keeps the first goal for good (the fixed-goal baseline; default `true`).
    pub online: bool,
    /// Goal switches kept in the log; older ones are dropped but still counted
    /// (default `1000`).
    pub switch_log: usize,
    /// A track not seen for this long is forgotten, s (default `2`).
    pub forget_after: f64,
    /// The span of frames a velocity is estimated over, s (default `0.6`).
    pub velocity_window: f64,
    /// Speeds under this are read as standing still, m/s (default `0.25`).
    pub velocity_deadband: f64,
    /// Side of the square of precomputed obstacle clearance around the first
    /// observation, m (default `30`).
    pub clearance_window: f64,
    /// The planner drives to the goal moved up to `goal_shift` away from anyone tracked
    /// closer than this, m (default `0.5`): a goal 0.4 m from a person as perceived can
    /// be closer in truth.
    pub goal_clearance: f64,
    /// The most the goal is moved for `goal_clearance`, m (default `0.15`).
    pub goal_shift: f64,
}

impl Default for SessionConfig {
    fn default() -> Self {
        Self {
            keep_radius: 0.4,
            top_k: 5,
            keep_energy: 0.1,
            persistence: 3,
            online: true,
            switch_log: 1000,
            forget_after: 2.0,
            velocity_window: 0.6,
            velocity_deadband: 0.25,
            clearance_window: 30.0,
            goal_clearance: 0.5,
            goal_shift: 0.15,
        }
    }
}

/// Why the goal changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SwitchReason {
    /// The first goal.
    Initial,
    /// A new membership persisted.
    Membership,
    /// Same members, but the goal is no longer near any good candidate.
    Drift,
    /// Set by the caller ([`JoinSession::set_goal`]).
    Manual,
}

impl SwitchReason {
    /// The name the trajectory format writes.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Initial => "initial",
            Self::Membership => "membership",
            Self::Drift => "drift",
            Self::Manual => "manual",
        }
    }
}

/// One goal switch.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalSwitch {
    /// When, s (the observation's time stamp).
    pub t: f64,
    /// The new goal.
    pub goal: Pose2,
    /// Why.
    pub reason: SwitchReason,
    /// The membership it serves.
    pub group: Vec<PersonId>,
}

/// Frames a track keeps for its estimates.
const TRACK_FRAMES: usize = 8;

#[derive(Debug, Clone)]
struct Track {
    history: VecDeque<(f64, Point2)>,
    yaw: Option<f64>,
    seen: f64,
}

impl Track {
    /// The velocity over the frames of the last `window` seconds, zero under `deadband`:
    /// a tracker's few centimetres of noise between frames 0.1 s apart would otherwise
    /// read as walking at half a metre per second.
    fn velocity(&self, window: f64, deadband: f64) -> Vector2 {
        let Some(&(t1, p1)) = self.history.back() else { return Vector2::zeros() };
        let Some(&(t0, p0)) = self.history.iter().find(|(t, _)| t1 - t <= window) else { return Vector2::zeros() };
        if t1 - t0 < 0.5 * window {
            return Vector2::zeros();
        }
        let v = (p1 - p0) / (t1 - t0);
        if v.norm() < deadband { Vector2::zeros() } else { v }
    }

    /// The latest position, averaged over every frame held when standing still: with
    /// the tracker's noise at face value, "no closer than now" lets the robot random-walk
    /// into a person whose perceived position jitters.
    fn position(&self, moving: bool) -> Point2 {
        let recent: Vec<Point2> =
            self.history.iter().rev().take(if moving { 1 } else { TRACK_FRAMES }).map(|h| h.1).collect();
        centroid(&recent)
    }
}

/// A robot joining one group over time.
#[derive(Debug)]
pub struct JoinSession<'p> {
    pipeline: PipelineRef<'p>,
    instruction: String,
    config: SessionConfig,
    options: JoinOptions,
    known_group: Option<Vec<PersonId>>,
    rule: OnlineRule,
    topology: Option<Topology>,
    goal: Option<Pose2>,
    switches: VecDeque<GoalSwitch>,
    switch_count: usize,
    last: Option<JoinGoal>,
    tracks: HashMap<PersonId, Track>,
    planner: Planner,
    world: Option<LocalWorld>,
    robot_radius: f64,
}

/// The session's pipeline: borrowed, or shared by reference counting (for callers that
/// cannot hold a borrow, such as the Python bindings).
#[derive(Debug, Clone)]
enum PipelineRef<'p> {
    Borrowed(&'p Pipeline),
    Shared(std::sync::Arc<Pipeline>),
}

impl std::ops::Deref for PipelineRef<'_> {
    type Target = Pipeline;
    fn deref(&self) -> &Pipeline {
        match self {
            Self::Borrowed(p) => p,
            Self::Shared(p) => p,
        }
    }
}

impl JoinSession<'static> {
    /// A session that shares ownership of its pipeline, with these parameters.
    ///
    /// # Errors
    /// As [`JoinSession::with_config`].
    pub fn shared(
        pipeline: std::sync::Arc<Pipeline>,
        instruction: impl Into<String>,
        config: SessionConfig,
        planner: DwaConfig,
    ) -> Result<Self> {
        Self::build(PipelineRef::Shared(pipeline), instruction.into(), config, planner)
    }
}

impl<'p> JoinSession<'p> {
    /// A session for `instruction`, with the default online rule and planner.
    ///
    /// # Errors
    /// [`JoinError::Observation`] for a blank instruction.
    pub fn new(pipeline: &'p Pipeline, instruction: impl Into<String>) -> Result<Self> {
        Self::with_config(pipeline, instruction, SessionConfig::default(), DwaConfig::default())
    }

    /// A session with these parameters.
    ///
    /// # Errors
    /// [`JoinError::Observation`] for a blank instruction or an invalid session
    /// parameter, [`JoinError::Planner`] for an invalid planner parameter.
    pub fn with_config(
        pipeline: &'p Pipeline,
        instruction: impl Into<String>,
        config: SessionConfig,
        planner: DwaConfig,
    ) -> Result<Self> {
        Self::build(PipelineRef::Borrowed(pipeline), instruction.into(), config, planner)
    }

    fn build(
        pipeline: PipelineRef<'p>,
        instruction: String,
        config: SessionConfig,
        planner: DwaConfig,
    ) -> Result<Self> {
        if instruction.trim().is_empty() {
            return Err(JoinError::observation("instruction", ObservationProblem::Blank));
        }
        check_config(&config)?;
        Ok(Self {
            pipeline,
            instruction,
            config,
            options: JoinOptions { modes: config.top_k.max(1), samples: 0, ..JoinOptions::default() },
            known_group: None,
            rule: OnlineRule::new(&config),
            topology: None,
            goal: None,
            switches: VecDeque::new(),
            switch_count: 0,
            last: None,
            tracks: HashMap::new(),
            robot_radius: planner.robot_radius,
            planner: Planner::new(planner)?,
            world: None,
        })
    }

    /// The members are known (the oracle-group entry point): no grounding, only the goal.
    /// Each frame uses the members in view; a frame with none of them fails.
    pub fn with_known_group(mut self, group: Vec<PersonId>) -> Self {
        self.known_group = Some(group);
        self
    }

    /// The current goal.
    pub fn goal(&self) -> Option<Pose2> {
        self.goal
    }

    /// The adopted membership.
    pub fn group(&self) -> &[PersonId] {
        self.rule.membership()
    }

    /// The adopted group's topology, when the ranker gave one.
    pub fn topology(&self) -> Option<Topology> {
        self.topology
    }

    /// The most recent goal switches, oldest first (at most `switch_log`).
    pub fn switches(&self) -> impl Iterator<Item = &GoalSwitch> {
        self.switches.iter()
    }

    /// Every goal switch so far, including those dropped from the log.
    pub fn switch_count(&self) -> usize {
        self.switch_count
    }

    /// The answer to the latest observation.
    pub fn last_answer(&self) -> Option<&JoinGoal> {
        self.last.as_ref()
    }

    /// People tracked now.
    pub fn tracked(&self) -> usize {
        self.tracks.len()
    }

    /// The planner.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// Runs the pipeline on an observation taken at time `t` (s) and applies the online
    /// rule. Returns the goal switch it caused, if any. The people are tracked too. A
    /// frame in which no group fits the instruction (no modes) keeps the current goal.
    ///
    /// # Errors
    /// The pipeline's errors; the session keeps its goal and membership.
    pub fn observe(&mut self, t: f64, observation: &Observation) -> Result<Option<GoalSwitch>> {
        if self.world.is_none() {
            self.world = Some(static_world(observation, self.config.clearance_window)?);
            self.robot_radius = observation.robot_radius;
        }
        if let Ok(people) = observation.place() {
            self.track(t, &people);
        }
        if !self.config.online && self.goal.is_some() {
            return Ok(None);
        }
        let answer = match &self.known_group {
            Some(group) => {
                // The known members in view (in their given order, a queue's line order):
                // one out of range or missed in this frame does not void the frame.
                let seen: Vec<PersonId> = observation.people.iter().map(Detection::id).collect();
                let group: Vec<PersonId> = group.iter().copied().filter(|id| seen.contains(id)).collect();
                self.pipeline.join_group(observation, &self.instruction, &group, &self.options)?
            }
            None => self.pipeline.join_goal_with(observation, &self.instruction, &self.options)?,
        };
        let switch = self.update(t, &answer);
        if let Some(s) = &switch {
            self.record(s.clone());
        }
        self.last = Some(answer);
        Ok(switch)
    }

    fn update(&mut self, t: f64, answer: &JoinGoal) -> Option<GoalSwitch> {
        let modes: Vec<Pose2> = answer.modes.iter().map(|m| m.pose).collect();
        let margin = self.config.keep_energy;
        let still_good = match (self.goal, answer.modes.first()) {
            (Some(goal), Some(best)) if margin >= 0.0 => {
                answer.map.energy_at(&goal.position()).is_some_and(|e| e <= best.energy + margin)
            }
            _ => false,
        };
        let switch = self.rule.update(t, &answer.group, &modes, still_good)?;
        if matches!(switch.reason, SwitchReason::Initial | SwitchReason::Membership) {
            self.topology = answer.topology.or(self.topology);
        }
        Some(switch)
    }

    fn record(&mut self, s: GoalSwitch) {
        self.goal = Some(s.goal);
        self.switch_count += 1;
        if self.switches.len() >= self.config.switch_log {
            self.switches.pop_front();
        }
        self.switches.push_back(s);
    }

    /// Replaces the goal (a caller's own rule, such as a baseline); recorded as a
    /// [`SwitchReason::Manual`] switch.
    pub fn set_goal(&mut self, t: f64, goal: Pose2) {
        let group = self.group().to_vec();
        self.rule.goal = Some(goal);
        self.record(GoalSwitch { t, goal, reason: SwitchReason::Manual, group });
    }

    /// Updates the people tracks from a tracker's frame at time `t` (s): positions as
    /// given, velocities over the last frames; a frame not newer than a track's latest
    /// is ignored for that track. Tracks not seen for `forget_after` are
    /// dropped, so memory stays bounded by the people recently in view.
    pub fn track(&mut self, t: f64, people: &[Person]) {
        for p in people {
            let entry = self.tracks.entry(p.id).or_insert(Track { history: VecDeque::new(), yaw: p.yaw, seen: t });
            // A frame older than what the track already holds (a grounding frame answered
            // after newer tracker frames) adds nothing.
            if entry.history.back().is_some_and(|(last, _)| *last >= t) {
                continue;
            }
            if entry.history.len() >= TRACK_FRAMES {
                entry.history.pop_front();
            }
            entry.history.push_back((t, p.position));
            entry.yaw = p.yaw.or(entry.yaw);
            entry.seen = t;
        }
        let horizon = self.config.forget_after;
        self.tracks.retain(|_, tr| t - tr.seen <= horizon);
    }

    /// The tracked people as the planner sees them.
    fn agents(&self) -> Vec<Agent> {
        let (window, deadband) = (self.config.velocity_window, self.config.velocity_deadband);
        let mut ids: Vec<&PersonId> = self.tracks.keys().collect();
        ids.sort_unstable();
        ids.into_iter()
            .map(|id| {
                let t = &self.tracks[id];
                let velocity = t.velocity(window, deadband);
                Agent { position: t.position(velocity.norm() > 0.0), velocity, yaw: t.yaw }
            })
            .collect()
    }

    /// The velocity command for the robot in `state`, towards the current goal, around
    /// the tracked people and the adopted group's keep-outs. `None` before the first goal.
    ///
    /// # Errors
    /// [`JoinError::Planner`] for a non-finite state.
    pub fn command(&mut self, state: &RobotState) -> Result<Option<Command>> {
        let Some(goal) = self.goal else { return Ok(None) };
        let people = self.agents();
        let keepouts = self.keepouts();
        let goal = self.clear_goal(goal, &people);
        let world = self.world.get_or_insert_with(|| LocalWorld::new(Vec::new()));
        world.people = people;
        world.keepouts = keepouts;
        let cmd = self.planner.plan(state, &goal, world)?;
        Ok(Some(cmd))
    }

    /// The goal moved away from anyone closer than `goal_clearance`, by at most
    /// `goal_shift` and never into an obstacle; unchanged when that is not enough.
    fn clear_goal(&self, goal: Pose2, people: &[Agent]) -> Pose2 {
        let (want, most) = (self.config.goal_clearance, self.config.goal_shift);
        let mut p = goal.position();
        for _ in 0..10 {
            let push: Vector2 = people
                .iter()
                .filter_map(|a| {
                    let d = p - a.position;
                    let n = d.norm();
                    (n < want && n > 1e-6).then(|| d / n * (want - n))
                })
                .sum();
            if push.norm() < 1e-4 {
                break;
            }
            p += push;
        }
        let shifted = (p - goal.position()).norm();
        let clear = people.iter().all(|a| (a.position - p).norm() >= want - 0.02);
        let free = self.world.as_ref().is_none_or(|w| w.clearance(&p) >= self.robot_radius);
        if shifted <= most && clear && free { Pose2::new(p.x, p.y, goal.yaw) } else { goal }
    }

    /// Searches the planner's path again (people have moved).
    ///
    /// # Errors
    /// [`JoinError::Planner`] for a non-finite state.
    pub fn replan(&mut self, state: &RobotState) -> Result<()> {
        let (Some(goal), Some(world)) = (self.goal, self.world.as_ref()) else { return Ok(()) };
        Ok(self.planner.replan(world, state, &goal)?)
    }

    /// The adopted group's o-space (a conversation) or the gaps between neighbours in
    /// line (a queue), from the tracked positions.
    fn keepouts(&self) -> Vec<Keepout> {
        let members: Vec<Point2> =
            self.group().iter().filter_map(|id| self.tracks.get(id)).map(|t| t.position(false)).collect();
        keepouts_of(self.topology, &members, self.robot_radius)
    }
}

/// The online update rule alone, without models: what [`JoinSession`] applies to each
/// answer. Feed it each frame's grounded members and its lowest-energy poses.
#[derive(Debug, Clone)]
pub struct OnlineRule {
    keep_radius: f64,
    top_k: usize,
    persistence: usize,
    membership: Option<Vec<PersonId>>,
    pending: Option<(Vec<PersonId>, usize)>,
    goal: Option<Pose2>,
}

impl OnlineRule {
    /// The rule with `config`'s radius, candidate count and persistence.
    pub fn new(config: &SessionConfig) -> Self {
        Self {
            keep_radius: config.keep_radius,
            top_k: config.top_k,
            persistence: config.persistence,
            membership: None,
            pending: None,
            goal: None,
        }
    }

    /// The adopted membership, sorted.
    pub fn membership(&self) -> &[PersonId] {
        self.membership.as_deref().unwrap_or(&[])
    }

    /// The current goal.
    pub fn goal(&self) -> Option<Pose2> {
        self.goal
    }

    /// One frame: `group` as grounded (any order) and `modes`, lowest energy first;
    /// `still_good` keeps the goal of an unchanged membership regardless of the modes
    /// (the session's energy margin). Returns the switch it makes, if any. A frame
    /// without modes changes nothing.
    pub fn update(&mut self, t: f64, group: &[PersonId], modes: &[Pose2], still_good: bool) -> Option<GoalSwitch> {
        let mut members = group.to_vec();
        members.sort_unstable();
        let best = *modes.first()?;
        let switch = |reason, group: Vec<PersonId>| Some(GoalSwitch { t, goal: best, reason, group });
        let decided = match (&self.membership, self.goal) {
            (None, _) | (_, None) => {
                self.membership = Some(members.clone());
                switch(SwitchReason::Initial, members)
            }
            (Some(current), Some(goal)) if *current == members => {
                self.pending = None;
                let near = still_good
                    || modes
                        .iter()
                        .take(self.top_k)
                        .any(|m| (m.position() - goal.position()).norm() <= self.keep_radius);
                if near { None } else { switch(SwitchReason::Drift, members) }
            }
            _ => {
                let count = match &self.pending {
                    Some((pending, n)) if *pending == members => n + 1,
                    _ => 1,
                };
                if count >= self.persistence {
                    self.pending = None;
                    self.membership = Some(members.clone());
                    switch(SwitchReason::Membership, members)
                } else {
                    self.pending = Some((members, count));
                    None
                }
            }
        };
        if let Some(s) = &decided {
            self.goal = Some(s.goal);
        }
        decided
    }
}

/// The keep-outs of a group: a conversation's o-space as a disc of
/// [`O_SPACE_FACTOR`] times the mean radius, a queue's gaps between neighbours in line
/// (ordered along the line's main axis) as segments kept `robot_radius` from.
pub fn keepouts_of(topology: Option<Topology>, members: &[Point2], robot_radius: f64) -> Vec<Keepout> {
    match topology {
        Some(Topology::Conversation) if members.len() >= 2 => {
            vec![Keepout::Disc { center: centroid(members), radius: O_SPACE_FACTOR * mean_radius(members) }]
        }
        Some(Topology::Queue) if members.len() >= 2 => {
            let c = centroid(members);
            let axis = principal_axis(members, &c);
            let mut sorted = members.to_vec();
            sorted.sort_by(|a, b| (a - c).dot(&axis).total_cmp(&(b - c).dot(&axis)));
            sorted.windows(2).map(|w| Keepout::Segment { a: w[0], b: w[1], clearance: robot_radius }).collect()
        }
        _ => Vec::new(),
    }
}

fn principal_axis(points: &[Point2], c: &Point2) -> Vector2 {
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = p - c;
        xx += d.x * d.x;
        xy += d.x * d.y;
        yy += d.y * d.y;
    }
    let angle = 0.5 * (2.0 * xy).atan2(xx - yy);
    Vector2::new(angle.cos(), angle.sin())
}

fn static_world(observation: &Observation, window: f64) -> Result<LocalWorld> {
    let obstacles: Vec<Obstacle> = observation.obstacles.clone();
    if obstacles.is_empty() {
        return Ok(LocalWorld::new(obstacles));
    }
    let centre = observation.robot.position();
    Ok(LocalWorld::new(obstacles).with_clearance_field(centre, window, 0.05)?)
}

fn check_config(c: &SessionConfig) -> Result<()> {
    let bad = |field: &'static str, value: f64, reason: &'static str| Err(JoinError::Config { field, value, reason });
    if !(c.keep_radius.is_finite() && c.keep_radius >= 0.0) {
        return bad("session.keep_radius", c.keep_radius, "must be a finite number >= 0");
    }
    if !c.keep_energy.is_finite() {
        return bad("session.keep_energy", f64::from(c.keep_energy), "must be finite");
    }
    if c.top_k == 0 {
        return bad("session.top_k", 0.0, "must be at least 1");
    }
    if c.persistence == 0 {
        return bad("session.persistence", 0.0, "must be at least 1");
    }
    if !(c.forget_after.is_finite() && c.forget_after > 0.0) {
        return bad("session.forget_after", c.forget_after, "must be > 0 s");
    }
    if !(c.velocity_window.is_finite() && c.velocity_window > 0.0) {
        return bad("session.velocity_window", c.velocity_window, "must be > 0 s");
    }
    if !(c.velocity_deadband.is_finite() && c.velocity_deadband >= 0.0) {
        return bad("session.velocity_deadband", c.velocity_deadband, "must be a finite number >= 0");
    }
    if !(c.goal_clearance.is_finite() && c.goal_clearance >= 0.0) {
        return bad("session.goal_clearance", c.goal_clearance, "must be a finite number >= 0");
    }
    if !(c.goal_shift.is_finite() && c.goal_shift >= 0.0) {
        return bad("session.goal_shift", c.goal_shift, "must be a finite number >= 0");
    }
    if !(c.clearance_window.is_finite() && c.clearance_window > 0.0) {
        return bad("session.clearance_window", c.clearance_window, "must be > 0 m");
    }
    Ok(())
}
