//! The F-formation datasets of `shared/data/fformation/` (CoffeeBreak, Cocktail Party,
//! GDet, Synth), converted to JSON: real recordings of people in conversation groups with
//! positions, head orientation and annotated groups.
//!
//! Conventions (the datasets' README): positions in the datasets' own planar units
//! (centimetres or close to it; every method here is scale-free), facing vector
//! `(cos theta, sin theta)` in the same frame, ids unique within a `sequence`.
//!
//! Annotated members who have no position in a frame cannot be seen by any detector, so
//! they are removed from that frame's groups, and a group left with fewer than two
//! members is dropped (counted in [`Frame::dropped_groups`]).

use std::path::{Path, PathBuf};

use groupjoin_geometry::{Person, PersonId, math::Point2};
use serde::Deserialize;

use crate::error::{EvalError, Result};

#[derive(Deserialize)]
struct RawDataset {
    dataset: String,
    #[serde(default)]
    units: String,
    frames: Vec<RawFrame>,
}

#[derive(Deserialize)]
struct RawFrame {
    frame: usize,
    sequence: String,
    people: Vec<RawPerson>,
    groups: Vec<Vec<PersonId>>,
}

#[derive(Deserialize)]
struct RawPerson {
    id: PersonId,
    x: f64,
    y: f64,
    theta: Option<f64>,
}

/// One annotated frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame index within the file.
    pub frame: usize,
    /// Sub-sequence name (ids are unique within it).
    pub sequence: String,
    /// The people with positions, facing from `theta`.
    pub people: Vec<Person>,
    /// Annotated groups of size >= 2, restricted to people with a position.
    pub groups: Vec<Vec<PersonId>>,
    /// For each of `groups`: true when every annotated member has a position.
    pub complete: Vec<bool>,
    /// Annotated groups dropped because fewer than two members have a position.
    pub dropped_groups: usize,
}

/// A loaded dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Its name as the file gives it.
    pub name: String,
    /// Its units as the file describes them.
    pub units: String,
    /// The file it came from.
    pub path: PathBuf,
    /// The frames.
    pub frames: Vec<Frame>,
}

impl Dataset {
    /// Loads one dataset file.
    ///
    /// # Errors
    /// I/O and JSON errors with the JSON path; non-finite positions or orientations and
    /// duplicate ids within a frame, naming the frame and person.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let raw: RawDataset = groupjoin_scene::read_json(path)?;
        let invalid = |field: String, reason: String| EvalError::Invalid { file: path.to_owned(), field, reason };
        let mut frames = Vec::with_capacity(raw.frames.len());
        for (f, rf) in raw.frames.into_iter().enumerate() {
            let mut people = Vec::with_capacity(rf.people.len());
            for (i, p) in rf.people.iter().enumerate() {
                if !(p.x.is_finite() && p.y.is_finite() && p.theta.is_none_or(f64::is_finite)) {
                    return Err(invalid(format!("frames[{f}].people[{i}]"), "a coordinate is not finite".into()));
                }
                if people.iter().any(|q: &Person| q.id == p.id) {
                    return Err(invalid(format!("frames[{f}].people[{i}].id"), format!("duplicate id {}", p.id)));
                }
                people.push(Person::new(p.id, Point2::new(p.x, p.y), p.theta));
            }
            let mut groups = Vec::with_capacity(rf.groups.len());
            let mut complete = Vec::with_capacity(rf.groups.len());
            let mut dropped = 0;
            for g in rf.groups {
                let annotated = g.len();
                let mut kept: Vec<PersonId> = g.into_iter().filter(|id| people.iter().any(|p| p.id == *id)).collect();
                kept.sort_unstable();
                kept.dedup();
                if kept.len() >= 2 {
                    complete.push(kept.len() == annotated);
                    groups.push(kept);
                } else {
                    dropped += 1;
                }
            }
            frames.push(Frame {
                frame: rf.frame,
                sequence: rf.sequence,
                people,
                groups,
                complete,
                dropped_groups: dropped,
            });
        }
        Ok(Self { name: raw.dataset, units: raw.units, path: path.to_owned(), frames })
    }

    /// Loads the four distributed datasets from a directory, in a fixed order.
    pub fn load_dir(dir: impl AsRef<Path>) -> Result<Vec<Self>> {
        ["coffeebreak.json", "cocktailparty.json", "gdet.json", "synth.json"]
            .iter()
            .map(|f| Self::load(dir.as_ref().join(f)))
            .collect()
    }
}

