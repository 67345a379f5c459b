//! The hypothesis ranker of groupjoin (the paper's section "Hypothesis Ranking"): a
//! GeoEncoder scores every candidate group of a scene against the instruction in one
//! batched forward pass, and a topology head says whether the best one is a queue, a
//! conversation or an audience.
//!
//! In the workspace it sits on `groupjoin-geometry`, `groupjoin-social` (`Topology`),
//! `groupjoin-text` (token states) and `groupjoin-nn`; training data is built by
//! `groupjoin-data`.
//!
//! - [`confidence`]: the calibrated probability of the best candidate and the "no group
//!   fits" verdict (`calibration.json`);
//! - [`count`]: counts stated in the instruction ("the two people", "the line of six")
//!   as a per-hypothesis score offset;
//! - [`features`]: robot-frame person and landmark tokens ([`SceneInput`] ->
//!   [`SceneFeatures`]) and the instruction's token states ([`TextFeatures`]);
//! - [`local`]: crowds beyond [`local::LOCAL_CONTEXT`] people, each hypothesis ranked
//!   among the people around it, in bounded time and memory;
//! - [`model`]: the network ([`Config`], [`GeoEncoder`]) and the dynamic-margin ranking
//!   loss;
//! - [`readout`]: the shared-scene readout ([`model::Readout::Shared`]): self-attention
//!   once per scene, a cheap membership-conditioned readout per hypothesis;
//! - [`Ranker`]: the shipped weights loaded once, [`Ranker::rank`] per query;
//! - [`train`]: the training loop (AdamW, checkpoints that resume, a per-epoch log);
//! - [`viewpoint`]: the robot pose the ranker sees, turned to the scene's middle unless
//!   the instruction is relative to the robot, so that grounding does not depend on
//!   where the robot happens to face.
//!
//! This release ranks top-down scenes (people, facing, landmarks, instruction); the image
//! embedding that FiLM modulates is an input of [`model::SceneBatch`], so that an image
//! tower can supply it later. Candidates come from `groupjoin-partition`.
//!
//! ```no_run
//! use groupjoin_geometry::{math::Point2, Person, Pose2};
//! use groupjoin_ranker::{Ranker, SceneInput};
//! use groupjoin_text::TextEncoder;
//!
//! let ranker = Ranker::from_dir("weights/ranker")?;
//! let text = TextEncoder::from_dir("weights/text-encoder")?;
//! let people: Vec<Person> = (0..4).map(|i| Person::new(i, Point2::new(3.0, i as f64 * 0.8), Some(0.0))).collect();
//! let scene = SceneInput { robot: Pose2::identity(), people: &people, landmarks: &[] };
//! let ranking = ranker.rank(&scene, &text.encode("Join the queue.")?, &[vec![0, 1, 2, 3], vec![0, 1]])?;
//! println!("best hypothesis {} ({}), scores {:?}", ranking.best, ranking.topology, ranking.scores);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub use candle_core;
pub use candle_nn;

pub mod appearance;
pub mod confidence;
pub mod count;
pub mod evidence;
pub mod features;
pub mod local;
pub mod model;
pub mod readout;
pub mod train;
pub mod viewpoint;

use std::path::Path;

use candle_core::{DType, Tensor};
use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Person, PersonId};
use groupjoin_social::Topology;
use groupjoin_text::TextEncoding;

pub use features::{LandmarkInput, SceneFeatures, SceneInput, TextFeatures};
pub use model::{AtFixture, Config, FaceToFace, GeoEncoder};
pub use viewpoint::{is_egocentric, ranking_viewpoint};

