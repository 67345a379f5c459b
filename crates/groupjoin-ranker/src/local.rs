//! Ranking in crowds. The paper's GeoEncoder attends person to person for every
//! hypothesis (the paper's section "Hypothesis Ranking"), so a whole-scene pass costs
//! candidates x people^2: 208 people took 10.6 s and 3.9 GB. A group is decided by the
//! people around it, so beyond [`LOCAL_CONTEXT`] people each hypothesis of up to
//! [`MAX_CROWD_GROUP`] members is ranked in its own local scene: its members and the
//! people nearest to them, up to [`LOCAL_CONTEXT`] in all, with every landmark and the
//! same robot. The scene pass runs once for the whole crowd and the local scenes are
//! cut from it ([`crate::model::Encoded::local`]): with [`Readout::PerHypothesis`] it
//! never attends token to token, so this equals encoding each local scene alone; with
//! [`Readout::Shared`] its self-attention lets each token see its [`LOCAL_CONTEXT`]
//! nearest people of the whole crowd. The hypothesis pass runs on [`CHUNK`] (or
//! [`SHARED_CHUNK`]) local scenes at a time, so time and memory grow linearly with the
//! candidates. Scenes up to [`LOCAL_CONTEXT`] people are ranked whole, exactly as before.

use candle_core::{DType, Tensor};
use groupjoin_geometry::{Person, PersonId};
use groupjoin_social::Topology;

use crate::features::{self, SceneFeatures, SceneInput, TextFeatures};
use crate::model::{GeoEncoder, HYPOTHESIS_FEATURES, Readout};
use crate::{RankerError, Ranking, Result};

/// The most people a hypothesis is ranked among (members first); a scene this size or
/// smaller is ranked whole. Training scenes hold 4 to about 40 people.
pub const LOCAL_CONTEXT: usize = 32;

/// Hypotheses scored per forward pass in a crowd by a [`Readout::PerHypothesis`] model
/// (16 and 64 were slower on 2 cores).
pub const CHUNK: usize = 32;

/// Hypotheses scored per forward pass in a crowd by a [`Readout::Shared`] model, whose
/// readout is cheap enough that fewer, bigger passes save candle's per-op overhead (the
/// 200-person crowd of `examples/crowd.rs`, about 1,050 ranked candidates, ranked in a
/// median 61 to 66 ms with 512, 64 to 68 with 384 and 67 to 80 with 256, same runs).
pub const SHARED_CHUNK: usize = 512;

/// The largest candidate ranked in a crowd: bigger ones (halves of the crowd, most of
/// them) would each be a scene of their own size, and are given [`UNRANKED`].
pub const MAX_CROWD_GROUP: usize = 24;

/// The score of a candidate not ranked, below any the network gives (cosines are at
/// least -1).
pub const UNRANKED: f32 = -2.0;

/// The local scene of `hypothesis`: its members and the nearest others (by distance to
/// the nearest member), up to [`LOCAL_CONTEXT`] people, as indices into `people`,
/// ascending (so in `people`'s order).
pub fn local_indices(people: &[Person], hypothesis: &[PersonId]) -> Vec<usize> {
    let members: Vec<usize> = (0..people.len()).filter(|&i| hypothesis.contains(&people[i].id)).collect();
    local_set(people, &members)
}

