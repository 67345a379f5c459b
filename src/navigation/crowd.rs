//! The people of a closed-loop trial as they really are: scripted people following
//! their `path` (standing ones swaying a little), and passers-by walking to their goal
//! under the social force model (Helbing & Molnár 1995), avoiding each other, the
//! others and the robot.

use groupjoin_geometry::math::{Point2, Vector2};
use groupjoin_geometry::{Person, PersonId};
use groupjoin_scene::{PersonSpec, Scene};
use rand::{Rng, RngExt};

/// A passer-by: walks from `start` to `goal` from `start_time` on, under the social
/// force model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walker {
    /// Where they stand until `start_time`.
    pub start: Point2,
    /// Where they walk to.
    pub goal: Point2,
    /// Preferred walking speed, m/s.
    pub speed: f64,
    /// When they set off, s.
    pub start_time: f64,
}

/// Strength and range of the social force's repulsion (N/kg and m), and the time people
/// take to reach their preferred velocity (s): the usual values of crowd simulators.
const SFM_A: f64 = 2.0;
const SFM_B: f64 = 0.3;
const SFM_TAU: f64 = 0.5;
/// Body radius of a person in the social force model, m.
const BODY: f64 = 0.25;

#[derive(Debug, Clone)]
struct WalkerState {
    id: PersonId,
    spec: Walker,
    position: Point2,
    velocity: Vector2,
}

#[derive(Debug, Clone)]
struct Scripted {
    spec: PersonSpec,
    phase: [f64; 2],
    rate: [f64; 2],
}

/// Everyone in a trial.
#[derive(Debug, Clone)]
pub(crate) struct Crowd {
    scripted: Vec<Scripted>,
    walkers: Vec<WalkerState>,
    sway: f64,
}

impl Crowd {
    /// The scene's people and the passers-by (ids after the scene's largest).
    pub(crate) fn new<R: Rng + ?Sized>(scene: &Scene, walkers: &[Walker], sway: f64, rng: &mut R) -> Self {
        let scripted = scene
            .people
            .iter()
            .map(|p| Scripted {
                spec: p.clone(),
                phase: [rng.random_range(0.0..std::f64::consts::TAU), rng.random_range(0.0..std::f64::consts::TAU)],
                rate: [rng.random_range(0.4..0.9), rng.random_range(0.4..0.9)],
            })
            .collect();
        let first = scene.people.iter().map(|p| p.id).max().map_or(0, |m| m + 1);
        let walkers = walkers
            .iter()
            .enumerate()
            .map(|(i, w)| WalkerState {
                id: first + i as PersonId,
                spec: *w,
                position: w.start,
                velocity: Vector2::zeros(),
            })
            .collect();
        Self { scripted, walkers, sway }
    }

    /// Everyone at time `t`: scripted people on their path plus sway, passers-by where
    /// the social force model has taken them.
    pub(crate) fn people(&self, t: f64) -> Vec<Person> {
        let mut out: Vec<Person> = self
            .scripted
            .iter()
            .filter_map(|s| {
                let (p, yaw) = s.spec.at_time(t)?;
                let sway = Vector2::new((s.rate[0] * t + s.phase[0]).sin(), (s.rate[1] * t + s.phase[1]).sin());
                Some(Person::new(s.spec.id, p + sway * self.sway, yaw))
            })
            .collect();
        out.extend(self.walkers.iter().map(|w| {
            let yaw = (w.velocity.norm() > 0.05).then(|| w.velocity.y.atan2(w.velocity.x));
            let yaw = yaw.or_else(|| {
                let d = w.spec.goal - w.spec.start;
                Some(d.y.atan2(d.x))
            });
            Person::new(w.id, w.position, yaw)
        }));
        out
    }

    /// Advances the passers-by by `dt` from time `t`; the robot, a disc of `robot_radius`
    /// at `robot`, repels them like anyone else.
    pub(crate) fn step(&mut self, t: f64, dt: f64, robot: Point2, robot_radius: f64) {
        let others: Vec<(Point2, f64)> =
            self.people(t).iter().map(|p| (p.position, BODY)).chain(std::iter::once((robot, robot_radius))).collect();
        for w in &mut self.walkers {
            if t < w.spec.start_time {
                continue;
            }
            let to_goal = w.spec.goal - w.position;
            if to_goal.norm() < 0.2 {
                w.velocity = Vector2::zeros();
                continue;
            }
            let desired = to_goal.normalize() * w.spec.speed;
            let mut force = (desired - w.velocity) / SFM_TAU;
            for (q, radius) in &others {
                let d = w.position - q;
                let dist = d.norm();
                if !(1e-6..=3.0).contains(&dist) {
                    continue; // itself, or too far to matter
                }
                force += d / dist * SFM_A * ((BODY + radius - dist) / SFM_B).exp();
            }
            w.velocity += force * dt;
            let cap = 1.3 * w.spec.speed;
            if w.velocity.norm() > cap {
                w.velocity = w.velocity.normalize() * cap;
            }
            w.position += w.velocity * dt;
        }
    }
}
