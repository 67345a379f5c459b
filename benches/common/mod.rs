//! Deterministic bench scenes: `n` people in groups of five (queues and conversations in
//! turn, each at its own landmark) on a grid 5 m apart, the robot looking at the grid.

use std::f64::consts::PI;

use groupjoin::Observation;
use groupjoin::geometry::math::Point2;
use groupjoin::geometry::{Obstacle, Person, Pose2};

const LABELS: [&str; 8] =
    ["coffee stall", "fountain", "ticket booth", "window", "food truck", "bench", "bus stop", "pillar"];

/// The observation and an instruction naming the last group.
pub(crate) fn scene(n: usize) -> (Observation, String) {
    let mut people = Vec::with_capacity(n);
    let mut landmarks = Vec::new();
    let groups = n.div_ceil(5);
    for g in 0..groups {
        let (cx, cy) = (3.0 + 5.0 * (g % 3) as f64, -5.0 + 5.0 * (g / 3) as f64);
        let size = (n - 5 * g).min(5);
        for k in 0..size {
            let id = people.len() as u32;
            let p = if g.is_multiple_of(2) {
                Person::new(id, Point2::new(cx - 0.8 * k as f64, cy), Some(0.0))
            } else {
                let a = k as f64 * 2.0 * PI / size as f64;
                Person::new(id, Point2::new(cx + 0.8 * a.cos(), cy + 0.8 * a.sin()), Some(a + PI))
            };
            people.push(p);
        }
        let at = if g.is_multiple_of(2) { Point2::new(cx + 1.0, cy) } else { Point2::new(cx + 1.8, cy + 1.0) };
        let outline = vec![
            at,
            at + groupjoin::geometry::math::Vector2::new(0.5, 0.0),
            at + groupjoin::geometry::math::Vector2::new(0.5, 0.6),
        ];
        landmarks.push((LABELS[g % LABELS.len()], outline));
    }
    let last = groups - 1;
    let text = if last.is_multiple_of(2) {
        format!("Join the queue at the {}.", LABELS[last % LABELS.len()])
    } else {
        format!("Join the conversation by the {}.", LABELS[last % LABELS.len()])
    };
    let mut obs = Observation::top_down(Pose2::new(-2.0, 0.0, 0.0), people)
        .with_obstacles(vec![Obstacle::circle(Point2::new(0.5, 2.0), 0.4).expect("a valid circle")]);
    for (label, outline) in landmarks {
        obs = obs.with_landmark(label, outline);
    }
    (obs, text)
}

/// The 20-person scene of [`scene`] in a crowd of `n` people in all: bystanders facing
/// anywhere, scattered within `radius` metres of the robot and at least 0.6 m from
/// everyone (a seeded stream, so every run is the same crowd).
#[allow(dead_code, reason = "each bench uses its own part of the shared scenes")]
pub(crate) fn crowd(n: usize, radius: f64) -> (Observation, String) {
    use rand::SeedableRng;
    let (mut obs, text) = scene(20);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut placed: Vec<Point2> = obs.place().expect("a valid scene").iter().map(|p| p.position).collect();
    let first = placed.len() as u32;
    let missing = n.saturating_sub(placed.len());
    let crowd = groupjoin_sim::crowd::scatter(&mut rng, (obs.robot.position(), radius), &mut placed, missing);
    for (id, (p, yaw)) in (first..).zip(crowd) {
        obs.people.push(groupjoin::Detection::Tracked(Person::new(id, p, Some(yaw))));
    }
    (obs, text)
}
