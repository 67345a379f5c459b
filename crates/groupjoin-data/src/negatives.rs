//! Negative hypotheses for training (the paper's section "Hypothesis Ranking"): perturbed
//! copies of the true group, made by removing members, adding non-members, swapping
//! members for non-members and random sampling, each kept only when its F1 with the truth
//! is more than `min_gap` below 1.

use groupjoin_geometry::PersonId;
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, RngExt};

/// F1 of a hypothesis against the true group (0 when either is empty).
pub fn f1(hypothesis: &[PersonId], truth: &[PersonId]) -> f32 {
    if hypothesis.is_empty() || truth.is_empty() {
        return 0.0;
    }
    let common = hypothesis.iter().filter(|id| truth.contains(id)).count() as f32;
    2.0 * common / (hypothesis.len() + truth.len()) as f32
}

/// How a negative was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Perturbation {
    /// Some members removed.
    Remove,
    /// Some non-members added (the nearest first, so that the negatives are hard).
    Add,
    /// Some members swapped for non-members.
    Swap,
    /// A random subset of everyone.
    Random,
}

/// Up to `count` distinct negatives of `truth` among `everyone`, cycling through the four
/// perturbations; `distance(a, b)` orders the non-members an `Add` picks from.
pub fn negatives<R: Rng + ?Sized>(
    rng: &mut R,
    truth: &[PersonId],
    everyone: &[PersonId],
    distance: impl Fn(PersonId, PersonId) -> f64,
    count: usize,
    min_gap: f32,
) -> Vec<Vec<PersonId>> {
    let outside: Vec<PersonId> = everyone.iter().copied().filter(|id| !truth.contains(id)).collect();
    let kinds = [Perturbation::Remove, Perturbation::Add, Perturbation::Swap, Perturbation::Random];
    let mut out: Vec<Vec<PersonId>> = Vec::new();
    for attempt in 0..count * 6 {
        if out.len() == count {
            break;
        }
        let mut h: Vec<PersonId> = truth.to_vec();
        match kinds[attempt % 4] {
            Perturbation::Remove => {
                if truth.len() < 3 {
                    continue;
                }
                let k = rng.random_range(1..=truth.len() - 2);
                h.shuffle(rng);
                h.truncate(truth.len() - k);
            }
            Perturbation::Add => {
                if outside.is_empty() {
                    continue;
                }
                let mut near = outside.clone();
                let d = |id: PersonId| truth.iter().map(|&t| distance(t, id)).fold(f64::INFINITY, f64::min);
                near.sort_by(|a, b| d(*a).total_cmp(&d(*b)));
                let k = rng.random_range(1..=near.len().min(3));
                // Mostly the nearest, sometimes any.
                let pool = &near[..near.len().min(k + 2)];
                h.extend(pool.sample(rng, k).copied());
            }
            Perturbation::Swap => {
                if outside.is_empty() || truth.len() < 2 {
                    continue;
                }
                let k = rng.random_range(1..=truth.len().min(outside.len()).min(3));
                h.shuffle(rng);
                h.truncate(truth.len() - k);
                h.extend(outside.sample(rng, k).copied());
            }
            Perturbation::Random => {
                let k = rng.random_range(2..=everyone.len().max(2));
                h = everyone.sample(rng, k.min(everyone.len())).copied().collect();
            }
        }
        h.sort_unstable();
        h.dedup();
        if h.len() >= 2 && f1(&h, truth) < 1.0 - min_gap && !out.contains(&h) {
            out.push(h);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn negatives_differ_from_the_truth_by_more_than_the_gap() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let truth = [1, 2, 3, 4, 5];
        let everyone: Vec<PersonId> = (0..12).collect();
        let negs = negatives(&mut rng, &truth, &everyone, |a, b| (a as f64 - b as f64).abs(), 8, 0.05);
        assert_eq!(negs.len(), 8);
        for n in &negs {
            assert!(f1(n, &truth) < 0.95, "{n:?}");
            assert!(n.len() >= 2);
        }
        assert!((f1(&[1, 2], &[1, 2, 3, 4]) - 2.0 / 3.0).abs() < 1e-6);
        assert_eq!(f1(&[], &[1]), 0.0);
    }
}