/// Everything that can go wrong loading, running or training the ranker.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RankerError {
    /// Loading, saving or training failed (a file, the config, a checkpoint).
    #[error(transparent)]
    Model(#[from] groupjoin_nn::NnError),
    /// A tensor operation failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// A person is unusable (not finite, out of range, a repeated id).
    #[error(transparent)]
    People(#[from] groupjoin_geometry::GeometryError),
    /// A field of the appearance model's `config.json` is out of range.
    #[error("appearance config: `{field}` is zero or out of range")]
    AppearanceConfig {
        /// The field.
        field: &'static str,
    },
    /// The scene has nobody in it.
    #[error("ranker input: the scene has no people")]
    NoPeople,
    /// The robot's pose is not finite.
    #[error("ranker input: the robot pose is not finite")]
    RobotPose,
    /// A landmark's outline is empty or not finite.
    #[error("landmarks[{index}]: the outline is empty or not finite")]
    LandmarkOutline {
        /// The landmark.
        index: usize,
    },
    /// An embedding has another width than the model's.
    #[error("{what}: the embedding has {found} values, the model reads {expected}")]
    EmbeddingWidth {
        /// `landmarks[i]` or `instruction`.
        what: String,
        /// The model's `text_dim`.
        expected: usize,
        /// The embedding's length.
        found: usize,
    },
    /// A colour given to the appearance cue is not three finite channels.
    #[error("{what}: the colour is not three finite channels")]
    Colour {
        /// `named` (the instruction's colour) or `colours[i]`.
        what: String,
    },
    /// An instruction has no tokens.
    #[error("ranker input: an instruction has no tokens")]
    EmptyInstruction,
    /// A batch pairs a different number of scenes and instructions (or none).
    #[error("ranker input: {scenes} scenes for {texts} instructions")]
    BatchMismatch {
        /// Scenes given.
        scenes: usize,
        /// Instructions given.
        texts: usize,
    },
    /// There is nothing to rank.
    #[error("ranker input: no hypotheses to rank")]
    NoHypotheses,
    /// A hypothesis is empty or names a token outside the scene.
    #[error("hypotheses[{index}] is empty or names a token outside the scene")]
    BadHypothesis {
        /// The hypothesis.
        index: usize,
    },
    /// A hypothesis names an id nobody in the scene has.
    #[error("hypothesis member {id} is not in the scene")]
    UnknownMember {
        /// The id.
        id: PersonId,
    },
    /// A training sample has no hypotheses, or not one F1 per hypothesis.
    #[error("training sample {index}: needs hypotheses with one F1 each")]
    BadSample {
        /// The sample's place in the batch.
        index: usize,
    },
    /// The network produced a non-finite score: the inputs overflowed it.
    #[error("the model produced a non-finite score")]
    NonFiniteScore,
    /// The calibration file could not be read or written.
    #[error("{}: {source}", file.display())]
    Calibration {
        /// The file.
        file: std::path::PathBuf,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The caller's per-epoch validation failed.
    #[error("validation: {source}")]
    Validation {
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// `Result` with [`RankerError`].
pub type Result<T, E = RankerError> = std::result::Result<T, E>;

/// The ranking of one scene's hypotheses.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranking {
    /// One score per hypothesis, higher is better: the model's, in `[-1, 1]`, plus any
    /// prior passed to [`rank_features_with_prior`].
    pub scores: Vec<f32>,
    /// Index of the best hypothesis.
    pub best: usize,
    /// The best hypothesis's topology: the likeliest of `topology_probs` or, ranked with
    /// the instruction's words ([`Ranker::rank_instruction`]), of `topology_probs` with
    /// the topology the instruction names by a word as a prior ([`topology_with_word`]);
    /// a conversation where one side of a table, read as an audience, was completed to
    /// the whole table ([`Config::fixture_closure`]).
    pub topology: Topology,
    /// Probabilities of queue, conversation, audience for the best hypothesis.
    pub topology_probs: [f32; Topology::COUNT],
}

impl Ranking {
    /// The ranking of `scores` (the network's, one per hypothesis) with `prior` added:
    /// the best hypothesis, and its topology from `topology_of(best)`, the probabilities
    /// of queue, conversation, audience.
    ///
    /// # Errors
    /// [`RankerError::NonFiniteScore`], [`RankerError::BadHypothesis`] for a prior of the
    /// wrong length, and `topology_of`'s.
    pub(crate) fn pick(
        mut scores: Vec<f32>,
        prior: Option<&[f32]>,
        topology_of: impl FnOnce(usize) -> Result<Vec<f32>>,
    ) -> Result<Self> {
        if scores.iter().any(|s| !s.is_finite()) {
            return Err(RankerError::NonFiniteScore);
        }
        let r = scores.len();
        if let Some(prior) = prior {
            if prior.len() != r {
                return Err(RankerError::BadHypothesis { index: prior.len().min(r) });
            }
            scores.iter_mut().zip(prior).for_each(|(s, p)| *s += p);
        }
        let best = (0..r).max_by(|&a, &b| scores[a].total_cmp(&scores[b])).unwrap_or(0);
        let probs = topology_of(best)?;
        let t = (0..Topology::COUNT).max_by(|&a, &b| probs[a].total_cmp(&probs[b])).unwrap_or(0);
        let topology_probs = std::array::from_fn(|k| probs.get(k).copied().unwrap_or(0.0));
        Ok(Self { scores, best, topology: Topology::ALL[t], topology_probs })
    }

    /// Hypothesis indices from best to worst.
    pub fn order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.scores.len()).collect();
        order.sort_by(|&a, &b| self.scores[b].total_cmp(&self.scores[a]));
        order
    }
}

/// The trained ranker, loaded once.
#[derive(Debug)]
pub struct Ranker {
    model: GeoEncoder,
    confidence: confidence::Confidence,
}

impl Ranker {
    /// Loads `config.json` and `model.safetensors` from `dir`, on the CPU, and
    /// `calibration.json` when it is there.
    ///
    /// # Errors
    /// [`RankerError::Model`] naming the file that is missing or malformed,
    /// [`RankerError::Candle`] for a weight of the wrong shape.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let (cfg, vb) = groupjoin_nn::dir::load::<Config>(dir.as_ref())?;
        let confidence = confidence::Confidence::load(dir.as_ref())?;
        Ok(Self { model: GeoEncoder::new(&cfg, vb)?, confidence })
    }

    /// Wraps a model (a freshly trained one, say), uncalibrated.
    pub fn from_model(model: GeoEncoder) -> Self {
        Self { model, confidence: confidence::Confidence::default() }
    }

    /// The calibration of its scores (`calibration.json`; uncalibrated without one).
    pub fn confidence(&self) -> &confidence::Confidence {
        &self.confidence
    }

    /// Replaces the calibration.
    pub fn with_confidence(mut self, confidence: confidence::Confidence) -> Self {
        self.confidence = confidence;
        self
    }

    /// The network.
    pub fn model(&self) -> &GeoEncoder {
        &self.model
    }

    /// Scores every hypothesis (lists of person ids) of a scene against an instruction.
    ///
    /// # Errors
    /// [`RankerError::NoHypotheses`], [`RankerError::BadHypothesis`] or
    /// [`RankerError::UnknownMember`] for the hypotheses, a bad scene (see
    /// [`features::scene_features`]), [`RankerError::NonFiniteScore`].
    pub fn rank(&self, scene: &SceneInput<'_>, text: &TextEncoding, hypotheses: &[Vec<PersonId>]) -> Result<Ranking> {
        let cfg = self.model.config();
        let features = features::scene_features(scene, cfg.scale, cfg.text_dim)?;
        let members = hypotheses.iter().map(|h| features.member_indices(h)).collect::<Result<Vec<_>>>()?;
        self.rank_features(&features, &TextFeatures::from_encoding(text)?, &members)
    }

    /// As [`Ranker::rank`], reading the instruction's own words too: the robot is turned
    /// to the scene's middle unless the instruction is relative to it
    /// ([`ranking_viewpoint`]), a count it states is a prior on the hypotheses' sizes
    /// ([`count::count_prior`]), and a topology it names by a word is a prior on the
    /// best one's topology ([`topology_with_word`]). A crowd beyond
    /// [`local::LOCAL_CONTEXT`] people is ranked hypothesis by hypothesis among the people
    /// around each ([`local::rank_local`]). This is what the facade's `join_goal` ranks
    /// with.
    ///
    /// # Errors
    /// As [`Ranker::rank`].
    pub fn rank_instruction(
        &self,
        scene: &SceneInput<'_>,
        instruction: &str,
        text: &TextEncoding,
        hypotheses: &[Vec<PersonId>],
    ) -> Result<Ranking> {
        self.rank_instruction_with_prior(scene, instruction, text, hypotheses, None)
    }

    /// As [`Ranker::rank_instruction`], with `extra[i]` added to hypothesis `i`'s score
    /// before the best is picked: the [`appearance::AppearanceCue::prior`], say.
    ///
    /// # Errors
    /// As [`Ranker::rank`], and [`RankerError::BadHypothesis`] for an `extra` of the
    /// wrong length.
    pub fn rank_instruction_with_prior(
        &self,
        scene: &SceneInput<'_>,
        instruction: &str,
        text: &TextEncoding,
        hypotheses: &[Vec<PersonId>],
        extra: Option<&[f32]>,
    ) -> Result<Ranking> {
        let cfg = self.model.config();
        let scene = SceneInput { robot: ranking_viewpoint(scene.robot, scene.people, instruction), ..*scene };
        let features = features::scene_features(&scene, cfg.scale, cfg.text_dim)?;
        let members = hypotheses.iter().map(|h| features.member_indices(h)).collect::<Result<Vec<_>>>()?;
        let text = TextFeatures::from_encoding(text)?;
        rank_instruction_with(&self.model, &scene, &features, (hypotheses, &members), instruction, &text, extra)
    }

    /// As [`Ranker::rank`], on precomputed features, hypotheses as token indices.
    ///
    /// # Errors
    /// As [`Ranker::rank`].
    pub fn rank_features(
        &self,
        scene: &SceneFeatures,
        text: &TextFeatures,
        hypotheses: &[Vec<usize>],
    ) -> Result<Ranking> {
        rank_features_with(&self.model, scene, text, hypotheses)
    }
}

