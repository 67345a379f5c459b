//! Ground-plane geometry for groupjoin: the bottom of the pipeline in the paper
//! "Where Should I Join? Robot Group Joining via Language-Guided Goal Prediction"
//! (section "Hypothesis Generation": people are placed on the top-down plane from
//! depth and intrinsics; section "Goal Prediction": the top-down representation and the
//! occupancy map).
//!
//! In the workspace it is the root: every other crate builds on it, and it depends on no
//! other groupjoin crate.
//!
//! - [`math`]: `Real = f64`, point types, and the one place yaw is wrapped
//!   ([`math::normalize_angle`], [`math::angle_diff`]);
//! - [`Pose2`] and [`Person`]: poses and people on the ground plane, and
//!   [`validate_people`], the one check of a list of people that every stage runs;
//! - [`Landmark`]: a labelled region an instruction may name;
//! - [`MapFrame`]: a square raster in a rotated, scaled frame (the goal decoder's map);
//! - [`Camera`]: an OpenCV pinhole on a 6-DoF robot mount, world <-> pixel + depth;
//! - [`place_person`]: a person's ground point from their bounding box and a depth
//!   image, robust to holes and background;
//! - [`Grid`], [`Obstacle`], [`OccupancyGrid`]: metric rasters, obstacle
//!   rasterisation and robot-radius inflation;
//! - [`render`]: a small RGB-D ray caster for tests and simulated scenes;
//! - [`appearance::person_colour`]: a person's clothing colour from a box of an RGB-D
//!   frame (the ranker's offline appearance cue).
//!
//! Conventions are those of `scene-format.md`: world frame right-handed with z up,
//! metres, yaw in radians counter-clockwise from +x in (-pi, pi].
//!
//! ```
//! use groupjoin_geometry::prelude::*;
//!
//! let camera = Camera::try_new(
//!     Intrinsics { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 },
//!     Mount { x: 0.1, z: 1.2, pitch: 0.1, ..Mount::default() },
//! )?;
//! let robot = Pose2::new(1.0, 2.0, 0.5);
//! let p = Point3::new(4.0, 3.5, 1.0);
//! let px = camera.project_world_point(&robot, &p).expect("in front of the camera");
//! let back = camera.unproject_to_world(&robot, px.u, px.v, px.depth);
//! assert!((back - p).norm() < 1e-9);
//!
//! let grid = Grid::try_new(Point2::new(0.0, 0.0), 0.1, 50, 50)?;
//! let table = Obstacle::circle(Point2::new(2.5, 2.5), 0.5)?;
//! let free = OccupancyGrid::inflated(grid, &[table], 0.3);
//! assert!(!free.is_free_at(&Point2::new(2.5, 3.2)));
//! assert!(free.is_free_at(&Point2::new(2.5, 3.4)));
//! # Ok::<(), groupjoin_geometry::GeometryError>(())
//! ```
//!
//! ## Limitations
//! Facing is not estimated from images; a person's yaw comes from the caller (a tracker
//! or keypoint detector) or stays unknown.

pub mod appearance;
pub mod camera;
pub mod depth;
mod error;
pub mod grid;
pub mod landmark;
pub mod map_frame;
pub mod math;
pub mod pose;
pub mod render;

pub use camera::{Camera, Intrinsics, Mount, PixelDepth};
pub use depth::{BBox, DepthImage, Placement, PlacementParams, place_person};
pub use error::{GeometryError, PersonProblem, Result};
pub use grid::{Cell, Grid, Obstacle, OccupancyGrid};
pub use landmark::Landmark;
pub use map_frame::MapFrame;
pub use pose::{Person, PersonId, Pose2, validate_people};

/// The types most users need.
pub mod prelude {
    #[doc(no_inline)]
    pub use crate::camera::{Camera, Intrinsics, Mount};
    #[doc(no_inline)]
    pub use crate::depth::{BBox, DepthImage, PlacementParams, place_person};
    #[doc(no_inline)]
    pub use crate::grid::{Cell, Grid, Obstacle, OccupancyGrid};
    #[doc(no_inline)]
    pub use crate::landmark::Landmark;
    #[doc(no_inline)]
    pub use crate::math::{Point2, Point3, Real, Vector2, angle_diff, normalize_angle};
    pub use crate::pose::{Person, PersonId, Pose2};
}

#[cfg(test)]
mod autotraits {
    fn assert_send_sync<T: Send + Sync>() {}

    #[test]
    fn public_types_are_send_and_sync() {
        assert_send_sync::<crate::Camera>();
        assert_send_sync::<crate::OccupancyGrid>();
        assert_send_sync::<crate::Obstacle>();
        assert_send_sync::<crate::DepthImage>();
        assert_send_sync::<crate::GeometryError>();
    }
}
