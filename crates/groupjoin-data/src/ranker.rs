//! Training and evaluation data of the ranker (the paper's section "Hypothesis
//! Ranking"): simulated multi-group scenes, each with its true group first, up to
//! [`SPECTRAL_NEGATIVES`] spectral candidates and [`PERTURBED_NEGATIVES`] perturbed
//! copies of the truth ([`crate::negatives`]), and an instruction that describes another
//! group for the text-pair term.

use std::collections::HashMap;

use groupjoin_geometry::Person;
use groupjoin_ranker::features::scene_features;
use groupjoin_ranker::local::{LOCAL_CONTEXT, local_indices};
use groupjoin_ranker::train::Sample;
use groupjoin_ranker::{
    Config, GeoEncoder, LandmarkInput, Ranking, SceneFeatures, SceneInput, TextFeatures, ranking_viewpoint,
};
use groupjoin_scene::{Scene, Topology};
use groupjoin_sim::language;
use groupjoin_sim::{SimParams, Simulated, Split, Variation, detailed_at};
use groupjoin_text::{EmbeddingCache, TextEncoder};
use rand::seq::IndexedRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::Result;
use crate::negatives::{f1, negatives};

/// Spectral candidates kept per training scene, besides the truth.
pub const SPECTRAL_NEGATIVES: usize = 8;
/// Perturbed copies of the truth per training scene.
pub const PERTURBED_NEGATIVES: usize = 6;
/// Smallest F1 gap between a negative and the truth.
pub const MIN_NEGATIVE_GAP: f32 = 0.05;
/// Texts per encoder pass.
pub const ENCODE_CHUNK: usize = 64;

/// Landmark label embeddings, each label encoded once.
#[derive(Debug)]
pub struct Labels<'a> {
    encoder: &'a TextEncoder,
    cache: EmbeddingCache,
}

impl<'a> Labels<'a> {
    /// An empty cache over `encoder`.
    pub fn new(encoder: &'a TextEncoder) -> Self {
        Self { encoder, cache: EmbeddingCache::with_capacity(usize::MAX) }
    }

    /// The place `instruction` names ([`groupjoin_ranker::evidence::named_place`]) and its
    /// embedding, `None` when it names none.
    ///
    /// # Errors
    /// The encoder's.
    pub fn place(&self, instruction: &str) -> Result<Option<(String, Vec<f32>)>> {
        let Some(place) = groupjoin_ranker::evidence::named_place(instruction) else { return Ok(None) };
        let embedding = self.cache.embed_all(self.encoder, &[place.as_str()])?.pop().unwrap_or_default();
        Ok(Some((place, embedding)))
    }

    /// The ranker's landmark inputs of a scene.
    ///
    /// # Errors
    /// The encoder's, for a blank label.
    pub fn landmarks(&self, scene: &Scene) -> Result<Vec<LandmarkInput>> {
        let labels: Vec<&str> = scene.landmarks.iter().map(|l| l.label.as_str()).collect();
        let embedded = self.cache.embed_all(self.encoder, &labels)?;
        Ok(scene
            .landmarks
            .iter()
            .zip(embedded)
            .map(|(l, label_embedding)| LandmarkInput { label_embedding, outline: l.vertices() })
            .collect())
    }
}

/// The spectral candidates of a scene's people (groups of two or more).
///
/// # Errors
/// The generator's, for unusable people.
pub fn candidates(people: &[Person]) -> Result<Vec<Vec<u32>>> {
    Ok(groupjoin_partition::hypotheses(people)?.as_slice().to_vec())
}

/// The ranker's reading of several texts, [`ENCODE_CHUNK`] per encoder pass.
///
/// # Errors
/// The encoder's.
pub fn encode_all(encoder: &TextEncoder, texts: &[String]) -> Result<Vec<TextFeatures>> {
    let mut out = Vec::with_capacity(texts.len());
    for chunk in texts.chunks(ENCODE_CHUNK) {
        let refs: Vec<&str> = chunk.iter().map(String::as_str).collect();
        for e in encoder.encode_batch(&refs)? {
            out.push(TextFeatures::from_encoding(&e)?);
        }
    }
    Ok(out)
}

