//! Ranking in crowds. The GeoEncoder attends person to person for every hypothesis
//! (the paper's section "Hypothesis Ranking"), so a whole-scene pass costs candidates x
//! people^2: 208 people took 10.6 s and 3.9 GB. A group is decided by the people around
//! it, so beyond [`LOCAL_CONTEXT`] people each hypothesis is ranked in its own local
//! scene: its members and the people nearest to them, up to [`LOCAL_CONTEXT`] in all,
//! with every landmark and the same robot. The cost per hypothesis is then bounded, and
//! hypotheses are scored [`CHUNK`] at a time, so memory is bounded too. Scenes up to
//! [`LOCAL_CONTEXT`] people are ranked whole, exactly as before.

use candle_core::{DType, Tensor};
use groupjoin_geometry::{Person, PersonId};
use groupjoin_social::Topology;

use crate::features::{self, SceneFeatures, SceneInput, TextFeatures};
use crate::model::{GeoEncoder, HYPOTHESIS_FEATURES};
use crate::{RankerError, Ranking, Result};

/// The most people a hypothesis is ranked among (members first); a scene this size or
/// smaller is ranked whole. Training scenes hold 4 to about 40 people; 32 keep a 200-person scene within 100 ms.
pub const LOCAL_CONTEXT: usize = 32;

/// Hypotheses scored per forward pass in a crowd.
pub const CHUNK: usize = 64;

/// The local scene of `hypothesis`: its members and the nearest others (by distance to
/// the nearest member), up to [`LOCAL_CONTEXT`] people, in `people`'s order.
pub fn local_people(people: &[Person], hypothesis: &[PersonId]) -> Vec<Person> {
    let members: Vec<&Person> = people.iter().filter(|p| hypothesis.contains(&p.id)).collect();
    let mut others: Vec<(f64, usize)> = people
        .iter()
        .enumerate()
        .filter(|(_, p)| !hypothesis.contains(&p.id))
        .map(|(i, p)| (members.iter().map(|m| (m.position - p.position).norm()).fold(f64::INFINITY, f64::min), i))
        .collect();
    let room = LOCAL_CONTEXT.saturating_sub(members.len());
    if others.len() > room {
        others.select_nth_unstable_by(room, |a, b| a.0.total_cmp(&b.0));
        others.truncate(room);
    }
    let mut keep: Vec<usize> = others.into_iter().map(|(_, i)| i).collect();
    keep.extend(people.iter().enumerate().filter(|(_, p)| hypothesis.contains(&p.id)).map(|(i, _)| i));
    keep.sort_unstable();
    keep.into_iter().map(|i| people[i]).collect()
}

/// Ranks `hypotheses` of a crowd, each in its local scene (see the module docs), with an
/// optional per-hypothesis `prior` added to the scores.
///
/// # Errors
/// As [`crate::Ranker::rank`].
pub fn rank_local(
    model: &GeoEncoder,
    scene: &SceneInput<'_>,
    text: &TextFeatures,
    hypotheses: &[Vec<PersonId>],
    prior: Option<&[f32]>,
) -> Result<Ranking> {
    if hypotheses.is_empty() {
        return Err(RankerError::NoHypotheses);
    }
    let cfg = model.config();
    let device = groupjoin_nn::device();
    let (mut scores, mut topology) = (Vec::with_capacity(hypotheses.len()), Vec::with_capacity(hypotheses.len()));
    for chunk in hypotheses.chunks(CHUNK) {
        let mut feats: Vec<SceneFeatures> = Vec::with_capacity(chunk.len());
        let mut members = Vec::with_capacity(chunk.len());
        for h in chunk {
            let people = local_people(scene.people, h);
            let f = features::scene_features(&SceneInput { people: &people, ..*scene }, cfg.scale, cfg.text_dim)?;
            members.push(f.member_indices(h)?);
            feats.push(f);
        }
        let refs: Vec<&SceneFeatures> = feats.iter().collect();
        let batch = features::scene_batch(&refs, &vec![text; chunk.len()], cfg.text_dim, &device)?;
        let (p, l) = (batch.people.dim(1)?, batch.landmarks.dim(1)?);
        let enc = model.encode(&batch)?;
        let n = chunk.len();
        let membership: Vec<u32> =
            feats.iter().zip(&members).flat_map(|(f, m)| features::membership_row(f, m, p, l)).collect();
        let membership = Tensor::from_vec(membership, (n, p + l), &device)?;
        let rows = Tensor::arange(0u32, n as u32, &device)?;
        let stats: Vec<f32> =
            feats.iter().zip(&members).flat_map(|(f, m)| features::hypothesis_features(f, m)).collect();
        let stats = Tensor::from_vec(stats, (n, HYPOTHESIS_FEATURES), &device)?;
        let (s, t) = model.score(&enc, &rows, &membership, &stats)?;
        scores.extend(s.to_vec1::<f32>()?);
        topology.extend(candle_nn::ops::softmax(&t.to_dtype(DType::F32)?, 1)?.to_vec2::<f32>()?);
    }
    if scores.iter().any(|s| !s.is_finite()) {
        return Err(RankerError::NonFiniteScore);
    }
    if let Some(prior) = prior {
        if prior.len() != scores.len() {
            return Err(RankerError::BadHypothesis { index: prior.len().min(scores.len()) });
        }
        scores.iter_mut().zip(prior).for_each(|(s, p)| *s += p);
    }
    let best = (0..scores.len()).max_by(|&a, &b| scores[a].total_cmp(&scores[b])).unwrap_or(0);
    let probs = &topology[best];
    let t = (0..Topology::COUNT).max_by(|&a, &b| probs[a].total_cmp(&probs[b])).unwrap_or(0);
    let topology_probs = std::array::from_fn(|k| probs.get(k).copied().unwrap_or(0.0));
    Ok(Ranking { scores, best, topology: Topology::ALL[t], topology_probs })
}

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_geometry::math::Point2;

    #[test]
    fn the_local_scene_keeps_members_and_their_nearest_neighbours() {
        let people: Vec<Person> =
            (0..100).map(|i| Person::new(i, Point2::new(f64::from(i) * 0.5, 0.0), None)).collect();
        let local = local_people(&people, &[50, 51]);
        assert_eq!(local.len(), LOCAL_CONTEXT);
        assert!(local.iter().any(|p| p.id == 50) && local.iter().any(|p| p.id == 51));
        assert!(local.iter().all(|p| (f64::from(p.id) - 50.5).abs() <= 21.0), "only the nearest");
        assert!(local.windows(2).all(|w| w[0].id < w[1].id), "in the scene's order");
        let few = &people[..10];
        assert_eq!(local_people(few, &[3]).len(), 10);
    }
}
