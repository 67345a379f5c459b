//! Closed-loop trials (the paper's robot trials, its Table III, in simulation): the
//! robot perceives the people, grounds the group, keeps the goal current with
//! [`JoinSession`]'s online rule and drives with the [`groupjoin_dwa`] planner, under
//! unicycle kinematics with acceleration limits, until its stop rule holds or time
//! runs out. The answer is a `groupjoin.trajectory/1` record (`scene-format.md`).
//!
//! - people stand (swaying a little), follow their scripted `path`, or walk past under
//!   the social force model ([`Walker`]);
//! - perception has a range, a field of view, position and heading noise and dropouts;
//!   people are tracked at the control rate and grounded at [`Perception::rate`];
//! - the pipeline's measured latency is applied as a delay: a frame's answer takes
//!   effect only once the query would have finished, rounded up to whole control steps.

mod crowd;
#[cfg(feature = "sim")]
pub mod scenarios;
mod soak;

use std::time::Instant;

use groupjoin_dwa::rollout::unicycle;
use groupjoin_dwa::{DwaConfig, Mode, RobotState};
use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Person, Pose2};
use groupjoin_scene::{GoalUpdate, NavTiming, PoseSpec, Scene, StateRecord, TRAJECTORY_SCHEMA, Trajectory};
use groupjoin_social::group::centroid;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub use crowd::Walker;
pub use soak::{SoakReport, soak};

use crate::error::{JoinError, Result};
use crate::observation::Observation;
use crate::pipeline::Pipeline;
use crate::session::{JoinSession, SessionConfig};
use crowd::Crowd;

/// The robot's perception of people.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perception {
    /// Farthest person seen, m (default `10`).
    pub range: f64,
    /// Full field of view, rad, centred on the robot's heading (default `2 pi`: a 360°
    /// tracker).
    pub fov: f64,
    /// Standard deviation of position noise, m (default `0.05`).
    pub position_noise: f64,
    /// Standard deviation of heading noise, rad (default `0.15`).
    pub yaw_noise: f64,
    /// Probability that a person is missed in a frame (default `0.05`).
    pub dropout: f64,
    /// Grounding queries per second (default `2`); people are tracked every step.
    pub rate: f64,
    /// The delay of a grounding answer, s; `None` uses the measured wall time of the
    /// previous query. Either way it is rounded up to whole control steps (at least one).
    pub latency: Option<f64>,
}

impl Default for Perception {
    fn default() -> Self {
        Self {
            range: 10.0,
            fov: std::f64::consts::TAU,
            position_noise: 0.05,
            yaw_noise: 0.15,
            dropout: 0.05,
            rate: 2.0,
            latency: None,
        }
    }
}

/// What drives the robot: the method and the baselines of the navigation issue.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// The online rule and the people-aware planner.
    Full,
    /// The online rule and DWB's critics only.
    DwbCritics,
    /// The first goal kept for good, people-aware planner.
    FixedGoal,
    /// Drive to 1 m from the first grounded group's centroid, facing it, with DWB's
    /// critics only.
    Centroid,
}

impl Strategy {
    /// All of them, the method first.
    pub const ALL: [Strategy; 4] = [Self::Full, Self::DwbCritics, Self::FixedGoal, Self::Centroid];

    /// A short name (`full`, `dwb`, `fixed`, `centroid`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Full => "full",
            Self::DwbCritics => "dwb",
            Self::FixedGoal => "fixed",
            Self::Centroid => "centroid",
        }
    }

    /// The strategy of a short name.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.as_str() == name)
    }
}

