//! The broad simulator's formation families (domain randomisation for the paper's
//! section "Goal Prediction", widened as grounding issue 12 asks): every shape a venue
//! shows, each a named [`Family`], so that whole families can be held out of training
//! as the shifted split.
//!
//! The generators keep [`crate::formation`]'s conventions: a formation is built in a
//! local frame (queue head at the origin facing +x; conversation centre at the origin;
//! audience focal point at the origin with the viewers on the +x side), with one slot
//! more than it has members, and that slot is the joiner.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

use groupjoin_geometry::Pose2;
use groupjoin_geometry::math::{Point2, Vector2, heading_of};
use groupjoin_scene::Topology;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::formation::{Formation, centroid, counter, rect, row_point};

/// A formation family: one way a group of a topology stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// A straight queue at a counter.
    StraightQueue,
    /// A gently curved queue.
    CurvedQueue,
    /// A queue that turns once by about a right angle.
    LQueue,
    /// A queue that turns by 45 to 75 degrees every two or three people, alternating.
    ZigZagQueue,
    /// A queue that doubles back (a U-turn between stanchions) every four to six people.
    SnakeQueue,
    /// A closed circle of three to ten, facing its centre.
    Circle,
    /// An open arc (a horseshoe) of three to ten.
    Arc,
    /// Two people: side by side facing a shared point, face to face, or at right angles.
    Pair,
    /// Two people half a metre apart, face to face.
    TightPair,
    /// A circle around a round table or a pillar.
    AroundTable,
    /// People along both long sides of a rectangular standing table, facing across it.
    TableSides,
    /// One to four straight rows facing a stage or screen, with gaps.
    Rows,
    /// One to four concentric arcs around a performer or exhibit, with gaps.
    Arcs,
    /// A ring of 200 to 320 degrees around a street performer, one or two deep.
    Ring,
    /// A conversation group of a real recording (`groupjoin-eval`'s F-formation frames):
    /// never drawn by the generators, so not in [`Family::ALL`].
    Recorded,
}

impl Family {
    /// Every family.
    pub const ALL: [Family; 14] = [
        Family::StraightQueue,
        Family::CurvedQueue,
        Family::LQueue,
        Family::ZigZagQueue,
        Family::SnakeQueue,
        Family::Circle,
        Family::Arc,
        Family::Pair,
        Family::TightPair,
        Family::AroundTable,
        Family::TableSides,
        Family::Rows,
        Family::Arcs,
        Family::Ring,
    ];

    /// The families of the shifted split: never used for training or model selection.
    pub const HELD_OUT: [Family; 4] = [Family::ZigZagQueue, Family::SnakeQueue, Family::TableSides, Family::Ring];

    /// The topology of the family.
    pub fn topology(self) -> Topology {
        match self {
            Family::StraightQueue | Family::CurvedQueue | Family::LQueue | Family::ZigZagQueue | Family::SnakeQueue => {
                Topology::Queue
            }
            Family::Circle
            | Family::Arc
            | Family::Pair
            | Family::TightPair
            | Family::AroundTable
            | Family::TableSides
            | Family::Recorded => Topology::Conversation,
            Family::Rows | Family::Arcs | Family::Ring => Topology::Audience,
        }
    }

    /// Whether the family belongs to the shifted split.
    pub fn held_out(self) -> bool {
        Self::HELD_OUT.contains(&self)
    }

