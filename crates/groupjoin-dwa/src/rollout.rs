//! Unicycle rollouts: the poses a constant (v, w) command visits over the horizon, at
//! steps no longer than the configured translation and rotation granularity.

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::normalize_angle;

/// The pose after driving `(v, w)` for `t` seconds from `p`, integrated exactly on the
/// arc.
pub fn unicycle(p: &Pose2, v: f64, w: f64, t: f64) -> Pose2 {
    if w.abs() < 1e-9 {
        return Pose2::new(p.x + v * t * p.yaw.cos(), p.y + v * t * p.yaw.sin(), p.yaw);
    }
    let yaw = p.yaw + w * t;
    let r = v / w;
    Pose2::new(p.x + r * (yaw.sin() - p.yaw.sin()), p.y - r * (yaw.cos() - p.yaw.cos()), normalize_angle(yaw))
}

/// One candidate command and the poses it visits.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rollout {
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub w: f64,
    /// Time between consecutive poses, s.
    pub dt: f64,
    /// The poses at `dt, 2 dt, ...`, the start excluded.
    pub poses: Vec<Pose2>,
}

impl Rollout {
    /// Rolls `(v, w)` out from `start` over `horizon` seconds.
    pub fn new(start: &Pose2, v: f64, w: f64, horizon: f64, granularity: f64, angular_granularity: f64) -> Self {
        let mut r = Self { v, w, dt: horizon, poses: Vec::new() };
        r.refill(start, v, w, horizon, granularity, angular_granularity);
        r
    }

    /// Reuses this rollout's buffer for another command.
    pub fn refill(&mut self, start: &Pose2, v: f64, w: f64, horizon: f64, granularity: f64, angular: f64) {
        let steps = ((v.abs() * horizon / granularity).max(w.abs() * horizon / angular)).ceil().clamp(1.0, 10_000.0);
        let n = steps as usize;
        self.v = v;
        self.w = w;
        self.dt = horizon / n as f64;
        self.poses.clear();
        self.poses.extend((1..=n).map(|k| unicycle(start, v, w, self.dt * k as f64)));
    }

    /// The last pose.
    pub fn end(&self) -> Option<&Pose2> {
        self.poses.last()
    }

    /// The time of pose `k`.
    pub fn time(&self, k: usize) -> f64 {
        self.dt * (k + 1) as f64
    }
}