/// Leave-one-out joining scenes from a dataset (`metrics.md`, "Real people are looser
/// than these rules"): for every annotated group of three or more whose members all have
/// a position and a facing (the datasets' README counts the same candidates), and for
/// every member, a conversation scene without that
/// member, whose truth is the rest and whose `truth.joiner` is where the member really
/// stood. Everyone else in the frame stays as a bystander. Positions are converted from
/// the datasets' centimetres to metres; the robot (whose pose no rule reads) is placed
/// 4 m from the group.
pub fn leave_one_out_scenes(dataset: &Dataset) -> Vec<groupjoin_scene::Scene> {
    use groupjoin_scene::{PersonSpec, PoseSpec, RobotSpec, Scene, Topology, Truth};
    let mut out = Vec::new();
    for f in &dataset.frames {
        let metres = in_metres(f);
        for (g, group) in f.groups.iter().enumerate() {
            let members: Vec<&Person> = group.iter().filter_map(|id| f.people.iter().find(|p| p.id == *id)).collect();
            if !f.complete[g] || members.len() < 3 || members.iter().any(|p| p.yaw.is_none()) {
                continue;
            }
            for held in &members {
                let people: Vec<PersonSpec> = metres.iter().filter(|p| p.id != held.id).map(person_spec).collect();
                let rest: Vec<PersonId> = group.iter().copied().filter(|id| *id != held.id).collect();
                let n = members.len() as f64;
                let (cx, cy) = (
                    members.iter().map(|p| p.position.x).sum::<f64>() / n * CM,
                    members.iter().map(|p| p.position.y).sum::<f64>() / n * CM,
                );
                let robot = RobotSpec { x: cx + 4.0, y: cy, yaw: std::f64::consts::PI, radius: 0.3 };
                let name = format!("{}_{}_f{}_g{}_p{}", dataset.name, f.sequence, f.frame, g, held.id);
                let mut scene = Scene::new(name, "Join the conversation.", robot, people);
                scene.truth = Some(Truth {
                    group: rest,
                    topology: Topology::Conversation,
                    queue_head: None,
                    focal: None,
                    joiner: Some(PoseSpec {
                        x: held.position.x * CM,
                        y: held.position.y * CM,
                        yaw: held.yaw.unwrap_or(0.0),
                    }),
                });
                out.push(scene);
            }
        }
    }
    out
}

/// How far beyond the frame's outermost person the robot stands, metres: outside every
/// group, as a robot arriving at a gathering would.
const ROBOT_MARGIN_M: std::ops::Range<f64> = 1.5..3.0;
/// How far the robot's heading may be off the frame's centre, radians.
const ROBOT_HEADING_NOISE: f64 = 0.3;

/// Grounding scenes from a dataset's recorded frames (`metrics.md`, grounding): for every
/// annotated group whose members all have a position, a scene with the robot standing
/// outside the gathering (at a seeded bearing, facing its middle) and an instruction of
/// the broad generator's in-distribution templates (`groupjoin_sim::phrasing`) that names
/// the target by a cue the frame supports: its size ("the three people chatting"), its
/// side, its distance, clearly the most or fewest people, or "the conversation" when it is
/// the only annotated group. Groups that no cue singles out are skipped. The people the
/// datasets leave unannotated stand in the scene as bystanders, so they may also be
/// grouped by the candidates. Positions are converted from centimetres to metres. Each
/// scene's groups are the frame's annotated groups, the target first, and its family
/// [`groupjoin_sim::Family::Recorded`].
pub fn grounding_scenes(dataset: &Dataset, seed: u64) -> Vec<groupjoin_sim::Simulated> {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for f in &dataset.frames {
        let people = in_metres(f);
        if people.is_empty() {
            continue;
        }
        let centre = groupjoin_social::group::centroid(&people.iter().map(|p| p.position).collect::<Vec<_>>());
        let reach = people.iter().map(|p| (p.position - centre).norm()).fold(0.0, f64::max);
        for (g, _) in f.groups.iter().enumerate().filter(|(g, _)| f.complete[*g]) {
            let bearing = rng.random_range(0.0..std::f64::consts::TAU);
            let r = reach + rng.random_range(ROBOT_MARGIN_M);
            let (x, y) = (centre.x + r * bearing.cos(), centre.y + r * bearing.sin());
            let yaw = bearing + std::f64::consts::PI + rng.random_range(-ROBOT_HEADING_NOISE..ROBOT_HEADING_NOISE);
            let robot = groupjoin_geometry::Pose2::new(x, y, groupjoin_geometry::math::normalize_angle(yaw));
            let order: Vec<usize> = std::iter::once(g).chain((0..f.groups.len()).filter(|o| *o != g)).collect();
            let views = group_views(f, &people, &order, &robot);
            let Some((cues, cue, instruction)) = recorded_instruction(&mut rng, &views) else { continue };
            let name = format!("{}_{}_f{}_g{}", dataset.name, f.sequence, f.frame, g);
            let groups = order
                .iter()
                .map(|&o| groupjoin_sim::SimGroup {
                    members: f.groups[o].clone(),
                    topology: groupjoin_scene::Topology::Conversation,
                    kind: views[0].kind,
                })
                .collect();
            out.push(groupjoin_sim::Simulated {
                scene: recorded_scene(name, instruction, &robot, &people, &f.groups[g]),
                groups,
                cues,
                cue,
                family: groupjoin_sim::Family::Recorded,
            });
        }
    }
    out
}

