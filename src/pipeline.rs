//! The end-to-end pipeline of the paper (its section "Method"): people on the ground
//! plane, candidate groups by spectral bisection (plus the single-linkage merges, our
//! addition), the GeoEncoder ranking against the instruction, and the goal decoder's
//! energy-orientation map of joining poses.
//!
//! [`Pipeline::from_dir`] loads the models once (text encoder, ranker, goal decoder and the
//! joiners' preference); [`Pipeline::join_goal`] answers
//! one [`Observation`] and instruction with a [`JoinGoal`].
//!
//! **Poses** (issue 13). A conversation's map gets the joiners' preference learnt on real
//! recordings ([`groupjoin_goal::preference`]). With the topology known (the ranker's, or
//! [`JoinOptions::topology`]), the rules are rebuilt from what is observed (a queue's
//! line order and an audience's focal point from the members' facings) and the poses come
//! only from the cells they accept, with the heading they ask for
//! ([`groupjoin_goal::EnergyMap::restricted_to_rules`]); every pose carries its check. No
//! pose comes from above the decoder's energy cut-off unless the rules found valid cells
//! only there, and every pose passes the exact clearance check.
//!
//! **Threads.** A `Pipeline` is `Send + Sync`: share one across threads. The model passes
//! (text encoder, ranker, goal decoder) already use every core through candle's CPU
//! kernels (rayon's pool, sized by `RAYON_NUM_THREADS`), so running several at once only
//! makes them fight over the cores: four threads sharing one pipeline took a median 123 ms
//! per query against 35 ms alone, with no gain in throughput. The pipeline therefore lets
//! one query at a time into its model passes; placement, candidate generation and pose
//! extraction run concurrently. Throughput with several threads is that of one thread
//! (`benches/pipeline.rs`, group `pipeline shared`). To serve many robots from one process, set
//! `RAYON_NUM_THREADS=1` and give each thread its own `Pipeline`.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};
use std::time::Instant;

use groupjoin_geometry::{Person, PersonId};
use groupjoin_goal::clearance::Clearance;
use groupjoin_goal::{GoalInput, GoalModel, PoseCheck, Preference};
use groupjoin_partition::{HypothesisParams, ValidHypothesisParams};
use groupjoin_ranker::appearance::{AppearanceModel, MARKED_GROUP_INSTRUCTION};
use groupjoin_ranker::evidence::{Evidence, NamedPlace};
use groupjoin_ranker::{LandmarkInput, Ranker, SceneInput};
use groupjoin_scene::{Grounding, GroundingStatus, RankedHypothesis};
use groupjoin_text::{EmbeddingCache, TextEncoder, TextEncoding};
use rand::SeedableRng;

use crate::answer::{JoinGoal, JoinOptions, StageTimes};
use crate::error::{JoinError, ObservationProblem, Result};
use crate::observation::{Observation, check_groupable, check_spacing, in_range};

/// Instructions whose encodings are kept.
const INSTRUCTION_CACHE: usize = 8;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The models, loaded once.
#[derive(Debug)]
pub struct Pipeline {
    text: TextEncoder,
    ranker: Ranker,
    goal: GoalModel,
    preference: Option<Preference>,
    appearance: Option<AppearanceModel>,
    hypotheses: ValidHypothesisParams,
    labels: EmbeddingCache,
    /// The last few instructions' encodings: a robot repeats one instruction frame after
    /// frame ([`crate::JoinSession`]), and the encoder is a fifth of a query.
    instructions: Mutex<Vec<(String, TextEncoding)>>,
    /// One query at a time in the model passes (see the module docs).
    models: Mutex<()>,
}

/// The place an instruction names and the phrase's sentence embedding.
type PlacePhrase = (String, Vec<f32>);

