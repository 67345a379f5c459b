//! Group matching as the GCFF evaluation defines it (`metrics.md`, "Group detection on
//! F-formation datasets"; Setti et al. 2015, `ff_evalgroups.m`).
//!
//! A detected group D matches a true group G when `|D & G| / max(|D|, |G|) >= T`, with
//! `T = 2/3` ("cardinality") or `T = 1` ("complete"). Singletons are removed from both
//! sides first.

use groupjoin_geometry::PersonId;

/// The cardinality criterion.
pub const T_CARDINALITY: f64 = 2.0 / 3.0;
/// The complete-overlap criterion.
pub const T_COMPLETE: f64 = 1.0;

/// True when `detected` matches `truth` at threshold `t`. Both are sets of ids (any order,
/// no repeats); singletons never match.
pub fn gcff_match(detected: &[PersonId], truth: &[PersonId], t: f64) -> bool {
    if detected.len() < 2 || truth.len() < 2 {
        return false;
    }
    let common = detected.iter().filter(|id| truth.contains(id)).count();
    // A tiny slack so that exactly 2/3 is not lost to rounding.
    common as f64 / detected.len().max(truth.len()) as f64 >= t - 1e-9
}

/// Counts of a group detector over frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DetectionCounts {
    /// True positives.
    pub tp: usize,
    /// False positives.
    pub fp: usize,
    /// False negatives.
    pub fn_: usize,
}

impl DetectionCounts {
    /// Adds one frame: each detected group matching some true group is a TP (each true
    /// group is matched at most once), unmatched detections are FPs, unmatched true
    /// groups FNs.
    pub fn add_frame(&mut self, detected: &[Vec<PersonId>], truth: &[Vec<PersonId>], t: f64) {
        let detected: Vec<&Vec<PersonId>> = detected.iter().filter(|d| d.len() >= 2).collect();
        let truth: Vec<&Vec<PersonId>> = truth.iter().filter(|g| g.len() >= 2).collect();
        let mut used = vec![false; truth.len()];
        let mut tp = 0;
        for d in &detected {
            if let Some(j) = (0..truth.len()).find(|&j| !used[j] && gcff_match(d, truth[j], t)) {
                used[j] = true;
                tp += 1;
            }
        }
        self.tp += tp;
        self.fp += detected.len() - tp;
        self.fn_ += truth.len() - tp;
    }

    /// Precision (1 when nothing was detected and nothing was there).
    pub fn precision(&self) -> f64 {
        ratio(self.tp, self.tp + self.fp)
    }

    /// Recall.
    pub fn recall(&self) -> f64 {
        ratio(self.tp, self.tp + self.fn_)
    }

    /// F1.
    pub fn f1(&self) -> f64 {
        let (p, r) = (self.precision(), self.recall());
        if p + r == 0.0 { 0.0 } else { 2.0 * p * r / (p + r) }
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 1.0 } else { a as f64 / b as f64 }
}

/// Hypothesis recall of one frame: how many true groups (size >= 2) are matched at `t`
/// by at least one hypothesis, and how many true groups there are.
pub fn hypothesis_hits(hypotheses: &[Vec<PersonId>], truth: &[Vec<PersonId>], t: f64) -> (usize, usize) {
    let truth: Vec<&Vec<PersonId>> = truth.iter().filter(|g| g.len() >= 2).collect();
    let hits = truth.iter().filter(|g| hypotheses.iter().any(|h| gcff_match(h, g, t))).count();
    (hits, truth.len())
}

/// Grounding precision, recall and F1 of one scene (`metrics.md`, "Grounding"):
/// `|P & G| / |P|`, `|P & G| / |G|` and their harmonic mean; an empty prediction scores 0.
pub fn grounding_prf(predicted: &[PersonId], truth: &[PersonId]) -> (f64, f64, f64) {
    if predicted.is_empty() || truth.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    let common = predicted.iter().filter(|id| truth.contains(id)).count() as f64;
    let (p, r) = (common / predicted.len() as f64, common / truth.len() as f64);
    let f1 = if p + r == 0.0 { 0.0 } else { 2.0 * p * r / (p + r) };
    (p, r, f1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matching_follows_the_gcff_rule() {
        assert!(gcff_match(&[1, 2, 3], &[1, 2, 3], T_COMPLETE));
        assert!(gcff_match(&[1, 2], &[1, 2, 3], T_CARDINALITY), "2/3 is enough");
        assert!(!gcff_match(&[1, 2], &[1, 2, 3], T_COMPLETE));
        assert!(!gcff_match(&[1, 2], &[1, 2, 3, 4], T_CARDINALITY), "2/4 is not");
        assert!(gcff_match(&[1, 2, 3, 4], &[1, 2, 3], T_CARDINALITY), "3/4 with one extra");
        assert!(!gcff_match(&[1], &[1], T_CARDINALITY), "singletons never match");
    }

    #[test]
    fn detection_counts() {
        let mut c = DetectionCounts::default();
        c.add_frame(&[vec![1, 2], vec![3, 4, 5], vec![7, 8]], &[vec![1, 2], vec![3, 4], vec![9, 10]], T_CARDINALITY);
        assert_eq!(c, DetectionCounts { tp: 2, fp: 1, fn_: 1 });
        assert!((c.f1() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(grounding_prf(&[1, 2, 3, 4], &[1, 2]), (0.5, 1.0, 2.0 / 3.0));
        assert_eq!(grounding_prf(&[], &[1, 2]), (0.0, 0.0, 0.0));
        assert_eq!(hypothesis_hits(&[vec![1, 2, 3], vec![3, 4]], &[vec![1, 2], vec![3, 4], vec![5, 6]], 0.6), (2, 3));
    }
}
