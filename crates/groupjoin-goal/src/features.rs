//! The decoder's inputs: a raster of the scene around the group in its [`MapFrame`] and
//! the person tokens of the People Encoder (the paper's section "Goal Prediction":
//! people as `(x, y, u, v)` normalised by the global scale, with membership; a scene
//! occupancy map constraining predictions to free space).
//!
//! Raster channels ([`CHANNELS`]), each `size x size`:
//! 0. member proximity, `exp(-d^2 / (2 * 0.25^2))` of the nearest member (metres);
//! 1. the same for bystanders;
//! 2. distance to the nearest member, metres / 3, clamped to 1;
//! 3. distance to the nearest person, metres / 3, clamped to 1;
//! 4. blocked: 1 where the robot cannot stand (within its radius of an obstacle, or within
//!    0.4 m of a person), else 0; this is also the free-space mask of the output;
//! 5. attention: the mean over members of known facing of `cos` of the angle between a
//!    member's facing and the direction to the cell (where the group looks);
//! 6. and 7. cos and sin of the nearest member's facing in the frame;
//! 8. and 9. the cell's x and y in map units / half;
//! 10. local attention: `cos` of the angle between the nearest member's facing and the
//!     direction from that member to the cell (-1 right behind them), 0 when unknown;
//! 11. and 12. the unit direction from the nearest member to *their* nearest fellow
//!     member, in the frame (0 for a group of one);
//! 13. the distance to the tail of a queue given in line order ([`GoalInput::in_line`]),
//!     metres / 3, clamped to 1; 1 everywhere for any other group.
//!
//! Channels 10 to 12 came with the broad simulator's snaking and L-shaped queues: what
//! is behind a queue's tail, and which way its line runs there, are local, and the
//! group-wide channels 5 to 7 describe the line's overall direction instead. Channel 13
//! came with the held-out snaking queues, with the tail frame (`Config::tail_frame`):
//! where a line doubles back, which member is the tail is not local either (the decoder
//! put its poses behind the member before the tail, in the next lane), and the line
//! order that says it had reached the decoder only as directions. The channel alone,
//! in the group's frame, did not move those queues after an epoch; the frame did (see
//! the crate README). A model reads the first `Config::channels` of them (10 or 13 for
//! weights trained before).
//!
//! With `Config::tail_window` a queue in line order is read from its last few members
//! only; those ahead of them count as other people. Joining a queue is decided at its
//! tail (the rules read the tail and the one ahead), and where a line doubles back the
//! lane beside the spot behind the tail is the same queue's: read as members it made
//! that spot look like the middle of a line, which training's lines never show, while
//! people standing beside a line they are not in are in training.
//!
//! Metric distances are given directly because the rules that make a spot joinable are
//! metric (0.5 to 1.2 m), while the map itself is in units of the global scale.

use groupjoin_geometry::math::{Point2, facing};
use groupjoin_geometry::{Obstacle, Person};
use groupjoin_social::group::nearest_fellows;

use crate::frame::MapFrame;

/// Number of raster channels computed.
pub const CHANNELS: usize = 14;
/// Number of raster channels before the local ones (10 to 12) were added.
pub const LEGACY_CHANNELS: usize = 10;
/// The raster channel that marks blocked cells (the free-space mask of the output).
pub const BLOCKED_CHANNEL: usize = 4;
/// Features of a person token: `(x, y, u, v)`.
pub const PERSON_FEATURES: usize = 4;
/// Membership code of a member of known facing.
pub const MEMBER: u32 = 0;
/// Membership code of a bystander of known facing.
pub const BYSTANDER: u32 = 1;
/// Membership code of a member of unknown facing.
pub const MEMBER_UNKNOWN_FACING: u32 = 2;
/// Membership code of a bystander of unknown facing (also padding, which the mask hides).
pub const BYSTANDER_UNKNOWN_FACING: u32 = 3;
/// Number of membership codes: the rows of the membership embedding.
pub const MEMBERSHIP_CODES: usize = 4;
/// Clearance from people that makes a cell blocked, metres: the rules' own.
pub const PERSON_CLEARANCE: f64 = groupjoin_social::rules::PERSON_CLEARANCE;