/// [`Ranker::rank_features`] with any model (one being trained, say).
///
/// # Errors
/// As [`Ranker::rank`].
pub fn rank_features_with(
    model: &GeoEncoder,
    scene: &SceneFeatures,
    text: &TextFeatures,
    hypotheses: &[Vec<usize>],
) -> Result<Ranking> {
    rank_features_with_prior(model, scene, text, hypotheses, None)
}

/// As [`rank_features_with`], with `prior[i]` added to hypothesis `i`'s score before the
/// best is picked (the [`count::count_prior`] of the instruction, say).
///
/// # Errors
/// As [`Ranker::rank`], and [`RankerError::BadHypothesis`] for a prior of the wrong length.
pub fn rank_features_with_prior(
    model: &GeoEncoder,
    scene: &SceneFeatures,
    text: &TextFeatures,
    hypotheses: &[Vec<usize>],
    prior: Option<&[f32]>,
) -> Result<Ranking> {
    let device = groupjoin_nn::device();
    if hypotheses.is_empty() {
        return Err(RankerError::NoHypotheses);
    }
    if let Some(i) = hypotheses.iter().position(|h| h.is_empty() || h.iter().any(|&m| m >= scene.ids.len())) {
        return Err(RankerError::BadHypothesis { index: i });
    }
    let cfg = model.config();
    let batch = features::scene_batch(&[scene], &[text], cfg.text_dim, &device)?;
    let (p, l) = (batch.people.dim(1)?, batch.landmarks.dim(1)?);
    let enc = model.encode(&batch)?;
    let r = hypotheses.len();
    let membership: Vec<u32> = hypotheses.iter().flat_map(|h| features::membership_row(scene, h, p, l)).collect();
    let membership = Tensor::from_vec(membership, (r, p + l), &device)?;
    let rows = Tensor::zeros(r, DType::U32, &device)?;
    let stats: Vec<f32> = hypotheses.iter().flat_map(|h| features::hypothesis_features(scene, h)).collect();
    let stats = Tensor::from_vec(stats, (r, model::HYPOTHESIS_FEATURES), &device)?;
    let (scores, topology) = model.score(&enc, &rows, &membership, &stats)?;
    Ranking::pick(scores.to_vec1()?, prior, |best| {
        Ok(candle_nn::ops::softmax(&topology.get(best)?, 0)?.to_vec1::<f32>()?)
    })
}

