//! Simulated group-joining scenes (the paper's section "Goal Prediction": training
//! scenes from the three attention topologies with bystanders, perturbations and random
//! obstacles; 10,000 train / 2,000 validation).
//!
//! In the workspace it sits on `groupjoin-geometry`, `groupjoin-social` (every scene's
//! joiner is checked against the rules) and `groupjoin-scene` (it writes scene files).
//!
//! [`simulate`] makes one `groupjoin.scene/1` scene with truth: a target group
//! ([`formation`]: queue, conversation or audience) at its landmark, distractor groups at
//! their own landmarks, bystanders, random obstacles that avoid people, position and
//! facing noise, a robot some metres away, and an instruction ([`language`]) that names the
//! target's landmark. The joiner slot each formation leaves open is kept as
//! `truth.joiner`, and a scene is only accepted when that pose is valid by the rules of
//! `metrics.md` after all the noise, so every scene has at least one valid joining pose.
//!
//! Randomness is passed in; [`write_dataset`] seeds scene `i` of a set as
//! `ChaCha8Rng::seed_from_u64(seed)` on stream `i`, so any scene can be regenerated alone.
//!
//! ```
//! use groupjoin_sim::{simulate, SimParams};
//! use rand::SeedableRng;
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! let scene = simulate(&mut rng, &SimParams::default(), "sim_0")?;
//! let truth = scene.truth.as_ref().unwrap();
//! assert!(truth.group.len() >= 2 && truth.joiner.is_some());
//! assert!(scene.validate().is_ok());
//! # Ok::<(), groupjoin_sim::SimError>(())
//! ```

pub mod appearance;
pub mod crowd;
pub mod families;
pub mod formation;
pub mod language;
pub mod phrasing;

use std::f64::consts::PI;
use std::path::Path;

use groupjoin_geometry::math::{Point2, Vector2, heading_of};
use groupjoin_geometry::{Obstacle, Pose2};
use groupjoin_scene::{LandmarkSpec, ObstacleSpec, PersonSpec, PoseSpec, RobotSpec, Scene, Topology, Truth, XY};
use rand::seq::SliceRandom;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub use crate::families::{Family, Variation};
use crate::formation::Formation;
use crate::language::LandmarkKind;
pub use crate::phrasing::Split;

/// Everything that can go wrong simulating.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// No acceptable scene was found in the allotted attempts (the parameters leave too
    /// little room; loosen them).
    #[error("no valid scene after {attempts} attempts")]
    NoScene {
        /// Attempts made.
        attempts: usize,
    },
    /// A parameter is out of range.
    #[error("parameter {name}: {reason}")]
    InvalidParam {
        /// The parameter.
        name: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// Writing a scene failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// `Result` with [`SimError`].
pub type Result<T, E = SimError> = std::result::Result<T, E>;

/// Settings of the simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct SimParams {
    /// Topologies the target is drawn from, uniformly (default: all three).
    pub topologies: Vec<Topology>,
    /// Fewest distractor groups (default: `0`).
    pub min_distractors: usize,
    /// Most distractor groups (default: `2`).
    pub max_distractors: usize,
    /// Most bystanders (default: `4`).
    pub max_bystanders: usize,
    /// Most random obstacles (default: `3`).
    pub max_obstacles: usize,
    /// Standard deviation of the position noise on people, metres (default: `0.04`).
    pub position_noise: f64,
    /// Standard deviation of the facing noise, radians (default: `0.12`).
    pub yaw_noise: f64,
    /// Robot footprint radius (default: `0.3`).
    pub robot_radius: f64,
    /// Attempts before giving up on a scene (default: `200`).
    pub max_attempts: usize,
    /// Where the robot stands and looks (default: [`RobotView::Target`]).
    pub robot_view: RobotView,
    /// How instructions pick out the target (default: [`Instructions::Landmark`]).
    pub instructions: Instructions,
    /// The target queue's shape family (default: [`QueueFamily::Standard`]); distractor
    /// queues are always standard. Not read when `breadth` is set.
    pub queue_family: QueueFamily,
    /// The broad generator (default: `None`, the first generator, whose scenes stay
    /// exactly reproducible): formation families, crowds, neighbouring groups, the broad
    /// language and typos ([`Breadth`]).
    pub breadth: Option<Breadth>,
}

/// The broad generator's settings (grounding issue 12's domain randomisation). Every
/// chance is per scene unless it says otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Breadth {
    /// The split: training families, templates and labels, or the held-out ones.
    pub split: Split,
    /// Queue spacing and phones.
    pub variation: Variation,
    /// Chance of a crowd: 10 to `max_crowd` more bystanders within 12 m (default `0.15`).
    pub crowd: f64,
    /// Most extra bystanders in a crowd (default `40`).
    pub max_crowd: usize,
    /// Most people in a scene (default `60`).
    pub max_people: usize,
    /// Chance of one or two bystanders right beside the target, or just behind a queue's
    /// tail (default `0.35`).
    pub near_bystanders: f64,
    /// Chance that a queue target has one or two parallel queues at neighbouring counters
    /// (default `0.3`).
    pub parallel_queues: f64,
    /// Chance that a conversation or audience target has a small conversation standing
    /// 1.4 to 2.4 m beyond its edge (default `0.25`).
    pub neighbour_groups: f64,
    /// Share of people whose facing the tracker does not know (default `0.03`).
    pub unknown_facing: f64,
    /// Chance that an instruction has typing slips (default `0.1`; the shifted split
    /// `0.2`).
    pub typos: f64,
    /// Chance that the robot faces a random direction rather than what it looks at
    /// (default `0.5`).
    pub random_heading: f64,
}

