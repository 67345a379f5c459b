//! The exact free-space check of returned poses. The decoder's free-space mask is a
//! raster (0.1 to 0.2 m cells), coarser than the rules: a mode refined to sub-cell
//! precision, or a sample placed anywhere in its cell, can graze an obstacle or stand
//! too close to a person. Every pose handed to a caller passes this check against the
//! obstacle shapes themselves (parry2d distances, the robot's radius) and every person's
//! clearance; one that fails is moved to the nearest free cell centre of the map or
//! dropped, never returned as it is.

use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Obstacle, Pose2};
use groupjoin_social::rules::is_clear;

use crate::{EnergyMap, GoalInput, ScoredPose};

/// How far a pose may be moved to reach free space, metres; farther, it is dropped.
pub const MAX_SHIFT: f64 = 0.5;

/// What a returned pose must keep clear of.
#[derive(Debug, Clone)]
pub struct Clearance<'a> {
    obstacles: &'a [Obstacle],
    people: Vec<Point2>,
    robot_radius: f64,
}

impl<'a> Clearance<'a> {
    /// The obstacles at the robot's radius, and everyone (members and others) at
    /// [`PERSON_CLEARANCE`](groupjoin_social::rules::PERSON_CLEARANCE), of a query.
    pub fn of(input: &GoalInput<'a>) -> Self {
        let people = input.members.iter().chain(input.others).map(|p| p.position).collect();
        Self { obstacles: input.obstacles, people, robot_radius: input.robot_radius }
    }

    /// The same for a group in its surroundings (an oracle that knows the truth).
    pub fn of_context(ctx: &'a groupjoin_social::JoinContext) -> Self {
        let people = ctx.group.members.iter().chain(&ctx.others).map(|p| p.position).collect();
        Self { obstacles: &ctx.obstacles, people, robot_radius: ctx.robot_radius }
    }

    /// Whether a robot centred at `p` touches no obstacle and keeps its distance from
    /// everyone.
    pub fn is_free(&self, p: &Point2) -> bool {
        is_clear(p, self.obstacles, self.robot_radius, self.people.iter().copied())
    }