/// How [`Ranker::rank_instruction`] ranks a scene whose features (robot already at the
/// [`ranking_viewpoint`]) and candidates' token indices are built: the count the
/// instruction states and the topology it names as priors (their strengths are the
/// model config's `count_penalty` and `topology_word_prior`), `extra` (one value per
/// candidate, such as the [`appearance`] cue's prior) added to the scores, and a crowd
/// beyond [`local::LOCAL_CONTEXT`] people ranked candidate by candidate in local scenes.
/// Without a stated count, the pick is then completed as the config asks (a queue
/// continued past its tail, a conversation taken face to face) when that group is a
/// candidate. `scene` is what `features` were built from; the candidates are given as
/// ids and as token indices.
///
/// # Errors
/// As [`Ranker::rank`], and [`RankerError::BadHypothesis`] for an `extra` of the wrong
/// length.
pub fn rank_instruction_with(
    model: &GeoEncoder,
    scene: &SceneInput<'_>,
    features: &SceneFeatures,
    (hypotheses, members): (&[Vec<PersonId>], &[Vec<usize>]),
    instruction: &str,
    text: &TextFeatures,
    extra: Option<&[f32]>,
) -> Result<Ranking> {
    let cfg = model.config();
    let mut prior = count::count_prior(instruction, hypotheses.iter().map(Vec::len), cfg.count_penalty);
    if let Some(extra) = extra {
        if extra.len() != hypotheses.len() {
            return Err(RankerError::BadHypothesis { index: extra.len().min(hypotheses.len()) });
        }
        let p = prior.get_or_insert_with(|| vec![0.0; hypotheses.len()]);
        p.iter_mut().zip(extra).for_each(|(p, e)| *p += e);
    }
    let mut ranking = rank_scene_with(model, scene, features, (hypotheses, members), text, prior.as_deref())?;
    ranking.topology = topology_with_word(&ranking.topology_probs, instruction, cfg.topology_word_prior);
    if count::stated_count(instruction).is_none() {
        let named = evidence::named_topology(instruction);
        (ranking.best, ranking.topology) = completed(cfg, scene, hypotheses, ranking.best, ranking.topology, named);
    }
    Ok(ranking)
}

