//! Closed-loop navigation metrics (`metrics.md`, "Closed-loop navigation"; the paper's
//! Table III): success, collision, navigation time and personal-space violation of a
//! `groupjoin.trajectory/1` trial, and their summary over trials.
//!
//! People are points and the robot a disc of the scene's `robot.radius` `r`:
//! - **SR**: `stopped`, and the final pose is valid by the rules for the group as it is
//!   at the end (`truth_final`, else `truth`, with everyone where their `path` leaves
//!   them);
//! - **CR**: some person's centre within `r + 0.1` of the robot at some state, or the
//!   disc overlapping an obstacle;
//! - **NT**: time from start to stop, successful trials;
//! - **PSV**: total time with some person's centre within `r + 0.25`.

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::Point2;
use groupjoin_scene::{Scene, Trajectory};

use crate::error::Result;
use crate::poses::median;

/// A person's centre within the radius plus this counts as a collision, m.
pub const COLLISION_MARGIN: f64 = 0.1;
/// A person's centre within the radius plus this counts as personal-space violation, m.
pub const PERSONAL_MARGIN: f64 = 0.25;

/// The metrics of one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialOutcome {
    /// Stopped at a valid pose.
    pub success: bool,
    /// Touched a person or an obstacle.
    pub collision: bool,
    /// Time to the stop, s.
    pub time: f64,
    /// Time with someone inside the personal margin, s.
    pub psv: f64,
    /// Closest approach to anyone's centre, m.
    pub min_distance: f64,
    /// When the first collision happened, s.
    pub collision_at: Option<f64>,
}

/// Scores a trial. `people[k]` are everyone's true positions at state `k`; when empty
/// (a trajectory scored from files), they are read from the scene's `path`s.
///
/// # Errors
/// The scene's, when its truth cannot be judged.
pub fn score_trial(scene: &Scene, trajectory: &Trajectory, people: &[Vec<Point2>]) -> Result<TrialOutcome> {
    let r = scene.robot.radius;
    let obstacles = scene.obstacle_shapes()?;
    let mut collision_at = None;
    let mut psv = 0.0;
    let mut min_distance = f64::INFINITY;
    let states = &trajectory.states;
    for (k, s) in states.iter().enumerate() {
        let p = Point2::new(s.x, s.y);
        let here: Vec<Point2> = match people.get(k) {
            Some(v) => v.clone(),
            None => scene.people.iter().filter_map(|q| q.at_time(s.t).map(|(pos, _)| pos)).collect(),
        };
        let nearest = here.iter().map(|q| (q - p).norm()).fold(f64::INFINITY, f64::min);
        min_distance = min_distance.min(nearest);
        if collision_at.is_none()
            && (nearest < r + COLLISION_MARGIN || obstacles.iter().any(|o| o.distance(&p) < r - 1e-9))
        {
            collision_at = Some(s.t);
        }
        if nearest < r + PERSONAL_MARGIN {
            let dt = states.get(k + 1).map_or(0.0, |n| n.t - s.t);
            psv += dt;
        }
    }
    let end = scene.at_time(trajectory.time_s, true);
    let f = trajectory.final_pose;
    let valid = end.judge()?.judge(&Pose2::new(f.x, f.y, f.yaw)).pose();
    Ok(TrialOutcome {
        success: trajectory.stopped && valid,
        collision: collision_at.is_some(),
        time: trajectory.time_s,
        psv,
        min_distance,
        collision_at,
    })
}

/// SR, CR, NT and PSV over trials.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NavSummary {
    /// Trials.
    pub trials: usize,
    /// Success rate.
    pub sr: f64,
    /// Collision rate.
    pub cr: f64,
    /// Mean navigation time of the successful trials, s.
    pub nt_mean: f64,
    /// Median navigation time of the successful trials, s.
    pub nt_median: f64,
    /// Mean personal-space violation, s.
    pub psv_mean: f64,
    /// Median personal-space violation, s.
    pub psv_median: f64,
}

impl NavSummary {
    /// The summary of `outcomes`.
    pub fn of(outcomes: &[TrialOutcome]) -> Self {
        let n = outcomes.len();
        if n == 0 {
            return Self::default();
        }
        let rate = |f: &dyn Fn(&TrialOutcome) -> bool| outcomes.iter().filter(|o| f(o)).count() as f64 / n as f64;
        let mut nt: Vec<f64> = outcomes.iter().filter(|o| o.success).map(|o| o.time).collect();
        let mut psv: Vec<f64> = outcomes.iter().map(|o| o.psv).collect();
        let mean = |v: &[f64]| if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
        Self {
            trials: n,
            sr: rate(&|o| o.success),
            cr: rate(&|o| o.collision),
            nt_mean: mean(&nt),
            nt_median: median(&mut nt),
            psv_mean: mean(&psv),
            psv_median: median(&mut psv),
        }
    }

    /// One Markdown table row: `| label | trials | SR | CR | NT mean / median | PSV mean / median |`.
    pub fn markdown_row(&self, label: &str) -> String {
        format!(
            "| {label} | {} | {:.1} % | {:.1} % | {:.1} / {:.1} | {:.2} / {:.2} |",
            self.trials,
            100.0 * self.sr,
            100.0 * self.cr,
            self.nt_mean,
            self.nt_median,
            self.psv_mean,
            self.psv_median
        )
    }
}

/// The header of [`NavSummary::markdown_row`]'s table.
pub const NAV_HEADER: &str = "| scenario / method | trials | SR | CR | NT mean / median (s) | PSV mean / median (s) |\n|---|---|---|---|---|---|";