impl Pipeline {
    /// Loads `text-encoder/`, `ranker/`, `goal/` and `preference/` (where real people
    /// join a conversation, [`groupjoin_goal::preference`]) from a weights directory (the
    /// repository's `weights/`, see [`default_weights_dir`]).
    ///
    /// # Errors
    /// [`JoinError::Load`] naming the model and directory.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let load_err = |model: &'static str, sub: &str| {
            let dir = dir.join(sub);
            move |e: Box<dyn std::error::Error + Send + Sync>| JoinError::Load { model, dir, source: e }
        };
        let text = TextEncoder::from_dir(dir.join("text-encoder"))
            .map_err(|e| load_err("text encoder", "text-encoder")(e.into()))?;
        let ranker = Ranker::from_dir(dir.join("ranker")).map_err(|e| load_err("ranker", "ranker")(e.into()))?;
        let goal = GoalModel::from_dir(dir.join("goal")).map_err(|e| load_err("goal decoder", "goal")(e.into()))?;
        let preference = Preference::from_dir(dir.join("preference"))
            .map_err(|e| load_err("joiners' preference", "preference")(e.into()))?;
        // Optional, so that a weights directory from before the appearance cue still loads.
        let appearance = if dir.join("appearance").join("config.json").exists() {
            let model = AppearanceModel::from_dir(dir.join("appearance"));
            Some(model.map_err(|e| load_err("appearance cue", "appearance")(e.into()))?)
        } else {
            None
        };
        Ok(Self::from_parts(text, ranker, goal).with_preference(Some(preference)).with_appearance(appearance))
    }

    /// From models loaded elsewhere (other directories, a freshly trained model), without
    /// the joiners' preference ([`Pipeline::with_preference`] adds it).
    pub fn from_parts(text: TextEncoder, ranker: Ranker, goal: GoalModel) -> Self {
        Self {
            text,
            ranker,
            goal,
            preference: None,
            appearance: None,
            hypotheses: HypothesisParams::new().check().expect("the defaults are valid"),
            labels: EmbeddingCache::default(),
            instructions: Mutex::new(Vec::new()),
            models: Mutex::new(()),
        }
    }

    /// With (or, given `None`, without) the joiners' preference added to the energy maps
    /// of conversations.
    pub fn with_preference(mut self, preference: Option<Preference>) -> Self {
        self.preference = preference;
        self
    }

    /// With (or, given `None`, without) the appearance cue: instructions that name people
    /// by their clothing colour ("join the two people in red") weigh on the candidates
    /// when the observation has an RGB-D frame with its colour image
    /// ([`groupjoin_ranker::appearance`]).
    pub fn with_appearance(mut self, appearance: Option<AppearanceModel>) -> Self {
        self.appearance = appearance;
        self
    }

    /// With other candidate-generation parameters.
    pub fn with_hypothesis_params(mut self, params: ValidHypothesisParams) -> Self {
        self.hypotheses = params;
        self
    }

    /// The text encoder.
    pub fn text_encoder(&self) -> &TextEncoder {
        &self.text
    }

    fn models(&self) -> MutexGuard<'_, ()> {
        self.models.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Grounds the group `text` names and predicts where to join it, with
    /// [`JoinOptions::default`].
    ///
    /// # Errors
    /// See [`Pipeline::join_goal_with`].
    pub fn join_goal(&self, observation: &Observation, text: &str) -> Result<JoinGoal> {
        self.join_goal_with(observation, text, &JoinOptions::default())
    }

    /// As [`Pipeline::join_goal`], with options.
    ///
    /// # Errors
    /// [`JoinError::Observation`] naming the field for anything wrong with the
    /// observation or a blank instruction (see [`Observation::place`]; also fewer than
    /// two people, or nobody within [`crate::MAX_NEIGHBOUR_SPACING`] of anyone), and the
    /// stages' own errors on valid input.
    pub fn join_goal_with(&self, observation: &Observation, text: &str, opts: &JoinOptions) -> Result<JoinGoal> {
        let mut goals = self.join_goals(observation, text, 1, opts)?;
        Ok(goals.remove(0))
    }

    /// The answers for the `groups` best-ranked candidate groups (at least one), best
    /// first, from one candidate generation and one ranking: each has its own energy map
    /// and poses and shares the ranking and the grounding's stage times (its `goal` and
    /// `total` times are its own). The topology head speaks for the best group only: the
    /// others' `topology` is `None`.
    ///
    /// # Errors
    /// As [`Pipeline::join_goal_with`].
    pub fn join_goals(
        &self,
        observation: &Observation,
        text: &str,
        groups: usize,
        opts: &JoinOptions,
    ) -> Result<Vec<JoinGoal>> {
        let start = Instant::now();
        let mut timing = StageTimes::default();
        let t = Instant::now();
        let everyone = placed_by_id(observation)?;
        check_instruction(text)?;
        check_spacing(&everyone)?;
        let people = in_range(everyone, &observation.robot);
        check_groupable(&people)?;
        timing.project = ms(t);
        let t = Instant::now();
        // The single-linkage merges too: they hold the exact group in most of the scenes
        // where no spectral cut isolates it (absent 15.8 % -> 1.3 % of held-out grounding
        // scenes, `groupjoin eval grounding`); and the queue chains, for curved, L-shaped
        // and unevenly spaced queues.
        let candidates = groupjoin_partition::pipeline_candidates(&self.hypotheses, &people)?;
        timing.hypotheses = ms(t);
        let gate = self.models();
        let t = Instant::now();
        let (instruction, landmarks, place) = self.encode(observation, text)?;
        timing.text = ms(t);
        let t = Instant::now();
        // Unless the instruction is relative to the robot, the ranker sees it turned to the
        // scene's middle, so where the robot happens to face does not change the group; a
        // count the instruction states weighs on the candidates' sizes.
        let scene = SceneInput { robot: observation.robot, people: &people, landmarks: &landmarks };
        let (extra, nobody, marked) =
            self.appearance_prior(observation, &people, (text, &instruction.embedding), &candidates)?;
        // A group marked by one member's thing is ranked with a plain request's embedding
        // (its words still count): the GeoEncoder misjudges extent on such instructions.
        let marked_encoding = if marked { Some(self.encoding_of(MARKED_GROUP_INSTRUCTION)?) } else { None };
        let encoding = marked_encoding.as_ref().unwrap_or(&instruction);
        let ranking = self.ranker.rank_instruction_with_prior(&scene, text, encoding, &candidates, extra.as_deref())?;
        // The ranker's own pick first (its topology head speaks for it), then the rest.
        let mut order = ranking.order();
        order.retain(|&i| i != ranking.best);
        order.insert(0, ranking.best);
        let hypotheses: Vec<RankedHypothesis> = order
            .iter()
            .map(|&i| RankedHypothesis { members: candidates[i].clone(), score: f64::from(ranking.scores[i]) })
            .collect();
        let confidence = self.ranker.confidence();
        let best: Vec<_> = people
            .iter()
            .filter(|p| candidates[ranking.best].contains(&p.id))
            .map(|p| (p.position, p.facing()))
            .collect();
        let evidence =
            Evidence::new(&ranking.scores, &best, &ranking.topology_probs, text, &instruction.embedding, &landmarks)
                .with_place(
                    place.as_ref().map(NamedPlace::from),
                    &landmarks,
                    &observation.landmarks.iter().map(|l| l.label.as_str()).collect::<Vec<_>>(),
                );
        let status = if !nobody && confidence.fits_evidence(&ranking.scores, &evidence) {
            GroundingStatus::Ok
        } else {
            GroundingStatus::NoGroupFits
        };
        let grounding = Grounding { probability: confidence.probability(&ranking.scores), status };
        timing.ranking = ms(t);
        drop(gate);
        let grounded = ms(start);
        let mut goals = Vec::new();
        for &i in order.iter().take(groups.max(1)) {
            let t = Instant::now();
            let gate = self.models();
            // Only the best candidate has a topology (the ranker's head speaks for it).
            let topology = (i == ranking.best).then_some(ranking.topology);
            // A queue whose line order cannot be read (no facings) is not judged; one read
            // as a whole chain of people each behind the next is trusted as a caller's.
            let (group, judged, chained) = match line_ordered(&people, &candidates[i], topology) {
                Some((group, chained)) => (group, topology, chained),
                None => (candidates[i].clone(), None, false),
            };
            let opts = JoinOptions { topology: judged, ..*opts };
            let mut goal =
                self.goal_for(observation, &people, &group, &instruction.embedding, &opts, chained, timing, gate)?;
            goal.topology = topology;
            if i == ranking.best {
                goal.topology_probs = Some(ranking.topology_probs);
                goal.grounding = Some(grounding);
                if grounding.status == GroundingStatus::NoGroupFits {
                    goal.group.clear();
                    goal.modes.clear();
                    goal.samples.clear();
                }
            }
            goal.hypotheses = hypotheses.clone();
            goal.timing.total = grounded + ms(t);
            goals.push(goal);
        }
        Ok(goals)
    }

    /// The appearance cue's prior on each candidate (`None` without the model or when no
    /// person's colour is seen), whether the cue finds nobody in view who looks as
    /// described ([`groupjoin_ranker::appearance::AppearanceConfig::nobody_below`]), and
    /// whether it marks the group by one member's thing
    /// ([`groupjoin_ranker::appearance::AppearanceCue::marks_group`]).
    fn appearance_prior(
        &self,
        observation: &Observation,
        people: &[Person],
        (text, embedding): (&str, &[f32]),
        candidates: &[Vec<PersonId>],
    ) -> Result<(Option<Vec<f32>>, bool, bool)> {
        let Some(model) = &self.appearance else { return Ok((None, false, false)) };
        let looks = observation.looks(people);
        if looks.iter().all(Option::is_none) {
            return Ok((None, false, false));
        }
        let named = groupjoin_ranker::appearance::named_colour(groupjoin_text::colours::ColourLexicon::shared(), text);
        let cue = model.read(embedding, named, &looks)?;
        let ids: Vec<PersonId> = people.iter().map(|p| p.id).collect();
        let nobody = model.describes_nobody(&cue);
        Ok((Some(cue.prior(&ids, candidates, model.config().fusion_weight)), nobody, cue.marks_group()))
    }

    /// The instruction's encoding, the landmarks' inputs and the embedding of the place
    /// the instruction names ([`groupjoin_ranker::evidence::named_place`]), all from their
    /// caches when seen before (the place is encoded and cached as a label is).
    fn encode(
        &self,
        observation: &Observation,
        text: &str,
    ) -> Result<(TextEncoding, Vec<LandmarkInput>, Option<PlacePhrase>)> {
        let place = groupjoin_ranker::evidence::named_place(text);
        let mut labels: Vec<&str> = observation.landmarks.iter().map(|l| l.label.as_str()).collect();
        labels.extend(place.as_deref());
        let (instruction, mut embedded) = match self.cached_instruction(text) {
            Some(instruction) => (instruction, self.labels.embed_all(&self.text, &labels)?),
            None => {
                let (instruction, embedded) = self.labels.encode_with_labels(&self.text, text, &labels)?;
                self.remember_instruction(text, &instruction);
                (instruction, embedded)
            }
        };
        let place = place.and_then(|phrase| Some((phrase, embedded.pop()?)));
        let landmarks = observation
            .landmarks
            .iter()
            .zip(embedded)
            .map(|(l, label_embedding)| LandmarkInput { label_embedding, outline: l.outline.clone() })
            .collect();
        Ok((instruction, landmarks, place))
    }

    fn cached_instruction(&self, text: &str) -> Option<TextEncoding> {
        let cache = self.instructions.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        cache.iter().find(|(t, _)| t == text).map(|(_, e)| e.clone())
    }

    fn remember_instruction(&self, text: &str, encoding: &TextEncoding) {
        let mut cache = self.instructions.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if cache.len() >= INSTRUCTION_CACHE {
            cache.remove(0);
        }
        cache.push((text.to_owned(), encoding.clone()));
    }

    /// The instruction's sentence embedding, from the cache when seen before.
    fn embed_instruction(&self, text: &str) -> Result<Vec<f32>> {
        Ok(self.encoding_of(text)?.embedding)
    }

    /// The encoding of `text`, from the cache when seen before.
    fn encoding_of(&self, text: &str) -> Result<TextEncoding> {
        if let Some(e) = self.cached_instruction(text) {
            return Ok(e);
        }
        let encoding = self.text.encode(text)?;
        self.remember_instruction(text, &encoding);
        Ok(encoding)
    }

    /// Predicts where to join a group the caller already knows (the oracle-group entry
    /// point): no candidates, no ranking.
    ///
    /// # Errors
    /// [`JoinError::Observation`] for a bad observation or instruction, an empty `group`
    /// or one naming someone not observed, and the stages' own errors.
    pub fn join_group(
        &self,
        observation: &Observation,
        text: &str,
        group: &[PersonId],
        opts: &JoinOptions,
    ) -> Result<JoinGoal> {
        let start = Instant::now();
        let mut timing = StageTimes::default();
        let t = Instant::now();
        let people = placed_by_id(observation)?;
        check_instruction(text)?;
        timing.project = ms(t);
        let gate = self.models();
        let t = Instant::now();
        let embedding = self.embed_instruction(text)?;
        timing.text = ms(t);
        let mut goal = self.goal_for(observation, &people, group, &embedding, opts, true, timing, gate)?;
        goal.timing.total = ms(start);
        Ok(goal)
    }

    #[expect(clippy::too_many_arguments, reason = "the shared tail of both entry points, private")]
    fn goal_for(
        &self,
        observation: &Observation,
        people: &[Person],
        group: &[PersonId],
        text: &[f32],
        opts: &JoinOptions,
        given: bool,
        mut timing: StageTimes,
        gate: MutexGuard<'_, ()>,
    ) -> Result<JoinGoal> {
        if group.is_empty() {
            return Err(JoinError::observation("group", ObservationProblem::EmptyGroup));
        }
        if let Some(id) = group.iter().find(|id| !people.iter().any(|p| p.id == **id)) {
            return Err(JoinError::observation("group", ObservationProblem::UnknownMember { id: *id }));
        }
        let t = Instant::now();
        // Members in the group's order (a queue's line order when the caller gives it).
        let members: Vec<Person> = group.iter().filter_map(|id| people.iter().find(|p| p.id == *id)).copied().collect();
        let others: Vec<Person> = people.iter().filter(|p| !group.contains(&p.id)).copied().collect();
        let input = GoalInput {
            members: &members,
            others: &others,
            obstacles: &observation.obstacles,
            robot_radius: observation.robot_radius,
            text,
            // A queue judged by the rules comes in line order (the caller's, or
            // `line_ordered`'s).
            in_line: opts.topology == Some(groupjoin_scene::Topology::Queue),
        };
        let mut map = self.goal.predict(&input)?;
        if let Some(p) = self.preference.as_ref().filter(|_| Preference::applies(opts.topology)) {
            map = p.apply(&members, &others, &map)?;
        }
        drop(gate);
        // With a topology, the rules pick the cells poses may come from and their heading
        // (the energies stay the model's): a mode between two people of a queue is never
        // returned.
        let judge = opts.topology.and_then(|t| runtime_judge(t, &input));
        if let Some(judge) = &judge {
            // Rules rebuilt from what is seen do not waive the decoder's cut-off (see
            // `restricted_to_rules`); the order and topology a caller gives do, and so does
            // a queue's order read as one whole chain (`line_ordered`).
            map = map.restricted_to_rules(judge, given);
        }
        // Every pose is checked against the obstacle shapes and people themselves, not
        // only the map's raster: one that grazes is moved to free space or dropped.
        let clearance = Clearance::of(&input);
        let mut modes = clearance.modes(&map, map.modes(opts.modes));
        modes.sort_by(|a, b| a.energy.total_cmp(&b.energy));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
        let mut samples = clearance.samples(&map, map.sample(opts.samples, &mut rng), &modes);
        samples.sort_by(|a, b| a.energy.total_cmp(&b.energy));
        if let Some(judge) = &judge {
            for p in modes.iter_mut().chain(samples.iter_mut()) {
                p.check = PoseCheck::of(&judge.judge(&p.pose));
            }
        }
        timing.goal = ms(t);
        Ok(JoinGoal {
            group: group.to_vec(),
            topology: opts.topology,
            topology_probs: None,
            hypotheses: Vec::new(),
            map,
            modes,
            samples,
            timing,
            grounding: None,
        })
    }
}