/// [`local_indices`] with the members given as indices into `people`.
fn local_set(people: &[Person], members: &[usize]) -> Vec<usize> {
    let mut is_member = vec![false; people.len()];
    members.iter().for_each(|&m| is_member[m] = true);
    let mut others: Vec<(f64, usize)> = (0..people.len())
        .filter(|&i| !is_member[i])
        // Squared distances order the same and spare a root per pair.
        .map(|i| {
            let p = people[i].position;
            (members.iter().map(|&m| (people[m].position - p).norm_squared()).fold(f64::INFINITY, f64::min), i)
        })
        .collect();
    let room = LOCAL_CONTEXT.saturating_sub(members.len());
    if others.len() > room {
        others.select_nth_unstable_by(room, |a, b| a.0.total_cmp(&b.0));
        others.truncate(room);
    }
    let mut keep: Vec<usize> = others.into_iter().map(|(_, i)| i).collect();
    keep.extend_from_slice(members);
    keep.sort_unstable();
    keep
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
    // Candidates too big for a crowd keep a score below any the network gives.
    let mut scores = vec![UNRANKED; hypotheses.len()];
    let mut topology = vec![vec![1.0 / Topology::COUNT as f32; Topology::COUNT]; hypotheses.len()];
    let ranked: Vec<usize> = (0..hypotheses.len()).filter(|&i| hypotheses[i].len() <= MAX_CROWD_GROUP).collect();
    // The scene pass once: person tokens do not attend to one another there.
    let full = features::scene_features(scene, cfg.scale, cfg.text_dim)?;
    let token_of = full.token_index();
    let batch = features::scene_batch(&[&full], &[text], cfg.text_dim, &device)?;
    let persons = batch.people.dim(1)?;
    let landmarks = batch.landmarks.dim(1)?;
    let encoded = model.encode(&batch)?;
    let chunk = match cfg.readout {
        Readout::PerHypothesis => CHUNK,
        Readout::Shared => SHARED_CHUNK,
    };
    for indices in ranked.chunks(chunk) {
        let mut feats: Vec<SceneFeatures> = Vec::with_capacity(indices.len());
        let (mut members, mut sets) = (Vec::with_capacity(indices.len()), Vec::with_capacity(indices.len()));
        for &i in indices {
            // The members' token indices in the whole scene, in the hypothesis's order.
            let whole = full.member_indices_in(&hypotheses[i], &token_of)?;
            let mut sorted = whole.clone();
            sorted.sort_unstable();
            sorted.dedup();
            let set = local_set(scene.people, &sorted);
            // `set` is ascending and holds every member.
            members.push(whole.iter().map(|m| set.binary_search(m).unwrap_or_default()).collect::<Vec<_>>());
            feats.push(full.local_geometry(&set));
            sets.push(set);
        }
        let enc = encoded.local(&sets, persons)?;
        let (n, p) = (indices.len(), sets.iter().map(Vec::len).max().unwrap_or(0));
        let membership: Vec<u32> =
            feats.iter().zip(&members).flat_map(|(f, m)| features::membership_row(f, m, p, landmarks)).collect();
        let membership = Tensor::from_vec(membership, (n, p + landmarks), &device)?;
        let rows = Tensor::arange(0u32, n as u32, &device)?;
        let stats: Vec<f32> =
            feats.iter().zip(&members).flat_map(|(f, m)| features::hypothesis_features(f, m)).collect();
        let stats = Tensor::from_vec(stats, (n, HYPOTHESIS_FEATURES), &device)?;
        let (s, t) = model.score(&enc, &rows, &membership, &stats)?;
        let probs = candle_nn::ops::softmax(&t.to_dtype(DType::F32)?, 1)?.to_vec2::<f32>()?;
        for ((&i, s), p) in indices.iter().zip(s.to_vec1::<f32>()?).zip(probs) {
            (scores[i], topology[i]) = (s, p);
        }
    }
    Ranking::pick(scores, prior, |best| Ok(std::mem::take(&mut topology[best])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Config;
    use crate::features::LandmarkInput;
    use candle_nn::{VarBuilder, VarMap};
    use groupjoin_geometry::Pose2;
    use groupjoin_geometry::math::Point2;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn a_scene_within_the_context_ranks_locally_as_it_does_whole() {
        // Every local scene then holds everyone: the gathered encoding must give the
        // whole-scene scores, padding and all.
        for readout in [Readout::PerHypothesis, Readout::Shared] {
            let cfg = Config { readout, dim: 16, heads: 2, embed_dim: 24, text_dim: 12, ..Config::default() };
            ranks_locally_as_whole(&cfg);
        }
    }

    /// A model of `cfg` with its variables drawn from `seed`.
    fn seeded_model(cfg: &Config, seed: u64) -> GeoEncoder {
        let varmap = VarMap::new();
        let model =
            GeoEncoder::new(cfg, VarBuilder::from_varmap(&varmap, DType::F32, &candle_core::Device::Cpu)).unwrap();
        crate::train::reseed(&varmap, seed).unwrap();
        crate::train::stir_zeros(&varmap, seed);
        model
    }

    fn ranks_locally_as_whole(cfg: &Config) {
        let model = seeded_model(cfg, 3);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let people: Vec<Person> = (0..9)
            .map(|i| Person::new(i, Point2::new(rng.random_range(-4.0..4.0), rng.random_range(-4.0..4.0)), Some(0.3)))
            .collect();
        let label: Vec<f32> = (0..cfg.text_dim).map(|_| rng.random_range(-0.1..0.1)).collect();
        let landmarks = [LandmarkInput { label_embedding: label, outline: vec![Point2::new(1.0, 2.0)] }];
        let scene = SceneInput { robot: Pose2::new(0.5, -0.5, 0.3), people: &people, landmarks: &landmarks };
        let text = TextFeatures::random(&mut rng, 5, cfg.text_dim);
        let hypotheses = vec![vec![0, 1, 2], vec![3, 4], vec![5, 6, 7, 8], vec![0, 8]];
        let local = rank_local(&model, &scene, &text, &hypotheses, None).unwrap();
        let features = features::scene_features(&scene, cfg.scale, cfg.text_dim).unwrap();
        let members: Vec<Vec<usize>> = hypotheses.iter().map(|h| features.member_indices(h).unwrap()).collect();
        let whole = crate::rank_features_with(&model, &features, &text, &members).unwrap();
        for (a, b) in local.scores.iter().zip(&whole.scores) {
            assert!((a - b).abs() < 1e-5, "{:?} vs {:?}", local.scores, whole.scores);
        }
        assert_eq!(local.best, whole.best);
    }

    #[test]
    fn in_a_crowd_people_beyond_every_local_context_change_nothing() {
        // The shared readout's scene pass lets each token attend to its nearest people
        // only, so a far-off crowd changes neither the tokens nor the local scenes.
        let cfg = Config { dim: 16, heads: 2, embed_dim: 24, text_dim: 12, ..Config::default() };
        assert_eq!(cfg.readout, Readout::Shared);
        let model = seeded_model(&cfg, 5);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let near: Vec<Person> = (0..40)
            .map(|i| {
                let at = Point2::new(f64::from(i % 8) * 0.6, f64::from(i / 8) * 0.6);
                Person::new(i, at, Some(rng.random_range(-3.0..3.0)))
            })
            .collect();
        let mut all = near.clone();
        all.extend((40..70).map(|i| Person::new(i, Point2::new(60.0 + f64::from(i), 30.0), Some(0.0))));
        let text = TextFeatures::random(&mut rng, 4, cfg.text_dim);
        let hypotheses = vec![vec![0, 1, 2], vec![8, 9, 16, 17], vec![39]];
        let rank = |people: &[Person]| {
            let scene = SceneInput { robot: Pose2::new(1.0, -2.0, 0.4), people, landmarks: &[] };
            rank_local(&model, &scene, &text, &hypotheses, None).unwrap().scores
        };
        let (alone, crowded) = (rank(&near), rank(&all));
        for (a, b) in alone.iter().zip(&crowded) {
            assert!((a - b).abs() < 1e-5, "{alone:?} vs {crowded:?}");
        }
    }

    #[test]
    fn local_scenes_of_a_crowd_score_as_their_gathered_tokens_do() {
        // The shared readout never builds per-hypothesis keys and values for local scenes
        // (it works through the crowd's tokens); it must give what the gathered local
        // scenes give, with padding (sets of unequal size) and rows in any order.
        for gaze_features in [false, true] {
            let cfg = Config { dim: 16, heads: 2, embed_dim: 24, text_dim: 12, gaze_features, ..Config::default() };
            factorised_scores_as_gathered(&cfg);
        }
    }

    fn factorised_scores_as_gathered(cfg: &Config) {
        let cfg = cfg.clone();
        assert_eq!(cfg.readout, Readout::Shared);
        let model = seeded_model(&cfg, 7);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let people: Vec<Person> = (0..45)
            .map(|i| {
                let at = Point2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
                Person::new(i, at, (i % 5 != 0).then(|| rng.random_range(-3.0..3.0)))
            })
            .collect();
        let label: Vec<f32> = (0..cfg.text_dim).map(|_| rng.random_range(-0.1..0.1)).collect();
        let landmarks = [LandmarkInput { label_embedding: label, outline: vec![Point2::new(1.0, 2.0)] }];
        let scene = SceneInput { robot: Pose2::new(0.5, -0.5, 0.3), people: &people, landmarks: &landmarks };
        let text = TextFeatures::random(&mut rng, 5, cfg.text_dim);
        let full = features::scene_features(&scene, cfg.scale, cfg.text_dim).unwrap();
        let device = candle_core::Device::Cpu;
        let batch = features::scene_batch(&[&full], &[&text], cfg.text_dim, &device).unwrap();
        let encoded = model.encode(&batch).unwrap();
        let hypotheses: [&[usize]; 3] = [&[0, 1, 2], &[10, 11], &[20, 30, 40, 44]];
        let sets: Vec<Vec<usize>> = hypotheses.iter().map(|h| local_set(&people, h)).collect();
        let sets = vec![sets[0][..12].to_vec(), sets[1].clone(), sets[2][..20].to_vec()];
        let local = encoded.local(&sets, people.len()).unwrap();
        let p = sets.iter().map(Vec::len).max().unwrap();
        let rows = [2u32, 0, 1, 2];
        let (mut membership, mut stats) = (Vec::new(), Vec::new());
        for &r in &rows {
            let f = full.local_geometry(&sets[r as usize]);
            let m: Vec<usize> = (0..2).collect();
            membership.extend(features::membership_row(&f, &m, p, 1));
            stats.extend(features::hypothesis_features(&f, &m));
        }
        let membership = Tensor::from_vec(membership, (rows.len(), p + 1), &device).unwrap();
        let stats = Tensor::from_vec(stats, (rows.len(), HYPOTHESIS_FEATURES), &device).unwrap();
        let rows = Tensor::new(&rows, &device).unwrap();
        let score = |enc: &crate::model::Encoded| {
            let (s, t) = model.score(enc, &rows, &membership, &stats).unwrap();
            (s.to_vec1::<f32>().unwrap(), t.flatten_all().unwrap().to_vec1::<f32>().unwrap())
        };
        let (factorised, direct) = (score(&local), score(&local.materialised().unwrap()));
        for (a, b) in factorised.0.iter().chain(&factorised.1).zip(direct.0.iter().chain(&direct.1)) {
            assert!((a - b).abs() < 1e-5, "{factorised:?} vs {direct:?}");
        }
    }

    #[test]
    fn the_local_scene_keeps_members_and_their_nearest_neighbours() {
        let people: Vec<Person> =
            (0..100).map(|i| Person::new(i, Point2::new(f64::from(i) * 0.5, 0.0), None)).collect();
        let local: Vec<Person> = local_indices(&people, &[50, 51]).into_iter().map(|i| people[i]).collect();
        assert_eq!(local.len(), LOCAL_CONTEXT);
        assert!(local.iter().any(|p| p.id == 50) && local.iter().any(|p| p.id == 51));
        assert!(local.iter().all(|p| (f64::from(p.id) - 50.5).abs() <= 21.0), "only the nearest");
        assert!(local.windows(2).all(|w| w[0].id < w[1].id), "in the scene's order");
        let few = &people[..10];
        assert_eq!(local_indices(few, &[3]).len(), 10);
    }
}
