//! The predicted energy-orientation map and the poses read from it (the paper's section
//! "Goal Prediction": the minimum energy gives the position, cos and sin there the heading;
//! the map is a multimodal distribution over joining poses).

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::{Point2, normalize_angle};
use rand::{Rng, RngExt};

use crate::frame::MapFrame;

/// A joining pose with its energy.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScoredPose {
    /// The pose in the world frame.
    pub pose: Pose2,
    /// The map's energy there (lower is better).
    pub energy: f32,
}

/// The channels of an [`EnergyMap`] as 2-D arrays: element `(iy, ix)` is cell `(ix, iy)`
/// of [`MapFrame`] (rows grow with the group frame's y), whose `corners` give the world
/// outline.
#[derive(Debug, Clone, PartialEq)]
pub struct MapChannels {
    /// Where the cells lie.
    pub frame: MapFrame,
    /// Energy per cell (lower is better; blocked cells keep the network's value).
    pub energy: nalgebra::DMatrix<f32>,
    /// World heading per cell, radians.
    pub heading: nalgebra::DMatrix<f64>,
    /// Free space per cell.
    pub free: nalgebra::DMatrix<bool>,
}

/// An energy map with its heading field, restricted to free space. It serialises as its
/// frame and row-major channels (`energy`, `cos`, `sin`, `free`) and the temperature.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EnergyMap {
    frame: MapFrame,
    energy: Vec<f32>,
    cos: Vec<f32>,
    sin: Vec<f32>,
    free: Vec<bool>,
    temperature: f64,
}

impl EnergyMap {
    /// A map from row-major channels over `frame`; `free[i]` false masks cell `i` out.
    pub fn new(
        frame: MapFrame,
        energy: Vec<f32>,
        cos: Vec<f32>,
        sin: Vec<f32>,
        free: Vec<bool>,
        temperature: f64,
    ) -> Self {
        Self { frame, energy, cos, sin, free, temperature }
    }

    /// Where the map lies.
    pub fn frame(&self) -> &MapFrame {
        &self.frame
    }

    /// The energy, heading and free-space channels as 2-D arrays with their frame.
    pub fn channels(&self) -> MapChannels {
        let n = self.frame.size;
        MapChannels {
            frame: self.frame,
            energy: nalgebra::DMatrix::from_fn(n, n, |iy, ix| self.energy[iy * n + ix]),
            heading: nalgebra::DMatrix::from_fn(n, n, |iy, ix| self.heading(iy * n + ix)),
            free: nalgebra::DMatrix::from_fn(n, n, |iy, ix| self.free[iy * n + ix]),
        }
    }

    /// Row-major energies (blocked cells keep the network's value; see [`Self::is_free`]).
    pub fn energies(&self) -> &[f32] {
        &self.energy
    }

    /// True when cell `i` is free space.
    pub fn is_free(&self, i: usize) -> bool {
        self.free[i]
    }

    /// The energy at a world point (nearest cell), `None` outside or in blocked space.
    pub fn energy_at(&self, p: &Point2) -> Option<f32> {
        let (ix, iy) = self.frame.world_to_cell(p)?;
        let i = iy * self.frame.size + ix;
        self.free[i].then(|| self.energy[i])
    }

    /// The world heading of cell `i`, from the normalised (cos, sin).
    pub fn heading(&self, i: usize) -> f64 {
        normalize_angle(f64::from(self.sin[i]).atan2(f64::from(self.cos[i])) + self.frame.pose.yaw)
    }

    /// Up to `k` distinct low-energy poses, lowest first: local minima of the free cells,
    /// non-maximum suppressed within `0.5 m`, refined to sub-cell precision by a parabola
    /// through each axis' neighbours.
    pub fn modes(&self, k: usize) -> Vec<ScoredPose> {
        let s = self.frame.size;
        let at = |ix: isize, iy: isize| -> Option<f32> {
            (ix >= 0 && iy >= 0 && (ix as usize) < s && (iy as usize) < s)
                .then(|| iy as usize * s + ix as usize)
                .filter(|&i| self.free[i])
                .map(|i| self.energy[i])
        };
        let mut minima: Vec<(f32, usize)> = Vec::new();
        for iy in 0..s as isize {
            for ix in 0..s as isize {
                let Some(e) = at(ix, iy) else { continue };
                let is_min = (-1..=1)
                    .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
                    .filter(|&d| d != (0, 0))
                    .all(|(dx, dy)| at(ix + dx, iy + dy).is_none_or(|n| e <= n));
                if is_min {
                    minima.push((e, iy as usize * s + ix as usize));
                }
            }
        }
        minima.sort_by(|a, b| a.0.total_cmp(&b.0));
        let suppress = 0.5;
        let mut out: Vec<ScoredPose> = Vec::new();
        for (e, i) in minima {
            if out.len() >= k {
                break;
            }
            let (ix, iy) = ((i % s) as isize, (i / s) as isize);
            let refine = |lo: Option<f32>, hi: Option<f32>| match (lo, hi) {
                (Some(l), Some(h)) => {
                    let curv = l - 2.0 * e + h;
                    if curv > 1e-6 { f64::from(((l - h) / (2.0 * curv)).clamp(-0.5, 0.5)) } else { 0.0 }
                }
                _ => 0.0,
            };
            let ox = refine(at(ix - 1, iy), at(ix + 1, iy));
            let oy = refine(at(ix, iy - 1), at(ix, iy + 1));
            let p = self.frame.continuous_to_world(ix as f64 + 0.5 + ox, iy as f64 + 0.5 + oy);
            if out.iter().any(|m| (m.pose.position() - p).norm() < suppress) {
                continue;
            }
            out.push(ScoredPose { pose: Pose2::new(p.x, p.y, self.heading(i)), energy: e });
        }
        out
    }

