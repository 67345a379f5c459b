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

#[test]
fn the_broad_generator_keeps_its_splits_apart() {
    use groupjoin_sim::phrasing::{Split, landmarks};
    use groupjoin_sim::{Family, detailed_at};
    for split in [Split::InDistribution, Split::Shifted] {
        let mut families = std::collections::HashSet::new();
        for params in [SimParams::broad(split), SimParams::broad_grounding(split)] {
            for i in 0..60 {
                let sim = detailed_at(9, i, "b", &params).unwrap();
                assert_eq!(sim, detailed_at(9, i, "b", &params).unwrap(), "scene {i} is not reproducible");
                let scene = &sim.scene;
                scene.validate().unwrap();
                let truth = scene.truth.as_ref().unwrap();
                let j = truth.joiner.unwrap();
                assert!(scene.judge().unwrap().judge(&Pose2::new(j.x, j.y, j.yaw)).pose(), "{i}: joiner invalid");
                assert_eq!(sim.family.held_out(), split == Split::Shifted, "{i}: {:?}", sim.family);
                assert_eq!(sim.family.topology(), truth.topology);
                families.insert(sim.family);
                let label = &scene.landmarks[0].label;
                assert!(landmarks(split, truth.topology).iter().any(|k| k.label == label), "{split:?}: {label}");
                assert!((4..=60).contains(&scene.people.len()), "{} people", scene.people.len());
            }
        }
        let expected = Family::ALL.iter().filter(|f| f.held_out() == (split == Split::Shifted)).count();
        assert!(families.len() + 2 >= expected, "{split:?}: only {families:?}");
    }
}

#[test]
fn mixed_labels_come_from_the_other_topologies_pools_of_the_split_and_are_named_as_given() {
    use groupjoin_sim::detailed_at;
    use groupjoin_sim::phrasing::{Split, landmarks};
    let pool_of = |split, label: &str| {
        Topology::ALL.into_iter().filter(|t| landmarks(split, *t).iter().any(|k| k.label == label)).collect::<Vec<_>>()
    };
    for split in [Split::InDistribution, Split::Shifted] {
        let plain = SimParams::broad_grounding(split);
        // Zero draws nothing: the scenes of a seed stay as they were.
        assert_eq!(
            detailed_at(4, 0, "m", &plain.clone().with_variation(|v| v.mixed_labels = 0.0)).unwrap(),
            detailed_at(4, 0, "m", &plain).unwrap()
        );
        let own = detailed_at(4, 1, "m", &plain).unwrap();
        assert!(own.groups.iter().all(|g| !groupjoin_sim::phrasing::label_is_mixed(g.topology, g.kind.label)));
        let mixed = plain.with_variation(|v| v.mixed_labels = 1.0);
        let (mut named, mut groups) = (0, 0);
        for i in 0..40 {
            let sim = detailed_at(4, i, "m", &mixed).unwrap();
            for g in &sim.groups {
                let pools = pool_of(split, g.kind.label);
                assert!(!pools.is_empty(), "{split:?}: {} is not a label of the split", g.kind.label);
                assert!(
                    !pools.contains(&g.topology),
                    "{split:?}: a {:?} got its own pool's {}",
                    g.topology,
                    g.kind.label
                );
                assert!(groupjoin_sim::phrasing::label_is_mixed(g.topology, g.kind.label), "{}", g.kind.label);
                groups += 1;
            }
            let target = &sim.scene.landmarks[0].label;
            named += usize::from(sim.scene.instruction.to_lowercase().contains(target.as_str()));
        }
        assert!(groups >= 80, "{groups} groups");
        // Landmark cues still name the target's landmark by its (mixed) label.
        assert!(named >= 5, "{split:?}: only {named} of 40 instructions name the target's landmark");
    }
}

#[test]
fn broad_scenes_have_crowds_unknown_facings_and_close_bystanders() {
    use groupjoin_sim::phrasing::Split;
    let params = SimParams::broad_grounding(Split::InDistribution);
    let scenes: Vec<_> = (0..150).map(|i| scene_at(4, i, "c", &params).unwrap()).collect();
    assert!(scenes.iter().any(|s| s.people.len() > 32), "no crowd");
    assert!(scenes.iter().any(|s| s.people.iter().any(|p| p.yaw.is_none())), "no unknown facing");
    // Someone outside the target within a metre of a member, in a fair share of scenes.
    let close = scenes
        .iter()
        .filter(|s| {
            let group = &s.truth.as_ref().unwrap().group;
            let pos = |p: &groupjoin_scene::PersonSpec| p.position().unwrap();
            let (members, others): (Vec<_>, Vec<_>) = s.people.iter().partition(|p| group.contains(&p.id));
            others.iter().any(|o| members.iter().any(|m| (pos(o) - pos(m)).norm() < 1.0))
        })
        .count();
    assert!(close >= 20, "{close} of 150 scenes with a close bystander");
}
