//! The group-centred top-down frame of the goal decoder (the paper's section "Goal
//! Prediction": positions normalised by the global scale).
//!
//! Origin at the members' centroid; x along the members' mean facing (a queue and an
//! audience then always look the same way), or towards the first member when the facings
//! cancel out (a closed circle): the canonical group frame,
//! [`groupjoin_social::group::group_pose`]. Lengths are in units of the global scale `s`
//! = the members' mean distance from the centroid, at least [`MIN_SCALE`].
//!
//! A model trained with `Config::tail_frame` turns a queue given in line order
//! ([`of_queue_tail`]) so that x runs from its tail to the one ahead of it instead: where
//! a joiner goes and which way it faces are then the same for a straight, curved,
//! L-shaped or doubled-back line, while the mean facing of a line that turns describes
//! none of its parts. With `Config::tail_origin` as well ([`of_queue_at_tail`]) the
//! origin moves to the tail, so that the joining spot, not only the direction, is the
//! same for every line.

use groupjoin_geometry::Person;
pub use groupjoin_geometry::map_frame::MapFrame;
use groupjoin_social::group::{group_pose, mean_radius};

/// Smallest global scale, metres: a tight pair still gets a map large enough to join.
pub const MIN_SCALE: f64 = 0.8;

/// The map frame of a group (non-empty `members`): `half` map units each side of the
/// centroid, `size` cells per side.
pub fn of_group(members: &[Person], half: f64, size: usize) -> MapFrame {
    let pose = group_pose(members);
    let spread = mean_radius(&members.iter().map(|m| m.position).collect::<Vec<_>>());
    MapFrame { pose, scale: spread.max(MIN_SCALE), half, size }
}

/// The map frame of a queue in line order, head first: [`of_group`]'s origin and scale,
/// x from the tail towards the member ahead of it. A queue of one keeps [`of_group`]'s
/// frame, as does a tail standing on the one ahead.
pub fn of_queue_tail(members: &[Person], half: f64, size: usize) -> MapFrame {
    let mut frame = of_group(members, half, size);
    if let [.., ahead, tail] = members
        && let Some(yaw) = groupjoin_geometry::math::heading_of(&(ahead.position - tail.position))
    {
        frame.pose.yaw = yaw;
    }
    frame
}

/// [`of_queue_tail`] with the origin at the tail: the spot behind it, where a joiner
/// goes, is then at the same place of the map for a line of any shape or length, and the
/// bystanders nearest the tail are the ones the map shows. The scale stays the group's,
/// so the members' tokens keep the range they have in the group's frame.
pub fn of_queue_at_tail(members: &[Person], half: f64, size: usize) -> MapFrame {
    let mut frame = of_queue_tail(members, half, size);
    if let Some(tail) = members.last() {
        (frame.pose.x, frame.pose.y) = (tail.position.x, tail.position.y);
    }
    frame
}

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_geometry::math::Point2;

    #[test]
    fn the_frame_follows_the_group() {
        let members =
            [Person::new(0, Point2::new(2.0, 1.0), Some(1.57)), Person::new(1, Point2::new(2.0, 0.0), Some(1.57))];
        let f = of_group(&members, 3.0, 64);
        assert!((f.pose.yaw - 1.57).abs() < 1e-9);
        assert_eq!(f.scale, MIN_SCALE);
        assert!((f.continuous_to_world(32.0, 32.0) - Point2::new(2.0, 0.5)).norm() < 1e-9);
    }

    #[test]
    fn a_queue_frame_looks_from_the_tail_to_the_one_ahead() {
        // A line facing +x that turns: the tail at (0, -1.6) stands behind (0, -0.8).
        let line = [(2.0, 0.0), (1.0, 0.0), (0.0, 0.0), (0.0, -0.8), (0.0, -1.6)];
        let members: Vec<Person> =
            line.iter().enumerate().map(|(i, &(x, y))| Person::new(i as u32, Point2::new(x, y), Some(0.0))).collect();
        let (tail, group) = (of_queue_tail(&members, 3.0, 48), of_group(&members, 3.0, 48));
        assert!((tail.pose.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "{}", tail.pose.yaw);
        assert!(group.pose.yaw.abs() < 1e-9);
        assert_eq!((tail.pose.x, tail.pose.y, tail.scale), (group.pose.x, group.pose.y, group.scale));
        assert_eq!(of_queue_tail(&members[..1], 3.0, 48), of_group(&members[..1], 3.0, 48));
        let at = of_queue_at_tail(&members, 3.0, 48);
        assert_eq!((at.pose.x, at.pose.y, at.pose.yaw, at.scale), (0.0, -1.6, tail.pose.yaw, group.scale));
        // Behind the tail, along the line's direction there, is the map's -x axis.
        let behind = at.to_local(&Point2::new(0.0, -2.4));
        assert!((behind.x + 0.8 / at.scale).abs() < 1e-9 && behind.y.abs() < 1e-9, "{behind:?}");
    }
}
