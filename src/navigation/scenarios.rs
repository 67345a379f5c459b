//! The seeded scenario suite of `groupjoin eval navigation` (the paper's four robot
//! trials, plus two that stress the planner): a static queue, a dynamic queue (a
//! newcomer walks to the tail while the robot approaches), a conversation, an audience,
//! a passer-by crossing the robot's way, and a narrow passage in a wall between the
//! robot and the group. Scenes come from the grounding simulator (`groupjoin-sim`),
//! with the robot moved 5 to 8 m away.

use groupjoin_dwa::{Agent, DwaConfig, GlobalPath, LocalWorld};
use groupjoin_geometry::Person;
use groupjoin_geometry::math::{Point2, Vector2};
use groupjoin_scene::{ObstacleSpec, PersonSpec, Scene, Topology, Waypoint};
use groupjoin_sim::{Instructions, RobotView, SimParams, simulate};
use groupjoin_social::group::{centroid, queue_direction};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::Walker;

/// One scenario family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scenario {
    /// A queue that stays as it is.
    StaticQueue,
    /// A newcomer joins the end of the queue during the approach.
    DynamicQueue,
    /// A conversation circle.
    Conversation,
    /// An audience in front of a stage or screen.
    Audience,
    /// Someone walks across the robot's way.
    PasserBy,
    /// A wall with a 1.1 to 1.4 m gap stands between the robot and the group.
    NarrowPassage,
}

impl Scenario {
    /// Every scenario, the paper's four first.
    pub const ALL: [Scenario; 6] = [
        Self::StaticQueue,
        Self::DynamicQueue,
        Self::Conversation,
        Self::Audience,
        Self::PasserBy,
        Self::NarrowPassage,
    ];

    /// Its name in tables and file names.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::StaticQueue => "static_queue",
            Self::DynamicQueue => "dynamic_queue",
            Self::Conversation => "conversation",
            Self::Audience => "audience",
            Self::PasserBy => "passer_by",
            Self::NarrowPassage => "narrow_passage",
        }
    }
}

/// A scenario instance: the scene (people with `path` where they move, `truth_final`
/// where the group changes) and its passers-by.
#[derive(Debug, Clone)]
pub struct NavTrial {
    /// The scene.
    pub scene: Scene,
    /// Passers-by under the social force model.
    pub walkers: Vec<Walker>,
}

/// Tries per instance before giving up.
const ATTEMPTS: usize = 200;

/// Instance `index` of `scenario` from `seed` (stream `index`), or `None` when no
/// instance was found in 200 tries.
pub fn scenario(kind: Scenario, seed: u64, index: usize) -> Option<NavTrial> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (kind as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    rng.set_stream(index as u64);
    let name = format!("{}_{index:03}", kind.as_str());
    (0..ATTEMPTS).find_map(|_| attempt(kind, &mut rng, &name))
}

fn attempt(kind: Scenario, rng: &mut ChaCha8Rng, name: &str) -> Option<NavTrial> {
    let topology = match kind {
        Scenario::StaticQueue | Scenario::DynamicQueue => Topology::Queue,
        Scenario::Conversation => Topology::Conversation,
        Scenario::Audience => Topology::Audience,
        Scenario::PasserBy | Scenario::NarrowPassage => *pick(rng, &Topology::ALL),
    };
    let params = SimParams {
        topologies: vec![topology],
        max_distractors: 1,
        max_bystanders: 2,
        max_obstacles: 2,
        robot_view: RobotView::Target,
        instructions: Instructions::Landmark,
        ..SimParams::default()
    };
    let mut scene = simulate(rng, &params, name).ok()?;
    let truth = scene.truth.clone()?;
    let members: Vec<Point2> =
        truth.group.iter().filter_map(|id| scene.people.iter().find(|p| p.id == *id)?.position()).collect();
    let target = centroid(&members);
    let mut walkers = Vec::new();
    if kind == Scenario::DynamicQueue {
        add_newcomer(rng, &mut scene)?;
    }
    let goal_hint = scene.truth.as_ref()?.joiner.map_or(target, |j| Point2::new(j.x, j.y));
    place_robot_far(rng, &mut scene, goal_hint)?;
    let robot = Point2::new(scene.robot.x, scene.robot.y);
    match kind {
        Scenario::PasserBy => walkers.push(crossing(rng, robot, goal_hint)),
        Scenario::NarrowPassage => add_wall(rng, &mut scene, robot, goal_hint)?,
        _ => {}
    }
    reachable(&scene, goal_hint).then_some(NavTrial { scene, walkers })
}

fn pick<'a, T>(rng: &mut ChaCha8Rng, items: &'a [T]) -> &'a T {
    &items[rng.random_range(0..items.len())]
}

fn people_at_end(scene: &Scene) -> Vec<Person> {
    scene.at_time(f64::MAX, true).persons().unwrap_or_default()
}

