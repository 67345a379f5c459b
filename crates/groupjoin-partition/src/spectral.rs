//! Recursive spectral bisection with a Fiedler threshold sweep (the paper's section
//! "Hypothesis Generation").
//!
//! For a node set S (starting from everyone):
//! 1. the self-tuning affinity on S: `sigma_i` = distance to the k-th neighbour within S
//!    (k clamped to `|S| - 1`), `A_ij = exp(-d_ij^2 / (sigma_i sigma_j))`, `A_ii = 0`. The
//!    scale is re-tuned on every node set, so that a sub-group is cut at its own scale
//!    rather than at the scale of the whole scene;
//! 2. if S falls apart into several connected components (affinities that underflow,
//!    e.g. a person far from everyone), the components are the split;
//! 3. otherwise the Fiedler vector of `L = I - D^-1 A`, computed through the symmetric
//!    `L_sym = I - D^-1/2 A D^-1/2` with faer (`v = D^-1/2 u_2`), is cut at `intervals + 1`
//!    evenly spaced thresholds between the 10th and the 90th percentile of its values.
//!    Each threshold gives two sides; both are hypotheses;
//! 4. **which cut the recursion descends into** (the paper leaves it open): the cut of
//!    the sweep with the smallest normalised cut `Ncut = cut(A,B)/vol(A) + cut(A,B)/vol(B)`
//!    (Shi & Malik). It is the cut the graph itself finds weakest, so the recursion follows
//!    the most likely group boundary; the other cuts of the sweep are still collected as
//!    hypotheses, which is what buys robustness to ambiguous gaps. Descending into every
//!    cut would make the count exponential;
//! 5. recursion goes on breadth-first until node sets are smaller than
//!    `min_split_size` (default 3; a pair only splits into singletons).
//!
//! Hypotheses are subsets of size >= 2, de-duplicated, each sorted by person id, in the
//! order they are found (coarse to fine). The eigenvector's sign is fixed (its largest
//! entry in magnitude is positive, ties to the lowest index) so the order is
//! deterministic.

use std::collections::{HashSet, VecDeque};

use faer::{Mat, Side};
use groupjoin_geometry::{Person, PersonId};

use crate::error::{PartitionError, Result};
use crate::params::{Affinity, ValidHypothesisParams};

/// Affinities at or below this count as no edge when finding connected components.
const EDGE_EPS: f64 = 1e-12;

/// A candidate group: member ids sorted ascending.
pub type Hypothesis = Vec<PersonId>;

/// The de-duplicated candidate groups of one scene, in the order they were found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct HypothesisSet {
    hypotheses: Vec<Hypothesis>,
}

impl HypothesisSet {
    /// The hypotheses in order.
    pub fn as_slice(&self) -> &[Hypothesis] {
        &self.hypotheses
    }

    /// Iterates over the hypotheses.
    pub fn iter(&self) -> std::slice::Iter<'_, Hypothesis> {
        self.hypotheses.iter()
    }

    /// Number of hypotheses.
    pub fn len(&self) -> usize {
        self.hypotheses.len()
    }

    /// True when there are none (fewer than two people).
    pub fn is_empty(&self) -> bool {
        self.hypotheses.is_empty()
    }

    /// True when the set holds exactly these members (in any order).
    pub fn contains(&self, members: &[PersonId]) -> bool {
        let mut m = members.to_vec();
        m.sort_unstable();
        self.hypotheses.contains(&m)
    }

    /// The hypotheses, consumed.
    pub fn into_vec(self) -> Vec<Hypothesis> {
        self.hypotheses
    }
}

impl<'a> IntoIterator for &'a HypothesisSet {
    type Item = &'a Hypothesis;
    type IntoIter = std::slice::Iter<'a, Hypothesis>;
    fn into_iter(self) -> Self::IntoIter {
        self.hypotheses.iter()
    }
}

struct Collector<'a> {
    ids: &'a [PersonId],
    seen: HashSet<Vec<usize>>,
    out: Vec<Hypothesis>,
}

impl Collector<'_> {
    /// Records a node set (indices sorted ascending) when it has at least two members.
    fn push(&mut self, nodes: &[usize]) {
        if nodes.len() >= 2 && self.seen.insert(nodes.to_vec()) {
            let mut ids: Vec<PersonId> = nodes.iter().map(|&i| self.ids[i]).collect();
            ids.sort_unstable();
            self.out.push(ids);
        }
    }
}