    /// The pose, or the nearest free cell centre of `map` within [`MAX_SHIFT`] (with that
    /// cell's heading and energy), or `None`.
    pub fn fix(&self, map: &EnergyMap, pose: &ScoredPose) -> Option<ScoredPose> {
        let p = pose.pose.position();
        if self.is_free(&p) {
            return Some(*pose);
        }
        let frame = map.frame();
        let (cx, cy) = frame.world_to_continuous(&p);
        let reach = (MAX_SHIFT / frame.cell_metres()).ceil() as i64 + 1;
        let mut best: Option<(f64, usize, Point2)> = None;
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                let (ix, iy) = (cx.floor() as i64 + dx, cy.floor() as i64 + dy);
                if ix < 0 || iy < 0 || ix >= frame.size as i64 || iy >= frame.size as i64 {
                    continue;
                }
                let (ix, iy) = (ix as usize, iy as usize);
                let i = iy * frame.size + ix;
                let c = frame.cell_center(ix, iy);
                let d = (c - p).norm();
                if d <= MAX_SHIFT && map.is_candidate(i) && self.is_free(&c) && best.is_none_or(|b| d < b.0) {
                    best = Some((d, i, c));
                }
            }
        }
        best.map(|(_, i, c)| ScoredPose::new(Pose2::new(c.x, c.y, map.heading(i)), map.energies()[i]))
    }

    /// Modes that pass: each one fixed or dropped ([`Clearance::fix`]).
    pub fn modes(&self, map: &EnergyMap, modes: Vec<ScoredPose>) -> Vec<ScoredPose> {
        modes.iter().filter_map(|m| self.fix(map, m)).collect()
    }

    /// Samples that pass, as many as given: each one fixed, or replaced by the first of
    /// `fallback` (the checked modes) when it cannot be; fewer only when there is no
    /// fallback either.
    pub fn samples(&self, map: &EnergyMap, samples: Vec<ScoredPose>, fallback: &[ScoredPose]) -> Vec<ScoredPose> {
        samples.iter().filter_map(|s| self.fix(map, s).or_else(|| fallback.first().copied())).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_geometry::MapFrame;
    use groupjoin_geometry::Person;
    use groupjoin_social::rules::PERSON_CLEARANCE;

    /// A 64 x 64 map of 0.1 m cells around the origin, every cell free, the energy lowest
    /// at `low` and below the cut-off within 2 m of it.
    fn map_low_at(low: Point2) -> EnergyMap {
        let frame = MapFrame { pose: Pose2::identity(), scale: 1.0, half: 3.2, size: 64 };
        let n = frame.len();
        let energy = (0..n).map(|i| (frame.cell_center(i % 64, i / 64) - low).norm() as f32 - 2.0).collect();
        EnergyMap::new(frame, energy, vec![1.0; n], vec![0.0; n], vec![true; n], 0.05)
    }

    fn check(obstacles: &[Obstacle], people: &[Person], pose: Point2) -> Option<ScoredPose> {
        let input = GoalInput::new(people, &[], obstacles, 0.3, &[]);
        let clearance = Clearance::of(&input);
        let map = map_low_at(pose);
        clearance.fix(&map, &ScoredPose::new(Pose2::new(pose.x, pose.y, 0.0), -1.0))
    }

    #[test]
    fn a_pose_grazing_a_circle_by_a_centimetre_is_moved_clear() {
        // The independent scene's case: a 0.155 m circle, a 0.3 m robot, a pose 0.445 m
        // from the centre, 1 cm inside.
        let circle = [Obstacle::circle(Point2::new(0.0, 0.0), 0.155).expect("circle")];
        let p = Point2::new(0.445, 0.0);
        let fixed = check(&circle, &[], p).expect("a free cell nearby");
        let d = fixed.pose.position().coords.norm();
        assert!(d >= 0.455, "still {d} m from the centre");
        assert!((fixed.pose.position() - p).norm() <= MAX_SHIFT);
        let clear = Point2::new(0.46, 0.0);
        assert_eq!(check(&circle, &[], clear).map(|s| s.pose.position()), Some(clear), "a clear pose is kept as is");
    }

    #[test]
    fn polygons_and_people_at_sub_cell_distances() {
        let square = [Obstacle::polygon(vec![
            Point2::new(-0.5, -0.5),
            Point2::new(0.5, -0.5),
            Point2::new(0.5, 0.5),
            Point2::new(-0.5, 0.5),
        ])
        .expect("square")];
        // 0.297 m from the square's edge: 3 mm too close.
        let fixed = check(&square, &[], Point2::new(0.797, 0.1)).expect("moved");
        assert!(square[0].distance(&fixed.pose.position()) >= 0.3);
        let person = [Person::new(0, Point2::new(2.0, 2.0), None)];
        let fixed = check(&[], &person, Point2::new(2.395, 2.0)).expect("moved");
        assert!((fixed.pose.position() - person[0].position).norm() >= PERSON_CLEARANCE);
        // Inside a large obstacle nothing free is within reach: dropped.
        let big = [Obstacle::circle(Point2::new(0.0, 0.0), 1.5).expect("circle")];
        assert!(check(&big, &[], Point2::new(0.1, 0.0)).is_none());
    }

    #[test]
    fn a_free_cell_above_the_energy_cut_off_is_no_place_to_move_to() {
        // Every cell free and clear, but the decoder predicts them all invalid.
        let frame = MapFrame { pose: Pose2::identity(), scale: 1.0, half: 3.2, size: 64 };
        let n = frame.len();
        let map = EnergyMap::new(frame, vec![0.5; n], vec![1.0; n], vec![0.0; n], vec![true; n], 0.05);
        assert!(map.modes(5).is_empty() && map.sample(3, &mut rand::rng()).is_empty());
        let person = [Person::new(0, Point2::new(0.0, 0.0), None)];
        let input = GoalInput::new(&person, &[], &[], 0.3, &[]);
        let moved = Clearance::of(&input).fix(&map, &ScoredPose::new(Pose2::new(0.3, 0.0, 0.0), 0.5));
        assert!(moved.is_none(), "{moved:?}");
    }
}