/// Centimetres to metres.
const CM: f64 = 0.01;

/// A frame's people with their positions in metres.
fn in_metres(f: &Frame) -> Vec<Person> {
    // The loader already normalised the facings; only the unit changes.
    f.people.iter().map(|p| Person { position: Point2::from(p.position.coords * CM), ..*p }).collect()
}

/// The scene record of a person whose position is in metres.
fn person_spec(p: &Person) -> groupjoin_scene::PersonSpec {
    groupjoin_scene::PersonSpec {
        id: p.id,
        x: Some(p.position.x),
        y: Some(p.position.y),
        yaw: p.yaw,
        bbox: None,
        path: Vec::new(),
    }
}

/// The annotated groups of a frame in `order` (the target first) as the robot sees them.
fn group_views(
    f: &Frame,
    people: &[Person],
    order: &[usize],
    robot: &groupjoin_geometry::Pose2,
) -> Vec<groupjoin_sim::language::GroupView> {
    use groupjoin_sim::language::{GroupView, landmarks};
    order
        .iter()
        .map(|&g| {
            let pts: Vec<Point2> = people.iter().filter(|p| f.groups[g].contains(&p.id)).map(|p| p.position).collect();
            let local = robot.inverse_transform_point(&groupjoin_social::group::centroid(&pts));
            GroupView {
                topology: groupjoin_scene::Topology::Conversation,
                // No cue used here reads the landmark: recordings have none.
                kind: &landmarks(groupjoin_scene::Topology::Conversation)[0],
                size: pts.len(),
                bearing: local.y.atan2(local.x),
                distance: local.coords.norm(),
            }
        })
        .collect()
}

/// The cues that single out `views[0]` without a landmark, the one picked, and its
/// instruction.
fn recorded_instruction<R: rand::Rng + ?Sized>(
    rng: &mut R,
    views: &[groupjoin_sim::language::GroupView],
) -> Option<(Vec<groupjoin_sim::language::Cue>, groupjoin_sim::language::Cue, String)> {
    use groupjoin_sim::language::Cue;
    use groupjoin_sim::phrasing::{Split, cues, instruction};
    use rand::seq::IndexedRandom;
    let mut usable: Vec<Cue> =
        cues(views).into_iter().filter(|c| !matches!(c, Cue::Landmark | Cue::Errand | Cue::Topology)).collect();
    if views.len() == 1 {
        usable.push(Cue::Topology);
    }
    let cue = *usable.choose(rng)?;
    let text = instruction(rng, Split::InDistribution, views, cue);
    Some((usable, cue, text))
}

/// The scene of one recorded target group.
fn recorded_scene(
    name: String,
    instruction: String,
    robot: &groupjoin_geometry::Pose2,
    people: &[Person],
    group: &[PersonId],
) -> groupjoin_scene::Scene {
    use groupjoin_scene::{RobotSpec, Scene, Topology, Truth};
    let specs = people.iter().map(person_spec).collect();
    let robot = RobotSpec { x: robot.x, y: robot.y, yaw: robot.yaw, radius: 0.3 };
    let mut scene = Scene::new(name, instruction, robot, specs);
    scene.truth = Some(Truth {
        group: group.to_vec(),
        topology: Topology::Conversation,
        queue_head: None,
        focal: None,
        joiner: None,
    });
    scene
}
