//! The predicted energy-orientation map and the poses read from it (the paper's section
//! "Goal Prediction": the minimum energy gives the position, cos and sin there the heading;
//! the map is a multimodal distribution over joining poses).

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::{Point2, normalize_angle};
use rand::{Rng, RngExt};

use crate::frame::MapFrame;

/// The energy cut-off of returned poses: a cell whose decoder energy lies above it is
/// never a mode or a sample. The decoder's target is 0 on the edge of the region the
/// rules accept, negative inside and positive outside (`groupjoin-data`'s `goal`
/// module), so a pose above the cut-off is one the decoder itself predicts breaks a
/// rule, such as a mode between two people of a queue. 0 is that edge itself, not a
/// tuned value; with it the shipped decoder's 10 samples on the first 100 validation
/// scenes are 99.9 % valid (99.8 % without it and the clearance check;
/// `weights/goal/PROVENANCE.md`).
pub const ENERGY_CUTOFF: f32 = 0.0;

/// A joining pose with its energy and its check against the social rules.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScoredPose {
    /// The pose in the world frame.
    pub pose: Pose2,
    /// The map's energy there (lower is better).
    pub energy: f32,
    /// What the validity rules say of it ([`PoseCheck::Unchecked`] until a caller that
    /// knows the group's topology judges it).
    #[serde(default)]
    pub check: PoseCheck,
}

impl ScoredPose {
    /// An unchecked pose.
    pub fn new(pose: Pose2, energy: f32) -> Self {
        Self { pose, energy, check: PoseCheck::Unchecked }
    }
}

/// A returned pose's check against the social rules of its group
/// ([`groupjoin_social::Judge`]): serialised as `{"status": "valid"}`, `{"status":
/// "unchecked"}` or `{"status": "breaks", "rule": "heading"}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "status", content = "rule")]
pub enum PoseCheck {
    /// Not judged: the topology is unknown, or the rules cannot be built from what is
    /// observed (a queue whose line order or an audience whose focal point the members'
    /// facings do not tell).
    #[default]
    Unchecked,
    /// Valid by every rule.
    Valid,
    /// Breaks this rule (the first one broken, in [`groupjoin_social::Rule`]'s order).
    Breaks(groupjoin_social::Rule),
}

impl PoseCheck {
    /// The check of a verdict.
    pub fn of(verdict: &groupjoin_social::Verdict) -> Self {
        verdict.broken.first().map_or(Self::Valid, |r| Self::Breaks(*r))
    }

