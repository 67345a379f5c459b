//! Single-linkage candidates: the connected components of the graph "distance < t" for
//! every distinct merge distance t, smallest first, i.e. every merge of the single-linkage
//! dendrogram (at most `n - 1` groups). They complement the spectral hypotheses of the
//! paper's section "Hypothesis Generation": a queue of evenly spaced people next to one
//! bystander is a single-linkage cluster even when no balanced spectral cut isolates it.

use groupjoin_geometry::{Person, PersonId};

use crate::{Result, ValidHypothesisParams};

/// Every single-linkage merge (members sorted, in merge order), at most `budget` of them.
pub fn single_linkage(people: &[Person], budget: usize) -> Vec<Vec<PersonId>> {
    let people = &crate::by_id(people);
    let n = people.len();
    let mut pairs: Vec<(f64, usize, usize)> = (0..n)
        .flat_map(|i| ((i + 1)..n).map(move |j| (i, j)))
        .map(|(i, j)| ((people[i].position - people[j].position).norm(), i, j))
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut out: Vec<Vec<PersonId>> = Vec::new();
    let mut k = 0;
    while k < pairs.len() && out.len() < budget {
        // Merge every pair at this exact distance, then read off the changed components.
        let t = pairs[k].0;
        let mut touched = Vec::new();
        while k < pairs.len() && pairs[k].0 == t {
            let (a, b) = (root(&mut parent, pairs[k].1), root(&mut parent, pairs[k].2));
            if a != b {
                parent[a] = b;
                touched.push(b);
            }
            k += 1;
        }
        let mut roots: Vec<usize> = touched.into_iter().map(|r| root(&mut parent, r)).collect();
        roots.sort_unstable();
        roots.dedup();
        for r in roots {
            if out.len() >= budget {
                break;
            }
            let mut members: Vec<PersonId> =
                (0..n).filter(|&i| root(&mut parent, i) == r).map(|i| people[i].id).collect();
            members.sort_unstable();
            if !out.contains(&members) {
                out.push(members);
            }
        }
    }
    out
}

/// `spectral` followed by every single-linkage merge of `people` that is not already
/// among them (compared as sets): the candidates the end-to-end pipeline ranks.
pub fn with_single_linkage(spectral: Vec<Vec<PersonId>>, people: &[Person]) -> Vec<Vec<PersonId>> {
    // Every merge joins two components, so none is a singleton.
    append_new(spectral, single_linkage(people, people.len()))
}

/// `candidates` followed by each of `more` (members sorted) not already among them,
/// compared as sets.
fn append_new(mut candidates: Vec<Vec<PersonId>>, more: Vec<Vec<PersonId>>) -> Vec<Vec<PersonId>> {
    let mut have: Vec<Vec<PersonId>> = candidates
        .iter()
        .map(|h| {
            let mut x = h.clone();
            x.sort_unstable();
            x
        })
        .collect();
    for h in more {
        if !have.contains(&h) {
            have.push(h.clone());
            candidates.push(h);
        }
    }
    candidates
}

/// `candidates` followed by every [`crate::queue_chains`] chain of `people` (default
/// [`crate::ChainParams`]) not already among them, compared as sets.
pub fn with_chains(candidates: Vec<Vec<PersonId>>, people: &[Person]) -> Vec<Vec<PersonId>> {
    append_new(candidates, crate::queue_chains(people, &crate::ChainParams::default()))
}

/// `candidates` followed by each one's [`crate::attending_core`], each one without a
/// single stray ([`crate::attending::without_one_stray`]) and each one's
/// [`crate::facing_core`] (default [`crate::AttendingParams`]) not already
/// among them, compared as sets.
pub fn with_attending(candidates: Vec<Vec<PersonId>>, people: &[Person]) -> Vec<Vec<PersonId>> {
    let params = crate::AttendingParams::default();
    let cores: Vec<Vec<PersonId>> = candidates
        .iter()
        .flat_map(|c| {
            let mut more = crate::attending::without_one_stray(c, people, &params);
            more.extend(crate::attending_core(c, people, &params));
            more.extend(crate::facing_core(c, people, &params));
            more
        })
        .collect();
    append_new(candidates, cores)
}

/// The candidates the end-to-end pipeline ranks: the spectral hypotheses of `params`,
/// then the new single-linkage merges, then their cores of members attending together
/// ([`with_attending`]), then the new queue chains (attending by construction).
///
/// # Errors
/// As [`ValidHypothesisParams::generate`].
pub fn pipeline_candidates(params: &ValidHypothesisParams, people: &[Person]) -> Result<Vec<Vec<PersonId>>> {
    Ok(with_chains(with_attending(spectral_and_linkage(params, people)?, people), people))
}

/// The spectral hypotheses of `params` followed by the new single-linkage merges (the
/// pipeline adds the queue chains: [`pipeline_candidates`]).
///
/// # Errors
/// As [`ValidHypothesisParams::generate`].
pub fn spectral_and_linkage(params: &ValidHypothesisParams, people: &[Person]) -> Result<Vec<Vec<PersonId>>> {
    Ok(with_single_linkage(params.generate(people)?.as_slice().to_vec(), people))
}

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_geometry::math::Point2;

    #[test]
    fn merges_in_distance_order_and_union_skips_repeats() {
        let at = |id, x: f64| Person::new(id, Point2::new(x, 0.0), None);
        let people = [at(0, 0.0), at(1, 0.5), at(2, 1.5), at(3, 5.0)];
        assert_eq!(single_linkage(&people, 10), vec![vec![0, 1], vec![0, 1, 2], vec![0, 1, 2, 3]]);
        assert_eq!(single_linkage(&people, 1), vec![vec![0, 1]]);
        let union = with_single_linkage(vec![vec![1, 0], vec![2, 3]], &people);
        assert_eq!(union, vec![vec![1, 0], vec![2, 3], vec![0, 1, 2], vec![0, 1, 2, 3]]);
    }
}