/// What the goal decoder is told about one query.
#[derive(Debug, Clone, Copy)]
pub struct GoalInput<'a> {
    /// The grounded group (at least one person).
    pub members: &'a [Person],
    /// Everyone else.
    pub others: &'a [Person],
    /// Static obstacles.
    pub obstacles: &'a [Obstacle],
    /// The robot's footprint radius, metres.
    pub robot_radius: f64,
    /// The instruction's sentence embedding.
    pub text: &'a [f32],
    /// Whether `members` are a queue in line order, head first. The local line
    /// direction (channels 11 and 12) then runs from each member to the one ahead (the
    /// head's to the one behind) instead of to the nearest fellow member: where a line
    /// doubles back, the tail's nearest fellow stands in the next row, not ahead of it.
    /// In a straight line the two agree at the tail, which is where a joiner goes.
    pub in_line: bool,
}

impl<'a> GoalInput<'a> {
    /// The input of `members` (not a queue in line order: see [`GoalInput::in_line`])
    /// among `others` and `obstacles`, for a robot of `robot_radius` metres.
    pub fn new(
        members: &'a [Person],
        others: &'a [Person],
        obstacles: &'a [Obstacle],
        robot_radius: f64,
        text: &'a [f32],
    ) -> Self {
        Self { members, others, obstacles, robot_radius, text, in_line: false }
    }

    /// The input of a group in its surroundings ([`groupjoin_social::JoinContext`]) and
    /// an instruction embedding; a queue's members are taken in line order, as
    /// [`groupjoin_social::Group`] holds them.
    pub fn from_context(ctx: &'a groupjoin_social::JoinContext, text: &'a [f32]) -> Self {
        Self {
            members: &ctx.group.members,
            others: &ctx.others,
            obstacles: &ctx.obstacles,
            robot_radius: ctx.robot_radius,
            text,
            in_line: ctx.group.topology == groupjoin_social::Topology::Queue,
        }
    }
}

/// Membership index of a person token: member or bystander, with or without a known
/// facing (the additive membership embeddings of the People Encoder).
pub fn membership_index(is_member: bool, has_facing: bool) -> u32 {
    match (is_member, has_facing) {
        (true, true) => MEMBER,
        (false, true) => BYSTANDER,
        (true, false) => MEMBER_UNKNOWN_FACING,
        (false, false) => BYSTANDER_UNKNOWN_FACING,
    }
}

/// The features of one query, ready to batch.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    /// The frame of the map.
    pub frame: MapFrame,
    /// `CHANNELS x size x size`, channel-major.
    pub raster: Vec<f32>,
    /// Person tokens `(x, y, u, v)` in map units, `max_people` of them (zero-padded).
    pub people: Vec<[f32; 4]>,
    /// Membership index per token.
    pub membership: Vec<u32>,
    /// 1 for real tokens, 0 for padding.
    pub mask: Vec<f32>,
    /// `ln(scale)`.
    pub log_scale: f32,
}

impl Features {
    /// Builds the features of `input` on a `size x size` map spanning `[-half, half]^2`
    /// in the group's frame ([`crate::frame::of_group`]), keeping the members and the
    /// `max_people - members` nearest others as tokens. For a model's own view of a query
    /// (a queue in line order in its tail's frame, when the model was trained so), use
    /// [`Features::for_model`] or [`crate::GoalModel::features`].
    pub fn new(input: &GoalInput<'_>, half: f64, size: usize, max_people: usize) -> Self {
        Self::in_frame(input, crate::frame::of_group(input.members, half, size), max_people)
    }

