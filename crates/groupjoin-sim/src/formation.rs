//! Formation generators for the three attention topologies (the paper's section "Goal
//! Prediction", after the F-formation catalogue of Barua et al. 2024).
//!
//! Every generator builds one slot more than the group has members and removes it: that
//! slot is the **joiner**, where one more person would naturally stand, and the scene
//! keeps it as `truth.joiner`. Formations are built in a local frame (queue head at the
//! origin facing +x; conversation centre at the origin; audience focal point at the
//! origin with the viewers on the +x side) and then placed by a random pose.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::{Point2, Vector2, heading_of};
use groupjoin_scene::Topology;
use rand::{Rng, RngExt};

use crate::families::Family;

/// One generated formation.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    /// The topology.
    pub topology: Topology,
    /// Members as (position, yaw); a queue in line order from the head.
    pub members: Vec<(Point2, f64)>,
    /// Where one more person would join.
    pub joiner: Pose2,
    /// The point an audience attends to.
    pub focal: Option<Point2>,
    /// The outline of the formation's landmark (service point, fixture, stage).
    pub landmark: Vec<Point2>,
    /// The shape family it was drawn from.
    pub family: Family,
}

impl Formation {
    /// The formation moved by `pose` (rotation about the origin, then translation).
    pub fn placed(&self, pose: &Pose2) -> Self {
        let p = |q: &Point2| pose.transform_point(q);
        Self {
            topology: self.topology,
            members: self.members.iter().map(|(q, yaw)| (p(q), yaw + pose.yaw)).collect(),
            joiner: Pose2::new(p(&self.joiner.position()).x, p(&self.joiner.position()).y, self.joiner.yaw + pose.yaw),
            focal: self.focal.as_ref().map(p),
            landmark: self.landmark.iter().map(p).collect(),
            family: self.family,
        }
    }

    /// The members' centroid.
    pub fn centroid(&self) -> Point2 {
        centroid(&self.members)
    }
}

/// A queue of `members` (2..=8) people; straight, gently curved or L-shaped, with
/// irregular spacing, facing a service point at the head.
pub fn queue<R: Rng + ?Sized>(rng: &mut R, members: usize) -> Formation {
    let shape = rng.random_range(0..10); // 0..6 straight, 6..8 curved, 8..10 L-shaped
    let curvature = if (6..8).contains(&shape) { rng.random_range(-0.22..0.22) } else { 0.0 };
    // The turn of an L never falls on the joiner's segment, so the joiner stays behind.
    let turn_at = if shape >= 8 && members >= 2 { Some(rng.random_range(1..members)) } else { None };
    let turn = if rng.random_bool(0.5) { FRAC_PI_2 } else { -FRAC_PI_2 };
    let mut back = PI;
    let mut slots = vec![Point2::origin()];
    for i in 1..=members {
        back += curvature;
        if turn_at == Some(i) {
            back += turn;
        }
        let s = rng.random_range(0.55..1.05);
        let prev = slots[i - 1];
        slots.push(prev + Vector2::new(back.cos(), back.sin()) * s);
    }
    let yaw_to_ahead = |i: usize| if i == 0 { 0.0 } else { heading_of(&(slots[i - 1] - slots[i])).unwrap_or(0.0) };
    let members_out = (0..members).map(|i| (slots[i], yaw_to_ahead(i))).collect();
    let joiner = Pose2::new(slots[members].x, slots[members].y, yaw_to_ahead(members));
    let landmark = counter(rng, (0.5, 0.9), (0.5, 0.9), (0.5, 0.8));
    let family = match shape {
        0..6 => Family::StraightQueue,
        6..8 => Family::CurvedQueue,
        _ => Family::LQueue,
    };
    Formation { topology: Topology::Queue, members: members_out, joiner, focal: None, landmark, family }
}