/// The settings of one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialConfig {
    /// Control step, s (default `0.1`).
    pub step: f64,
    /// Time limit, s (default `60`).
    pub max_time: f64,
    /// Perception model.
    pub perception: Perception,
    /// The planner; its `people_aware` flag is overridden by the strategy.
    pub planner: DwaConfig,
    /// The online rule; its `online` flag is overridden by the strategy.
    pub session: SessionConfig,
    /// Method or baseline.
    pub strategy: Strategy,
    /// Seed of the noise, the sway and the dropouts.
    pub seed: u64,
    /// Ground with the scene's truth group instead of the ranker.
    pub oracle_group: bool,
    /// Amplitude of standing people's sway, m (default `0.02`).
    pub sway: f64,
    /// The planner's path is searched again this often, s (default `1`).
    pub replan_every: f64,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            step: 0.1,
            max_time: 60.0,
            perception: Perception::default(),
            planner: DwaConfig::default(),
            session: SessionConfig::default(),
            strategy: Strategy::Full,
            seed: 0,
            oracle_group: false,
            sway: 0.02,
            replan_every: 1.0,
        }
    }
}

/// One trial: its trajectory and everyone's true positions at each state (what the
/// metrics need beyond the trajectory when passers-by walk).
#[derive(Debug, Clone)]
pub struct TrialRecord {
    /// The `groupjoin.trajectory/1` record.
    pub trajectory: Trajectory,
    /// Everyone's true position at each state, in state order.
    pub people: Vec<Vec<Point2>>,
    /// Grounding queries that failed (too few people in view after dropouts, ...); the
    /// robot kept its goal through them.
    pub failed_queries: usize,
}

fn check(cfg: &TrialConfig) -> Result<()> {
    let bad = |field: &'static str, value: f64, reason: &'static str| Err(JoinError::Config { field, value, reason });
    let p = &cfg.perception;
    if !(cfg.step > 0.0 && cfg.step <= 1.0) {
        return bad("trial.step", cfg.step, "must be in (0, 1] s");
    }
    if !(cfg.max_time.is_finite() && cfg.max_time > 0.0 && cfg.max_time <= 3600.0) {
        return bad("trial.max_time", cfg.max_time, "must be in (0, 3600] s");
    }
    if !(p.rate.is_finite() && p.rate > 0.0) {
        return bad("perception.rate", p.rate, "must be > 0 Hz");
    }
    if !(0.0..=1.0).contains(&p.dropout) {
        return bad("perception.dropout", p.dropout, "must be a probability");
    }
    for (field, v) in [
        ("perception.range", p.range),
        ("perception.fov", p.fov),
        ("perception.position_noise", p.position_noise),
        ("perception.yaw_noise", p.yaw_noise),
        ("trial.sway", cfg.sway),
        ("trial.replan_every", cfg.replan_every),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return bad(field, v, "must be a finite number >= 0");
        }
    }
    Ok(())
}

/// A scene's robot, obstacles and landmarks with nobody in view yet: the frame each
/// perceived observation of a trial or a soak fills with people.
fn scene_frame(scene: &Scene) -> Result<Observation> {
    let mut frame = Observation::top_down(scene.robot.pose(), Vec::new())
        .with_obstacles(scene.obstacle_shapes()?)
        .with_robot_radius(scene.robot.radius);
    frame.landmarks = scene.landmarks.iter().map(groupjoin_scene::LandmarkSpec::to_landmark).collect();
    Ok(frame)
}

/// What the robot perceives of `people` from `robot`.
fn perceive<R: Rng + ?Sized>(people: &[Person], robot: &Pose2, p: &Perception, rng: &mut R) -> Vec<Person> {
    let pos = Normal::new(0.0, p.position_noise.max(1e-12)).expect("finite sigma");
    let yaw = Normal::new(0.0, p.yaw_noise.max(1e-12)).expect("finite sigma");
    people
        .iter()
        .filter(|q| {
            let d = q.position - robot.position();
            let bearing = groupjoin_geometry::math::angle_diff(d.y.atan2(d.x), robot.yaw).abs();
            d.norm() <= p.range && bearing <= p.fov / 2.0 + 1e-9
        })
        .filter_map(|q| {
            if rng.random_bool(p.dropout) {
                return None;
            }
            let noisy = q.position + groupjoin_geometry::math::Vector2::new(pos.sample(rng), pos.sample(rng));
            Some(Person::new(
                q.id,
                noisy,
                q.yaw.map(|y| groupjoin_geometry::math::normalize_angle(y + yaw.sample(rng))),
            ))
        })
        .collect()
}

fn percentile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// A frame captured at `captured`, to be answered at `ready`.
struct Queued {
    captured: f64,
    ready: f64,
    observation: Observation,
}