impl Breadth {
    /// The defaults for `split`.
    pub fn new(split: Split) -> Self {
        Self {
            split,
            variation: Variation::default(),
            crowd: 0.15,
            max_crowd: 40,
            max_people: 60,
            near_bystanders: 0.35,
            parallel_queues: 0.3,
            neighbour_groups: 0.25,
            unknown_facing: 0.03,
            typos: if split == Split::Shifted { 0.2 } else { 0.1 },
            random_heading: 0.5,
        }
    }

    /// The families a target of `topology` is drawn from.
    pub fn target_families(&self, topology: Topology) -> Vec<Family> {
        Family::of(topology, self.split == Split::Shifted)
    }
}

/// Shape families of the target queue, so that a whole family can be held out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QueueFamily {
    /// Straight, gently curved or L-shaped, 2 to 8 people, 0.55 to 1.05 m apart
    /// ([`formation::queue`]): what training sees.
    Standard,
    /// Zig-zag or snaking, 2 to 14 people, 0.4 to 1.6 m apart, phones
    /// ([`formation::shifted_queue`]): never used for training or model selection.
    Shifted,
}

/// Where the simulated robot stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotView {
    /// A few metres from the target group, looking at it (goal-prediction scenes).
    Target,
    /// A few metres from the middle of all groups, looking at that middle, so that the
    /// target may be anywhere in view (grounding scenes: the robot's view must not give
    /// the target away).
    Scene,
}

/// How the simulated instruction singles out the target group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instructions {
    /// The paper's templates, always naming the target's landmark.
    Landmark,
    /// One of the [`language::Cue`]s that hold for the target, drawn uniformly: its
    /// landmark, its topology or activity, its side, its distance or its size.
    Referring,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            topologies: Topology::ALL.to_vec(),
            min_distractors: 0,
            max_distractors: 2,
            max_bystanders: 4,
            max_obstacles: 3,
            position_noise: 0.04,
            yaw_noise: 0.12,
            robot_radius: 0.3,
            max_attempts: 200,
            robot_view: RobotView::Target,
            instructions: Instructions::Landmark,
            queue_family: QueueFamily::Standard,
            breadth: None,
        }
    }
}

impl SimParams {
    /// Settings for grounding scenes: one to three distractor groups, the robot looking at
    /// the whole scene, and referring instructions.
    pub fn grounding() -> Self {
        Self {
            min_distractors: 1,
            max_distractors: 3,
            robot_view: RobotView::Scene,
            instructions: Instructions::Referring,
            ..Self::default()
        }
    }

    /// Goal-prediction scenes of the broad generator: up to three distractor groups and
    /// six bystanders, plus [`Breadth::new`]`(split)`.
    pub fn broad(split: Split) -> Self {
        Self { max_distractors: 3, max_bystanders: 6, breadth: Some(Breadth::new(split)), ..Self::default() }
    }

    /// Grounding scenes of the broad generator: one to four distractor groups and up to
    /// six bystanders, the robot looking at the whole scene, referring instructions, plus
    /// [`Breadth::new`]`(split)`.
    pub fn broad_grounding(split: Split) -> Self {
        Self { max_distractors: 4, max_bystanders: 6, breadth: Some(Breadth::new(split)), ..Self::grounding() }
    }

    /// These settings with their breadth's [`Variation`] edited by `edit` (for example
    /// `|v| v.long_tables = 0.3`, or [`Variation::mixed_labels`]); settings without a
    /// breadth (the first generator) have no variation and are returned as they are.
    pub fn with_variation(mut self, edit: impl FnOnce(&mut Variation)) -> Self {
        if let Some(b) = self.breadth.as_mut() {
            edit(&mut b.variation);
        }
        self
    }
}

/// One group of a simulated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SimGroup {
    /// Member ids, in formation order (a queue's head first).
    pub members: Vec<u32>,
    /// Its topology.
    pub topology: Topology,
    /// Its landmark.
    pub kind: &'static LandmarkKind,
}

/// A simulated scene with what the simulator knows beyond `truth`.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulated {
    /// The scene.
    pub scene: Scene,
    /// Every group, the target first.
    pub groups: Vec<SimGroup>,
    /// The cues that single the target out in this scene.
    pub cues: Vec<language::Cue>,
    /// The cue the instruction uses.
    pub cue: language::Cue,
    /// The target's formation family.
    pub family: Family,
}

