//! Placing people from rendered depth images with holes and background in their boxes.

use groupjoin_geometry::prelude::*;
use groupjoin_geometry::render::{Cylinder, RenderScene, Wall, cylinder_bbox, render_rgbd};
use groupjoin_geometry::{DepthImage, GeometryError};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn camera(mount: Mount) -> Camera {
    Camera::try_new(Intrinsics { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 }, mount).unwrap()
}

fn person(x: f64, y: f64) -> Cylinder {
    Cylinder { center: Point2::new(x, y), radius: 0.15, base: 0.0, height: 1.7, color: [200, 60, 60] }
}

fn scene(people: Vec<Cylinder>) -> RenderScene {
    RenderScene {
        cylinders: people,
        // A wall 2 m behind the people fills the box around each silhouette.
        walls: vec![Wall { a: Point2::new(8.0, -10.0), b: Point2::new(8.0, 10.0), height: 3.0, color: [90; 3] }],
        floor_color: [120, 110, 100],
        sky_color: [0; 3],
        max_range: 12.0,
    }
}

/// Knocks out `fraction` of the pixels (value 0), as a real sensor does.
fn with_holes(depth: &DepthImage, fraction: f64, seed: u64) -> DepthImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let raw = depth.raw().iter().map(|&v| if rng.random_bool(fraction) { 0 } else { v }).collect();
    DepthImage::try_new(depth.width(), depth.height(), raw, depth.scale()).unwrap()
}

#[test]
fn people_land_within_5cm_despite_holes_and_background() {
    let mounts = [
        Mount { x: 0.1, z: 1.2, ..Mount::default() },
        Mount { x: 0.1, z: 1.4, pitch: 0.15, ..Mount::default() },
        Mount { x: 0.0, y: 0.1, z: 1.0, roll: 0.1, pitch: 0.05, yaw: 0.2 },
    ];
    // Bearings far enough apart that no widened box holds a nearer person (see the
    // occlusion limit in the module docs of `depth`).
    let people = vec![person(3.0, 0.3), person(4.2, -1.0), person(5.5, 2.0)];
    let robot = Pose2::new(0.0, 0.0, 0.0);
    for (m, mount) in mounts.into_iter().enumerate() {
        let cam = camera(mount);
        let frame = render_rgbd(&scene(people.clone()), &cam, &robot, 0.001).unwrap();
        let depth = with_holes(&frame.depth, 0.2, 7 + m as u64);
        for (id, p) in people.iter().enumerate() {
            // A loose box, twice the silhouette's width plus 12 px of margin, so that
            // wall and floor show beside the person even in the sampled torso window.
            let tight =
                cylinder_bbox(&cam, &robot, p, 12.0).unwrap_or_else(|| panic!("mount {m}, person {id} not in view"));
            let half = (tight.u1 - tight.u0) / 2.0;
            let bbox = BBox { u0: (tight.u0 - half).max(0.0), u1: (tight.u1 + half).min(640.0), ..tight };
            let placed = place_person(id as u32, &bbox, &depth, &cam, &robot, &PlacementParams::default())
                .unwrap_or_else(|e| panic!("mount {m}, person {id}: {e}"));
            let err = (placed.position - p.center).norm();
            assert!(err < 0.05, "mount {m}, person {id}: off by {err:.3} m");
            assert!(placed.cluster_pixels < placed.valid_pixels, "the box holds background too");
        }
    }
}

#[test]
fn background_majority_does_not_drag_the_estimate() {
    // A thin person far away in a wide box: most samples in the window are wall.
    let cam = camera(Mount { x: 0.1, z: 1.2, ..Mount::default() });
    let robot = Pose2::identity();
    let p = person(6.0, 0.0);
    let frame = render_rgbd(&scene(vec![p]), &cam, &robot, 0.001).unwrap();
    let tight = cylinder_bbox(&cam, &robot, &p, 0.0).unwrap();
    let w = tight.u1 - tight.u0;
    let wide = BBox { u0: tight.u0 - 1.2 * w, u1: tight.u1 + 1.2 * w, ..tight };
    let placed = place_person(0, &wide, &frame.depth, &cam, &robot, &PlacementParams::default()).unwrap();
    assert!(placed.cluster_pixels * 2 < placed.valid_pixels, "background is the majority");
    assert!((placed.position - p.center).norm() < 0.05);
}

#[test]
fn no_usable_depth_names_the_person() {
    let cam = camera(Mount { z: 1.2, ..Mount::default() });
    let empty = DepthImage::try_new(640, 480, vec![0; 640 * 480], 0.001).unwrap();
    let bbox = BBox { u0: 300.0, v0: 100.0, u1: 340.0, v1: 400.0 };
    let err = place_person(17, &bbox, &empty, &cam, &Pose2::identity(), &PlacementParams::default()).unwrap_err();
    assert!(matches!(err, GeometryError::NoDepth { person: 17, valid: 0, .. }), "{err}");
    assert!(err.to_string().contains("person 17"));

    let outside = BBox { u0: 600.0, v0: 100.0, u1: 700.0, v1: 400.0 };
    let err = place_person(3, &outside, &empty, &cam, &Pose2::identity(), &PlacementParams::default()).unwrap_err();
    assert!(matches!(err, GeometryError::BBoxOutsideImage { person: 3, .. }));

    let small = DepthImage::try_new(320, 240, vec![1000; 320 * 240], 0.001).unwrap();
    let err = place_person(3, &bbox, &small, &cam, &Pose2::identity(), &PlacementParams::default()).unwrap_err();
    assert!(matches!(err, GeometryError::DepthSizeMismatch { .. }));
}
