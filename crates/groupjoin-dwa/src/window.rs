//! The dynamic window of Fox, Burgard & Thrun (1997): the velocities reachable within
//! one control period from the current ones (V_d), within the speed limits (V_s), and
//! the admissibility test (V_a) that the robot can still brake before the first
//! collision on the arc.

use crate::config::Limits;

/// The (v, w) rectangle reachable within one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicWindow {
    /// Linear velocity range, m/s.
    pub v: (f64, f64),
    /// Angular velocity range, rad/s.
    pub w: (f64, f64),
}

impl DynamicWindow {
    /// The window V_s ∩ V_d from the current velocity `(v, w)`. A current velocity
    /// outside the limits is first brought back within them.
    pub fn new(limits: &Limits, v: f64, w: f64, period: f64) -> Self {
        let v = v.clamp(limits.min_v, limits.max_v);
        let w = w.clamp(-limits.max_w, limits.max_w);
        let v_lo = (v - limits.dec_v.max(limits.acc_v) * period).max(limits.min_v);
        let v_hi = (v + limits.acc_v * period).min(limits.max_v);
        let w_lo = (w - limits.acc_w * period).max(-limits.max_w);
        let w_hi = (w + limits.acc_w * period).min(limits.max_w);
        Self { v: (v_lo, v_hi), w: (w_lo, w_hi) }
    }

    /// Caps the forward speed (the approach to a goal the robot must be able to stop at).
    pub fn cap_v(&mut self, max_v: f64) {
        self.v.1 = self.v.1.min(max_v).max(self.v.0);
    }

    /// `nv x nw` evenly spaced samples, ends included, plus zero on each axis where the
    /// window holds it: stopping and driving straight are always candidates.
    pub fn samples(&self, nv: usize, nw: usize) -> Vec<(f64, f64)> {
        let vs = axis(self.v, nv);
        let ws = axis(self.w, nw);
        let mut out = Vec::with_capacity(vs.len() * ws.len());
        for &v in &vs {
            for &w in &ws {
                out.push((v, w));
            }
        }
        out
    }

    /// The velocity in the window nearest to `(v, w)`.
    pub fn clamp(&self, v: f64, w: f64) -> (f64, f64) {
        (v.clamp(self.v.0, self.v.1), w.clamp(self.w.0, self.w.1))
    }
}

fn axis((lo, hi): (f64, f64), n: usize) -> Vec<f64> {
    let mut out: Vec<f64> = if hi - lo < 1e-9 {
        vec![lo]
    } else {
        (0..n).map(|i| if i + 1 == n { hi } else { lo + (hi - lo) * i as f64 / (n - 1).max(1) as f64 }).collect()
    };
    if lo < 0.0 && hi > 0.0 && !out.contains(&0.0) {
        out.push(0.0);
    }
    out
}

/// Fox et al.'s admissibility: at speed `v` the robot can brake to a stop within
/// `free_distance` at deceleration `dec`.
pub fn admissible(v: f64, free_distance: f64, dec: f64) -> bool {
    v.abs() <= (2.0 * dec * free_distance.max(0.0)).sqrt()
}
