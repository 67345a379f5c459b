//! Every validity rule of `metrics.md` at its edges, table-driven, through the scene
//! format's one conversion of truth into rules (`Scene::judge`).

use std::f64::consts::PI;

use groupjoin_geometry::Pose2;
use groupjoin_scene::Scene;
use groupjoin_social::{Judge, Rule};
use serde_json::{Value, json};

fn scene(people: Value, truth: Value, obstacles: Value) -> Scene {
    serde_json::from_value(json!({
        "schema": "groupjoin.scene/1", "name": "rules", "instruction": "join",
        "robot": {"x": 0.0, "y": -6.0, "yaw": 0.0, "radius": 0.3},
        "people": people, "obstacles": obstacles, "truth": truth
    }))
    .unwrap()
}

/// Queue along x: head (0, 0), then (-0.8, 0), tail (-1.6, 0); the queue faces +x.
/// Person 9 is a bystander at (-2.4, 1.2).
fn queue(obstacles: Value) -> Judge {
    let people = json!([
        {"id": 0, "x": 0.0, "y": 0.0, "yaw": 0.0}, {"id": 1, "x": -0.8, "y": 0.0, "yaw": 0.0},
        {"id": 2, "x": -1.6, "y": 0.0, "yaw": 0.0}, {"id": 9, "x": -2.4, "y": 1.2, "yaw": 0.0}]);
    let truth = json!({"group": [0, 1, 2], "topology": "queue", "queue_head": 0});
    scene(people, truth, obstacles).judge().unwrap()
}

/// Conversation of four on the unit circle at 0, 90, 180, 270 degrees: c = 0, R = 1.
fn conversation() -> Judge {
    let people: Vec<Value> = (0..4)
        .map(|i| {
            let a = i as f64 * PI / 2.0;
            json!({"id": i, "x": a.cos(), "y": a.sin(), "yaw": a + PI})
        })
        .collect();
    let truth = json!({"group": [0, 1, 2, 3], "topology": "conversation"});
    scene(Value::Array(people), truth, json!([])).judge().unwrap()
}

/// Audience facing f = 0: a first row at radius 2 (-20, 0, 20 degrees) and one viewer
/// behind at (3, 0); r1 = 2.
fn audience() -> Judge {
    let mut people: Vec<Value> = [-20.0f64, 0.0, 20.0]
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let a = d.to_radians();
            json!({"id": i, "x": 2.0 * a.cos(), "y": 2.0 * a.sin(), "yaw": a + PI})
        })
        .collect();
    people.push(json!({"id": 3, "x": 3.0, "y": 0.0, "yaw": PI}));
    let truth = json!({"group": [0, 1, 2, 3], "topology": "audience", "focal": {"x": 0.0, "y": 0.0}});
    scene(Value::Array(people), truth, json!([])).judge().unwrap()
}

/// A pose at polar (r, degrees) from `origin`, heading `yaw_deg`.
fn polar(origin: (f64, f64), r: f64, deg: f64, yaw_deg: f64) -> Pose2 {
    let a = deg.to_radians();
    Pose2::new(origin.0 + r * a.cos(), origin.1 + r * a.sin(), yaw_deg.to_radians())
}

/// A pose at polar (r, degrees) around the origin facing the origin, turned by `off` degrees.
fn facing_origin(r: f64, deg: f64, off: f64) -> Pose2 {
    polar((0.0, 0.0), r, deg, deg + 180.0 + off)
}

