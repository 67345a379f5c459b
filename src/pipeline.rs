//! The end-to-end pipeline of the paper (its section "Method"): people on the ground
//! plane, candidate groups by spectral bisection (plus the single-linkage merges, our
//! addition), the GeoEncoder ranking against the instruction, and the goal decoder's
//! energy-orientation map of joining poses.
//!
//! [`Pipeline::from_dir`] loads the three models once; [`Pipeline::join_goal`] answers
//! one [`Observation`] and instruction with a [`JoinGoal`]. A `Pipeline` is `Send + Sync`,
//! so one instance can serve several threads.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{BBox, Camera, DepthImage, Obstacle, Person, PersonId, PlacementParams, Pose2, place_person};
use groupjoin_goal::{EnergyMap, GoalInput, GoalModel, ScoredPose};
use groupjoin_partition::{HypothesisParams, ValidHypothesisParams};
use groupjoin_ranker::{LandmarkInput, Ranker, SceneInput};
use groupjoin_scene::{JoinResult, LoadedScene, RESULT_SCHEMA, RankedHypothesis, ResultPose, Timing, Topology};
use groupjoin_text::TextEncoder;
use rand::SeedableRng;

/// Everything that can go wrong joining a group.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JoinError {
    /// A model could not be loaded.
    #[error("loading the {model} from {}: {source}", dir.display())]
    Load {
        /// Which model.
        model: &'static str,
        /// Its directory.
        dir: PathBuf,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A scene file could not be read.
    #[error(transparent)]
    Scene(#[from] groupjoin_scene::SceneError),
    /// A person could not be placed from depth.
    #[error("people: {0}")]
    Geometry(#[from] groupjoin_geometry::GeometryError),
    /// Candidate generation failed.
    #[error("hypotheses: {0}")]
    Partition(#[from] groupjoin_partition::PartitionError),
    /// The instruction could not be encoded.
    #[error("instruction: {0}")]
    Text(#[from] groupjoin_text::TextError),
    /// Ranking failed.
    #[error("ranking: {0}")]
    Ranker(#[from] groupjoin_ranker::RankerError),
    /// Goal prediction failed.
    #[error("goal: {0}")]
    Goal(#[from] groupjoin_goal::GoalError),
    /// The observation cannot be answered.
    #[error("observation: {0}")]
    Observation(String),
}

/// `Result` with [`JoinError`].
pub type Result<T, E = JoinError> = std::result::Result<T, E>;

/// A person as the robot's perception reports them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Detection {
    /// On the ground plane already (a tracker, a LiDAR).
    Tracked(Person),
    /// A box in the RGB-D frame of [`Observation::rgbd`], placed from depth.
    Boxed {
        /// Unique id.
        id: PersonId,
        /// The box, pixels.
        bbox: BBox,
        /// Body facing, when known.
        yaw: Option<f64>,
    },
}

/// The camera and depth image that [`Detection::Boxed`] people are placed from.
#[derive(Debug, Clone)]
pub struct Rgbd {
    /// The calibrated camera.
    pub camera: Camera,
    /// The depth image.
    pub depth: DepthImage,
    /// How boxes are turned into positions.
    pub placement: PlacementParams,
}

/// A labelled region the instruction may name ("coffee stall").
#[derive(Debug, Clone, PartialEq)]
pub struct Landmark {
    /// The label.
    pub label: String,
    /// Its outline in the world frame.
    pub outline: Vec<Point2>,
}

/// What the robot observes when it is told to join a group.
#[derive(Debug, Clone)]
pub struct Observation {
    /// The robot's pose in the world frame.
    pub robot: Pose2,
    /// Its footprint radius, metres.
    pub robot_radius: f64,
    /// The people.
    pub people: Vec<Detection>,
    /// The RGB-D frame, when some people are boxes.
    pub rgbd: Option<Rgbd>,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Labelled landmarks.
    pub landmarks: Vec<Landmark>,
}

impl Observation {
    /// A top-down observation: people already on the ground plane, a 0.3 m robot.
    pub fn top_down(robot: Pose2, people: Vec<Person>) -> Self {
        Self {
            robot,
            robot_radius: 0.3,
            people: people.into_iter().map(Detection::Tracked).collect(),
            rgbd: None,
            obstacles: Vec::new(),
            landmarks: Vec::new(),
        }
    }

    /// An RGB-D observation: people as boxes with optional facing, placed from `depth`.
    pub fn rgbd(robot: Pose2, camera: Camera, depth: DepthImage, boxes: Vec<(PersonId, BBox, Option<f64>)>) -> Self {
        Self {
            robot,
            robot_radius: 0.3,
            people: boxes.into_iter().map(|(id, bbox, yaw)| Detection::Boxed { id, bbox, yaw }).collect(),
            rgbd: Some(Rgbd { camera, depth, placement: PlacementParams::default() }),
            obstacles: Vec::new(),
            landmarks: Vec::new(),
        }
    }

    /// With these obstacles.
    pub fn with_obstacles(mut self, obstacles: Vec<Obstacle>) -> Self {
        self.obstacles = obstacles;
        self
    }

    /// With one more landmark.
    pub fn with_landmark(mut self, label: impl Into<String>, outline: Vec<Point2>) -> Self {
        self.landmarks.push(Landmark { label: label.into(), outline });
        self
    }

    /// With this robot radius.
    pub fn with_robot_radius(mut self, radius: f64) -> Self {
        self.robot_radius = radius;
        self
    }

    /// The observation of a loaded scene (its truth is not read). People with a position
    /// are tracked; the others are boxes placed from the scene's depth image.
    pub fn from_scene(loaded: &LoadedScene) -> Self {
        let scene = &loaded.scene;
        let people = scene
            .people
            .iter()
            .map(|p| match (p.position(), p.bbox) {
                (Some(position), _) => Detection::Tracked(Person::new(p.id, position, p.yaw)),
                (None, Some(bbox)) => Detection::Boxed { id: p.id, bbox: BBox::from_array(bbox), yaw: p.yaw },
                // A validated scene has a position or a box; an unusable entry is reported
                // by `place` instead of panicking here.
                (None, None) => Detection::Tracked(Person::new(p.id, Point2::new(f64::NAN, f64::NAN), p.yaw)),
            })
            .collect();
        let rgbd = match (loaded.camera(), loaded.depth.as_ref()) {
            (Some(camera), Some(depth)) => {
                Some(Rgbd { camera: *camera, depth: depth.clone(), placement: PlacementParams::default() })
            }
            _ => None,
        };
        Self {
            robot: loaded.robot_pose(),
            robot_radius: scene.robot.radius,
            people,
            rgbd,
            obstacles: loaded.obstacles(),
            landmarks: scene
                .landmarks
                .iter()
                .map(|l| Landmark {
                    label: l.label.clone(),
                    outline: l.polygon.iter().map(|p| Point2::new(p[0], p[1])).collect(),
                })
                .collect(),
        }
    }

    /// Loads a `groupjoin.scene/1` file (and its images) as an observation, with its
    /// instruction.
    ///
    /// # Errors
    /// [`JoinError::Scene`] naming the file and field.
    pub fn load(path: impl AsRef<Path>) -> Result<(Self, String)> {
        let loaded = LoadedScene::load(path)?;
        Ok((Self::from_scene(&loaded), loaded.scene.instruction.clone()))
    }

    /// Everyone on the ground plane.
    ///
    /// # Errors
    /// [`JoinError::Observation`] for a box without an RGB-D frame, a repeated id, a
    /// non-finite value or a bad radius; [`JoinError::Geometry`] when a box holds no
    /// usable depth.
    pub fn place(&self) -> Result<Vec<Person>> {
        let bad = |m: String| Err(JoinError::Observation(m));
        if !self.robot.is_finite() {
            return bad("the robot pose is not finite".into());
        }
        if !(self.robot_radius.is_finite() && self.robot_radius > 0.0) {
            return bad(format!("robot radius {} must be a positive number", self.robot_radius));
        }
        let mut out: Vec<Person> = Vec::with_capacity(self.people.len());
        for (i, d) in self.people.iter().enumerate() {
            let person = match d {
                Detection::Tracked(p) => *p,
                Detection::Boxed { id, bbox, yaw } => {
                    let Some(rgbd) = &self.rgbd else {
                        return bad(format!("people[{i}] (id {id}) is a box but the observation has no RGB-D frame"));
                    };
                    let placed = place_person(*id, bbox, &rgbd.depth, &rgbd.camera, &self.robot, &rgbd.placement)?;
                    Person::new(*id, placed.position, *yaw)
                }
            };
            if !(person.position.x.is_finite()
                && person.position.y.is_finite()
                && person.yaw.is_none_or(f64::is_finite))
            {
                return bad(format!("people[{i}] (id {}) has a non-finite position or yaw", person.id));
            }
            if out.iter().any(|p| p.id == person.id) {
                return bad(format!("people[{i}]: id {} appears twice", person.id));
            }
            out.push(person);
        }
        Ok(out)
    }
}

/// Per-stage wall time of one query, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimes {
    /// People placement.
    pub project: f64,
    /// Candidate generation (0 for [`Pipeline::join_group`]).
    pub hypotheses: f64,
    /// Encoding the instruction and landmark labels.
    pub text: f64,
    /// Ranking (0 for [`Pipeline::join_group`]).
    pub ranking: f64,
    /// Goal prediction and pose extraction.
    pub goal: f64,
    /// The whole query.
    pub total: f64,
}

/// How many poses to extract, and the sampling seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JoinOptions {
    /// Distinct low-energy modes (default: `5`).
    pub modes: usize,
    /// Poses sampled from the predicted distribution (default: `10`).
    pub samples: usize,
    /// Seed of the sampling (default: `0`).
    pub seed: u64,
}

impl Default for JoinOptions {
    fn default() -> Self {
        Self { modes: 5, samples: 10, seed: 0 }
    }
}

/// The answer to one query.
#[derive(Debug, Clone)]
pub struct JoinGoal {
    /// The grounded group's member ids.
    pub group: Vec<PersonId>,
    /// Its topology: the ranker's, or `None` from [`Pipeline::join_group`].
    pub topology: Option<Topology>,
    /// The ranker's probabilities of queue, conversation, audience.
    pub topology_probs: Option<[f32; 3]>,
    /// Every candidate with its score, best first (empty from [`Pipeline::join_group`]).
    pub hypotheses: Vec<RankedHypothesis>,
    /// The energy-orientation map.
    pub map: EnergyMap,
    /// The distinct low-energy modes, lowest first.
    pub modes: Vec<ScoredPose>,
    /// Poses sampled from the map.
    pub samples: Vec<ScoredPose>,
    /// Stage timings.
    pub timing: StageTimes,
}

impl JoinGoal {
    /// The lowest-energy pose.
    pub fn best(&self) -> Option<&ScoredPose> {
        self.modes.first()
    }

    /// As a `groupjoin.result/1` record: the samples as poses when there are any, else
    /// the modes.
    pub fn to_result(&self, scene: &str) -> JoinResult {
        let poses = if self.samples.is_empty() { &self.modes } else { &self.samples };
        let t = &self.timing;
        let ranked = !self.hypotheses.is_empty();
        JoinResult {
            schema: RESULT_SCHEMA.to_owned(),
            scene: scene.to_owned(),
            group: self.group.clone(),
            topology: self.topology,
            poses: poses
                .iter()
                .map(|p| ResultPose { x: p.pose.x, y: p.pose.y, yaw: p.pose.yaw, energy: Some(f64::from(p.energy)) })
                .collect(),
            hypotheses: self.hypotheses.clone(),
            timing_ms: Timing {
                project: Some(t.project),
                hypotheses: ranked.then_some(t.hypotheses),
                // The text encoding serves both models; it is counted with the ranking.
                ranking: ranked.then_some(t.text + t.ranking),
                goal: Some(if ranked { t.goal } else { t.text + t.goal }),
                total: t.total,
            },
        }
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The three models, loaded once.
#[derive(Debug)]
pub struct Pipeline {
    text: TextEncoder,
    ranker: Ranker,
    goal: GoalModel,
    hypotheses: ValidHypothesisParams,
    /// Landmark label embeddings: landmarks are static, so after the first query only the
    /// instruction needs the encoder (8 ms instead of 24 ms with four labels).
    labels: Mutex<HashMap<String, Vec<f32>>>,
}

impl Pipeline {
    /// Loads `text-encoder/`, `ranker/` and `goal/` from a weights directory (the
    /// repository's `weights/`).
    ///
    /// # Errors
    /// [`JoinError::Load`] naming the model and directory.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let load = |model: &'static str, sub: &str| (model, dir.join(sub));
        let (m, d) = load("text encoder", "text-encoder");
        let text =
            TextEncoder::from_dir(&d).map_err(|e| JoinError::Load { model: m, dir: d.clone(), source: e.into() })?;
        let (m, d) = load("ranker", "ranker");
        let ranker =
            Ranker::from_dir(&d).map_err(|e| JoinError::Load { model: m, dir: d.clone(), source: e.into() })?;
        let (m, d) = load("goal decoder", "goal");
        let goal =
            GoalModel::from_dir(&d).map_err(|e| JoinError::Load { model: m, dir: d.clone(), source: e.into() })?;
        Ok(Self { text, ranker, goal, hypotheses: HypothesisParams::new().check()?, labels: Mutex::default() })
    }

    /// From models loaded elsewhere (other directories, a freshly trained model).
    pub fn from_parts(text: TextEncoder, ranker: Ranker, goal: GoalModel) -> Self {
        Self {
            text,
            ranker,
            goal,
            hypotheses: HypothesisParams::new().check().expect("the defaults are valid"),
            labels: Mutex::default(),
        }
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
    /// [`JoinError::Observation`] for fewer than two people or a bad observation,
    /// [`JoinError::Text`] for an empty instruction, and the stages' own errors.
    pub fn join_goal_with(&self, observation: &Observation, text: &str, opts: &JoinOptions) -> Result<JoinGoal> {
        let start = Instant::now();
        let mut timing = StageTimes::default();
        let t = Instant::now();
        let people = observation.place()?;
        timing.project = ms(t);
        if people.len() < 2 {
            return Err(JoinError::Observation(format!("{} people in view: a group needs two", people.len())));
        }
        let t = Instant::now();
        // The single-linkage merges too: they hold the exact group in most of the scenes
        // where no spectral cut isolates it (absent 15.8 % -> 1.3 % of held-out grounding
        // scenes, `groupjoin eval grounding`).
        let candidates = groupjoin_partition::spectral_and_linkage(&self.hypotheses, &people)?;
        timing.hypotheses = ms(t);
        let t = Instant::now();
        if text.trim().is_empty() {
            return Err(groupjoin_text::TextError::Empty.into());
        }
        if let Some(l) = observation.landmarks.iter().position(|l| l.label.trim().is_empty()) {
            return Err(JoinError::Observation(format!("landmarks[{l}] has an empty label")));
        }
        // One encoder pass for the instruction and every label not seen before.
        // The lock is not held while encoding, so that threads sharing the pipeline only
        // wait on each other for the look-ups.
        let lock = || self.labels.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut texts: Vec<&str> = vec![text];
        {
            let cache = lock();
            for l in &observation.landmarks {
                if !cache.contains_key(&l.label) && !texts[1..].contains(&l.label.as_str()) {
                    texts.push(&l.label);
                }
            }
        }
        let mut encoded = self.text.encode_batch(&texts)?.into_iter();
        let instruction = encoded.next().expect("one output per input");
        let mut cache = lock();
        for (label, e) in texts[1..].iter().zip(encoded) {
            cache.insert((*label).to_owned(), e.embedding);
        }
        let landmarks: Vec<LandmarkInput> = observation
            .landmarks
            .iter()
            .map(|l| LandmarkInput { label_embedding: cache[&l.label].clone(), outline: l.outline.clone() })
            .collect();
        drop(cache);
        timing.text = ms(t);
        let t = Instant::now();
        let scene = SceneInput { robot: observation.robot, people: &people, landmarks: &landmarks };
        let ranking = self.ranker.rank(&scene, &instruction, &candidates)?;
        let hypotheses = ranking
            .order()
            .into_iter()
            .map(|i| RankedHypothesis { members: candidates[i].clone(), score: f64::from(ranking.scores[i]) })
            .collect();
        timing.ranking = ms(t);
        let group = candidates[ranking.best].clone();
        let mut goal = self.goal_for(observation, &people, &group, &instruction.embedding, opts, timing)?;
        goal.topology = Some(ranking.topology);
        goal.topology_probs = Some(ranking.topology_probs);
        goal.hypotheses = hypotheses;
        goal.timing.total = ms(start);
        Ok(goal)
    }

    /// Predicts where to join a group the caller already knows (the oracle-group entry
    /// point): no candidates, no ranking.
    ///
    /// # Errors
    /// [`JoinError::Observation`] when `group` is empty or names someone not observed,
    /// and the stages' own errors.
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
        let people = observation.place()?;
        timing.project = ms(t);
        let t = Instant::now();
        let embedding = self.text.embed(text)?;
        timing.text = ms(t);
        let mut goal = self.goal_for(observation, &people, group, &embedding, opts, timing)?;
        goal.timing.total = ms(start);
        Ok(goal)
    }

    fn goal_for(
        &self,
        observation: &Observation,
        people: &[Person],
        group: &[PersonId],
        text: &[f32],
        opts: &JoinOptions,
        mut timing: StageTimes,
    ) -> Result<JoinGoal> {
        if group.is_empty() {
            return Err(JoinError::Observation("the group is empty".into()));
        }
        if let Some(id) = group.iter().find(|id| !people.iter().any(|p| p.id == **id)) {
            return Err(JoinError::Observation(format!("group member {id} is not among the people observed")));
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
        };
        let map = self.goal.predict(&input)?;
        let modes = map.modes(opts.modes);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
        let samples = map.sample(opts.samples, &mut rng);
        timing.goal = ms(t);
        Ok(JoinGoal {
            group: group.to_vec(),
            topology: None,
            topology_probs: None,
            hypotheses: Vec::new(),
            map,
            modes,
            samples,
            timing,
        })
    }
}

/// The weights directory of this repository (`GROUPJOIN_WEIGHTS` overrides it).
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