/// The simulated grounding scenes `0..count` of a seed.
///
/// # Errors
/// The simulator's.
pub fn grounding_scenes(seed: u64, count: usize, prefix: &str) -> Result<Vec<Simulated>> {
    grounding_scenes_with(&SimParams::grounding(), seed, count, prefix)
}

/// As [`grounding_scenes`], with other simulator settings (a held-out queue family, say).
///
/// # Errors
/// The simulator's.
pub fn grounding_scenes_with(params: &SimParams, seed: u64, count: usize, prefix: &str) -> Result<Vec<Simulated>> {
    (0..count).map(|i| Ok(detailed_at(seed, i, prefix, params)?)).collect()
}

/// The ranker's training scenes: `count` grounding scenes of `seed`, then the first
/// `goal_scenes` of the goal decoder's training set (`simulate --seed 1`: the robot
/// facing the target, landmark instructions, often no other group), so that the ranker
/// knows that setting too.
///
/// # Errors
/// The simulator's.
pub fn training_scenes(count: usize, seed: u64, goal_scenes: usize) -> Result<Vec<Simulated>> {
    let mut sims = grounding_scenes(seed, count, "ground_")?;
    let params = SimParams::default();
    for i in 0..goal_scenes {
        sims.push(detailed_at(1, i, "sim_", &params)?);
    }
    Ok(sims)
}

/// The broad generator's training scenes (its in-distribution split): `count` grounding
/// scenes of `seed`, then `goal_scenes` of its goal-prediction scenes of seed 1, both with
/// their [`Variation`] edited by `variation` (for example
/// [`Variation::long_tables`] or [`Variation::mixed_labels`]); an edit that changes
/// nothing gives the scenes as they were.
///
/// # Errors
/// The simulator's.
pub fn broad_training_scenes(
    count: usize,
    seed: u64,
    goal_scenes: usize,
    variation: impl Fn(&mut Variation),
) -> Result<Vec<Simulated>> {
    let knobs = |p: SimParams| p.with_variation(&variation);
    let grounding = knobs(SimParams::broad_grounding(Split::InDistribution));
    let mut sims = grounding_scenes_with(&grounding, seed, count, "ground_")?;
    let params = knobs(SimParams::broad(Split::InDistribution));
    for i in 0..goal_scenes {
        sims.push(detailed_at(1, i, "sim_", &params)?);
    }
    Ok(sims)
}

/// The people a training scene is seen through: all of them, or, in a crowd of more
/// than [`LOCAL_CONTEXT`], the true group and the people nearest to it, as the pipeline
/// ranks a crowd's candidates in their local scenes.
fn training_people(people: Vec<Person>, truth: &[u32]) -> Vec<Person> {
    if people.len() <= LOCAL_CONTEXT {
        return people;
    }
    local_indices(&people, truth).into_iter().map(|i| people[i]).collect()
}

/// Two negatives one member off the truth, the hardest there are: without one member
/// (a queue's tail, or anyone), and with the nearest non-member added.
fn one_off(rng: &mut ChaCha8Rng, truth: &[u32], people: &[Person]) -> Vec<Vec<u32>> {
    let mut out = Vec::new();
    if truth.len() >= 3 {
        let drop = if rng.random_bool(0.5) { truth.len() - 1 } else { rng.random_range(0..truth.len()) };
        out.push(truth.iter().enumerate().filter(|(i, _)| *i != drop).map(|(_, id)| *id).collect());
    }
    let members: Vec<&Person> = people.iter().filter(|p| truth.contains(&p.id)).collect();
    let nearest = people
        .iter()
        .filter(|p| !truth.contains(&p.id))
        .map(|p| (members.iter().map(|m| (m.position - p.position).norm()).fold(f64::INFINITY, f64::min), p.id))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((_, id)) = nearest {
        let mut h = truth.to_vec();
        h.push(id);
        out.push(h);
    }
    out
}