impl SimParams {
    fn check(&self) -> Result<()> {
        let bad = |name, reason| Err(SimError::InvalidParam { name, reason });
        if self.topologies.is_empty() {
            return bad("topologies", "must not be empty");
        }
        if !(self.position_noise.is_finite() && self.position_noise >= 0.0) {
            return bad("position_noise", "must be a finite number >= 0");
        }
        if !(self.yaw_noise.is_finite() && self.yaw_noise >= 0.0) {
            return bad("yaw_noise", "must be a finite number >= 0");
        }
        if !(self.robot_radius.is_finite() && self.robot_radius > 0.0) {
            return bad("robot_radius", "must be > 0");
        }
        if self.max_attempts == 0 {
            return bad("max_attempts", "must be at least 1");
        }
        if self.min_distractors > self.max_distractors {
            return bad("min_distractors", "must not exceed max_distractors");
        }
        if let Some(b) = &self.breadth {
            let chances = [
                ("breadth.crowd", b.crowd),
                ("breadth.near_bystanders", b.near_bystanders),
                ("breadth.parallel_queues", b.parallel_queues),
                ("breadth.neighbour_groups", b.neighbour_groups),
                ("breadth.unknown_facing", b.unknown_facing),
                ("breadth.typos", b.typos),
                ("breadth.random_heading", b.random_heading),
                ("breadth.variation.phones", b.variation.phones),
                ("breadth.variation.long_tables", b.variation.long_tables),
                ("breadth.variation.mixed_labels", b.variation.mixed_labels),
            ];
            if let Some((name, _)) = chances.iter().find(|(_, p)| !(0.0..=1.0).contains(p)) {
                return bad(name, "must be a chance in [0, 1]");
            }
            let v = &b.variation;
            if !(v.min_spacing >= 0.3 && v.min_spacing < v.max_spacing && v.max_spacing <= 3.0) {
                return bad("breadth.variation", "needs 0.3 <= min_spacing < max_spacing <= 3");
            }
        }
        Ok(())
    }
}

/// A random formation of `topology` with a random size.
pub fn random_formation<R: Rng + ?Sized>(rng: &mut R, topology: Topology) -> Formation {
    match topology {
        Topology::Queue => {
            let n = rng.random_range(2..=8);
            formation::queue(rng, n)
        }
        Topology::Conversation => {
            let n = rng.random_range(2..=9);
            formation::conversation(rng, n)
        }
        Topology::Audience => {
            let n = rng.random_range(2..=12);
            formation::audience(rng, n)
        }
    }
}

struct Draft {
    groups: Vec<(Formation, &'static LandmarkKind)>,
    bystanders: Vec<(Point2, f64)>,
    obstacles: Vec<Obstacle>,
    specs: Vec<ObstacleSpec>,
}

impl Draft {
    fn people(&self) -> impl Iterator<Item = Point2> + '_ {
        self.groups.iter().flat_map(|(f, _)| f.members.iter().map(|m| m.0)).chain(self.bystanders.iter().map(|b| b.0))
    }

    fn clear_of_people(&self, p: &Point2, d: f64) -> bool {
        self.people().all(|q| (q - p).norm() >= d)
    }

    fn clear_of_obstacles(&self, p: &Point2, d: f64) -> bool {
        self.obstacles.iter().all(|o| o.distance(p) >= d)
    }

    /// Up to `tries` draws of a spot `radii` metres from `centre` that keeps `clearance`
    /// from everyone, 0.9 m from the joining spot and 0.4 m from obstacles; the first
    /// gets a bystander facing anywhere.
    fn place_bystander<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        centre: Point2,
        radii: (f64, f64),
        clearance: f64,
        (tries, joiner): (usize, &Pose2),
    ) {
        for _ in 0..tries {
            let p = centre + random_offset(rng, radii.0, radii.1);
            if self.clear_of_people(&p, clearance)
                && (p - joiner.position()).norm() > 0.9
                && self.clear_of_obstacles(&p, 0.4)
            {
                self.bystanders.push((p, rng.random_range(-PI..PI)));
                return;
            }
        }
    }
}

/// Simulates one scene named `name`.
///
/// # Errors
/// [`SimError::InvalidParam`] for bad settings, [`SimError::NoScene`] when no valid scene
/// was found in `params.max_attempts` tries.
pub fn simulate<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, name: &str) -> Result<Scene> {
    Ok(simulate_detailed(rng, params, name)?.scene)
}

/// As [`simulate`], with every group and the instruction's cue.
///
/// # Errors
/// As [`simulate`].
pub fn simulate_detailed<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, name: &str) -> Result<Simulated> {
    params.check()?;
    // The topology is drawn once, so that rejections do not skew the mix.
    let topology = *language::pick(rng, &params.topologies);
    // So is the broad generator's target family.
    let family = params.breadth.as_ref().map(|b| *language::pick(rng, &b.target_families(topology)));
    for _ in 0..params.max_attempts {
        if let Some(scene) = attempt(rng, params, (topology, family), name) {
            return Ok(scene);
        }
    }
    Err(SimError::NoScene { attempts: params.max_attempts })
}