/// The moving parts of one trial.
struct Run<'a, 'p> {
    scene: &'a Scene,
    cfg: TrialConfig,
    session: JoinSession<'p>,
    crowd: Crowd,
    rng: ChaCha8Rng,
    base: Observation,
    queued: Option<Queued>,
    latency: f64,
    perceive_ms: Vec<f64>,
    plan_ms: Vec<f64>,
    failed: usize,
    centroid_goal_set: bool,
}

/// Runs one closed-loop trial of `scene` with passers-by `walkers`.
///
/// # Errors
/// [`JoinError::Config`] for bad settings, [`JoinError::Scene`] for a scene whose
/// people or obstacles cannot be read, [`JoinError::Observation`] for a blank
/// instruction, and the planner's errors.
pub fn run_trial(pipeline: &Pipeline, scene: &Scene, walkers: &[Walker], cfg: &TrialConfig) -> Result<TrialRecord> {
    check(cfg)?;
    let mut run = Run::new(pipeline, scene, walkers, cfg)?;
    let mut state = RobotState::at_rest(scene.robot.pose());
    let (mut states, mut people) = (Vec::new(), Vec::new());
    let mut stopped = false;
    let steps = (cfg.max_time / cfg.step).round() as usize;
    let mut next_replan = 0.0;
    for k in 0..=steps {
        // Rounded so that time stamps print as written (12.3, not 12.300000000000001).
        let t = (k as f64 * cfg.step * 1e6).round() / 1e6;
        run.sense(t, &state);
        if t >= next_replan {
            run.session.replan(&state)?;
            next_replan = t + cfg.replan_every;
        }
        let clock = Instant::now();
        let command = run.session.command(&state)?;
        run.plan_ms.push(clock.elapsed().as_secs_f64() * 1e3);
        let (v, w) = match command {
            Some(c) if c.mode == Mode::Arrived => {
                stopped = true;
                (0.0, 0.0)
            }
            Some(c) => run.accelerate(&state, c.v, c.w),
            None => (0.0, 0.0),
        };
        people.push(run.crowd.people(t).iter().map(|p| p.position).collect());
        states.push(StateRecord { t, x: state.pose.x, y: state.pose.y, yaw: state.pose.yaw, v, w });
        if stopped || k == steps {
            break;
        }
        state = RobotState { pose: unicycle(&state.pose, v, w, cfg.step), v, w };
        run.crowd.step(t, cfg.step, state.pose.position(), scene.robot.radius);
    }
    Ok(run.finish(states, people, stopped, &state))
}

impl<'a, 'p> Run<'a, 'p> {
    fn new(pipeline: &'p Pipeline, scene: &'a Scene, walkers: &[Walker], cfg: &TrialConfig) -> Result<Self> {
        let mut session_cfg = cfg.session;
        session_cfg.online = matches!(cfg.strategy, Strategy::Full | Strategy::DwbCritics);
        let mut planner = cfg.planner;
        planner.people_aware = matches!(cfg.strategy, Strategy::Full | Strategy::FixedGoal);
        planner.robot_radius = scene.robot.radius;
        let mut session = JoinSession::with_config(pipeline, scene.instruction.clone(), session_cfg, planner)?;
        if cfg.oracle_group
            && let Some(truth) = &scene.truth
        {
            session = session.with_known_group(truth.group.clone());
        }
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let crowd = Crowd::new(scene, walkers, cfg.sway, &mut rng);
        let base = scene_frame(scene)?;
        Ok(Self {
            scene,
            cfg: *cfg,
            session,
            crowd,
            rng,
            base,
            queued: None,
            latency: 0.0,
            perceive_ms: Vec::new(),
            plan_ms: Vec::new(),
            failed: 0,
            centroid_goal_set: false,
        })
    }

