//! The facade: `Pipeline` on the sample scenes, shared across threads, the oracle-group
//! entry point, and the errors a caller can cause.

use std::sync::Arc;

use groupjoin::geometry::math::Point2;
use groupjoin::geometry::{BBox, Person, Pose2};
use groupjoin::prelude::*;

fn pipeline() -> Pipeline {
    Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap()
}

fn load(name: &str) -> (Observation, String) {
    Observation::load(format!("{}/examples/scenes/{name}.json", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn pipeline_is_shareable_and_deterministic_across_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Pipeline>();
    let p = Arc::new(pipeline());
    let (obs, text) = load("two_groups");
    let here = p.join_goal(&obs, &text).unwrap();
    let there = {
        let (p, obs, text) = (Arc::clone(&p), obs.clone(), text.clone());
        std::thread::spawn(move || p.join_goal(&obs, &text).unwrap()).join().unwrap()
    };
    assert_eq!(here.group, there.group);
    assert_eq!(here.modes, there.modes);
    assert_eq!(here.samples, there.samples, "sampling is seeded");
    assert_eq!(here.samples.len(), JoinOptions::default().samples);
    assert_eq!(here.topology, Some(Topology::Conversation));
    let mut group = here.group.clone();
    group.sort_unstable();
    assert_eq!(group, vec![4, 5, 6], "the instruction picks the conversation, not the nearer queue");
}

#[test]
fn the_instruction_decides_which_group() {
    let p = pipeline();
    let (obs, _) = load("two_groups");
    let queue = p.join_goal(&obs, "Join the queue at the ticket booth.").unwrap();
    let mut group = queue.group.clone();
    group.sort_unstable();
    assert_eq!(group, vec![0, 1, 2, 3]);
    assert_eq!(queue.topology, Some(Topology::Queue));
}

#[test]
fn join_group_uses_the_given_members() {
    let p = pipeline();
    let (obs, text) = load("queue_coffee");
    let goal = p
        .join_group(&obs, &text, &[0, 1, 2, 3, 4], &JoinOptions { modes: 3, samples: 0, ..JoinOptions::default() })
        .unwrap();
    assert_eq!(goal.group, vec![0, 1, 2, 3, 4]);
    assert!(goal.hypotheses.is_empty() && goal.topology.is_none());
    // Of the three modes asked for, those above the decoder's energy cut-off (beside the
    // line, cutting in) are not returned.
    assert!((1..3).contains(&goal.modes.len()), "{:?}", goal.modes);
    assert!(goal.modes.iter().all(|m| m.energy <= groupjoin::goal::ENERGY_CUTOFF));
    let best = goal.best().unwrap().pose;
    // The tail of the queue is at x = 2.2: joining means standing behind it.
    assert!(best.x < 2.2 && (best.y - 0.6).abs() < 0.6, "{best:?}");
    let r = goal.to_result("queue_coffee");
    assert_eq!(r.poses.len(), goal.modes.len(), "no samples: the modes are the poses");
}

#[test]
fn every_returned_pose_carries_its_check_and_none_lies_above_the_cut_off() {
    let p = pipeline();
    for name in ["queue_coffee", "conversation_fountain", "audience_stage", "two_groups"] {
        let (obs, text) = load(name);
        let goal = p.join_goal(&obs, &text).unwrap();
        assert!(goal.found(), "{name}");
        let best = goal.best().unwrap();
        assert_eq!(best.check, PoseCheck::Valid, "{name}: the lowest mode is valid by the rules it was filtered by");
        for pose in goal.modes.iter().chain(&goal.samples) {
            assert_ne!(pose.check, PoseCheck::Unchecked, "{name}: the topology is known, so every pose is checked");
            let cell = goal.map.frame().world_to_cell(&pose.pose.position()).unwrap();
            let raw = goal.map.raw_energies()[cell.1 * goal.map.frame().size + cell.0];
            assert!(raw <= groupjoin::goal::ENERGY_CUTOFF + 0.05, "{name}: a pose at decoder energy {raw}");
        }
    }
    // The oracle entry point checks only against a topology it is told.
    let (obs, text) = load("queue_coffee");
    let told = JoinOptions { topology: Some(Topology::Queue), ..JoinOptions::default() };
    let checked = p.join_group(&obs, &text, &[0, 1, 2, 3, 4], &told).unwrap();
    assert!(checked.modes.iter().all(|m| m.check != PoseCheck::Unchecked));
    assert_eq!(checked.topology, Some(Topology::Queue));
    let unchecked = p.join_group(&obs, &text, &[0, 1, 2, 3, 4], &JoinOptions::default()).unwrap();
    assert!(unchecked.modes.iter().all(|m| m.check == PoseCheck::Unchecked));
}

#[test]
fn rgbd_observations_are_placed_from_depth() {
    let p = pipeline();
    let (obs, text) = load("queue_coffee_rgbd");
    assert!(obs.rgbd.is_some() && obs.people.iter().all(|d| matches!(d, Detection::Boxed { .. })));
    let goal = p.join_goal(&obs, &text).unwrap();
    assert!(goal.timing.project > 0.0);
    let mut group = goal.group.clone();
    group.sort_unstable();
    assert_eq!(group, vec![0, 1, 2, 3]);
}

#[test]
fn caller_errors_are_reported_not_panicked() {
    let p = pipeline();
    let (obs, text) = load("queue_coffee");
    let err = |r: Result<JoinGoal, JoinError>| r.unwrap_err().to_string();
    assert_eq!(err(p.join_goal(&obs, "  ")), "observation: instruction: is blank");
    let alone = Observation::top_down(Pose2::identity(), vec![Person::new(1, Point2::new(2.0, 0.0), None)]);
    assert!(err(p.join_goal(&alone, &text)).contains("a group needs two"));
    assert!(err(p.join_group(&obs, &text, &[42], &JoinOptions::default())).contains("42"));
    let twice = Observation::top_down(
        Pose2::identity(),
        vec![Person::new(1, Point2::new(2.0, 0.0), None), Person::new(1, Point2::new(3.0, 0.0), None)],
    );
    assert_eq!(err(p.join_goal(&twice, &text)), "observation: people[1]: the id is also used by people[0]");
    let nan = Observation::top_down(
        Pose2::identity(),
        vec![Person::new(1, Point2::new(f64::NAN, 0.0), None), Person::new(2, Point2::new(3.0, 0.0), None)],
    );
    assert_eq!(err(p.join_goal(&nan, &text)), "observation: people[0]: position is not a finite number");
    let mut boxed = obs.clone();
    boxed.people.push(Detection::Boxed { id: 99, bbox: BBox::from_array([0.0, 0.0, 10.0, 10.0]), yaw: None });
    assert!(err(p.join_goal(&boxed, &text)).contains("no RGB-D frame"));
    // A colour image that is not the depth image's size would leave every colour unread.
    let (mut framed, framed_text) = load("queue_coffee_rgbd");
    assert!(p.join_goal(&framed, &framed_text).is_ok());
    framed.rgbd.as_mut().and_then(|f| f.rgb.as_mut()).expect("the sample has a colour image").pop();
    assert_eq!(
        err(p.join_goal(&framed, &framed_text)),
        "observation: rgbd.rgb: has 307199 pixels; the depth image has 307200"
    );
    assert_eq!(
        err(p.join_goal(&obs.clone().with_robot_radius(-1.0), &text)),
        "observation: robot_radius: -1 is not a positive number of metres"
    );
    let missing = Pipeline::from_dir("/nonexistent").unwrap_err().to_string();
    assert!(missing.contains("text encoder") && missing.contains("/nonexistent"), "{missing}");
}