    /// The snake-case name, as serialised.
    pub fn as_str(self) -> &'static str {
        match self {
            Family::StraightQueue => "straight_queue",
            Family::CurvedQueue => "curved_queue",
            Family::LQueue => "l_queue",
            Family::ZigZagQueue => "zig_zag_queue",
            Family::SnakeQueue => "snake_queue",
            Family::Circle => "circle",
            Family::Arc => "arc",
            Family::Pair => "pair",
            Family::TightPair => "tight_pair",
            Family::AroundTable => "around_table",
            Family::TableSides => "table_sides",
            Family::Rows => "rows",
            Family::Arcs => "arcs",
            Family::Ring => "ring",
            Family::Recorded => "recorded",
        }
    }

    /// The families of `topology`, held out or not.
    pub fn of(topology: Topology, held_out: bool) -> Vec<Family> {
        Self::ALL.into_iter().filter(|f| f.topology() == topology && f.held_out() == held_out).collect()
    }

    /// The family's usual sizes (members, without the joiner).
    pub fn sizes(self) -> std::ops::RangeInclusive<usize> {
        match self {
            Family::StraightQueue | Family::CurvedQueue => 2..=20,
            Family::LQueue | Family::ZigZagQueue => 3..=20,
            Family::SnakeQueue => 5..=20,
            Family::Circle | Family::Arc => 3..=10,
            Family::Pair | Family::TightPair => 2..=2,
            Family::AroundTable | Family::TableSides => 3..=8,
            Family::Rows | Family::Arcs => 2..=16,
            Family::Ring => 5..=16,
            // The recordings' annotated groups.
            Family::Recorded => 2..=6,
        }
    }
}

/// Knobs of the broad generators that are not a family's shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variation {
    /// Share of queue members looking at their phones, facing up to 45 degrees off.
    pub phones: f64,
    /// Fewest metres between neighbours in a queue.
    pub min_spacing: f64,
    /// Most metres between neighbours in a queue.
    pub max_spacing: f64,
    /// Chance that an [`Family::AroundTable`] conversation stands at a long rectangular
    /// table, 1.2 to 2.8 m by 0.6 to 1.0 m, its members along any of its edges facing
    /// the point of the table nearest their middle (default `0`, so that the
    /// generators' scenes stay as they were; `groupjoin train ranker --long-tables`
    /// sets it). Not the held-out [`Family::TableSides`], whose members line both long
    /// sides and face straight across.
    pub long_tables: f64,
    /// Chance that a group's landmark takes its label from another topology's pool of the
    /// same split (a conversation by a ticket window, a queue at a fountain), so that a
    /// label's meaning alone does not say what the people near it are doing (default
    /// `0`, so that the generators' scenes stay as they were; `groupjoin train ranker
    /// --mixed-labels` sets it). An instruction naming the landmark names it by that
    /// label.
    pub mixed_labels: f64,
}

impl Default for Variation {
    fn default() -> Self {
        Self { phones: 0.3, min_spacing: 0.4, max_spacing: 1.6, long_tables: 0.0, mixed_labels: 0.0 }
    }
}

/// A random size for `family`: long queues and big audiences are rarer than short ones.
pub fn random_size<R: Rng + ?Sized>(rng: &mut R, family: Family) -> usize {
    let r = family.sizes();
    let (lo, hi) = (*r.start(), *r.end());
    let soft = (lo + 6).min(hi);
    if rng.random_bool(0.75) { rng.random_range(lo..=soft) } else { rng.random_range(lo..=hi) }
}

/// A formation of `family` with `members` people (clamped to the family's sizes).
pub fn generate<R: Rng + ?Sized>(rng: &mut R, family: Family, members: usize, v: &Variation) -> Formation {
    let r = family.sizes();
    let n = members.clamp(*r.start(), *r.end());
    match family.topology() {
        Topology::Queue => queue(rng, family, n, v),
        Topology::Conversation => conversation(rng, family, n, v),
        Topology::Audience => audience(rng, family, n),
    }
}