    /// `"valid"`, `"unchecked"`, or the broken rule's name ([`groupjoin_social::Rule::as_str`]).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Unchecked => "unchecked",
            Self::Valid => "valid",
            Self::Breaks(rule) => rule.as_str(),
        }
    }

    /// True for [`PoseCheck::Valid`].
    pub fn is_valid(&self) -> bool {
        *self == Self::Valid
    }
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
/// frame and row-major channels (`energy`, `cos`, `sin`, `free`), the temperature and,
/// when a learnt term was added to the decoder's energy
/// ([`crate::preference::Preference::apply`]), the decoder's own energy as
/// `decoder_energy`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EnergyMap {
    frame: MapFrame,
    energy: Vec<f32>,
    cos: Vec<f32>,
    sin: Vec<f32>,
    free: Vec<bool>,
    temperature: f64,
    #[serde(rename = "decoder_energy", skip_serializing_if = "Option::is_none")]
    raw: Option<Vec<f32>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    allowed: Option<Vec<bool>>,
    /// Set when the rules found valid cells only above the cut-off.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    waive_cutoff: bool,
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
        Self { frame, energy, cos, sin, free, temperature, raw: None, allowed: None, waive_cutoff: false }
    }

    /// The same map with another energy per cell (the decoder's energy plus a learnt
    /// term, one per cell); the decoder's own stays [`Self::raw_energies`], which the
    /// cut-off reads.
    pub(crate) fn with_energy(&self, energy: Vec<f32>) -> Self {
        debug_assert_eq!(energy.len(), self.energy.len(), "one energy per cell");
        let raw = Some(self.raw_energies().to_vec());
        Self { energy, raw, ..self.clone() }
    }

    /// The same map with its returned poses restricted to the cells where `allowed` (one
    /// flag per cell) is true, or `None` when that leaves no candidate cell. It
    /// serialises as `allowed`.
    pub(crate) fn restricted(&self, allowed: Vec<bool>) -> Option<Self> {
        debug_assert_eq!(allowed.len(), self.energy.len(), "one flag per cell");
        let map = Self { allowed: Some(allowed), ..self.clone() };
        (0..map.energy.len()).any(|i| map.is_candidate(i)).then_some(map)
    }

    /// The map with its poses taken from the cells whose centre `judge` accepts as a
    /// position, with the heading its rules ask for there (along the queue at its tail,
    /// towards the centroid, towards the focal point), among the cells below the
    /// decoder's cut-off; the map as it is when there are none, so that a pose still comes
    /// back with its check saying which rule it breaks.
    ///
    /// `given` rules (the caller knows the group's topology and order, as an oracle does)
    /// also outrank the decoder's own guess: when no valid cell lies below the cut-off (a
    /// zig-zag queue whose tail the decoder misreads), the valid cells above it are used.
    /// Rules inferred from what is observed (a queue's line order read from facings) do
    /// not, as they may be wrong themselves.
    pub fn restricted_to_rules(&self, judge: &groupjoin_social::Judge, given: bool) -> Self {
        let mut ruled = self.clone();
        let yaw0 = self.frame.pose.yaw;
        let mut allowed = vec![false; self.energy.len()];
        for (i, a) in allowed.iter_mut().enumerate() {
            let p = self.frame.cell_center(i % self.frame.size, i / self.frame.size);
            let heading = judge.target_heading(&p);
            *a = self.free[i] && judge.judge(&Pose2::new(p.x, p.y, heading)).position();
            if *a {
                ruled.cos[i] = (heading - yaw0).cos() as f32;
                ruled.sin[i] = (heading - yaw0).sin() as f32;
            }
        }
        if let Some(map) = ruled.restricted(allowed.clone()) {
            return map;
        }
        ruled.waive_cutoff = given;
        ruled.restricted(allowed).filter(|_| given).unwrap_or_else(|| self.clone())
    }

    /// The sampling temperature `T` of `exp(-E / T)`.
    pub fn temperature(&self) -> f64 {
        self.temperature
    }

    /// The decoder's own energy per cell (the same as [`Self::energies`] unless a learnt
    /// term was added).
    pub fn raw_energies(&self) -> &[f32] {
        self.raw.as_deref().unwrap_or(&self.energy)
    }

    /// Whether cell `i` may give a returned pose: free, its decoder energy at most
    /// [`ENERGY_CUTOFF`] (unless the rules waived it, [`Self::restricted_to_rules`]), and
    /// allowed by a restriction if one was set ([`Self::restricted_to_rules`]).
    pub fn is_candidate(&self, i: usize) -> bool {
        self.free[i]
            && (self.waive_cutoff || self.raw_energies()[i] <= ENERGY_CUTOFF)
            && self.allowed.as_ref().is_none_or(|a| a[i])
    }

    /// `ln p` of the map's distribution at a world point, per square metre: `p(cell) ~
    /// exp(-E / T)` over the free cells, spread uniformly over the cell. `None` off the
    /// map or on a blocked cell (where the density is 0).
    pub fn log_density(&self, p: &Point2) -> Option<f64> {
        let (ix, iy) = self.frame.world_to_cell(p)?;
        let i = iy * self.frame.size + ix;
        if !self.free[i] {
            return None;
        }
        let t = self.temperature.max(1e-6);
        let logits: Vec<f64> =
            (0..self.energy.len()).filter(|&j| self.free[j]).map(|j| -f64::from(self.energy[j]) / t).collect();
        let max = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lse = max + logits.iter().map(|l| (l - max).exp()).sum::<f64>().ln();
        Some(-f64::from(self.energy[i]) / t - lse - 2.0 * self.frame.cell_metres().ln())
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
    /// through each axis' neighbours, all among the candidate cells
    /// ([`Self::is_candidate`]: free, below the cut-off, allowed).
    pub fn modes(&self, k: usize) -> Vec<ScoredPose> {
        let s = self.frame.size;
        // Only candidate cells count as neighbours: a minimum at the edge of the allowed
        // region is not refined towards a cell that may not give a pose.
        let at = |ix: isize, iy: isize| -> Option<f32> {
            (ix >= 0 && iy >= 0 && (ix as usize) < s && (iy as usize) < s)
                .then(|| iy as usize * s + ix as usize)
                .filter(|&i| self.is_candidate(i))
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
            out.push(ScoredPose::new(Pose2::new(p.x, p.y, self.heading(i)), e));
        }
        out
    }

    /// `k` poses drawn from the map's distribution restricted to the candidate cells
    /// (free, below the cut-off, allowed), `p(cell) ~ exp(-(E - E_min) / T)`, each placed
    /// uniformly within its cell (at its centre on a [`Self::restricted_to_rules`] map, where the
    /// centre is what was allowed); repeats are possible. Empty when no cell is a
    /// candidate.
    pub fn sample<R: Rng + ?Sized>(&self, k: usize, rng: &mut R) -> Vec<ScoredPose> {
        let free: Vec<usize> = (0..self.energy.len()).filter(|&i| self.is_candidate(i)).collect();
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
                // A restricted map's cells were accepted at their centre: samples stay there.
                let (jx, jy) = if self.allowed.is_some() {
                    (0.5, 0.5)
                } else {
                    (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0))
                };
                let (cx, cy) = ((i % s) as f64 + jx, (i / s) as f64 + jy);
                let p = self.frame.continuous_to_world(cx, cy);
                ScoredPose::new(Pose2::new(p.x, p.y, self.heading(i)), self.energy[i])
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
    fn the_rules_pick_the_cells_and_the_heading_and_outrank_the_cut_off() {
        use groupjoin_geometry::Person;
        use groupjoin_social::{Group, JoinContext, Judge, Topology};
        // Four people on a 1 m circle; the decoder (a flat, positive map) calls every
        // cell invalid and faces everything along +x.
        let members: Vec<Person> = (0..4)
            .map(|k| {
                let a = k as f64 * std::f64::consts::FRAC_PI_2 + 0.3;
                Person::new(k, Point2::new(a.cos(), a.sin()), Some(a + std::f64::consts::PI))
            })
            .collect();
        let frame = MapFrame { pose: Pose2::identity(), scale: 1.0, half: 3.0, size: 48 };
        let n = frame.len();
        let map = EnergyMap::new(frame, vec![0.3; n], vec![1.0; n], vec![0.0; n], vec![true; n], 0.05);
        assert!(map.modes(3).is_empty(), "above the cut-off: nothing");
        let judge = Judge::new(&JoinContext::new(Group::new(Topology::Conversation, members))).unwrap();
        let ruled = map.restricted_to_rules(&judge, true);
        let modes = ruled.modes(3);
        assert!(!modes.is_empty(), "the rules found valid cells");
        for m in modes.iter().chain(&ruled.sample(20, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1))) {
            assert!(judge.judge(&m.pose).pose(), "{m:?}: {:?}", judge.judge(&m.pose));
        }
        // Inferred rules do not waive the cut-off: nothing is returned still.
        assert!(map.restricted_to_rules(&judge, false).modes(3).is_empty());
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