impl ValidHypothesisParams {
    /// Generates the hypotheses for the people of one scene.
    ///
    /// Fewer than two people give an empty set; people at one and the same spot cannot
    /// be told apart and stay together. The set does not depend on the order in which
    /// people are listed: they are taken by id.
    ///
    /// # Errors
    /// [`PartitionError::People`] for a person that
    /// [`groupjoin_geometry::validate_people`] rejects (not finite, out of range, a
    /// repeated id).
    pub fn generate(&self, people: &[Person]) -> Result<HypothesisSet> {
        groupjoin_geometry::validate_people(people)?;
        let people = &crate::by_id(people);
        let n = people.len();
        let ids: Vec<PersonId> = people.iter().map(|p| p.id).collect();
        let mut c = Collector { ids: &ids, seen: HashSet::new(), out: Vec::new() };
        if n < 2 {
            return Ok(HypothesisSet::default());
        }
        let dist = self.distances(people);
        let all: Vec<usize> = (0..n).collect();
        if self.include_root {
            c.push(&all);
        }
        let mut queue = VecDeque::from([(all, 0usize)]);
        while let Some((nodes, depth)) = queue.pop_front() {
            if nodes.len() < self.min_split_size.max(2) || depth >= self.max_depth {
                continue;
            }
            let split = self.split(&nodes, &dist)?;
            for part in split.descend {
                c.push(&part);
                queue.push_back((part, depth + 1));
            }
            for part in &split.others {
                c.push(part);
            }
        }
        Ok(HypothesisSet { hypotheses: c.out })
    }

    /// The pairwise distances the affinity is built on, row-major `n x n`.
    fn distances(&self, people: &[Person]) -> Vec<f64> {
        let n = people.len();
        let mut d = vec![0.0; n * n];
        for i in 0..n {
            for j in (i + 1)..n {
                let value = self.effective_distance(&people[i], &people[j]);
                d[i * n + j] = value;
                d[j * n + i] = value;
            }
        }
        d
    }

    /// The distance between two people that the affinity uses: the ground distance for
    /// [`Affinity::Distance`] or when either facing is unknown, else the blend with the
    /// distance between their o-space points (see [`Affinity::Orientation`]).
    pub fn effective_distance(&self, a: &Person, b: &Person) -> f64 {
        let dp = (a.position - b.position).norm();
        match (self.affinity, a.facing(), b.facing()) {
            (Affinity::Orientation { weight }, Some(fa), Some(fb)) => {
                let oa = a.position + fa * (dp / 2.0);
                let ob = b.position + fb * (dp / 2.0);
                let dobs = (oa - ob).norm();
                ((1.0 - weight) * dp * dp + weight * dobs * dobs).sqrt()
            }
            _ => dp,
        }
    }