/// The heading change before each step of a queue of `members` (the last step is the
/// joiner's and never turns, so that the joiner stays behind the tail).
fn queue_turns<R: Rng + ?Sized>(rng: &mut R, family: Family, members: usize) -> Vec<f64> {
    let mut turns = vec![0.0; members + 1];
    match family {
        Family::StraightQueue => turns.iter_mut().for_each(|t| *t = rng.random_range(-0.04..0.04)),
        Family::CurvedQueue => {
            let c = rng.random_range(0.08..0.25) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            turns.iter_mut().for_each(|t| *t = c);
        }
        Family::LQueue => {
            let at = rng.random_range(1..members);
            turns[at] = (FRAC_PI_2 + rng.random_range(-0.25..0.25)) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        }
        Family::ZigZagQueue => {
            let every = rng.random_range(2..=3);
            let zig = rng.random_range(0.8..1.3);
            let mut sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            for (i, t) in turns.iter_mut().enumerate().take(members).skip(1) {
                if i % every == 0 {
                    *t = sign * zig;
                    sign = -sign;
                }
            }
        }
        Family::SnakeQueue => {
            let every = rng.random_range(4..=6);
            let mut sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            // Two quarter turns on consecutive steps make the U of a stanchion lane.
            let mut i = every;
            while i + 1 < members {
                turns[i] = sign * FRAC_PI_2;
                turns[i + 1] = sign * FRAC_PI_2;
                sign = -sign;
                i += every;
            }
        }
        _ => {}
    }
    turns[members] = 0.0;
    turns
}

fn queue<R: Rng + ?Sized>(rng: &mut R, family: Family, members: usize, v: &Variation) -> Formation {
    let turns = queue_turns(rng, family, members);
    let base = rng.random_range(v.min_spacing.max(0.45)..v.max_spacing.min(1.3));
    let mut back = PI;
    let mut slots = vec![Point2::origin()];
    for i in 1..=members {
        back += turns[i];
        let s = (base * rng.random_range(0.75..1.25)).clamp(v.min_spacing, v.max_spacing);
        // The joiner's step keeps within the rules' 0.5 to 1.2 m of the tail.
        let s = if i == members { s.clamp(0.6, 1.05) } else { s };
        let prev = slots[i - 1];
        slots.push(prev + Vector2::new(back.cos(), back.sin()) * s);
    }
    let yaw_to_ahead = |i: usize| if i == 0 { 0.0 } else { heading_of(&(slots[i - 1] - slots[i])).unwrap_or(0.0) };
    let members_out = (0..members)
        .map(|i| {
            let phone = if rng.random_bool(v.phones) { rng.random_range(-FRAC_PI_4..FRAC_PI_4) } else { 0.0 };
            (slots[i], yaw_to_ahead(i) + phone)
        })
        .collect();
    let joiner = Pose2::new(slots[members].x, slots[members].y, yaw_to_ahead(members));
    let landmark = counter(rng, (0.4, 0.9), (0.4, 1.0), (0.45, 0.8));
    Formation { topology: Topology::Queue, members: members_out, joiner, focal: None, landmark, family }
}

/// Members on a circle of `radius` at `angles`, facing its centre, and the joiner at
/// `angles[joiner_slot]` facing the members' centroid.
fn ring_of(angles: &[f64], radius: f64, joiner_slot: usize) -> (Vec<(Point2, f64)>, Pose2) {
    let at = |a: f64| Point2::new(radius * a.cos(), radius * a.sin());
    let members: Vec<(Point2, f64)> =
        angles.iter().enumerate().filter(|(i, _)| *i != joiner_slot).map(|(_, &a)| (at(a), a + PI)).collect();
    let c = centroid(&members);
    let jp = at(angles[joiner_slot]);
    (members, Pose2::new(jp.x, jp.y, heading_of(&(c - jp)).unwrap_or(angles[joiner_slot] + PI)))
}