/// An instruction for another group of the scene, or for another kind of group at
/// another landmark when there is none.
fn mismatched_instruction(rng: &mut ChaCha8Rng, sim: &Simulated) -> String {
    let target = &sim.groups[0];
    match sim.groups[1..].choose(rng) {
        Some(other) => language::instruction(rng, other.topology, other.kind),
        None => {
            let others: Vec<Topology> = Topology::ALL.into_iter().filter(|t| *t != target.topology).collect();
            let t = *others.choose(rng).expect("three topologies");
            let kind = language::landmarks(t).choose(rng).expect("landmarks");
            language::instruction(rng, t, kind)
        }
    }
}

/// The hypotheses of a training scene: the truth first, then the scene's other groups
/// (those of two or more in view: the lookalikes that only the instruction's cue tells
/// apart, such as another group of the same size for "the two people chatting"), then
/// spectral candidates and perturbed negatives that differ from every hypothesis already
/// chosen.
fn training_hypotheses(
    rng: &mut ChaCha8Rng,
    truth: &[u32],
    others: &[&[u32]],
    people: &[Person],
) -> Result<Vec<Vec<u32>>> {
    let mut hyps: Vec<Vec<u32>> = vec![truth.to_vec()];
    for other in others {
        let seen: Vec<u32> = other.iter().copied().filter(|id| people.iter().any(|p| p.id == *id)).collect();
        if seen.len() >= 2 && f1(&seen, truth) < 1.0 {
            hyps.push(seen);
        }
    }
    let mut spectral = candidates(people)?;
    spectral.retain(|h| f1(h, truth) < 1.0 && !hyps.iter().any(|g| f1(g, h) == 1.0));
    hyps.extend(spectral.sample(rng, SPECTRAL_NEGATIVES).cloned());
    let pos: HashMap<u32, _> = people.iter().map(|p| (p.id, p.position)).collect();
    let ids: Vec<u32> = people.iter().map(|p| p.id).collect();
    let sorted = |h: &[u32]| {
        let mut x = h.to_vec();
        x.sort_unstable();
        x
    };
    let distance = |a: u32, b: u32| (pos[&a] - pos[&b]).norm();
    let mut perturbed = one_off(rng, truth, people);
    perturbed.extend(negatives(rng, truth, &ids, distance, PERTURBED_NEGATIVES, MIN_NEGATIVE_GAP));
    for n in perturbed {
        let key = sorted(&n);
        if !hyps.iter().any(|h| sorted(h) == key) {
            hyps.push(n);
        }
    }
    Ok(hyps)
}

/// Training samples of simulated scenes, seeded by `seed`; with `other_groups`, each
/// scene's other groups are among its negatives (see `training_hypotheses`). One sample
/// per scene, in the order of `sims`, so that a caller can edit a scene's sample by what
/// the simulator knows of it (`groupjoin train ranker --topology-from-own-labels` does).
///
/// # Errors
/// The encoder's, the generator's, and [`crate::DataError::Scene`] for a scene without
/// positions.
pub fn samples(
    sims: &[Simulated],
    labels: &Labels<'_>,
    cfg: &Config,
    seed: u64,
    other_groups: bool,
) -> Result<Vec<Sample>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut texts = Vec::with_capacity(2 * sims.len());
    for s in sims {
        texts.push(s.scene.instruction.clone());
        texts.push(mismatched_instruction(&mut rng, s));
    }
    let encoded = encode_all(labels.encoder, &texts)?;
    let mut out = Vec::with_capacity(sims.len());
    for (k, s) in sims.iter().enumerate() {
        let truth = &s.scene.truth.as_ref().expect("simulated scenes have truth").group;
        let everyone = s.scene.persons()?;
        // The view is the whole scene's, as the pipeline turns it before cutting a crowd.
        let robot = ranking_viewpoint(s.scene.robot.pose(), &everyone, &s.scene.instruction);
        let people = training_people(everyone, truth);
        let landmarks = labels.landmarks(&s.scene)?;
        let input = SceneInput { robot, people: &people, landmarks: &landmarks };
        let features = scene_features(&input, cfg.scale, cfg.text_dim)?;
        let others: Vec<&[u32]> =
            if other_groups { s.groups[1..].iter().map(|g| g.members.as_slice()).collect() } else { Vec::new() };
        let hyps = training_hypotheses(&mut rng, truth, &others, &people)?;
        let f1s: Vec<f32> = hyps.iter().map(|h| f1(h, truth)).collect();
        let members = hyps.iter().map(|h| features.member_indices(h)).collect::<Result<Vec<_>, _>>()?;
        out.push(Sample {
            scene: features,
            text: encoded[2 * k].clone(),
            mismatched: encoded[2 * k + 1].clone(),
            hypotheses: members,
            f1: f1s,
            topology: Some(s.groups[0].topology.index() as u32),
        });
    }
    Ok(out)
}