#[test]
fn rules_at_their_edges() {
    let tail = (-1.6, 0.0);
    let q = queue(json!([]));
    let c = conversation();
    let a = audience();
    let cases: Vec<(&str, &Judge, Pose2, &[Rule])> = vec![
        // Queue: behind the tail at 0.5..1.2 m, within 60 degrees of the backward direction,
        // heading within 30 degrees of the queue direction (+x).
        ("queue: 0.8 m straight behind", &q, polar(tail, 0.8, 180.0, 0.0), &[]),
        ("queue: 0.501 m", &q, polar(tail, 0.501, 180.0, 0.0), &[]),
        ("queue: 0.499 m", &q, polar(tail, 0.499, 180.0, 0.0), &[Rule::Distance]),
        ("queue: 1.199 m", &q, polar(tail, 1.199, 180.0, 0.0), &[]),
        ("queue: 1.201 m", &q, polar(tail, 1.201, 180.0, 0.0), &[Rule::Distance]),
        ("queue: 59.9 degrees off behind", &q, polar(tail, 0.8, 180.0 - 59.9, 0.0), &[]),
        ("queue: 60.1 degrees off behind", &q, polar(tail, 0.8, 180.0 - 60.1, 0.0), &[Rule::NotBehind]),
        ("queue: beside the tail", &q, polar(tail, 0.8, 90.0, 0.0), &[Rule::NotBehind]),
        ("queue: heading 29.9", &q, polar(tail, 0.8, 180.0, 29.9), &[]),
        ("queue: heading 30.1", &q, polar(tail, 0.8, 180.0, -30.1), &[Rule::Heading]),
        ("queue: facing backwards", &q, polar(tail, 0.8, 180.0, 180.0), &[Rule::Heading]),
        // Common rules: 0.4 m from every person (bystander 9 at (-2.4, 1.2)).
        ("queue: 0.41 m from a bystander", &q, Pose2::new(-2.4, 0.79, 0.0), &[]),
        ("queue: 0.39 m from a bystander", &q, Pose2::new(-2.4, 0.81, 0.0), &[Rule::PersonClearance]),
        // Conversation: nearest member 0.5..1.2, outside 0.8 R, nothing in the way, facing c.
        ("conversation: in the gap at R", &c, facing_origin(1.2, 45.0, 0.0), &[]),
        ("conversation: o-space bound 0.801 R", &c, facing_origin(0.801, 45.0, 0.0), &[]),
        ("conversation: o-space bound 0.799 R", &c, facing_origin(0.799, 45.0, 0.0), &[Rule::InsideOSpace]),
        ("conversation: too far", &c, facing_origin(2.0, 45.0, 0.0), &[Rule::Distance]),
        ("conversation: centroid occluded", &c, facing_origin(1.8, 0.0, 0.0), &[Rule::Occluded]),
        ("conversation: heading 29.9", &c, facing_origin(1.2, 45.0, 29.9), &[]),
        ("conversation: heading 30.1", &c, facing_origin(1.2, 45.0, 30.1), &[Rule::Heading]),
        // Audience: nearest member 0.5..1.2, behind the first row, no view blocked, facing f.
        ("audience: behind the first row", &a, facing_origin(2.8, 10.0, 0.0), &[]),
        ("audience: in front of the first row", &a, facing_origin(1.4, 40.0, 0.0), &[Rule::InFront]),
        ("audience: blocks the viewer behind", &a, Pose2::new(2.5, 0.34, PI), &[Rule::BlocksView]),
        ("audience: clear of the viewer behind", &a, Pose2::new(2.5, 0.36, PI - 0.14), &[]),
        ("audience: heading 30.1", &a, facing_origin(2.8, 10.0, 30.1), &[Rule::Heading]),
    ];
    for (name, judge, pose, expected) in cases {
        let verdict = judge.judge(&pose);
        assert_eq!(verdict.broken, expected, "{name}: {pose:?}");
        assert_eq!(verdict.pose(), expected.is_empty(), "{name}");
        assert_eq!(verdict.orientation(), !expected.contains(&Rule::Heading), "{name}");
        let positional = expected.iter().any(|r| *r != Rule::Heading);
        assert_eq!(verdict.position(), !positional, "{name}");
    }
}

#[test]
fn obstacles_need_the_robot_radius_of_clearance() {
    let pose = Pose2::new(-2.4, 0.0, 0.0);
    // Boundary 0.31 m away: clear for a 0.3 m robot; 0.29 m: not; inside: not.
    let clear = queue(json!([{"circle": {"x": -2.4, "y": -0.41, "r": 0.1}}]));
    assert!(clear.judge(&pose).pose());
    let close = queue(json!([{"circle": {"x": -2.4, "y": -0.39, "r": 0.1}}]));
    assert_eq!(close.judge(&pose).broken, vec![Rule::Obstacle]);
    let inside = queue(json!([{"polygon": [[-3.0, -0.5], [-2.0, -0.5], [-2.0, 0.5], [-3.0, 0.5]]}]));
    assert_eq!(inside.judge(&pose).broken, vec![Rule::Obstacle]);
}

#[test]
fn a_queue_of_one_uses_the_heads_facing() {
    let people = json!([{"id": 0, "x": 0.0, "y": 0.0, "yaw": PI / 2.0}]);
    let s = scene(people, json!({"group": [0], "topology": "queue", "queue_head": 0}), json!([]));
    let j = s.judge().unwrap();
    assert!(j.judge(&Pose2::new(0.0, -0.8, PI / 2.0)).pose());
    assert!(!j.judge(&Pose2::new(0.0, 0.8, PI / 2.0)).pose());
    let unknown = scene(json!([{"id": 0, "x": 0.0, "y": 0.0}]), json!({"group": [0], "topology": "queue"}), json!([]));
    assert!(unknown.judge().is_err(), "no direction for a one-person queue of unknown facing");
}