fn attempt<R: Rng + ?Sized>(
    rng: &mut R,
    params: &SimParams,
    (topology, family): (Topology, Option<Family>),
    name: &str,
) -> Option<Simulated> {
    let kind = pick_kind(rng, params, topology);
    let place = Pose2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-PI..PI));
    let target = match (family, &params.breadth) {
        (Some(family), Some(b)) => {
            let n = families::random_size(rng, family);
            families::generate(rng, family, n, &b.variation)
        }
        _ => draw_formation(rng, params, topology, true),
    }
    .placed(&place);
    let centre = target.centroid();
    let mut draft =
        Draft { groups: vec![(target, kind)], bystanders: Vec::new(), obstacles: Vec::new(), specs: Vec::new() };
    if !formation_fits(&draft, 0) {
        return None;
    }
    if let Some(b) = &params.breadth {
        add_neighbours(rng, params, b, &mut draft, &place);
    }
    add_distractors(rng, params, &mut draft, centre);
    if draft.groups.len() < 1 + params.min_distractors {
        return None;
    }
    for (f, _) in &draft.groups {
        draft.obstacles.push(Obstacle::polygon(f.landmark.clone()).ok()?);
        draft.specs.push(ObstacleSpec::Polygon(f.landmark.iter().map(|p| [p.x, p.y]).collect()));
    }
    if !(0..draft.groups.len()).all(|g| formation_fits(&draft, g)) {
        return None;
    }
    let joiner = draft.groups[0].0.joiner;
    add_bystanders(rng, params, &mut draft, centre, &joiner);
    if let Some(b) = &params.breadth {
        add_near_bystanders(rng, b, &mut draft, &joiner);
        add_crowd(rng, b, &mut draft, centre, &joiner);
        turn_bystanders_away(rng, &mut draft);
        if draft.people().count() > b.max_people {
            return None;
        }
    }
    add_obstacles(rng, params, &mut draft, centre, &joiner)?;
    add_noise(rng, params, &mut draft)?;
    let robot = place_robot(rng, params, &draft, centre)?;
    let (people, group_ids, groups) = assign_ids(rng, &draft);
    let (instruction, cues, cue) = instruct(rng, params, topology, &draft, &groups, &robot);
    let mut scene = Scene::new(name, instruction, robot, people);
    scene.obstacles = draft.specs.clone();
    scene.landmarks = draft
        .groups
        .iter()
        .map(|(f, k)| LandmarkSpec {
            label: k.label.to_owned(),
            polygon: f.landmark.iter().map(|p| [p.x, p.y]).collect(),
        })
        .collect();
    scene.truth = Some(Truth {
        group: group_ids.clone(),
        topology,
        queue_head: (topology == Topology::Queue).then(|| group_ids[0]),
        focal: draft.groups[0].0.focal.map(|f| XY { x: f.x, y: f.y }),
        joiner: Some(PoseSpec { x: joiner.x, y: joiner.y, yaw: joiner.yaw }),
    });
    if scene.validate().is_err() {
        return None;
    }
    let judge = scene.judge().ok()?;
    let family = draft.groups[0].0.family;
    judge.judge(&joiner).pose().then_some(Simulated { scene, groups, cues, cue, family })
}

/// A landmark kind for a group of `topology`: the first generator's pool, or the split's
/// (another topology's pool of that split with the chance [`Variation::mixed_labels`]).
fn pick_kind<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, topology: Topology) -> &'static LandmarkKind {
    match &params.breadth {
        None => language::pick(rng, language::landmarks(topology)),
        Some(b) => {
            let mixed = b.variation.mixed_labels;
            // No draw at 0, so that the scenes of every seed stay as they were.
            let pool = if mixed > 0.0 && rng.random_bool(mixed) {
                let others: Vec<Topology> = Topology::ALL.into_iter().filter(|t| *t != topology).collect();
                *language::pick(rng, &others)
            } else {
                topology
            };
            language::pick::<&LandmarkKind, R>(rng, &phrasing::landmarks(b.split, pool))
        }
    }
}

/// A formation of `topology`: the first generator's (with its queue family for the
/// target), or, with breadth, one of the training families (for the groups around the
/// target, whose family the scene drew up front).
fn draw_formation<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, topology: Topology, target: bool) -> Formation {
    match (&params.breadth, topology, params.queue_family) {
        (Some(b), ..) => {
            let family = *language::pick(rng, &Family::of(topology, false));
            let n = families::random_size(rng, family);
            families::generate(rng, family, n, &b.variation)
        }
        (None, Topology::Queue, QueueFamily::Shifted) if target => {
            let n = rng.random_range(2..=14);
            formation::shifted_queue(rng, n)
        }
        _ => random_formation(rng, topology),
    }
}