    /// `k` poses drawn from the map's distribution restricted to free space,
    /// `p(cell) ~ exp(-(E - E_min) / T)`, each placed uniformly within its cell; repeats
    /// are possible. Empty when no cell is free.
    pub fn sample<R: Rng + ?Sized>(&self, k: usize, rng: &mut R) -> Vec<ScoredPose> {
        let free: Vec<usize> = (0..self.energy.len()).filter(|&i| self.free[i]).collect();
        let Some(emin) = free.iter().map(|&i| self.energy[i]).min_by(f32::total_cmp) else {
            return Vec::new();
        };
        let t = self.temperature.max(1e-6);
        let mut cumulative = Vec::with_capacity(free.len());
        let mut total = 0.0f64;
        for &i in &free {
            total += (-(f64::from(self.energy[i] - emin)) / t).exp();
            cumulative.push(total);
        }
        let s = self.frame.size;
        (0..k)
            .map(|_| {
                let u = rng.random_range(0.0..total);
                let j = cumulative.partition_point(|&c| c < u).min(free.len() - 1);
                let i = free[j];
                let cx = (i % s) as f64 + rng.random_range(0.0..1.0);
                let cy = (i / s) as f64 + rng.random_range(0.0..1.0);
                let p = self.frame.continuous_to_world(cx, cy);
                ScoredPose { pose: Pose2::new(p.x, p.y, self.heading(i)), energy: self.energy[i] }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn bowl() -> EnergyMap {
        // Two wells on an 8 x 8 map: a deep one at cell (5.3, 2) and a shallow one at (1, 6).
        let frame = MapFrame { pose: Pose2::identity(), scale: 1.0, half: 4.0, size: 8 };
        let mut e = vec![0.0f32; 64];
        for iy in 0..8 {
            for ix in 0..8 {
                let (x, y) = (ix as f32 - 5.3, iy as f32 - 2.0);
                let (x2, y2) = (ix as f32 - 1.0, iy as f32 - 6.0);
                e[iy * 8 + ix] = (0.1 * (x * x + y * y) - 1.0).min(0.1 * (x2 * x2 + y2 * y2) - 0.5);
            }
        }
        let mut free = vec![true; 64];
        free[8 * 2 + 5] = false; // block the deepest cell: its neighbour must win
        EnergyMap::new(frame, e, vec![1.0; 64], vec![0.0; 64], free, 0.05)
    }

    #[test]
    fn modes_are_distinct_refined_and_respect_free_space() {
        let map = bowl();
        let modes = map.modes(5);
        assert_eq!(modes.len(), 2, "{modes:?}");
        assert!(modes[0].energy <= modes[1].energy);
        let first = map.frame().world_to_cell(&modes[0].pose.position()).unwrap();
        assert_ne!(first, (5, 2), "a blocked cell is never a mode");
        assert!(modes[0].pose.yaw.abs() < 1e-6, "heading from (cos, sin) = (1, 0)");
    }

    #[test]
    fn samples_come_from_free_low_energy_cells_and_are_reproducible() {
        let map = bowl();
        let a = map.sample(200, &mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
        let b = map.sample(200, &mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
        assert_eq!(a, b);
        for s in &a {
            let (ix, iy) = map.frame().world_to_cell(&s.pose.position()).unwrap();
            assert!(map.is_free(iy * 8 + ix));
        }
        // At T = 0.05 the shallow well (0.45 higher) gets about e^-9 of the weight.
        let low = a.iter().filter(|s| s.energy < -0.6).count();
        assert!(low >= 190, "only {low} of 200 samples near the deepest free cells");
    }
}
