//! Hypothesis recall of candidate-group generators on the F-formation datasets
//! (`metrics.md`: the fraction of true groups matched at T = 2/3 and T = 1 by at least
//! one hypothesis, next to the mean number of hypotheses per frame), with the two
//! references the evaluation asks for:
//!
//! - **connected components**: the components of the graph "distance < t" for every
//!   threshold t of a sweep over the distinct single-linkage merge distances, smallest
//!   first, collected until the spectral generator's hypothesis count for the same frame
//!   is reached (the same budget). The full sweep is the single-linkage hierarchy, at most
//!   `n - 1` groups, so the budget only ever truncates it;
//! - **exhaustive**: every subset of size >= 2, the ceiling (recall 1 by construction,
//!   `2^n - 1 - n` hypotheses).

use groupjoin_geometry::{Person, PersonId};
use groupjoin_partition::{Affinity, HypothesisParams, ValidHypothesisParams};

use crate::error::Result;
use crate::fformation::Dataset;
use crate::groups::{T_CARDINALITY, T_COMPLETE, hypothesis_hits};

/// One row of the recall table.
#[derive(Debug, Clone, PartialEq)]
pub struct RecallRow {
    /// Dataset name.
    pub dataset: String,
    /// Method label (`spectral/distance`, `spectral/orientation`, `components`, `exhaustive`).
    pub method: String,
    /// Sweep intervals, for the spectral methods and the baseline that shares their budget.
    pub intervals: Option<usize>,
    /// Hypothesis recall at T = 2/3.
    pub recall_cardinality: f64,
    /// Hypothesis recall at T = 1.
    pub recall_complete: f64,
    /// Mean hypotheses per frame.
    pub mean_hypotheses: f64,
    /// Mean people per frame.
    pub mean_people: f64,
    /// Largest hypotheses-per-person ratio over frames with people.
    pub max_ratio: f64,
    /// True groups evaluated.
    pub groups: usize,
}

/// Candidate groups from connected components over a distance-threshold sweep, capped at
/// `budget` (see the module docs); [`groupjoin_partition::single_linkage`].
pub fn connected_component_hypotheses(people: &[Person], budget: usize) -> Vec<Vec<PersonId>> {
    groupjoin_partition::single_linkage(people, budget)
}

struct Acc {
    hits23: usize,
    hits1: usize,
    groups: usize,
    hyps: usize,
    people: usize,
    frames: usize,
    max_ratio: f64,
}

impl Acc {
    fn new() -> Self {
        Self { hits23: 0, hits1: 0, groups: 0, hyps: 0, people: 0, frames: 0, max_ratio: 0.0 }
    }

    fn add(&mut self, hyps: &[Vec<PersonId>], n_hyps: usize, people: usize, truth: &[Vec<PersonId>]) {
        let (h23, g) = hypothesis_hits(hyps, truth, T_CARDINALITY);
        let (h1, _) = hypothesis_hits(hyps, truth, T_COMPLETE);
        self.hits23 += h23;
        self.hits1 += h1;
        self.groups += g;
        self.hyps += n_hyps;
        self.people += people;
        self.frames += 1;
        if people > 0 {
            self.max_ratio = self.max_ratio.max(n_hyps as f64 / people as f64);
        }
    }

    fn row(&self, dataset: &str, method: &str, intervals: Option<usize>) -> RecallRow {
        let frames = self.frames.max(1) as f64;
        let groups = self.groups.max(1) as f64;
        RecallRow {
            dataset: dataset.to_owned(),
            method: method.to_owned(),
            intervals,
            recall_cardinality: self.hits23 as f64 / groups,
            recall_complete: self.hits1 as f64 / groups,
            mean_hypotheses: self.hyps as f64 / frames,
            mean_people: self.people as f64 / frames,
            max_ratio: self.max_ratio,
            groups: self.groups,
        }
    }
}

/// Runs the spectral generator with `params` over a dataset: its row, and the number of
/// hypotheses it made for each frame (the budget of the baseline).
pub fn spectral_row(dataset: &Dataset, label: &str, params: &ValidHypothesisParams) -> Result<(RecallRow, Vec<usize>)> {
    let mut acc = Acc::new();
    let mut budgets = Vec::with_capacity(dataset.frames.len());
    for f in &dataset.frames {
        let set = params.generate(&f.people)?;
        acc.add(set.as_slice(), set.len(), f.people.len(), &f.groups);
        budgets.push(set.len());
    }
    Ok((acc.row(&dataset.name, label, Some(params.intervals())), budgets))
}

/// The connected-components baseline with a per-frame budget.
pub fn components_row(dataset: &Dataset, budgets: &[usize], intervals: Option<usize>) -> RecallRow {
    let mut acc = Acc::new();
    for (f, &budget) in dataset.frames.iter().zip(budgets) {
        let hyps = connected_component_hypotheses(&f.people, budget);
        acc.add(&hyps, hyps.len(), f.people.len(), &f.groups);
    }
    acc.row(&dataset.name, "components", intervals)
}

/// The exhaustive ceiling: every subset of size >= 2.
pub fn exhaustive_row(dataset: &Dataset) -> RecallRow {
    let mut acc = Acc::new();
    for f in &dataset.frames {
        let n = f.people.len() as u32;
        let all = if n < 2 { 0 } else { (1usize << n) - 1 - n as usize };
        // Every true group is itself a subset: the truth stands in for the hypotheses.
        acc.add(&f.groups, all, f.people.len(), &f.groups);
    }
    acc.row(&dataset.name, "exhaustive", None)
}

/// The recall table for one dataset: the spectral generator with the paper's
/// distance-only affinity and with the default orientation-aware one at each number of
/// intervals, the connected-components baseline at the default's budget, and the
/// exhaustive ceiling.
pub fn recall_rows(dataset: &Dataset, intervals: &[usize]) -> Result<Vec<RecallRow>> {
    let mut rows = Vec::new();
    for &iv in intervals {
        let paper = HypothesisParams::paper().intervals(iv).check()?;
        rows.push(spectral_row(dataset, "spectral/distance", &paper)?.0);
        let default = HypothesisParams::new().intervals(iv).check()?;
        let (row, budgets) = spectral_row(dataset, "spectral/orientation", &default)?;
        rows.push(row);
        rows.push(components_row(dataset, &budgets, Some(iv)));
    }
    rows.push(exhaustive_row(dataset));
    Ok(rows)
}

/// The orientation-aware affinity at several blend weights (0 is the distance-only
/// affinity), at the default number of intervals: the sweep that chose the default.
pub fn weight_rows(dataset: &Dataset, weights: &[f64]) -> Result<Vec<RecallRow>> {
    weights
        .iter()
        .map(|&weight| {
            let params = HypothesisParams::new().affinity(Affinity::Orientation { weight }).check()?;
            Ok(spectral_row(dataset, &format!("orientation w={weight}"), &params)?.0)
        })
        .collect()
}

/// Renders rows as a Markdown table.
pub fn markdown_table(rows: &[RecallRow]) -> String {
    let mut s = String::from(
        "| dataset | method | intervals | recall T=2/3 | recall T=1 | mean H/frame | mean N | max H/N |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let iv = r.intervals.map_or_else(|| "-".to_owned(), |i| i.to_string());
        s += &format!(
            "| {} | {} | {} | {:.3} | {:.3} | {:.1} | {:.1} | {:.2} |\n",
            r.dataset,
            r.method,
            iv,
            r.recall_cardinality,
            r.recall_complete,
            r.mean_hypotheses,
            r.mean_people,
            r.max_ratio
        );
    }
    s
}