/// Distractor groups 4.5 to 8 m from the target, each at a landmark of its own, clear of
/// everyone placed so far.
fn add_distractors<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, draft: &mut Draft, centre: Point2) {
    let wanted = rng.random_range(params.min_distractors..=params.max_distractors);
    for _ in 0..wanted {
        for _ in 0..20 {
            let t = Topology::ALL[rng.random_range(0..Topology::COUNT)];
            let k = pick_kind(rng, params, t);
            if draft.groups.iter().any(|(_, used)| used.label == k.label) {
                continue;
            }
            let bearing = rng.random_range(0.0..std::f64::consts::TAU);
            let dist = if params.breadth.is_some() { rng.random_range(3.5..9.0) } else { rng.random_range(4.5..8.0) };
            let at =
                Pose2::new(centre.x + dist * bearing.cos(), centre.y + dist * bearing.sin(), rng.random_range(-PI..PI));
            let f = draw_formation(rng, params, t, false).placed(&at);
            let far = f.members.iter().all(|m| draft.clear_of_people(&m.0, 1.8))
                && f.landmark.iter().all(|v| draft.clear_of_people(v, 1.0))
                && draft
                    .groups
                    .iter()
                    .all(|(g, _)| g.landmark.iter().all(|v| f.members.iter().all(|m| (m.0 - v).norm() > 1.0)));
            if far {
                draft.groups.push((f, k));
                break;
            }
        }
    }
}

/// Bystanders 1.5 to 7 m from the target, clear of people, obstacles and the joining
/// spot.
fn add_bystanders<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, draft: &mut Draft, centre: Point2, joiner: &Pose2) {
    for _ in 0..rng.random_range(0..=params.max_bystanders) {
        draft.place_bystander(rng, centre, (1.5, 7.0), 1.0, (20, joiner));
    }
}

/// Clutter: circles and rectangles 1.5 to 6 m from the target that leave the people and
/// the joining spot free.
fn add_obstacles<R: Rng + ?Sized>(
    rng: &mut R,
    params: &SimParams,
    draft: &mut Draft,
    centre: Point2,
    joiner: &Pose2,
) -> Option<()> {
    for _ in 0..rng.random_range(0..=params.max_obstacles) {
        for _ in 0..20 {
            let c = centre + random_offset(rng, 1.5, 6.0);
            let (obstacle, spec) = if rng.random_bool(0.5) {
                let r = rng.random_range(0.2..0.5);
                (Obstacle::circle(c, r).ok()?, ObstacleSpec::Circle(groupjoin_scene::CircleSpec { x: c.x, y: c.y, r }))
            } else {
                let v = formation::rect(
                    c,
                    rng.random_range(0.4..1.2),
                    rng.random_range(0.4..1.2),
                    rng.random_range(0.0..PI),
                );
                (Obstacle::polygon(v.clone()).ok()?, ObstacleSpec::Polygon(v.iter().map(|p| [p.x, p.y]).collect()))
            };
            let clear = draft.people().all(|q| obstacle.distance(&q) >= 0.5)
                && obstacle.distance(&joiner.position()) >= params.robot_radius + 0.2;
            if clear {
                draft.obstacles.push(obstacle);
                draft.specs.push(spec);
                break;
            }
        }
    }
    Some(())
}

/// Noise on everyone the robot observes; the joiner is where a person would stand.
fn add_noise<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, draft: &mut Draft) -> Option<()> {
    let pos_noise = Normal::new(0.0, params.position_noise).ok()?;
    let yaw_noise = Normal::new(0.0, params.yaw_noise).ok()?;
    let jitter = |(p, yaw): (Point2, f64), rng: &mut R| {
        (Point2::new(p.x + pos_noise.sample(rng), p.y + pos_noise.sample(rng)), yaw + yaw_noise.sample(rng))
    };
    for (f, _) in draft.groups.iter_mut() {
        for m in f.members.iter_mut() {
            *m = jitter(*m, rng);
        }
    }
    for b in draft.bystanders.iter_mut() {
        *b = jitter(*b, rng);
    }
    if let Some(b) = &params.breadth {
        let people = draft.groups.iter_mut().flat_map(|(f, _)| f.members.iter_mut()).chain(draft.bystanders.iter_mut());
        for m in people {
            if rng.random_bool(b.unknown_facing) {
                m.1 = f64::NAN;
            }
        }
    }
    Some(())
}

