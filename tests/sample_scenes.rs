//! The sample scenes in `examples/scenes/` are generated here from known truth, and this
//! test checks that the committed files are exactly what the generator makes and that
//! the pipeline's placement recovers the truth from them.
//!
//! Regenerate after a deliberate change with
//! `GROUPJOIN_BLESS=1 cargo test --release --test sample_scenes`.

use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};

use groupjoin::geometry::math::Point2;
use groupjoin::geometry::render::{Cylinder, RenderScene, Wall, cylinder_bbox, render_rgbd};
use groupjoin::geometry::{Camera, Intrinsics, Mount, PlacementParams, Pose2};
use groupjoin::scene::{
    CameraSpec, LandmarkSpec, LoadedScene, ObstacleSpec, PersonSpec, RobotSpec, SCENE_SCHEMA, Scene, Topology, Truth,
};
use image::{ImageBuffer, Luma, RgbImage};

struct Sample {
    scene: Scene,
    rgb: RgbImage,
    depth: ImageBuffer<Luma<u16>, Vec<u16>>,
    truth_positions: Vec<(u32, Point2)>,
}

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes")
}

/// A queue of four at a coffee stall seen by a robot's RGB-D camera, with one bystander.
/// The queue runs across the view so that nobody hides anybody.
fn queue_coffee_rgbd() -> Sample {
    let name = "queue_coffee_rgbd";
    let intrinsics = Intrinsics { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 };
    let mount = Mount { x: 0.1, y: 0.0, z: 1.2, roll: 0.0, pitch: 0.08, yaw: 0.0 };
    let camera = Camera::try_new(intrinsics, mount).unwrap();
    let robot = Pose2::new(0.0, 0.0, 0.0);
    // (id, x, y, yaw as the file states it, colour); the head (id 0) is nearest the stall.
    type Row = (u32, f64, f64, Option<f64>, [u8; 3]);
    let people: [Row; 5] = [
        (0, 4.50, 1.50, Some(FRAC_PI_2), [200, 70, 60]),
        (1, 4.55, 0.72, Some(FRAC_PI_2 + 0.1), [60, 120, 200]),
        (2, 4.45, -0.10, None, [70, 170, 90]),
        (3, 4.60, -0.92, Some(FRAC_PI_2 - 0.15), [210, 170, 50]),
        (4, 2.60, -1.20, Some(-2.0), [150, 80, 170]),
    ];
    let stall = [[4.0, 2.3], [5.2, 2.3], [5.2, 2.9], [4.0, 2.9]];
    let cylinders: Vec<Cylinder> = people
        .iter()
        .map(|&(_, x, y, _, color)| Cylinder { center: Point2::new(x, y), radius: 0.15, base: 0.0, height: 1.7, color })
        .collect();
    let render = RenderScene {
        cylinders: cylinders.clone(),
        walls: vec![
            Wall { a: Point2::new(4.0, 2.3), b: Point2::new(5.2, 2.3), height: 1.1, color: [120, 80, 40] },
            Wall { a: Point2::new(9.0, -8.0), b: Point2::new(9.0, 8.0), height: 3.0, color: [180, 180, 175] },
        ],
        floor_color: [110, 105, 100],
        sky_color: [0, 0, 0],
        max_range: 10.0,
    };
    let depth_scale = 0.001;
    let frame = render_rgbd(&render, &camera, &robot, depth_scale).unwrap();
    let specs = people
        .iter()
        .zip(&cylinders)
        .map(|(&(id, _, _, yaw, _), c)| {
            let b = cylinder_bbox(&camera, &robot, c, 4.0).expect("every sample person is in view");
            PersonSpec { id, x: None, y: None, yaw, bbox: Some([b.u0, b.v0, b.u1, b.v1]), path: Vec::new() }
        })
        .collect();
    let mut scene = Scene::new(
        name,
        "Join the queue at the coffee stall",
        RobotSpec { x: robot.x, y: robot.y, yaw: robot.yaw, radius: 0.3 },
        specs,
    );
    scene.schema = SCENE_SCHEMA.to_owned();
    scene.obstacles = vec![ObstacleSpec::Polygon(stall.to_vec())];
    scene.landmarks = vec![LandmarkSpec { label: "coffee stall".into(), polygon: stall.to_vec() }];
    scene.camera = Some(CameraSpec {
        width: intrinsics.width,
        height: intrinsics.height,
        fx: intrinsics.fx,
        fy: intrinsics.fy,
        cx: intrinsics.cx,
        cy: intrinsics.cy,
        mount,
    });
    scene.rgb = Some(format!("{name}.rgb.png"));
    scene.depth = Some(format!("{name}.depth.png"));
    scene.depth_scale = Some(depth_scale);
    scene.truth = Some(Truth {
        group: vec![0, 1, 2, 3],
        topology: Topology::Queue,
        queue_head: Some(0),
        focal: None,
        joiner: None,
    });
    let (w, h) = (intrinsics.width, intrinsics.height);
    let rgb = RgbImage::from_fn(w, h, |u, v| image::Rgb(frame.rgb[(v * w + u) as usize]));
    let depth = ImageBuffer::from_raw(w, h, frame.depth.raw().to_vec()).unwrap();
    let truth_positions = people.iter().map(|&(id, x, y, ..)| (id, Point2::new(x, y))).collect();
    Sample { scene, rgb, depth, truth_positions }
}

#[test]
fn committed_sample_matches_the_generator_and_places_people() {
    let sample = queue_coffee_rgbd();
    let dir = scenes_dir();
    let json_path = dir.join(format!("{}.json", sample.scene.name));
    if std::env::var_os("GROUPJOIN_BLESS").is_some() {
        std::fs::create_dir_all(&dir).unwrap();
        let text = serde_json::to_string_pretty(&sample.scene).unwrap() + "\n";
        std::fs::write(&json_path, text).unwrap();
        sample.rgb.save(dir.join(sample.scene.rgb.as_ref().unwrap())).unwrap();
        sample.depth.save(dir.join(sample.scene.depth.as_ref().unwrap())).unwrap();
    }
    let loaded = LoadedScene::load(&json_path).expect("the committed sample loads");
    assert_eq!(loaded.scene, sample.scene, "the committed JSON is stale: regenerate (see the module docs)");
    assert_eq!(loaded.rgb.as_ref().unwrap(), &sample.rgb, "the committed RGB is stale");
    assert_eq!(loaded.depth.as_ref().unwrap().raw(), sample.depth.as_raw().as_slice(), "the committed depth is stale");

    let placed = loaded.place_people(&PlacementParams::default()).unwrap();
    for (p, (id, truth)) in placed.iter().zip(&sample.truth_positions) {
        assert_eq!(p.person.id, *id);
        let err = (p.person.position - truth).norm();
        assert!(err < 0.05, "person {id} placed {err:.3} m from the truth");
    }
}