/// A scene ready for ranking: features, candidates as ids and as token indices.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The ranker's features of the scene.
    pub features: SceneFeatures,
    /// Its people.
    pub people: Vec<Person>,
    /// The candidates, as ids.
    pub candidates: Vec<Vec<u32>>,
    /// The candidates, as token indices.
    pub members: Vec<Vec<usize>>,
    /// The robot pose the ranker sees, and the landmarks: what a crowd's local scenes
    /// are built from.
    robot: groupjoin_geometry::Pose2,
    landmarks: Vec<LandmarkInput>,
    /// The landmarks' labels, in the same order (the evidence spells places out).
    labels: Vec<String>,
}

impl Prepared {
    /// A simulated scene with its spectral candidates.
    ///
    /// # Errors
    /// As [`samples`].
    pub fn new(sim: &Simulated, labels: &Labels<'_>, cfg: &Config) -> Result<Self> {
        Self::from_scene(&sim.scene, labels, cfg)
    }

    /// Any scene (a recorded frame, say) with its spectral candidates.
    ///
    /// # Errors
    /// As [`samples`].
    pub fn from_scene(scene: &Scene, labels: &Labels<'_>, cfg: &Config) -> Result<Self> {
        let people = scene.persons()?;
        let landmarks = labels.landmarks(scene)?;
        let robot = ranking_viewpoint(scene.robot.pose(), &people, &scene.instruction);
        let input = SceneInput { robot, people: &people, landmarks: &landmarks };
        let features = scene_features(&input, cfg.scale, cfg.text_dim)?;
        let candidates = candidates(&people)?;
        let members = candidates.iter().map(|h| features.member_indices(h)).collect::<Result<Vec<_>, _>>()?;
        let labels = scene.landmarks.iter().map(|l| l.label.clone()).collect();
        Ok(Self { features, people, candidates, members, robot, landmarks, labels })
    }