/// A grounded queue's members in line order, head first, from their positions and
/// facings (candidates come in id order): who stands behind whom when that makes one
/// line through them all ([`groupjoin_partition::chain_order`], which reads a line that
/// doubles back), else by their mean facing ([`groupjoin_social::group::line_order`]);
/// `None` when neither tells. Any other group as it is. The flag says the order is the
/// whole chain's: each member faces the back of the one ahead, which is as good as a
/// caller's word, so the rules may outrank the decoder's cut-off
/// ([`groupjoin_goal::EnergyMap::restricted_to_rules`]).
fn line_ordered(
    people: &[Person],
    group: &[PersonId],
    topology: Option<groupjoin_scene::Topology>,
) -> Option<(Vec<PersonId>, bool)> {
    if topology != Some(groupjoin_scene::Topology::Queue) {
        return Some((group.to_vec(), false));
    }
    let members: Vec<Person> = group.iter().filter_map(|id| people.iter().find(|p| p.id == *id)).copied().collect();
    if let Some(order) = groupjoin_partition::chain_order(&members, &Default::default()) {
        return Some((order, true));
    }
    groupjoin_social::group::line_order(&members).map(|m| (m.iter().map(|p| p.id).collect(), false))
}

/// The rules of a group as the pipeline sees it: the members in the order given (a
/// grounded queue's line order, [`line_ordered`], or the caller's), an audience's focal
/// point where their sight lines meet (or ahead of them,
/// [`groupjoin_social::group::focal_or_ahead`]). `None` when the rules cannot be built
/// (a one-person queue or an audience of unknown facings).
fn runtime_judge(topology: groupjoin_scene::Topology, input: &GoalInput<'_>) -> Option<groupjoin_social::Judge> {
    use groupjoin_social::group::focal_or_ahead;
    let members = input.members.to_vec();
    let mut group = groupjoin_social::Group::new(topology, members);
    group.focal = (topology == groupjoin_scene::Topology::Audience).then(|| focal_or_ahead(input.members)).flatten();
    let ctx = groupjoin_social::JoinContext::new(group)
        .with_others(input.others.to_vec())
        .with_obstacles(input.obstacles.to_vec())
        .with_robot_radius(input.robot_radius);
    groupjoin_social::Judge::new(&ctx).ok()
}

/// Everyone placed and checked, in id order: the answer does not depend on the order in
/// which the observation lists people.
fn placed_by_id(observation: &Observation) -> Result<Vec<Person>> {
    let mut people = observation.place()?;
    people.sort_by_key(|p| p.id);
    Ok(people)
}

fn check_instruction(text: &str) -> Result<()> {
    if text.trim().is_empty() {
        return Err(JoinError::observation("instruction", ObservationProblem::Blank));
    }
    Ok(())
}

/// The weights directory: `GROUPJOIN_WEIGHTS` when set, else this repository's
/// `weights/` (where the crate was built from). The library and the command line find
/// the models the same way.
pub fn default_weights_dir() -> PathBuf {
    std::env::var_os("GROUPJOIN_WEIGHTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("weights"))
}

/// One-off use: loads the models from [`default_weights_dir`] and answers one query.
/// A robot that asks more than once should keep a [`Pipeline`].
///
/// # Errors
/// As [`Pipeline::from_dir`] and [`Pipeline::join_goal`].
pub fn join_goal(observation: &Observation, text: &str) -> Result<JoinGoal> {
    Pipeline::from_dir(default_weights_dir())?.join_goal(observation, text)
}