/// A queue of a shape family the default generator never makes, for the shifted split:
/// zig-zag (the line turns by 45 to 75 degrees every two or three people, alternating)
/// or snaking (a 180-degree turn after four to six people, as between stanchions), with
/// spacing anywhere from 0.4 to 1.6 m, and a third of the people looking at their phones
/// (facing up to 45 degrees off the person ahead).
pub fn shifted_queue<R: Rng + ?Sized>(rng: &mut R, members: usize) -> Formation {
    let snake = rng.random_bool(0.5);
    let every = if snake { rng.random_range(4..=6) } else { rng.random_range(2..=3) };
    let zig = rng.random_range(0.8..1.3) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let mut back = PI;
    let mut slots = vec![Point2::origin()];
    let mut sign = 1.0;
    let mut i = 1;
    while i <= members {
        if i % every == 0 {
            if snake {
                // Two quarter turns half a metre apart make the U of a stanchion lane.
                back += sign * FRAC_PI_2;
                let prev = slots[i - 1];
                slots.push(prev + Vector2::new(back.cos(), back.sin()) * rng.random_range(0.7..1.1));
                back += sign * FRAC_PI_2;
                i += 1;
                if i > members {
                    break;
                }
            } else {
                back += sign * zig;
            }
            sign = -sign;
        }
        let s = rng.random_range(0.4..1.6);
        let prev = slots[i - 1];
        slots.push(prev + Vector2::new(back.cos(), back.sin()) * s);
        i += 1;
    }
    let yaw_to_ahead = |i: usize| if i == 0 { 0.0 } else { heading_of(&(slots[i - 1] - slots[i])).unwrap_or(0.0) };
    let members_out = (0..members)
        .map(|i| {
            let phone = if rng.random_bool(1.0 / 3.0) { rng.random_range(-FRAC_PI_4..FRAC_PI_4) } else { 0.0 };
            (slots[i], yaw_to_ahead(i) + phone)
        })
        .collect();
    let joiner = Pose2::new(slots[members].x, slots[members].y, yaw_to_ahead(members));
    let landmark = counter(rng, (0.5, 0.9), (0.5, 0.9), (0.5, 0.8));
    let family = if snake { Family::SnakeQueue } else { Family::ZigZagQueue };
    Formation { topology: Topology::Queue, members: members_out, joiner, focal: None, landmark, family }
}

/// A conversation of `members` (2..=9) on an arc of a circle facing its centre: a closed
/// circle, a semicircle, or (for two) a side-by-side pair.
pub fn conversation<R: Rng + ?Sized>(rng: &mut R, members: usize) -> Formation {
    let slots = members + 1;
    let s = rng.random_range(0.6..0.95);
    let kind = rng.random_range(0..20);
    let (span, closed) = if members == 2 && kind < 5 {
        (rng.random_range(0.9..1.4), false) // side by side, facing a point in front
    } else if slots >= 3 && kind < 11 {
        (PI, false)
    } else {
        (TAU, true)
    };
    let gaps = if closed { slots } else { slots - 1 } as f64;
    let step = span / gaps;
    let radius = (s / (2.0 * (step / 2.0).sin())).max(0.45);
    let phase = rng.random_range(0.0..TAU);
    let angles: Vec<f64> = (0..slots).map(|i| phase + step * i as f64 + rng.random_range(-0.08..0.08) * step).collect();
    let joiner_slot = rng.random_range(0..slots);
    let at = |a: f64| Point2::new(radius * a.cos(), radius * a.sin());
    let members_out: Vec<(Point2, f64)> =
        angles.iter().enumerate().filter(|(i, _)| *i != joiner_slot).map(|(_, &a)| (at(a), a + PI)).collect();
    let c = centroid(&members_out);
    let jp = at(angles[joiner_slot]);
    let joiner = Pose2::new(jp.x, jp.y, heading_of(&(c - jp)).unwrap_or(angles[joiner_slot] + PI));
    // A fixture beside the group, on the side away from the joiner.
    let away = angles[joiner_slot] + PI + rng.random_range(-0.8..0.8);
    let dist = radius + rng.random_range(1.2..2.0);
    let size = rng.random_range(0.4..0.9);
    let landmark = rect(Point2::new(dist * away.cos(), dist * away.sin()), size, size, away);
    let family = if closed {
        Family::Circle
    } else if members == 2 && kind < 5 {
        Family::Pair
    } else {
        Family::Arc
    };
    Formation { topology: Topology::Conversation, members: members_out, joiner, focal: None, landmark, family }
}