    /// Tracking every step; a grounding frame at the perception rate, answered once its
    /// latency has passed.
    fn sense(&mut self, t: f64, state: &RobotState) {
        let truth = self.crowd.people(t);
        let tracked = perceive(&truth, &state.pose, &self.cfg.perception, &mut self.rng);
        self.session.track(t, &tracked);
        let period = 1.0 / self.cfg.perception.rate;
        let due = self.queued.is_none() && (t / period - (t / period).round()).abs() * period < self.cfg.step / 2.0;
        if due {
            let people = perceive(&truth, &state.pose, &self.cfg.perception, &mut self.rng);
            let mut observation = self.base.clone();
            observation.robot = state.pose;
            observation.people = people.into_iter().map(crate::Detection::Tracked).collect();
            // The delay in whole control steps: a measured latency under one step (the
            // usual 20 to 60 ms) always delays by one, so runs repeat exactly.
            let delay = self.cfg.perception.latency.unwrap_or(self.latency);
            let ready = t + (delay / self.cfg.step).ceil().max(1.0) * self.cfg.step;
            self.queued = Some(Queued { captured: t, ready, observation });
        }
        if self.queued.as_ref().is_some_and(|q| t + 1e-9 >= q.ready) {
            let q = self.queued.take().expect("checked");
            let clock = Instant::now();
            let answered = self.session.observe(q.captured, &q.observation);
            let ms = clock.elapsed().as_secs_f64() * 1e3;
            self.perceive_ms.push(ms);
            self.latency = ms / 1e3;
            match answered {
                Ok(_) => self.centroid_baseline(t, &q.observation),
                Err(_) => self.failed += 1,
            }
        }
    }

    /// The centroid baseline replaces the first goal by 1 m from the group's centroid.
    fn centroid_baseline(&mut self, t: f64, observation: &Observation) {
        if self.cfg.strategy != Strategy::Centroid || self.centroid_goal_set || self.session.goal().is_none() {
            return;
        }
        let Ok(people) = observation.place() else { return };
        let members: Vec<Point2> =
            people.iter().filter(|p| self.session.group().contains(&p.id)).map(|p| p.position).collect();
        if members.is_empty() {
            return;
        }
        let c = centroid(&members);
        let from = observation.robot.position() - c;
        let dir = from.try_normalize(1e-9).unwrap_or(groupjoin_geometry::math::Vector2::x());
        let p = c + dir * 1.0;
        self.session.set_goal(t, Pose2::new(p.x, p.y, (-dir.y).atan2(-dir.x)));
        self.centroid_goal_set = true;
    }

    /// The unicycle's acceleration limits applied to a command.
    fn accelerate(&self, state: &RobotState, v: f64, w: f64) -> (f64, f64) {
        let l = &self.cfg.planner.limits;
        let dt = self.cfg.step;
        let v = v.clamp(state.v - l.dec_v.max(l.acc_v) * dt, state.v + l.acc_v * dt).clamp(l.min_v, l.max_v);
        let w = w.clamp(state.w - l.acc_w * dt, state.w + l.acc_w * dt).clamp(-l.max_w, l.max_w);
        (v, w)
    }

    fn finish(
        self,
        states: Vec<StateRecord>,
        people: Vec<Vec<Point2>>,
        stopped: bool,
        state: &RobotState,
    ) -> TrialRecord {
        let goal_updates = self
            .session
            .switches()
            .map(|s| GoalUpdate {
                t: s.t,
                x: s.goal.x,
                y: s.goal.y,
                yaw: s.goal.yaw,
                reason: s.reason.as_str().to_owned(),
            })
            .collect();
        let time_s = states.last().map_or(0.0, |s| s.t);
        let trajectory = Trajectory {
            schema: TRAJECTORY_SCHEMA.to_owned(),
            scene: self.scene.name.clone(),
            group: self.session.group().to_vec(),
            topology: self.session.topology(),
            goal_updates,
            states,
            final_pose: PoseSpec { x: state.pose.x, y: state.pose.y, yaw: state.pose.yaw },
            stopped,
            time_s,
            timing_ms: NavTiming {
                plan_p50: percentile(&self.plan_ms, 0.5),
                plan_p99: percentile(&self.plan_ms, 0.99),
                perceive_p50: percentile(&self.perceive_ms, 0.5),
            },
        };
        TrialRecord { trajectory, people, failed_queries: self.failed }
    }
}