/// The candidate that is `hypotheses[best]` completed as the config asks for a group of
/// `topology` ([`Config::queue_continuation`], [`Config::face_to_face`],
/// [`Config::fixture_closure`]), or `best`, with its topology. One row of people at a
/// table, facing across it, looks like an audience; when the instruction does not name
/// an audience and the fixture's closure takes in people facing them from the other
/// side, the whole table is the pick, and a conversation.
fn completed(
    cfg: &Config,
    scene: &SceneInput<'_>,
    hypotheses: &[Vec<PersonId>],
    best: usize,
    topology: Topology,
    named: Option<Topology>,
) -> (usize, Topology) {
    let (people, group) = (scene.people, &hypotheses[best]);
    let most = hypotheses.iter().map(Vec::len).max().unwrap_or(0);
    // Only the fixture closures read the outlines.
    let outlines = || -> Vec<&[Point2]> { scene.landmarks.iter().map(|l| l.outline.as_slice()).collect() };
    let mut pick = best;
    match topology {
        Topology::Queue => {
            if let Some(stretch) = cfg.queue_continuation {
                let whole = groupjoin_partition::continue_queue(people, group, &Default::default(), stretch);
                pick = candidate_or(hypotheses, &whole, pick);
            }
        }
        Topology::Conversation => {
            if let Some(f) = cfg.face_to_face {
                let whole = groupjoin_partition::face_to_face_closure(people, group, f.reach, f.cone, most);
                pick = candidate_or(hypotheses, &whole, pick);
            }
            if let Some(at) = cfg.fixture_closure {
                let whole =
                    groupjoin_partition::fixture_closure(people, &hypotheses[pick], &outlines(), &at.into(), most);
                pick = candidate_or(hypotheses, &whole, pick);
            }
        }
        Topology::Audience => {
            if let Some(at) = cfg.fixture_closure
                && named != Some(Topology::Audience)
            {
                let whole = groupjoin_partition::fixture_closure(people, group, &outlines(), &at.into(), most);
                let table = candidate_or(hypotheses, &whole, pick);
                if table != pick && faces_across(people, group, &whole) {
                    return (table, Topology::Conversation);
                }
            }
        }
    }
    (pick, topology)
}