fn conversation<R: Rng + ?Sized>(rng: &mut R, family: Family, members: usize, v: &Variation) -> Formation {
    let slots = members + 1;
    let phase = rng.random_range(0.0..TAU);
    // The chance is drawn only when it is set, so that the default leaves the random
    // stream, and with it every scene, as it was.
    let long_table = family == Family::AroundTable && v.long_tables > 0.0 && rng.random_bool(v.long_tables);
    let (members_out, joiner, landmark) = match family {
        Family::AroundTable if long_table => around_long_table(rng, members, phase),
        Family::Circle | Family::Arc | Family::AroundTable => {
            let closed = family != Family::Arc;
            let span = if closed { TAU } else { rng.random_range(PI..1.5 * PI) };
            let gaps = if closed { slots } else { slots - 1 } as f64;
            let step = span / gaps;
            let s = rng.random_range(0.5..1.0);
            let table = (family == Family::AroundTable).then(|| rng.random_range(0.3..0.6));
            // A square table's corners reach sqrt(2) of its half side; people keep 0.45 m.
            let radius = (s / (2.0 * (step / 2.0).sin())).max(0.4).max(table.map_or(0.0, |t| t * 1.42 + 0.45));
            let angles: Vec<f64> =
                (0..slots).map(|i| phase + step * i as f64 + rng.random_range(-0.1..0.1) * step).collect();
            let (m, j) = ring_of(&angles, radius, rng.random_range(0..slots));
            let landmark = match table {
                Some(t) => rect(Point2::origin(), 2.0 * t, 2.0 * t, phase),
                None => fixture_beside(rng, radius, &j),
            };
            (m, j, landmark)
        }
        Family::Pair | Family::TightPair => pair(rng, family == Family::TightPair, phase),
        Family::TableSides => table_sides(rng, members, phase),
        _ => unreachable!("conversation families only"),
    };
    Formation { topology: Topology::Conversation, members: members_out, joiner, focal: None, landmark, family }
}

/// A fixture on the far side of a group from its joiner.
fn fixture_beside<R: Rng + ?Sized>(rng: &mut R, radius: f64, joiner: &Pose2) -> Vec<Point2> {
    let away = heading_of(&-joiner.position().coords).unwrap_or(0.0) + rng.random_range(-0.8..0.8);
    let dist = radius + rng.random_range(1.2..2.0);
    let size = rng.random_range(0.4..0.9);
    rect(Point2::new(dist * away.cos(), dist * away.sin()), size, size, away)
}

/// Two people and where a third joins: side by side, face to face or at right angles
/// (a tight pair is always face to face, half a metre apart).
fn pair<R: Rng + ?Sized>(rng: &mut R, tight: bool, phase: f64) -> (Vec<(Point2, f64)>, Pose2, Vec<Point2>) {
    let kind = if tight { 1 } else { rng.random_range(0..3) };
    let d = if tight { rng.random_range(0.45..0.7) } else { rng.random_range(0.8..1.5) };
    let (a, b) = (Point2::new(-d / 2.0, 0.0), Point2::new(d / 2.0, 0.0));
    let members = match kind {
        // Side by side, both facing +y a little inwards.
        0 => vec![(a, FRAC_PI_2 - 0.3), (b, FRAC_PI_2 + 0.3)],
        1 => vec![(a, 0.0), (b, PI)],
        // At right angles: the second stands ahead of the first and faces back along x.
        _ => vec![(Point2::new(-d / 2.0, -d / 2.0), FRAC_PI_4), (Point2::new(d / 2.0, d / 2.0), -3.0 * FRAC_PI_4)],
    };
    let side: f64 = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    // Within the rules' 1.2 m of the nearer member, however far apart the two stand.
    let reach = rng.random_range(0.45..0.85);
    let jp = match kind {
        0 => Point2::new(0.0, reach),
        1 => Point2::new(0.0, side * reach),
        _ => Point2::new(-side * reach * 0.7, side * reach * 0.7),
    };
    let c = centroid(&members);
    let joiner = Pose2::new(jp.x, jp.y, heading_of(&(c - jp)).unwrap_or(0.0));
    let landmark = fixture_beside(rng, d, &joiner);
    let (moved, joiner) = turned(phase, &members, &joiner);
    let pose = Pose2::new(0.0, 0.0, phase);
    (moved, joiner, landmark.iter().map(|p| pose.transform_point(p)).collect())
}