    /// The scene as the ranker's input: what a crowd's local scenes are cut from.
    fn input(&self) -> SceneInput<'_> {
        SceneInput { robot: self.robot, people: &self.people, landmarks: &self.landmarks }
    }

    fn with_candidates(&self, candidates: Vec<Vec<u32>>) -> Result<Self> {
        let members = candidates.iter().map(|h| self.features.member_indices(h)).collect::<Result<Vec<_>, _>>()?;
        Ok(Self { candidates, members, ..self.clone() })
    }

    /// The same scene with the single-linkage merges, the attending cores and the queue
    /// chains added to the candidates, as the pipeline ranks them.
    ///
    /// # Errors
    /// The ranker's, for a candidate outside the scene (never, for these).
    pub fn linked(&self) -> Result<Self> {
        let candidates = groupjoin_partition::with_single_linkage(self.candidates.clone(), &self.people);
        let candidates = groupjoin_partition::with_attending(candidates, &self.people);
        let candidates = groupjoin_partition::with_chains(candidates, &self.people);
        self.with_candidates(candidates)
    }

    /// Ranks the candidates with any model (the shipped one, or one in training), through
    /// the same code path as the pipeline (a crowd's candidates in their local scenes),
    /// but without the priors the instruction's words give ([`Prepared::rank_instruction`]).
    ///
    /// # Errors
    /// The ranker's.
    pub fn rank(&self, model: &GeoEncoder, text: &TextFeatures) -> groupjoin_ranker::Result<Ranking> {
        groupjoin_ranker::rank_scene_with(
            model,
            &self.input(),
            &self.features,
            (&self.candidates, &self.members),
            text,
            None,
        )
    }

    /// What `ranking` (of these candidates, for `instruction`) says about whether the
    /// asked-for group is in view ([`groupjoin_ranker::evidence`]), with the place the
    /// instruction names and its embedding ([`Labels::place`]).
    pub fn evidence(
        &self,
        ranking: &Ranking,
        instruction: &str,
        text: &TextFeatures,
        place: Option<&(String, Vec<f32>)>,
    ) -> groupjoin_ranker::evidence::Evidence {
        let best: Vec<_> = self.candidates[ranking.best]
            .iter()
            .filter_map(|id| self.people.iter().find(|p| p.id == *id).map(|p| (p.position, p.facing())))
            .collect();
        groupjoin_ranker::evidence::Evidence::new(
            &ranking.scores,
            &best,
            &ranking.topology_probs,
            instruction,
            &text.embedding,
            &self.landmarks,
        )
        .with_place(
            place.map(groupjoin_ranker::evidence::NamedPlace::from),
            &self.landmarks,
            &self.labels.iter().map(String::as_str).collect::<Vec<_>>(),
        )
    }

    /// As [`Prepared::rank`], with the count `instruction` states as a prior on the
    /// candidates' sizes and a crowd's candidates ranked in their local scenes, as the
    /// pipeline ranks ([`groupjoin_ranker::Ranker::rank_instruction`]).
    ///
    /// # Errors
    /// As [`Prepared::rank`].
    pub fn rank_instruction(
        &self,
        model: &GeoEncoder,
        instruction: &str,
        text: &TextFeatures,
    ) -> groupjoin_ranker::Result<Ranking> {
        self.rank_instruction_with_prior(model, instruction, text, None)
    }

    /// As [`Prepared::rank_instruction`], with `extra[i]` added to candidate `i`'s score
    /// (the appearance cue's prior, say).
    ///
    /// # Errors
    /// As [`Prepared::rank`], and a prior of the wrong length.
    pub fn rank_instruction_with_prior(
        &self,
        model: &GeoEncoder,
        instruction: &str,
        text: &TextFeatures,
        extra: Option<&[f32]>,
    ) -> groupjoin_ranker::Result<Ranking> {
        let (candidates, members) = (&self.candidates, &self.members);
        groupjoin_ranker::rank_instruction_with(
            model,
            &self.input(),
            &self.features,
            (candidates, members),
            instruction,
            text,
            extra,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_geometry::math::Point2;

    #[test]
    fn the_scenes_other_groups_are_negatives_where_they_are_in_view() {
        // Two pairs far apart and a third pair of which one member is out of view.
        let people: Vec<Person> = [(0, 0.0), (1, 0.8), (2, 6.0), (3, 6.8), (4, 12.0)]
            .map(|(id, x)| Person::new(id, Point2::new(x, 0.0), Some(0.0)))
            .to_vec();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let others: [&[u32]; 2] = [&[2, 3], &[4, 9]];
        let hyps = training_hypotheses(&mut rng, &[0, 1], &others, &people).unwrap();
        assert_eq!(hyps[0], vec![0, 1]);
        assert_eq!(hyps[1], vec![2, 3], "the other pair is the first negative");
        assert!(!hyps.iter().any(|h| h == &[4] || h.contains(&9)), "a group of one in view is no negative: {hyps:?}");
        let sorted = |h: &Vec<u32>| {
            let mut h = h.clone();
            h.sort_unstable();
            h
        };
        let unique: std::collections::HashSet<Vec<u32>> = hyps.iter().map(sorted).collect();
        assert_eq!(unique.len(), hyps.len(), "no hypothesis twice: {hyps:?}");
    }
}