/// An audience facing a focal point: one to three arcs or straight rows with variable
/// spacing, `members` (2..=12) people in all.
pub fn audience<R: Rng + ?Sized>(rng: &mut R, members: usize) -> Formation {
    let rows = match members {
        0..=3 => 1,
        4..=6 => rng.random_range(1..=2),
        _ => rng.random_range(2..=3),
    };
    let r0 = rng.random_range(1.6..3.0);
    let gap = rng.random_range(0.8..1.2);
    let arc = rng.random_bool(0.6);
    // Split the members over the rows, front rows no smaller than back ones.
    let mut counts = vec![members / rows; rows];
    for c in counts.iter_mut().take(members % rows) {
        *c += 1;
    }
    let joiner_row = rng.random_range(0..rows);
    let mut out = Vec::with_capacity(members);
    let mut joiner = Pose2::identity();
    let centre_angle = rng.random_range(-0.3..0.3);
    for (k, &count) in counts.iter().enumerate() {
        let r = r0 + gap * k as f64;
        let s = rng.random_range(0.6..1.0);
        let slots = count + usize::from(k == joiner_row);
        let joiner_slot = if rng.random_bool(0.5) { 0 } else { slots - 1 };
        let stagger = if k % 2 == 1 { 0.5 } else { 0.0 };
        for i in 0..slots {
            let offset = (i as f64 - (slots - 1) as f64 / 2.0 + stagger * 0.5) * s;
            let p = row_point(arc, centre_angle, r, offset);
            let yaw = heading_of(&-p.coords).unwrap_or(PI);
            if k == joiner_row && i == joiner_slot {
                joiner = Pose2::new(p.x, p.y, yaw);
            } else {
                out.push((p, yaw));
            }
        }
    }
    let (depth, width) = (rng.random_range(0.6..1.2), rng.random_range(1.0..2.5));
    let landmark = rect(Point2::new(-depth / 2.0 + 0.3, 0.0), depth, width, 0.0);
    let family = if arc { Family::Arcs } else { Family::Rows };
    Formation { topology: Topology::Audience, members: out, joiner, focal: Some(Point2::origin()), landmark, family }
}

/// A service counter ahead of a queue's head (which stands at the origin facing +x):
/// depth, half width and gap to the head drawn from the given ranges, in that order.
pub(crate) fn counter<R: Rng + ?Sized>(
    rng: &mut R,
    depth: (f64, f64),
    half: (f64, f64),
    front: (f64, f64),
) -> Vec<Point2> {
    let (depth, half) = (rng.random_range(depth.0..depth.1), rng.random_range(half.0..half.1));
    let front = rng.random_range(front.0..front.1);
    rect(Point2::new(front + depth / 2.0, 0.0), depth, 2.0 * half, 0.0)
}

/// A viewer's place `offset` metres along a row at distance `r` from the origin in the
/// direction `centre_angle`: along the arc of radius `r`, or along the straight row's
/// tangent.
pub(crate) fn row_point(arc: bool, centre_angle: f64, r: f64, offset: f64) -> Point2 {
    if arc {
        let a = centre_angle + offset / r;
        Point2::new(r * a.cos(), r * a.sin())
    } else {
        Point2::new(r * centre_angle.cos(), r * centre_angle.sin())
            + Vector2::new(-centre_angle.sin(), centre_angle.cos()) * offset
    }
}

/// A rectangle centred at `c`, `w` along its own x axis (rotated by `yaw`) and `h`
/// across, counter-clockwise.
pub fn rect(c: Point2, w: f64, h: f64, yaw: f64) -> Vec<Point2> {
    let pose = Pose2::new(c.x, c.y, yaw);
    [(-w / 2.0, -h / 2.0), (w / 2.0, -h / 2.0), (w / 2.0, h / 2.0), (-w / 2.0, h / 2.0)]
        .iter()
        .map(|&(x, y)| pose.transform_point(&Point2::new(x, y)))
        .collect()
}

/// The centroid of `members` (not empty).
pub(crate) fn centroid(members: &[(Point2, f64)]) -> Point2 {
    let n = members.len() as f64;
    Point2::new(members.iter().map(|m| m.0.x).sum::<f64>() / n, members.iter().map(|m| m.0.y).sum::<f64>() / n)
}