/// `members` and `joiner`, laid out facing +x, turned by `phase` about the origin.
fn turned(phase: f64, members: &[(Point2, f64)], joiner: &Pose2) -> (Vec<(Point2, f64)>, Pose2) {
    let pose = Pose2::new(0.0, 0.0, phase);
    let moved = members.iter().map(|(p, y)| (pose.transform_point(p), y + phase)).collect();
    let jq = pose.transform_point(&joiner.position());
    (moved, Pose2::new(jq.x, jq.y, joiner.yaw + phase))
}

/// People along the edges of a long rectangular table, a contiguous stretch of its
/// perimeter 0.6 to 0.9 m apart (all the way round when they are many), each facing the
/// point of the table nearest the group's middle (the joiner's place included) with a
/// little noise; the joiner takes one of the places.
fn around_long_table<R: Rng + ?Sized>(
    rng: &mut R,
    members: usize,
    phase: f64,
) -> (Vec<(Point2, f64)>, Pose2, Vec<Point2>) {
    let slots = members + 1;
    let (len, width) = (rng.random_range(1.2..2.8), rng.random_range(0.6..1.0));
    let (a, b) = (len + 2.0 * rng.random_range(0.35..0.5), width + 2.0 * rng.random_range(0.35..0.5));
    let perimeter = 2.0 * (a + b);
    let pitch = rng.random_range(0.6..0.9f64).min(perimeter / slots as f64);
    let start = rng.random_range(0.0..perimeter);
    // A point `s` metres along the offset rectangle's edge, from its corner at (-a/2, -b/2).
    let along = |s: f64| {
        let s = s.rem_euclid(perimeter);
        if s < a {
            Point2::new(-a / 2.0 + s, -b / 2.0)
        } else if s < a + b {
            Point2::new(a / 2.0, -b / 2.0 + (s - a))
        } else if s < 2.0 * a + b {
            Point2::new(a / 2.0 - (s - a - b), b / 2.0)
        } else {
            Point2::new(-a / 2.0, b / 2.0 - (s - 2.0 * a - b))
        }
    };
    let places: Vec<Point2> =
        (0..slots).map(|i| along(start + pitch * (i as f64 + rng.random_range(-0.1..0.1)))).collect();
    // The group's o-space lies over the table: the point of the table nearest the
    // places' middle (the middle itself when they sit all round).
    let middle = Point2::from(places.iter().map(|p| p.coords).sum::<Vector2>() / slots as f64);
    let o = Point2::new(middle.x.clamp(-len / 2.0, len / 2.0), middle.y.clamp(-width / 2.0, width / 2.0));
    let joiner_slot = rng.random_range(0..slots);
    let face = |p: &Point2| heading_of(&(o - p)).unwrap_or(0.0);
    let kept: Vec<(Point2, f64)> = places
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != joiner_slot)
        .map(|(_, p)| (*p, face(p) + rng.random_range(-0.15..0.15)))
        .collect();
    let jp = places[joiner_slot];
    let joiner = Pose2::new(jp.x, jp.y, heading_of(&(centroid(&kept) - jp)).unwrap_or(0.0));
    let (moved, joiner) = turned(phase, &kept, &joiner);
    (moved, joiner, rect(Point2::origin(), len, width, phase))
}

/// People on both long sides of a rectangular table, facing across it; the joiner takes
/// a free place at a side or the head of the table.
fn table_sides<R: Rng + ?Sized>(rng: &mut R, members: usize, phase: f64) -> (Vec<(Point2, f64)>, Pose2, Vec<Point2>) {
    let per_side = (members + 2) / 2;
    let pitch = rng.random_range(0.6..0.85);
    let (len, width) = (pitch * per_side as f64 + 0.2, rng.random_range(0.6..0.9));
    let mut places: Vec<(Point2, f64)> = Vec::new();
    for side in [-1.0f64, 1.0] {
        for i in 0..per_side {
            let x = (i as f64 - (per_side - 1) as f64 / 2.0) * pitch;
            places.push((Point2::new(x, side * (width / 2.0 + 0.35)), -side * FRAC_PI_2));
        }
    }
    // The head of the table is a place too.
    places.push((Point2::new(len / 2.0 + 0.35, 0.0), PI));
    let joiner_slot = rng.random_range(0..places.len());
    let mut kept: Vec<(Point2, f64)> =
        places.iter().enumerate().filter(|(i, _)| *i != joiner_slot).map(|(_, p)| *p).collect();
    kept.truncate(members);
    let c = centroid(&kept);
    let jp = places[joiner_slot].0;
    let joiner = Pose2::new(jp.x, jp.y, heading_of(&(c - jp)).unwrap_or(0.0));
    let (moved, joiner) = turned(phase, &kept, &joiner);
    (moved, joiner, rect(Point2::origin(), len, width, phase))
}

