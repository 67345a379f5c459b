//! The simulator's guarantees: reproducible, valid scenes with a valid joiner, all three
//! topologies, instructions that name a landmark of the scene.

use groupjoin_geometry::Pose2;
use groupjoin_scene::{LoadedScene, Topology};
use groupjoin_sim::{SimParams, scene_at, write_dataset};

#[test]
fn scenes_are_reproducible_valid_and_joinable() {
    let params = SimParams::default();
    let mut seen = std::collections::HashSet::new();
    for i in 0..120 {
        let a = scene_at(5, i, "t", &params).unwrap();
        assert_eq!(a, scene_at(5, i, "t", &params).unwrap(), "scene {i} is not reproducible");
        a.validate().unwrap();
        let truth = a.truth.as_ref().unwrap();
        seen.insert(truth.topology);
        let j = truth.joiner.unwrap();
        let judge = a.judge().unwrap();
        assert!(judge.judge(&Pose2::new(j.x, j.y, j.yaw)).pose(), "scene {i}: the joiner is not a valid pose");
        let target_landmark = a.landmarks.first().unwrap();
        assert!(a.instruction.contains(&target_landmark.label), "{}: {}", a.instruction, target_landmark.label);
        match truth.topology {
            Topology::Queue => assert_eq!(truth.queue_head, Some(truth.group[0])),
            Topology::Audience => assert!(truth.focal.is_some()),
            Topology::Conversation => {}
        }
    }
    assert_eq!(seen.len(), 3);
    assert_ne!(scene_at(5, 0, "t", &params).unwrap(), scene_at(6, 0, "t", &params).unwrap());
}

#[test]
fn written_scenes_load_back() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), "w_", 5, 3, &SimParams::default()).unwrap();
    for i in 0..5 {
        let loaded = LoadedScene::load(dir.path().join(format!("w_{i:05}.json"))).unwrap();
        assert_eq!(loaded.scene, scene_at(3, i, "w_", &SimParams::default()).unwrap());
    }
}

#[test]
fn bad_parameters_are_errors() {
    let bad = SimParams { topologies: vec![], ..SimParams::default() };
    assert!(scene_at(1, 0, "x", &bad).is_err());
    let bad = SimParams { position_noise: f64::NAN, ..SimParams::default() };
    assert!(scene_at(1, 0, "x", &bad).is_err());
}
