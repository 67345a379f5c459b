//! The online rule, `JoinSession` and closed-loop trials on the sample scenes: the
//! update rule's cases, a static and a dynamic queue driven to the end, and a soak of a
//! session over a noisy stream.

use groupjoin::geometry::Pose2;
use groupjoin::navigation::{Strategy, TrialConfig, run_trial, soak};
use groupjoin::scene::{LoadedScene, PersonSpec, Scene, Trajectory, Waypoint};
use groupjoin::{OnlineRule, Pipeline, SessionConfig, SwitchReason};
use groupjoin_eval::navigation::score_trial;

fn pipeline() -> Pipeline {
    Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap()
}

fn sample(name: &str) -> Scene {
    LoadedScene::load(format!("{}/examples/scenes/{name}.json", env!("CARGO_MANIFEST_DIR"))).unwrap().scene
}

fn pose(x: f64, y: f64) -> Pose2 {
    Pose2::new(x, y, 0.0)
}

#[test]
fn the_online_rule_keeps_drifts_and_waits_three_frames_for_a_new_membership() {
    let mut rule = OnlineRule::new(&SessionConfig::default());
    let first = rule.update(0.0, &[2, 1], &[pose(1.0, 0.0)], false).unwrap();
    assert_eq!(first.reason, SwitchReason::Initial);
    assert_eq!(rule.membership(), &[1, 2]);
    // Same members: kept while within 0.4 m of any of the top 5.
    let near_fifth = [pose(5.0, 5.0), pose(6.0, 5.0), pose(7.0, 5.0), pose(8.0, 5.0), pose(1.3, 0.0)];
    assert!(rule.update(0.5, &[1, 2], &near_fifth, false).is_none());
    let near_sixth = [pose(5.0, 5.0), pose(6.0, 5.0), pose(7.0, 5.0), pose(8.0, 5.0), pose(9.0, 5.0), pose(1.0, 0.0)];
    assert!(rule.update(0.8, &[1, 2], &near_sixth, true).is_none(), "still good by energy: kept");
    let drift = rule.update(1.0, &[1, 2], &near_sixth, false).unwrap();
    assert_eq!((drift.reason, drift.goal), (SwitchReason::Drift, pose(5.0, 5.0)));
    // A new membership: two frames are not enough, an interruption starts the count over.
    assert!(rule.update(1.5, &[1, 2, 3], &[pose(0.0, 0.0)], false).is_none());
    assert!(rule.update(2.0, &[1, 2, 3], &[pose(0.0, 0.0)], false).is_none());
    assert!(rule.update(2.5, &[1, 2, 4], &[pose(0.0, 0.0)], false).is_none());
    assert!(rule.update(3.0, &[1, 2, 3], &[pose(0.0, 0.0)], false).is_none());
    assert!(rule.update(3.5, &[3, 2, 1], &[pose(0.0, 0.0)], false).is_none());
    let adopted = rule.update(4.0, &[1, 2, 3], &[pose(0.2, 0.0)], false).unwrap();
    assert_eq!((adopted.reason, rule.membership()), (SwitchReason::Membership, &[1, 2, 3][..]));
    // A frame with no poses changes nothing.
    assert!(rule.update(4.5, &[7, 8], &[], false).is_none());
    assert_eq!(rule.goal(), Some(pose(0.2, 0.0)));
}

#[test]
fn a_static_queue_is_joined_and_the_trajectory_follows_the_contract() {
    let p = pipeline();
    let scene = sample("queue_coffee");
    let record = run_trial(&p, &scene, &[], &TrialConfig::default()).unwrap();
    let t = &record.trajectory;
    assert!(t.stopped, "{:?}", t.final_pose);
    assert_eq!(t.goal_updates[0].reason, "initial");
    assert_eq!(t.states.len(), record.people.len());
    assert!(t.states.windows(2).all(|w| (w[1].t - w[0].t - 0.1).abs() < 1e-6), "one state per 0.1 s step");
    let outcome = score_trial(&scene, t, &record.people).unwrap();
    assert!(outcome.success && !outcome.collision, "{outcome:?}");
    let line = t.to_json_line();
    assert!(line.contains("\"final\":"));
    let back = Trajectory::from_json(std::path::Path::new("t.jsonl"), &line).unwrap();
    assert_eq!(&back, t);
}

/// The coffee queue with a newcomer walking to its tail while the robot approaches.
fn dynamic_queue() -> Scene {
    let mut scene = sample("queue_coffee");
    scene.name = "queue_coffee_dynamic".into();
    scene.robot.x = -3.0;
    scene.robot.y = -3.5;
    scene.people.push(PersonSpec {
        id: 9,
        x: Some(0.4),
        y: Some(-2.6),
        yaw: Some(1.3),
        bbox: None,
        path: vec![Waypoint { t: 0.5, x: 0.4, y: -2.6, yaw: 1.3 }, Waypoint { t: 4.0, x: 1.4, y: 0.62, yaw: 0.0 }],
    });
    let mut end = scene.truth.clone().unwrap();
    end.group.push(9);
    scene.truth_final = Some(end);
    scene.validate().unwrap();
    scene
}

#[test]
fn a_dynamic_queue_needs_the_online_rule() {
    let p = pipeline();
    let scene = dynamic_queue();
    let online = run_trial(&p, &scene, &[], &TrialConfig::default()).unwrap();
    let reasons: Vec<&str> = online.trajectory.goal_updates.iter().map(|g| g.reason.as_str()).collect();
    assert!(reasons.contains(&"membership"), "{reasons:?}");
    assert!(online.trajectory.group.contains(&9));
    let outcome = score_trial(&scene, &online.trajectory, &online.people).unwrap();
    assert!(outcome.success && !outcome.collision, "{outcome:?}");
    let fixed = TrialConfig { strategy: Strategy::FixedGoal, ..TrialConfig::default() };
    let fixed = run_trial(&p, &scene, &[], &fixed).unwrap();
    assert_eq!(fixed.trajectory.goal_updates.len(), 1);
    let outcome = score_trial(&scene, &fixed.trajectory, &fixed.people).unwrap();
    assert!(!outcome.success, "the first goal is where the newcomer now stands: {outcome:?}");
}

#[test]
fn a_session_survives_a_noisy_changing_stream() {
    let p = pipeline();
    let scene = sample("two_groups");
    let report = soak(&p, &scene, 150, 3).unwrap();
    assert_eq!(report.frames, 150);
    assert_eq!(report.bad_commands, 0);
    assert!(report.switches >= 1);
    assert!(report.max_tracked <= scene.people.len() + 8, "{report:?}");
    assert!(report.failed < 15, "{report:?}");
}