    /// Splits one node set (global indices, sorted) into the parts the recursion
    /// descends into and the other sides of the sweep, which are hypotheses only.
    fn split(&self, nodes: &[usize], dist: &[f64]) -> Result<Split> {
        let m = nodes.len();
        let n = (dist.len() as f64).sqrt().round() as usize;
        let d = |a: usize, b: usize| dist[nodes[a] * n + nodes[b]];
        let max_d = (0..m).flat_map(|a| (0..m).map(move |b| (a, b))).map(|(a, b)| d(a, b)).fold(0.0, f64::max);
        if max_d <= 0.0 {
            return Ok(Split::default()); // everyone at one spot: indistinguishable
        }
        // Self-tuning local scales, floored so that coincident neighbours cannot give 0.
        let k = self.k.min(m - 1);
        let floor = max_d * 1e-6;
        let sigma: Vec<f64> = (0..m)
            .map(|a| {
                let mut row: Vec<f64> = (0..m).filter(|&b| b != a).map(|b| d(a, b)).collect();
                row.select_nth_unstable_by(k - 1, f64::total_cmp);
                row[k - 1].max(floor)
            })
            .collect();
        let mut aff = vec![0.0; m * m];
        for a in 0..m {
            for b in (a + 1)..m {
                let v = (-d(a, b).powi(2) / (sigma[a] * sigma[b])).exp();
                aff[a * m + b] = v;
                aff[b * m + a] = v;
            }
        }
        let components = components(&aff, m);
        if components.len() > 1 {
            let descend = components.into_iter().map(|c| c.into_iter().map(|a| nodes[a]).collect()).collect();
            return Ok(Split { descend, others: Vec::new() });
        }
        let degree: Vec<f64> = (0..m).map(|a| aff[a * m..(a + 1) * m].iter().sum()).collect();
        let inv_sqrt: Vec<f64> = degree.iter().map(|&g| 1.0 / g.sqrt()).collect();
        let lsym = Mat::<f64>::from_fn(m, m, |a, b| {
            let off = -aff[a * m + b] * inv_sqrt[a] * inv_sqrt[b];
            if a == b { 1.0 + off } else { off }
        });
        let eig = lsym.self_adjoint_eigen(Side::Lower).map_err(|cause| PartitionError::Eigen { size: m, cause })?;
        let u = eig.U();
        let mut fiedler: Vec<f64> = (0..m).map(|a| u[(a, 1)] * inv_sqrt[a]).collect();
        let pivot = (0..m).fold(0, |best, a| if fiedler[a].abs() > fiedler[best].abs() + 1e-12 { a } else { best });
        if fiedler[pivot] < 0.0 {
            fiedler.iter_mut().for_each(|v| *v = -*v);
        }

        let mut sorted = fiedler.clone();
        sorted.sort_by(f64::total_cmp);
        let (plo, phi) = (percentile(&sorted, self.percentiles.0), percentile(&sorted, self.percentiles.1));
        let mut cuts: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
        for i in 0..=self.intervals {
            let t = plo + (phi - plo) * i as f64 / self.intervals as f64;
            let (left, right): (Vec<usize>, Vec<usize>) = (0..m).partition(|&a| fiedler[a] <= t);
            if left.is_empty() || right.is_empty() || cuts.iter().any(|(l, _)| *l == left) {
                continue;
            }
            cuts.push((left, right));
        }
        if cuts.is_empty() {
            // Percentile thresholds missed every gap (possible for tiny sets): fall back to
            // the largest jump in the sorted Fiedler values.
            let (gap, _) = sorted.windows(2).enumerate().fold((0, f64::NEG_INFINITY), |best, (i, w)| {
                if w[1] - w[0] > best.1 { (i, w[1] - w[0]) } else { best }
            });
            let t = sorted[gap];
            let (left, right): (Vec<usize>, Vec<usize>) = (0..m).partition(|&a| fiedler[a] <= t);
            if left.is_empty() || right.is_empty() {
                return Ok(Split::default());
            }
            cuts.push((left, right));
        }
        let ncut = |left: &[usize], right: &[usize]| {
            let cut: f64 =
                left.iter().flat_map(|&a| right.iter().map(move |&b| (a, b))).map(|(a, b)| aff[a * m + b]).sum();
            let vol = |s: &[usize]| s.iter().map(|&a| degree[a]).sum::<f64>();
            cut / vol(left) + cut / vol(right)
        };
        let best = (0..cuts.len())
            .min_by(|&x, &y| ncut(&cuts[x].0, &cuts[x].1).total_cmp(&ncut(&cuts[y].0, &cuts[y].1)))
            .expect("at least one cut");
        let to_global = |s: &[usize]| -> Vec<usize> { s.iter().map(|&a| nodes[a]).collect() };
        let descend = vec![to_global(&cuts[best].0), to_global(&cuts[best].1)];
        let others = cuts
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != best)
            .flat_map(|(_, (l, r))| [to_global(l), to_global(r)])
            .collect();
        Ok(Split { descend, others })
    }
}

/// The outcome of splitting one node set.
#[derive(Default)]
struct Split {
    /// The parts the recursion goes on with.
    descend: Vec<Vec<usize>>,
    /// The other sides of the sweep: hypotheses, not split further.
    others: Vec<Vec<usize>>,
}

/// Connected components of the graph with edges `aff > EDGE_EPS`, each sorted, in order of
/// their smallest index.
fn components(aff: &[f64], m: usize) -> Vec<Vec<usize>> {
    let mut label = vec![usize::MAX; m];
    let mut out = Vec::new();
    for start in 0..m {
        if label[start] != usize::MAX {
            continue;
        }
        let id = out.len();
        let mut stack = vec![start];
        let mut comp = Vec::new();
        label[start] = id;
        while let Some(a) = stack.pop() {
            comp.push(a);
            for b in 0..m {
                if label[b] == usize::MAX && aff[a * m + b] > EDGE_EPS {
                    label[b] = id;
                    stack.push(b);
                }
            }
        }
        comp.sort_unstable();
        out.push(comp);
    }
    out
}

/// Linear-interpolation percentile (numpy's default) of sorted values.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let pos = q / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}