/// Groups standing close to the target: parallel queues at neighbouring counters beside
/// a queue, or a small conversation just beyond a conversation's or an audience's edge.
fn add_neighbours<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, b: &Breadth, draft: &mut Draft, place: &Pose2) {
    let target = draft.groups[0].0.clone();
    let (chance, count) = match target.topology {
        Topology::Queue => (b.parallel_queues, rng.random_range(1..=2)),
        _ => (b.neighbour_groups, 1),
    };
    if !rng.random_bool(chance) {
        return;
    }
    let c = target.centroid();
    let radius = target.members.iter().map(|m| (m.0 - c).norm()).fold(0.0, f64::max);
    for _ in 0..count {
        for _ in 0..10 {
            let (t, at) = if target.topology == Topology::Queue {
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let head =
                    place.transform_point(&Point2::new(rng.random_range(-0.4..0.4), side * rng.random_range(1.2..2.6)));
                (Topology::Queue, Pose2::new(head.x, head.y, place.yaw))
            } else {
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                let d = radius + rng.random_range(1.4..2.4) + 0.6;
                (Topology::Conversation, Pose2::new(c.x + d * a.cos(), c.y + d * a.sin(), rng.random_range(-PI..PI)))
            };
            let k = pick_kind(rng, params, t);
            if draft.groups.iter().any(|(_, used)| used.label == k.label) {
                continue;
            }
            let family = if t == Topology::Queue {
                *language::pick(rng, &[Family::StraightQueue, Family::CurvedQueue])
            } else {
                *language::pick(rng, &[Family::Pair, Family::TightPair, Family::Circle])
            };
            let n = if t == Topology::Queue { families::random_size(rng, family) } else { 3 };
            let f = families::generate(rng, family, n, &b.variation).placed(&at);
            let clear = f.members.iter().all(|m| draft.clear_of_people(&m.0, 0.8))
                && f.landmark.iter().all(|v| draft.clear_of_people(v, 0.6))
                && (f.joiner.position() - target.joiner.position()).norm() > 0.8;
            if clear {
                draft.groups.push((f, k));
                break;
            }
        }
    }
}

/// One or two bystanders right beside the target's members, or just behind a queue's
/// tail (beyond the joining spot), as people stand in real venues. They do not attend
/// with the group: each faces at least 70 degrees away from the way its members attend.
fn add_near_bystanders<R: Rng + ?Sized>(rng: &mut R, b: &Breadth, draft: &mut Draft, joiner: &Pose2) {
    if !rng.random_bool(b.near_bystanders) {
        return;
    }
    let target = draft.groups[0].0.clone();
    for _ in 0..rng.random_range(1..=2) {
        for _ in 0..20 {
            let (p, attending) = near_spot(rng, &target, joiner);
            if draft.clear_of_people(&p, 0.55)
                && (p - joiner.position()).norm() > 0.6
                && draft.clear_of_obstacles(&p, 0.3)
            {
                let away = rng.random_range(1.2..PI) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                draft.bystanders.push((p, heading_of(&attending).unwrap_or(0.0) + away));
                break;
            }
        }
    }
}

/// A spot right beside `target` (or behind a queue's joining spot) and the direction the
/// group attends in there.
fn near_spot<R: Rng + ?Sized>(rng: &mut R, target: &Formation, joiner: &Pose2) -> (Point2, Vector2) {
    let n = target.members.len();
    let unit = |v: Vector2| v.try_normalize(1e-9).unwrap_or(Vector2::x());
    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    if target.topology == Topology::Queue {
        if rng.random_bool(0.5) {
            let d = unit(joiner.position() - target.members[n - 1].0);
            let p = joiner.position()
                + d * rng.random_range(0.4..1.0)
                + Vector2::new(-d.y, d.x) * rng.random_range(-0.7..0.7);
            return (p, -d);
        }
        let i = rng.random_range(0..n);
        let m = target.members[i].0;
        let behind = if i + 1 < n { target.members[i + 1].0 } else { joiner.position() };
        let along = unit(m - behind);
        return (m + Vector2::new(-along.y, along.x) * side * rng.random_range(0.6..1.0), along);
    }
    let m = target.members[rng.random_range(0..n)].0;
    let centre = target.focal.unwrap_or_else(|| target.centroid());
    let out = unit(m - target.centroid());
    (m + out * rng.random_range(0.6..1.0), centre - m)
}

/// Bystanders within 1.5 m of a group's member who face into the group within 75
/// degrees would be members by every cue a person has, and a truth nobody could
/// recover: they are turned to face away.
fn turn_bystanders_away<R: Rng + ?Sized>(rng: &mut R, draft: &mut Draft) {
    let groups: Vec<(Point2, Vec<Point2>)> = draft
        .groups
        .iter()
        .map(|(f, _)| (f.focal.unwrap_or_else(|| f.centroid()), f.members.iter().map(|m| m.0).collect()))
        .collect();
    for (p, yaw) in draft.bystanders.iter_mut() {
        for (centre, members) in &groups {
            let near = members.iter().any(|m| (m - *p).norm() < 1.5);
            let Some(to) = heading_of(&(centre - *p)) else { continue };
            if near && groupjoin_geometry::math::angle_between(*yaw, to) < 75f64.to_radians() {
                *yaw = to + rng.random_range(1.6..(2.0 * PI - 1.6));
            }
        }
    }
}

/// A crowd: 10 to `max_crowd` more bystanders 1.5 to 12 m from the target.
fn add_crowd<R: Rng + ?Sized>(rng: &mut R, b: &Breadth, draft: &mut Draft, centre: Point2, joiner: &Pose2) {
    if !rng.random_bool(b.crowd) {
        return;
    }
    for _ in 0..rng.random_range(10..=b.max_crowd.max(10)) {
        if draft.people().count() >= b.max_people {
            return;
        }
        draft.place_bystander(rng, centre, (1.5, 12.0), 0.8, (10, joiner));
    }
}