fn audience<R: Rng + ?Sized>(rng: &mut R, family: Family, members: usize) -> Formation {
    let (out, joiner) =
        if family == Family::Ring { ring(rng, members) } else { rows(rng, family == Family::Arcs, members) };
    let landmark = if family == Family::Ring {
        let s = rng.random_range(0.4..0.8);
        rect(Point2::origin(), s, s, rng.random_range(0.0..PI))
    } else {
        let (depth, width) = (rng.random_range(0.6..1.2), rng.random_range(1.0..3.0));
        rect(Point2::new(-depth / 2.0 + 0.3, 0.0), depth, width, 0.0)
    };
    Formation { topology: Topology::Audience, members: out, joiner, focal: Some(Point2::origin()), landmark, family }
}

/// Rows or concentric arcs facing the origin, with gaps; the joiner ends a row.
fn rows<R: Rng + ?Sized>(rng: &mut R, arc: bool, members: usize) -> (Vec<(Point2, f64)>, Pose2) {
    let rows = match members {
        0..=3 => 1,
        4..=7 => rng.random_range(1..=2),
        8..=11 => rng.random_range(2..=3),
        _ => rng.random_range(2..=4),
    };
    let gaps = if members >= 6 && rng.random_bool(0.4) { rng.random_range(1..=2) } else { 0 };
    let total = members + gaps;
    let mut counts = vec![total / rows; rows];
    for c in counts.iter_mut().take(total % rows) {
        *c += 1;
    }
    let (r0, between) = (rng.random_range(1.5..3.2), rng.random_range(0.75..1.2));
    let centre_angle = rng.random_range(-0.3..0.3);
    let joiner_row = rng.random_range(0..rows);
    let mut places: Vec<(Point2, f64, bool)> = Vec::new();
    let mut joiner = Pose2::identity();
    for (k, &count) in counts.iter().enumerate() {
        let r = r0 + between * k as f64;
        let s = rng.random_range(0.55..1.0);
        let slots = count + usize::from(k == joiner_row);
        let joiner_slot = if rng.random_bool(0.5) { 0 } else { slots - 1 };
        let stagger = if k % 2 == 1 { 0.25 } else { 0.0 };
        for i in 0..slots {
            let offset = (i as f64 - (slots - 1) as f64 / 2.0 + stagger) * s;
            let p = row_point(arc, centre_angle, r, offset);
            let yaw = heading_of(&-p.coords).unwrap_or(PI);
            if k == joiner_row && i == joiner_slot {
                joiner = Pose2::new(p.x, p.y, yaw);
            } else {
                places.push((p, yaw, i != 0 && i != slots - 1));
            }
        }
    }
    // Gaps: inner places left empty.
    let mut out: Vec<(Point2, f64)> = Vec::with_capacity(members);
    let mut to_drop = gaps;
    for (p, yaw, inner) in places {
        if to_drop > 0 && inner && rng.random_bool(0.3) {
            to_drop -= 1;
            continue;
        }
        out.push((p, yaw));
    }
    out.truncate(members);
    (out, joiner)
}