/// Whether someone in `whole` but not in `group` faces a member of `group` from the
/// front, the two facing opposite ways (more than 120 degrees apart): the other side
/// of a table, not more of one row.
fn faces_across(people: &[Person], group: &[PersonId], whole: &[PersonId]) -> bool {
    let find = |id: &PersonId| people.iter().find(|p| p.id == *id);
    let members: Vec<&Person> = group.iter().filter_map(find).collect();
    whole.iter().filter(|id| !group.contains(id)).filter_map(find).any(|o| {
        let Some(fo) = o.facing() else { return false };
        members
            .iter()
            .any(|m| m.facing().is_some_and(|fm| fm.dot(&fo) < -0.5 && fo.dot(&(m.position - o.position)) > 0.0))
    })
}

/// The candidate holding exactly `group` (ids sorted), or `best` when `group` is the
/// size of `hypotheses[best]` (nobody added) or no candidate.
fn candidate_or(hypotheses: &[Vec<PersonId>], group: &[PersonId], best: usize) -> usize {
    if group.len() == hypotheses[best].len() {
        return best;
    }
    hypotheses
        .iter()
        .position(|h| {
            h.len() == group.len() && {
                let mut h = h.clone();
                h.sort_unstable();
                h == group
            }
        })
        .unwrap_or(best)
}

/// Ranks as the pipeline does, with `prior[i]` (if any) added to hypothesis `i`'s score
/// but nothing read from the instruction's words: a crowd of more than
/// [`local::LOCAL_CONTEXT`] people in local scenes ([`local::rank_local`]), a smaller
/// scene whole ([`rank_features_with_prior`]). `features` and `members` are `scene`'s
/// features and the hypotheses as its token indices.
///
/// # Errors
/// As [`Ranker::rank`], and [`RankerError::BadHypothesis`] for a prior of the wrong length.
pub fn rank_scene_with(
    model: &GeoEncoder,
    scene: &SceneInput<'_>,
    features: &SceneFeatures,
    (hypotheses, members): (&[Vec<PersonId>], &[Vec<usize>]),
    text: &TextFeatures,
    prior: Option<&[f32]>,
) -> Result<Ranking> {
    if scene.people.len() > local::LOCAL_CONTEXT {
        local::rank_local(model, scene, text, hypotheses, prior)
    } else {
        rank_features_with_prior(model, features, text, members, prior)
    }
}