/// The robot: 3 to 6 m from what it looks at (the target, or the middle of all groups),
/// in free space, facing it within 0.3 rad.
fn place_robot<R: Rng + ?Sized>(rng: &mut R, params: &SimParams, draft: &Draft, target: Point2) -> Option<RobotSpec> {
    let centre = match params.robot_view {
        RobotView::Target => target,
        RobotView::Scene => {
            let sum = draft.groups.iter().fold(Point2::origin(), |acc, (f, _)| acc + f.centroid().coords);
            Point2::from(sum.coords / draft.groups.len() as f64)
        }
    };
    for _ in 0..30 {
        let p = centre + random_offset(rng, 3.0, 6.0);
        if draft.clear_of_people(&p, 0.8) && draft.clear_of_obstacles(&p, params.robot_radius + 0.1) {
            let mut yaw = heading_of(&(centre - p)).unwrap_or(0.0) + rng.random_range(-0.3..0.3);
            if params.breadth.as_ref().is_some_and(|b| rng.random_bool(b.random_heading)) {
                yaw = rng.random_range(-PI..PI);
            }
            return Some(RobotSpec {
                x: p.x,
                y: p.y,
                yaw: groupjoin_geometry::math::normalize_angle(yaw),
                radius: params.robot_radius,
            });
        }
    }
    None
}

/// Ids as a random permutation, so that the target is not always `0..n`: the people
/// sorted by id, the target's ids in member order, and every group.
fn assign_ids<R: Rng + ?Sized>(rng: &mut R, draft: &Draft) -> (Vec<PersonSpec>, Vec<u32>, Vec<SimGroup>) {
    let total = draft.people().count();
    let mut ids: Vec<u32> = (0..total as u32).collect();
    ids.shuffle(rng);
    let mut people = Vec::with_capacity(total);
    let members = draft.groups.iter().flat_map(|(f, _)| f.members.iter());
    for (id, m) in ids.iter().zip(members.chain(draft.bystanders.iter())) {
        people.push(person(*id, *m));
    }
    people.sort_by_key(|p| p.id);
    let mut groups = Vec::with_capacity(draft.groups.len());
    let mut next = 0;
    for (f, k) in &draft.groups {
        let members = ids[next..next + f.members.len()].to_vec();
        next += f.members.len();
        groups.push(SimGroup { members, topology: f.topology, kind: k });
    }
    let group_ids = groups[0].members.clone();
    (people, group_ids, groups)
}

/// The instruction, every cue that singles the target out, and the cue it uses.
fn instruct<R: Rng + ?Sized>(
    rng: &mut R,
    params: &SimParams,
    topology: Topology,
    draft: &Draft,
    groups: &[SimGroup],
    robot: &RobotSpec,
) -> (String, Vec<language::Cue>, language::Cue) {
    let kind = draft.groups[0].1;
    if let Some(b) = &params.breadth {
        return broad_instruction(rng, params, b, draft, groups, robot);
    }
    match params.instructions {
        Instructions::Landmark => {
            (language::instruction(rng, topology, kind), vec![language::Cue::Landmark], language::Cue::Landmark)
        }
        Instructions::Referring => {
            let views = group_views(draft, groups, robot);
            let cues = language::cues(&views);
            let cue = *language::pick(rng, &cues);
            (language::referring(rng, &views, cue), cues, cue)
        }
    }
}

/// Every group as the robot sees it.
fn group_views(draft: &Draft, groups: &[SimGroup], robot: &RobotSpec) -> Vec<language::GroupView> {
    let eye = Pose2::new(robot.x, robot.y, robot.yaw);
    draft
        .groups
        .iter()
        .zip(groups)
        .map(|((f, k), g)| {
            let local = eye.inverse_transform_point(&f.centroid());
            language::GroupView {
                topology: g.topology,
                kind: k,
                size: f.members.len(),
                bearing: local.y.atan2(local.x),
                distance: local.coords.norm(),
            }
        })
        .collect()
}

/// The broad language's instruction: a cue of [`phrasing::cues`] (or the landmark, for
/// landmark instructions), a template of the split, and sometimes typing slips.
fn broad_instruction<R: Rng + ?Sized>(
    rng: &mut R,
    params: &SimParams,
    b: &Breadth,
    draft: &Draft,
    groups: &[SimGroup],
    robot: &RobotSpec,
) -> (String, Vec<language::Cue>, language::Cue) {
    let views = group_views(draft, groups, robot);
    let (cues, cue) = match params.instructions {
        Instructions::Landmark => (vec![language::Cue::Landmark], language::Cue::Landmark),
        Instructions::Referring => {
            let cues = phrasing::cues(&views);
            let cue = *language::pick(rng, &cues);
            (cues, cue)
        }
    };
    let mut text = phrasing::instruction(rng, b.split, &views, cue);
    if rng.random_bool(b.typos) {
        text = phrasing::with_typos(rng, &text, 0.3);
    }
    (text, cues, cue)
}