/// A ring of 200 to 320 degrees around the origin, one or two deep; the joiner stands
/// at an end of the outer layer's arc.
fn ring<R: Rng + ?Sized>(rng: &mut R, members: usize) -> (Vec<(Point2, f64)>, Pose2) {
    let layers = if members >= 10 && rng.random_bool(0.5) { 2 } else { 1 };
    let span = rng.random_range(200f64.to_radians()..320f64.to_radians());
    let start = rng.random_range(0.0..TAU);
    let r0 = rng.random_range(1.4..2.4);
    let mut out = Vec::new();
    let mut joiner = Pose2::identity();
    let per_layer = members.div_ceil(layers);
    for k in 0..layers {
        let r = r0 + 0.9 * k as f64;
        let count = per_layer.min(members - out.len());
        let slots = count + usize::from(k == layers - 1);
        let step = span / (slots.max(2) - 1) as f64;
        let flip = rng.random_bool(0.5);
        for i in 0..slots {
            let a = start + step * i as f64 + if k == 1 { step / 2.0 } else { 0.0 };
            let p = Point2::new(r * a.cos(), r * a.sin());
            let yaw = heading_of(&-p.coords).unwrap_or(PI);
            let is_joiner = k == layers - 1 && i == if flip { 0 } else { slots - 1 };
            if is_joiner {
                joiner = Pose2::new(p.x, p.y, yaw);
            } else {
                out.push((p, yaw));
            }
        }
    }
    (out, joiner)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_family_makes_its_topology_and_size() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for family in Family::ALL {
            for _ in 0..30 {
                let n = random_size(&mut rng, family);
                let f = generate(&mut rng, family, n, &Variation::default());
                assert_eq!(f.topology, family.topology(), "{family:?}");
                assert_eq!(f.family, family);
                assert!(family.sizes().contains(&f.members.len()), "{family:?}: {} members", f.members.len());
                let clear = f.members.iter().all(|m| (m.0 - f.joiner.position()).norm() > 0.3);
                assert!(clear, "{family:?}: the joiner's slot is taken");
                assert!(f.members.iter().all(|m| m.0.x.is_finite() && m.1.is_finite()));
            }
        }
    }

    #[test]
    fn long_tables_seat_their_people_around_the_table_facing_over_it() {
        let long = Variation { long_tables: 1.0, ..Variation::default() };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..50 {
            let n = random_size(&mut rng, Family::AroundTable);
            let f = generate(&mut rng, Family::AroundTable, n, &long);
            let (lo, hi) = f.landmark.iter().fold((f64::MAX, 0.0f64), |(lo, hi), p| {
                let d = (p - f.landmark[0]).norm();
                (if d > 0.0 { lo.min(d) } else { lo }, hi.max(d))
            });
            // Its shorter edge at least 0.6 m, its diagonal at most 3 m.
            assert!(lo >= 0.6 - 1e-9 && hi <= 3.0, "edges {lo:.2} and diagonal {hi:.2}");
            let centre = Point2::from(f.landmark.iter().map(|p| p.coords).sum::<Vector2>() / 4.0);
            for (i, (p, yaw)) in f.members.iter().enumerate() {
                // Outside the table, and no one on anyone's toes.
                assert!((p - centre).norm() >= 0.6, "member {i} stands on the table");
                assert!(f.members.iter().skip(i + 1).all(|(q, _)| (p - q).norm() > 0.4), "member {i} is crowded");
                // Facing a point over the table: towards its side of them.
                let to_table = heading_of(&(centre - p)).unwrap_or(0.0);
                assert!(groupjoin_geometry::math::normalize_angle(yaw - to_table).abs() < FRAC_PI_2, "member {i}");
            }
        }
        // The option changes what the same seed draws.
        let draw = |v: &Variation| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            generate(&mut rng, Family::AroundTable, 5, v).members
        };
        assert_ne!(draw(&Variation::default()), draw(&long));
    }

    #[test]
    fn held_out_families_cover_every_topology() {
        for t in Topology::ALL {
            assert!(!Family::of(t, true).is_empty() && !Family::of(t, false).is_empty(), "{t}");
        }
    }
}
