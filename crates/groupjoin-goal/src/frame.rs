//! The group-centred top-down frame of the goal decoder (the paper's section "Goal
//! Prediction": positions normalised by the global scale).
//!
//! Origin at the members' centroid; x along the members' mean facing (a queue and an
//! audience then always look the same way), or towards the first member when the facings
//! cancel out (a closed circle): the canonical group frame,
//! [`groupjoin_social::group::group_pose`]. Lengths are in units of the global scale `s`
//! = the members' mean distance from the centroid, at least [`MIN_SCALE`].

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
}