    /// The features of `input` as a model of configuration `cfg` reads them: its map,
    /// tokens and frame (a queue in line order in its tail's frame with
    /// `Config::tail_frame`).
    pub fn for_model(input: &GoalInput<'_>, cfg: &crate::Config) -> Self {
        let window = cfg.tail_window;
        if cfg.tail_frame && input.in_line && window > 0 && input.members.len() > window {
            let (ahead, tail) = input.members.split_at(input.members.len() - window);
            let others: Vec<Person> = input.others.iter().chain(ahead).cloned().collect();
            return Self::for_model(&GoalInput { members: tail, others: &others, ..*input }, cfg);
        }
        let frame = match (cfg.tail_frame && input.in_line, cfg.tail_origin) {
            (true, true) => crate::frame::of_queue_at_tail(input.members, cfg.half, cfg.size),
            (true, false) => crate::frame::of_queue_tail(input.members, cfg.half, cfg.size),
            (false, _) => crate::frame::of_group(input.members, cfg.half, cfg.size),
        };
        Self::in_frame(input, frame, cfg.max_people)
    }

    fn in_frame(input: &GoalInput<'_>, frame: MapFrame, max_people: usize) -> Self {
        let raster = raster(input, &frame);
        let (people, membership, mask) = tokens(input, &frame, max_people);
        Self { frame, raster, people, membership, mask, log_scale: frame.scale.ln() as f32 }
    }

    /// The blocked flag of cell `i` ([`BLOCKED_CHANNEL`]).
    pub fn blocked(&self, i: usize) -> bool {
        self.raster[BLOCKED_CHANNEL * self.frame.len() + i] > 0.5
    }

    /// Whether token `k` is a member of the group (either facing code, not padding).
    pub fn is_member(&self, k: usize) -> bool {
        self.mask[k] > 0.0 && matches!(self.membership[k], MEMBER | MEMBER_UNKNOWN_FACING)
    }
}

/// The raster channels of `input` on `frame` ([`CHANNELS`], channel-major).
fn raster(input: &GoalInput<'_>, frame: &MapFrame) -> Vec<f32> {
    let n = frame.len();
    let mut raster = vec![0.0f32; CHANNELS * n];
    let known: Vec<(Point2, groupjoin_geometry::math::Vector2)> =
        input.members.iter().filter_map(|m| m.facing().map(|f| (m.position, f))).collect();
    let sigma2 = 2.0 * 0.25f64.powi(2);
    // Each member's unit direction to their nearest fellow member (in a line, to the
    // one ahead), in the frame.
    let positions: Vec<Point2> = input.members.iter().map(|m| m.position).collect();
    let fellow: Vec<(f64, f64)> = line_neighbours(&positions, input.in_line)
        .into_iter()
        .map(|nearest| {
            nearest.and_then(|d| d.try_normalize(1e-9)).map_or((0.0, 0.0), |d| {
                let l = facing(-frame.pose.yaw);
                (l.x * d.x - l.y * d.y, l.y * d.x + l.x * d.y)
            })
        })
        .collect();
    let tail = input.members.last().filter(|_| input.in_line).map(|m| m.position);
    let size = frame.size;
    for iy in 0..size {
        for ix in 0..size {
            let p = frame.cell_center(ix, iy);
            let i = iy * size + ix;
            let (mut dm, mut nearest) = (f64::INFINITY, 0);
            for (k, m) in input.members.iter().enumerate() {
                let d = (m.position - p).norm();
                if d < dm {
                    dm = d;
                    nearest = k;
                }
            }
            let member = input.members.get(nearest);
            let db = input.others.iter().map(|o| (o.position - p).norm()).fold(f64::INFINITY, f64::min);
            let dp = dm.min(db);
            let blocked = dp < PERSON_CLEARANCE || input.obstacles.iter().any(|o| o.distance(&p) < input.robot_radius);
            let attention = if known.is_empty() {
                0.0
            } else {
                known.iter().map(|(q, f)| (p - q).try_normalize(1e-9).map_or(0.0, |d| f.dot(&d))).sum::<f64>()
                    / known.len() as f64
            };
            let (fc, fs) = member.and_then(|m| m.yaw).map_or((0.0, 0.0), |y| {
                let l = y - frame.pose.yaw;
                (l.cos(), l.sin())
            });
            let local_attention = member
                .and_then(|m| m.facing().zip((p - m.position).try_normalize(1e-9)))
                .map_or(0.0, |(f, d)| f.dot(&d));
            let (fellow_x, fellow_y) = fellow.get(nearest).copied().unwrap_or_default();
            let local = frame.to_local(&p);
            let to_tail = tail.map_or(1.0, |t| ((t - p).norm() / 3.0).min(1.0));
            let values = [
                (-dm * dm / sigma2).exp(),
                (-db * db / sigma2).exp(),
                (dm / 3.0).min(1.0),
                (dp / 3.0).min(1.0),
                if blocked { 1.0 } else { 0.0 },
                attention,
                fc,
                fs,
                local.x / frame.half,
                local.y / frame.half,
                local_attention,
                fellow_x,
                fellow_y,
                to_tail,
            ];
            for (c, v) in values.into_iter().enumerate() {
                raster[c * n + i] = v as f32;
            }
        }
    }
    raster
}

