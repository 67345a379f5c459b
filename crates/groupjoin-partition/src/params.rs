//! Parameters of the hypothesis generator, in the linfa style: [`HypothesisParams`] is
//! an unchecked consuming builder, [`HypothesisParams::check`] validates it into
//! [`ValidHypothesisParams`], which runs.

use crate::error::{PartitionError, Result};

/// Which pairwise distance the self-tuning affinity is built on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Affinity {
    /// Ground-plane distance only, as in the paper.
    Distance,
    /// Distance blended with the distance between the two people's o-space points: each
    /// person is projected half the pair distance along their facing, so two people who
    /// face each other (or a common centre) come closer, and two who stand back to back
    /// move apart. `d_eff^2 = (1 - weight) d^2 + weight d_o^2`; a pair in which either
    /// facing is unknown keeps `d_o = d`.
    Orientation {
        /// Blend weight in `[0, 1]`.
        weight: f64,
    },
}

/// Unchecked parameters; see [`HypothesisParams::new`] for the defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
#[must_use = "Builder functions return the updated builder"]
pub struct HypothesisParams(pub(crate) ValidHypothesisParams);

/// Validated parameters; obtain them from [`HypothesisParams::check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidHypothesisParams {
    pub(crate) k: usize,
    pub(crate) intervals: usize,
    pub(crate) percentiles: (f64, f64),
    pub(crate) max_depth: usize,
    pub(crate) min_split_size: usize,
    pub(crate) include_root: bool,
    pub(crate) affinity: Affinity,
}

impl Default for HypothesisParams {
    fn default() -> Self {
        Self::new()
    }
}

impl HypothesisParams {
    /// The defaults:
    /// - `k = 7`: the self-tuning local scale is the distance to the k-th neighbour,
    ///   clamped to `n - 1` within each node set (paper, after Zelnik-Manor & Perona);
    /// - `intervals = 6`: the Fiedler vector is cut at `intervals + 1` evenly spaced
    ///   thresholds from the 10th to the 90th percentile (paper);
    /// - `percentiles = (10, 90)`;
    /// - `max_depth = 32` recursion levels and `min_split_size = 3`: node sets smaller
    ///   than this are not split further (a pair can only split into singletons,
    ///   which are never hypotheses);
    /// - `include_root = true`: the whole scene is a hypothesis too, so that a scene that
    ///   is one group can be grounded (the paper's cuts alone never produce it);
    /// - `affinity = Affinity::Orientation { weight: 0.25 }`: chosen over the paper's
    ///   distance-only affinity on the F-formation data (see the crate README).
    pub fn new() -> Self {
        Self(ValidHypothesisParams {
            k: 7,
            intervals: 6,
            percentiles: (10.0, 90.0),
            max_depth: 32,
            min_split_size: 3,
            include_root: true,
            affinity: Affinity::Orientation { weight: 0.25 },
        })
    }

    /// The paper's configuration: as [`HypothesisParams::new`] but with the
    /// distance-only affinity.
    pub fn paper() -> Self {
        Self::new().affinity(Affinity::Distance)
    }

    /// Neighbour rank of the local scale (>= 1).
    pub fn k(mut self, k: usize) -> Self {
        self.0.k = k;
        self
    }

    /// Number of sweep intervals (>= 1).
    pub fn intervals(mut self, intervals: usize) -> Self {
        self.0.intervals = intervals;
        self
    }

    /// The percentile range of the sweep, `0 <= lo <= hi <= 100`.
    pub fn percentiles(mut self, lo: f64, hi: f64) -> Self {
        self.0.percentiles = (lo, hi);
        self
    }

    /// Deepest recursion level (>= 1).
    pub fn max_depth(mut self, depth: usize) -> Self {
        self.0.max_depth = depth;
        self
    }

    /// Smallest node set that is split further (>= 2).
    pub fn min_split_size(mut self, size: usize) -> Self {
        self.0.min_split_size = size;
        self
    }

    /// Whether the whole scene is itself a hypothesis.
    pub fn include_root(mut self, include: bool) -> Self {
        self.0.include_root = include;
        self
    }

    /// The affinity.
    pub fn affinity(mut self, affinity: Affinity) -> Self {
        self.0.affinity = affinity;
        self
    }

    /// Validates the parameters.
    pub fn check(self) -> Result<ValidHypothesisParams> {
        let p = self.0;
        let bad = |name, reason: &str| Err(PartitionError::InvalidParam { name, reason: reason.to_owned() });
        if p.k == 0 {
            return bad("k", "must be at least 1");
        }
        if p.intervals == 0 {
            return bad("intervals", "must be at least 1");
        }
        let (lo, hi) = p.percentiles;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= 100.0) {
            return bad("percentiles", "need 0 <= lo <= hi <= 100");
        }
        if p.max_depth == 0 {
            return bad("max_depth", "must be at least 1");
        }
        if p.min_split_size < 2 {
            return bad("min_split_size", "must be at least 2");
        }
        if let Affinity::Orientation { weight } = p.affinity
            && !(weight.is_finite() && (0.0..=1.0).contains(&weight))
        {
            return bad("affinity.weight", "must be in [0, 1]");
        }
        Ok(p)
    }
}

impl ValidHypothesisParams {
    /// Neighbour rank of the local scale.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Number of sweep intervals.
    pub fn intervals(&self) -> usize {
        self.intervals
    }

    /// The percentile range of the sweep.
    pub fn percentiles(&self) -> (f64, f64) {
        self.percentiles
    }

    /// The affinity.
    pub fn affinity(&self) -> Affinity {
        self.affinity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        let p = HypothesisParams::new().check().unwrap();
        assert_eq!((p.k(), p.intervals(), p.percentiles()), (7, 6, (10.0, 90.0)));
        assert_eq!(HypothesisParams::paper().check().unwrap().affinity(), Affinity::Distance);
    }

    #[test]
    fn each_rule_rejects() {
        let cases: [(HypothesisParams, &str); 8] = [
            (HypothesisParams::new().k(0), "k"),
            (HypothesisParams::new().intervals(0), "intervals"),
            (HypothesisParams::new().percentiles(90.0, 10.0), "percentiles"),
            (HypothesisParams::new().percentiles(-1.0, 10.0), "percentiles"),
            (HypothesisParams::new().percentiles(f64::NAN, 10.0), "percentiles"),
            (HypothesisParams::new().max_depth(0), "max_depth"),
            (HypothesisParams::new().min_split_size(1), "min_split_size"),
            (HypothesisParams::new().affinity(Affinity::Orientation { weight: 1.5 }), "affinity.weight"),
        ];
        for (p, name) in cases {
            match p.check() {
                Err(PartitionError::InvalidParam { name: got, .. }) => assert_eq!(got, name),
                other => panic!("{name}: {other:?}"),
            }
        }
    }
}