/// The topology picked from the network's probabilities `probs` when the one
/// `instruction` names by a word ([`evidence::named_topology`]) is taken to be `prior`
/// times likelier: the network's own pick when no word names one, or when it is sure
/// enough of another.
pub fn topology_with_word(probs: &[f32; Topology::COUNT], instruction: &str, prior: f32) -> Topology {
    let named = evidence::named_topology(instruction);
    let weighted = |k: usize| probs[k] * if Some(Topology::ALL[k]) == named { prior } else { 1.0 };
    let best = (0..Topology::COUNT).max_by(|&a, &b| weighted(a).total_cmp(&weighted(b))).unwrap_or(0);
    Topology::ALL[best]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_topology_word_tips_the_pick_only_as_far_as_its_prior() {
        // The network leans to a conversation; the instruction asks for a queue.
        let probs = [0.3, 0.6, 0.1];
        let ask = "Join the queue at the kiosk.";
        assert_eq!(topology_with_word(&probs, ask, 1.0), Topology::Conversation);
        assert_eq!(topology_with_word(&probs, ask, 3.0), Topology::Queue);
        // Sure enough of a conversation, the network keeps it.
        assert_eq!(topology_with_word(&[0.05, 0.9, 0.05], ask, 3.0), Topology::Conversation);
        // No word, or two topologies named: the network's pick.
        assert_eq!(topology_with_word(&probs, "Join the group by the kiosk.", 3.0), Topology::Conversation);
        assert_eq!(topology_with_word(&probs, "Join the queue of people chatting.", 3.0), Topology::Conversation);
    }

    #[test]
    fn scoring_constants_out_of_range_are_refused_by_name() {
        let varmap = candle_nn::VarMap::new();
        let vb = candle_nn::VarBuilder::from_varmap(&varmap, DType::F32, &groupjoin_nn::device());
        let tiny = Config { dim: 16, heads: 2, embed_dim: 24, text_dim: 12, ..Config::default() };
        for (cfg, field) in [
            (Config { count_penalty: -0.1, ..tiny.clone() }, "count_penalty"),
            (Config { topology_word_prior: 0.0, ..tiny.clone() }, "topology_word_prior"),
            (Config { topology_word_prior: f32::INFINITY, ..tiny.clone() }, "topology_word_prior"),
            (Config { queue_continuation: Some(f64::NAN), ..tiny.clone() }, "queue_continuation"),
            (
                Config { fixture_closure: Some(AtFixture { reach: -1.0, cone: 0.8 }), ..tiny.clone() },
                "fixture_closure.reach",
            ),
            (Config { face_to_face: Some(FaceToFace { reach: 1.0, cone: 4.0 }), ..tiny.clone() }, "face_to_face.cone"),
        ] {
            let err = GeoEncoder::new(&cfg, vb.clone()).unwrap_err().to_string();
            assert!(err.contains(field), "{err}");
        }
        assert!(GeoEncoder::new(&tiny, vb).is_ok());
    }

    #[test]
    fn a_conversation_at_one_end_of_a_table_is_completed_to_the_whole_table() {
        use groupjoin_geometry::Pose2;
        // Three a side of a table along x, facing across; a candidate holds one end.
        let people: Vec<Person> = (0..3)
            .flat_map(|k| {
                let x = 0.7 * f64::from(k);
                [
                    Person::new(k, Point2::new(x, 0.75), Some(-std::f64::consts::FRAC_PI_2)),
                    Person::new(k + 3, Point2::new(x, -0.75), Some(std::f64::consts::FRAC_PI_2)),
                ]
            })
            .collect();
        let table =
            vec![Point2::new(-0.4, -0.4), Point2::new(1.8, -0.4), Point2::new(1.8, 0.4), Point2::new(-0.4, 0.4)];
        let landmarks = [LandmarkInput { label_embedding: vec![], outline: table }];
        let scene = SceneInput { robot: Pose2::identity(), people: &people, landmarks: &landmarks };
        let hypotheses = vec![vec![0, 1, 3, 4], vec![0, 1, 2, 3, 4, 5], vec![2, 5]];
        let off = Config::default();
        let on = Config { fixture_closure: Some(AtFixture { reach: 0.8, cone: 0.8 }), ..Config::default() };
        assert_eq!(completed(&off, &scene, &hypotheses, 0, Topology::Conversation, None).0, 0);
        assert_eq!(completed(&on, &scene, &hypotheses, 0, Topology::Conversation, None).0, 1);
        // Not for a queue, and not when the whole table is no candidate.
        assert_eq!(completed(&on, &scene, &hypotheses, 0, Topology::Queue, None).0, 0);
        assert_eq!(completed(&on, &scene, &hypotheses[..1], 0, Topology::Conversation, None).0, 0);
        // One side of the table read as an audience: the table, and a conversation, unless
        // the instruction asks for an audience.
        let row = vec![vec![0, 1, 2], vec![0, 1, 2, 3, 4, 5]];
        assert_eq!(completed(&on, &scene, &row, 0, Topology::Audience, None), (1, Topology::Conversation));
        assert_eq!(completed(&off, &scene, &row, 0, Topology::Audience, None), (0, Topology::Audience));
        let asked = Some(Topology::Audience);
        assert_eq!(completed(&on, &scene, &row, 0, Topology::Audience, asked), (0, Topology::Audience));
    }

    #[test]
    fn an_audience_along_a_railing_stays_an_audience() {
        use groupjoin_geometry::Pose2;
        // Six in a row along a railing at y = 0.5, all facing it (+y); a candidate holds
        // the left half, another everyone at the railing.
        let people: Vec<Person> = (0..6)
            .map(|k| Person::new(k, Point2::new(0.7 * f64::from(k), 0.0), Some(std::f64::consts::FRAC_PI_2)))
            .collect();
        let railing = vec![Point2::new(-0.5, 0.5), Point2::new(4.0, 0.5)];
        let landmarks = [LandmarkInput { label_embedding: vec![], outline: railing }];
        let scene = SceneInput { robot: Pose2::identity(), people: &people, landmarks: &landmarks };
        let hypotheses = vec![vec![0, 1, 2], vec![0, 1, 2, 3, 4, 5]];
        let on = Config { fixture_closure: Some(AtFixture { reach: 0.8, cone: 0.8 }), ..Config::default() };
        assert_eq!(completed(&on, &scene, &hypotheses, 0, Topology::Audience, None), (0, Topology::Audience));
    }
}