/// A newcomer who walks 3 to 4 m at 1 m/s to the spot behind the tail, from half a
/// second in, and stays there facing along the line; `truth_final` lists them last.
fn add_newcomer(rng: &mut ChaCha8Rng, scene: &mut Scene) -> Option<()> {
    let truth = scene.truth.clone()?;
    let line: Vec<Person> = truth
        .group
        .iter()
        .filter_map(|id| {
            let p = scene.people.iter().find(|p| p.id == *id)?;
            Some(Person::new(p.id, p.position()?, p.yaw))
        })
        .collect();
    let [.., ahead, tail] = line.as_slice() else { return None };
    let forward = queue_direction(&line)?;
    let spacing = (ahead.position - tail.position).norm().clamp(0.6, 1.2);
    let spot = tail.position - forward * spacing;
    let everyone = scene.persons().ok()?;
    let obstacles = scene.obstacle_shapes().ok()?;
    let clear = |p: &Point2, d: f64| {
        everyone.iter().all(|q| (q.position - p).norm() >= d) && obstacles.iter().all(|o| o.distance(p) >= 0.5)
    };
    if !clear(&spot, 0.6) {
        return None;
    }
    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let across = Vector2::new(-forward.y, forward.x) * side;
    let start = spot + across * rng.random_range(3.0..4.0) - forward * rng.random_range(0.0..1.0);
    if !clear(&start, 1.0) {
        return None;
    }
    let walk = (spot - start).norm();
    let towards = (spot - start).y.atan2((spot - start).x);
    let id = everyone.iter().map(|p| p.id).max()? + 1;
    let facing = forward.y.atan2(forward.x);
    scene.people.push(PersonSpec {
        id,
        x: Some(start.x),
        y: Some(start.y),
        yaw: Some(towards),
        bbox: None,
        path: vec![
            Waypoint { t: 0.5, x: start.x, y: start.y, yaw: towards },
            Waypoint { t: 0.5 + walk, x: spot.x, y: spot.y, yaw: facing },
        ],
    });
    let mut end = truth.clone();
    end.group.push(id);
    let joiner = spot - forward * spacing;
    end.joiner = Some(groupjoin_scene::PoseSpec { x: joiner.x, y: joiner.y, yaw: facing });
    scene.truth_final = Some(end);
    // The robot aims for the final tail from the start of its placement on.
    scene.truth.as_mut()?.joiner = scene.truth_final.as_ref()?.joiner;
    Some(())
}

/// The robot 5 to 8 m from `goal`, clear of everyone (1 m) and of obstacles, facing the
/// goal within 0.5 rad.
fn place_robot_far(rng: &mut ChaCha8Rng, scene: &mut Scene, goal: Point2) -> Option<()> {
    let people = people_at_end(scene);
    let start_people = scene.persons().ok()?;
    let obstacles = scene.obstacle_shapes().ok()?;
    for _ in 0..40 {
        let angle = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let p = goal + Vector2::new(angle.cos(), angle.sin()) * rng.random_range(5.0..8.0);
        let clear_people = people.iter().chain(&start_people).all(|q| (q.position - p).norm() >= 1.0);
        if clear_people && obstacles.iter().all(|o| o.distance(&p) >= scene.robot.radius + 0.2) {
            let towards = (goal - p).y.atan2((goal - p).x) + rng.random_range(-0.5..0.5);
            scene.robot.x = p.x;
            scene.robot.y = p.y;
            scene.robot.yaw = groupjoin_geometry::math::normalize_angle(towards);
            return Some(());
        }
    }
    None
}

/// Someone crossing the robot's straight line halfway, 4 m either side, timed to meet
/// the robot there.
fn crossing<R: Rng + ?Sized>(rng: &mut R, robot: Point2, goal: Point2) -> Walker {
    let mid = robot + (goal - robot) * 0.5;
    let along = (goal - robot).normalize();
    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let across = Vector2::new(-along.y, along.x) * side;
    let speed = rng.random_range(0.9..1.3);
    // The robot covers the first half at about 0.45 m/s on average.
    let meet = (mid - robot).norm() / 0.45;
    Walker { start: mid + across * 4.0, goal: mid - across * 4.0, speed, start_time: (meet - 4.0 / speed).max(0.0) }
}

/// A wall across the way at 40 to 55 % of the distance, with one 1.1 to 1.4 m gap.
fn add_wall<R: Rng + ?Sized>(rng: &mut R, scene: &mut Scene, robot: Point2, goal: Point2) -> Option<()> {
    let along = (goal - robot).normalize();
    let across = Vector2::new(-along.y, along.x);
    let centre = robot + (goal - robot) * rng.random_range(0.4..0.55);
    let gap = rng.random_range(1.1..1.4);
    let offset = rng.random_range(-1.0..1.0);
    let half_thick = 0.1;
    let segment = |from: f64, to: f64| {
        let a = centre + across * from;
        let b = centre + across * to;
        let t = along * half_thick;
        ObstacleSpec::Polygon(vec![
            [(a - t).x, (a - t).y],
            [(b - t).x, (b - t).y],
            [(b + t).x, (b + t).y],
            [(a + t).x, (a + t).y],
        ])
    };
    let walls = [segment(-5.0, offset - gap / 2.0), segment(offset + gap / 2.0, 5.0)];
    let people = people_at_end(scene).into_iter().chain(scene.persons().ok()?).collect::<Vec<_>>();
    for w in &walls {
        let shape = w.to_obstacle().ok()?;
        if people.iter().any(|p| shape.distance(&p.position) < 0.7) || shape.distance(&robot) < 1.0 {
            return None;
        }
        if scene.landmarks.iter().any(|l| l.vertices().iter().any(|v| shape.distance(v) < 0.3)) {
            return None;
        }
    }
    scene.obstacles.extend(walls);
    Some(())
}

/// Whether the planner's grid search reaches the goal past everyone as they end up.
fn reachable(scene: &Scene, goal: Point2) -> bool {
    let Ok(obstacles) = scene.obstacle_shapes() else { return false };
    let people = people_at_end(scene).iter().map(|p| Agent::standing(p.position, p.yaw)).collect();
    let world = LocalWorld::new(obstacles).with_people(people);
    let start = Point2::new(scene.robot.x, scene.robot.y);
    GlobalPath::plan(&world, start, goal, &DwaConfig::default()).is_ok_and(|p| p.is_searched())
}