/// True when the members of group `g` stay clear of every obstacle and landmark.
fn formation_fits(draft: &Draft, g: usize) -> bool {
    let (f, _) = &draft.groups[g];
    let own = Obstacle::polygon(f.landmark.clone()).ok();
    let clear = |p: &Point2| own.as_ref().is_none_or(|o| o.distance(p) >= 0.3) && draft.clear_of_obstacles(p, 0.3);
    f.members.iter().all(|m| clear(&m.0)) && clear(&f.joiner.position())
}

fn random_offset<R: Rng + ?Sized>(rng: &mut R, min: f64, max: f64) -> groupjoin_geometry::math::Vector2 {
    let a = rng.random_range(0.0..std::f64::consts::TAU);
    let r = rng.random_range(min..max);
    groupjoin_geometry::math::Vector2::new(r * a.cos(), r * a.sin())
}

fn person(id: u32, (p, yaw): (Point2, f64)) -> PersonSpec {
    PersonSpec {
        id,
        x: Some(p.x),
        y: Some(p.y),
        // NaN marks a facing the tracker does not know.
        yaw: (!yaw.is_nan()).then(|| groupjoin_geometry::math::normalize_angle(yaw)),
        bbox: None,
        path: Vec::new(),
    }
}

/// Writes `count` scenes `{prefix}{i:05}.json` into `dir`, scene `i` seeded from `seed`
/// on stream `i`.
///
/// # Errors
/// [`SimError::Io`] naming the path, and [`simulate`]'s errors.
pub fn write_dataset(dir: &Path, prefix: &str, count: usize, seed: u64, params: &SimParams) -> Result<()> {
    write_dataset_with(dir, prefix, count, seed, params, |_, _| {})
}

/// As [`write_dataset`], calling `written(i, &simulated)` after scene `i` (a progress
/// bar, or a record of each scene's family and cue).
///
/// # Errors
/// As [`write_dataset`].
pub fn write_dataset_with(
    dir: &Path,
    prefix: &str,
    count: usize,
    seed: u64,
    params: &SimParams,
    mut written: impl FnMut(usize, &Simulated),
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| SimError::Io { path: dir.to_owned(), source })?;
    for i in 0..count {
        let sim = detailed_at(seed, i, prefix, params)?;
        let path = dir.join(format!("{}.json", sim.scene.name));
        let text = serde_json::to_string(&sim.scene).expect("a scene serialises");
        std::fs::write(&path, text).map_err(|source| SimError::Io { path, source })?;
        written(i, &sim);
    }
    Ok(())
}

/// Scene `i` of the set with `seed`, exactly as [`write_dataset`] writes it.
pub fn scene_at(seed: u64, i: usize, prefix: &str, params: &SimParams) -> Result<Scene> {
    Ok(detailed_at(seed, i, prefix, params)?.scene)
}

/// As [`scene_at`], with every group and the instruction's cue.
pub fn detailed_at(seed: u64, i: usize, prefix: &str, params: &SimParams) -> Result<Simulated> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i as u64);
    simulate_detailed(&mut rng, params, &format!("{prefix}{i:05}"))
}

/// The same people as a queue scene, told to be an audience: the group, standing in one
/// file and facing its head, watches something just in front of the head (the queue's
/// landmark, relabelled as an audience's focal object), and the instruction says so.
/// The geometry is identical and only the words differ, which is what teaches a model
/// that the instruction, not just the shape, decides how a group is joined. `None` when
/// the scene is not a queue or its joiner is not also a valid place to join the audience.
pub fn queue_as_audience<R: Rng + ?Sized>(scene: &Scene, rng: &mut R) -> Option<Scene> {
    let truth = scene.truth.as_ref()?;
    if truth.topology != Topology::Queue {
        return None;
    }
    let head = scene.people.iter().find(|p| p.id == truth.group[0])?;
    let (hp, yaw) = (head.position()?, head.yaw?);
    let focal = hp + groupjoin_geometry::math::facing(yaw) * rng.random_range(1.2..2.0);
    let kind = language::pick(rng, language::AUDIENCE_LANDMARKS);
    let mut out = scene.clone();
    out.name = format!("{}_as_audience", scene.name);
    if let Some(l) = out.landmarks.first_mut() {
        l.label = kind.label.to_owned();
    }
    out.instruction = language::instruction(rng, Topology::Audience, kind);
    let t = out.truth.as_mut()?;
    t.topology = Topology::Audience;
    t.queue_head = None;
    t.focal = Some(XY { x: focal.x, y: focal.y });
    let joiner = t.joiner?;
    let judge = out.judge().ok()?;
    judge
        .judge(&Pose2::new(joiner.x, joiner.y, judge.target_heading(&Point2::new(joiner.x, joiner.y))))
        .pose()
        .then_some(out)
}