/// For each of `positions`, the vector to its nearest fellow, or with `in_line` (a queue
/// head first) to the one ahead, the head's to the one behind; `None` for a group of one.
fn line_neighbours(positions: &[Point2], in_line: bool) -> Vec<Option<groupjoin_geometry::math::Vector2>> {
    if !in_line || positions.len() < 2 {
        return nearest_fellows(positions);
    }
    (0..positions.len()).map(|k| Some(positions[if k == 0 { 1 } else { k - 1 }] - positions[k])).collect()
}

/// The person tokens, membership codes and mask: the members, then the nearest others,
/// `max_people` in all (zero-padded).
fn tokens(input: &GoalInput<'_>, frame: &MapFrame, max_people: usize) -> (Vec<[f32; 4]>, Vec<u32>, Vec<f32>) {
    let mut tokens: Vec<(f64, [f32; 4], u32)> = Vec::new();
    let token = |p: &Person, member: bool| {
        let l = frame.to_local(&p.position);
        let (u, v) = p.yaw.map_or((0.0, 0.0), |y| {
            let d = facing(y - frame.pose.yaw);
            (d.x, d.y)
        });
        ([l.x as f32, l.y as f32, u as f32, v as f32], membership_index(member, p.yaw.is_some()))
    };
    for m in input.members {
        let (t, k) = token(m, true);
        tokens.push((-1.0, t, k));
    }
    let mut others: Vec<(f64, &Person)> =
        input.others.iter().map(|o| ((o.position - frame.pose.position()).norm(), o)).collect();
    others.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (d, o) in others {
        let (t, k) = token(o, false);
        tokens.push((d, t, k));
    }
    tokens.truncate(max_people);
    let real = tokens.len();
    let mut people: Vec<[f32; 4]> = tokens.iter().map(|t| t.1).collect();
    let mut membership: Vec<u32> = tokens.iter().map(|t| t.2).collect();
    people.resize(max_people, [0.0; 4]);
    membership.resize(max_people, MEMBER);
    let mask = (0..max_people).map(|i| if i < real { 1.0 } else { 0.0 }).collect();
    (people, membership, mask)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(f: &Features, c: usize, world: Point2) -> f32 {
        let (ix, iy) = f.frame.world_to_cell(&world).expect("on the map");
        f.raster[c * f.frame.len() + iy * f.frame.size + ix]
    }

    /// People at `(x, y, yaw)`, ids in order.
    fn people_at(spots: &[(f64, f64, f64)]) -> Vec<Person> {
        spots.iter().enumerate().map(|(i, &(x, y, yaw))| Person::new(i as u32, Point2::new(x, y), Some(yaw))).collect()
    }

    #[test]
    fn the_local_channels_read_behind_a_tail_and_along_its_line() {
        // A line facing +x, then turning: the tail at (0, -1.6) faces +y towards (0, -0.8).
        let spots = [(2.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, -0.8, 1.57), (0.0, -1.6, 1.57)];
        let members = people_at(&spots);
        let text = vec![0.0f32; 4];
        let input = GoalInput::new(&members, &[], &[], 0.3, &text);
        let f = Features::new(&input, 3.0, 48, 32);
        assert_eq!(f.raster.len(), CHANNELS * f.frame.len());
        // Right behind the tail: its own facing points away from the cell.
        let behind = Point2::new(0.0, -2.3);
        assert!(channel(&f, 10, behind) < -0.95, "{}", channel(&f, 10, behind));
        // Its nearest fellow is straight ahead along +y, whatever the line does further on.
        let ahead = f.frame.to_local(&Point2::new(0.0, -0.6)) - f.frame.to_local(&Point2::new(0.0, -1.6));
        let ahead = ahead / ahead.norm();
        assert!((f64::from(channel(&f, 11, behind)) - ahead.x).abs() < 1e-3);
        assert!((f64::from(channel(&f, 12, behind)) - ahead.y).abs() < 1e-3);
        // Beside the head, which looks away from the line: in front of it.
        assert!(channel(&f, 10, Point2::new(2.7, 0.0)) > 0.95);
    }

    #[test]
    fn in_line_the_direction_at_a_tail_is_to_the_one_ahead() {
        use std::f64::consts::{FRAC_PI_2, PI};
        // A line that doubles back: four along -x from the head at (0, 0), then back
        // along +x 0.6 m to the side, the tail at (-1.4, -0.6) with (-1.4, 0) beside it
        // nearer than the one ahead (-2.1, -0.6).
        let spots = [
            (0.0, 0.0, 0.0),
            (-0.7, 0.0, 0.0),
            (-1.4, 0.0, 0.0),
            (-2.1, 0.0, 0.0),
            (-2.1, -0.6, FRAC_PI_2),
            (-1.4, -0.6, PI),
        ];
        let members = people_at(&spots);
        let text = vec![0.0f32; 4];
        let behind = Point2::new(-1.0, -0.75);
        let along = |in_line: bool| {
            let input = GoalInput { in_line, ..GoalInput::new(&members, &[], &[], 0.3, &text) };
            let f = Features::new(&input, 3.0, 48, 32);
            let d = |a: (f64, f64), b: (f64, f64)| {
                let v = f.frame.to_local(&Point2::new(b.0, b.1)) - f.frame.to_local(&Point2::new(a.0, a.1));
                v / v.norm()
            };
            let got = (f64::from(channel(&f, 11, behind)), f64::from(channel(&f, 12, behind)));
            (got, d((-1.4, -0.6), (-2.1, -0.6)), d((-1.4, -0.6), (-1.4, 0.0)))
        };
        let ((x, y), ahead, _) = along(true);
        assert!((x - ahead.x).abs() < 1e-3 && (y - ahead.y).abs() < 1e-3, "{x} {y} {ahead:?}");
        // Without the order, the nearest fellow: the one in the next row.
        let ((x, y), _, beside) = along(false);
        assert!((x - beside.x).abs() < 1e-3 && (y - beside.y).abs() < 1e-3, "{x} {y} {beside:?}");
    }

    #[test]
    fn in_line_the_tail_channel_measures_from_the_last_member() {
        // The same doubled-back line: the tail (-1.4, -0.6) stands 0.6 m from a member of
        // the first lane, and only the line order says which of the two is the tail.
        use std::f64::consts::{FRAC_PI_2, PI};
        let spots = [(0.0, 0.0, 0.0), (-0.7, 0.0, 0.0), (-1.4, 0.0, 0.0), (-2.1, -0.6, FRAC_PI_2), (-1.4, -0.6, PI)];
        let members = people_at(&spots);
        let text = vec![0.0f32; 4];
        let at = |in_line: bool, x: f64, y: f64| {
            let input = GoalInput { in_line, ..GoalInput::new(&members, &[], &[], 0.3, &text) };
            f64::from(channel(&Features::new(&input, 3.0, 48, 32), 13, Point2::new(x, y)))
        };
        assert!((at(true, -0.6, -0.6) - 0.8 / 3.0).abs() < 0.05, "{}", at(true, -0.6, -0.6));
        // Behind the first lane's member beside it, 1.4 m from the tail.
        assert!((at(true, -1.4, 0.8) - 1.4 / 3.0).abs() < 0.05, "{}", at(true, -1.4, 0.8));
        assert_eq!(at(false, -0.6, -0.6), 1.0, "no line order: no tail");
    }

    #[test]
    fn a_model_with_the_tail_frame_sees_a_queue_in_line_from_its_tail() {
        let spots = [(2.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, -0.8, 1.57), (0.0, -1.6, 1.57)];
        let members = people_at(&spots);
        let text = vec![0.0f32; 4];
        let yaw = |tail_frame: bool, in_line: bool| {
            let cfg = crate::Config { tail_frame, ..crate::Config::default() };
            let input = GoalInput { in_line, ..GoalInput::new(&members, &[], &[], 0.3, &text) };
            Features::for_model(&input, &cfg).frame.pose.yaw
        };
        let group = Features::new(&GoalInput::new(&members, &[], &[], 0.3, &text), 3.0, 48, 32).frame.pose.yaw;
        assert!((yaw(true, true) - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert_eq!(yaw(false, true), group);
        assert_eq!(yaw(true, false), group, "not in line order: no tail to look from");
        // Weights written before the field keep the group's frame.
        let old: crate::Config = serde_json::from_str("{\"channels\": 13}").expect("config");
        assert!(!old.tail_frame && crate::Config::default().tail_frame);
        let origin = |tail_origin: bool| {
            let cfg = crate::Config { tail_origin, ..crate::Config::default() };
            let input = GoalInput { in_line: true, ..GoalInput::new(&members, &[], &[], 0.3, &text) };
            Features::for_model(&input, &cfg).frame.pose.position()
        };
        assert!((origin(true) - Point2::new(0.0, -1.6)).norm() < 1e-9, "{}", origin(true));
        assert!((origin(false) - Point2::new(0.6, -0.48)).norm() < 1e-9, "centroid: {}", origin(false));
        let tail_only: crate::Config = serde_json::from_str("{\"tail_frame\": true}").expect("config");
        assert!(!tail_only.tail_origin && crate::Config::default().tail_origin);
    }

    #[test]
    fn a_tail_window_reads_the_line_ahead_of_it_as_other_people() {
        // A line that doubles back: its first three stand beside the spot behind the tail.
        let pi = std::f64::consts::PI;
        let spots = [
            (0.0, 1.0, 0.0),
            (-0.8, 1.0, 0.0),
            (-1.6, 1.0, 0.0),
            (-1.6, 0.0, pi / 2.0),
            (-0.8, 0.0, pi),
            (0.0, 0.0, pi),
        ];
        let members = people_at(&spots);
        let bystander = people_at(&[(3.0, 3.0, 0.0)]);
        let text = vec![0.0f32; 4];
        let cfg = |tail_window: usize| crate::Config { tail_window, ..crate::Config::default() };
        let line = GoalInput { in_line: true, ..GoalInput::new(&members, &bystander, &[], 0.3, &text) };
        let windowed = Features::for_model(&line, &cfg(3));
        let others: Vec<Person> = bystander.iter().chain(&members[..3]).copied().collect();
        let by_hand = GoalInput { in_line: true, ..GoalInput::new(&members[3..], &others, &[], 0.3, &text) };
        assert_eq!(windowed, Features::for_model(&by_hand, &cfg(0)));
        assert_ne!(windowed, Features::for_model(&line, &cfg(0)));
        // Beside the spot behind the tail, the first three are bystanders now.
        let beside = Point2::new(0.8, 1.0);
        assert!(channel(&windowed, 1, beside) > channel(&windowed, 0, beside));
        // A window as long as the line, or a group not in line order, changes nothing.
        assert_eq!(Features::for_model(&line, &cfg(6)), Features::for_model(&line, &cfg(0)));
        let group = GoalInput::new(&members, &bystander, &[], 0.3, &text);
        assert_eq!(Features::for_model(&group, &cfg(3)), Features::for_model(&group, &cfg(0)));
        let old: crate::Config = serde_json::from_str("{\"tail_frame\": true}").expect("config");
        assert_eq!(old.tail_window, 0, "weights written before the field read the whole line");
    }
}
