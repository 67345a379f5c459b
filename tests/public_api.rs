//! A new user's program: only the public API, the prelude and what the docs say. One
//! top-down scene holds a queue at a coffee stall, a conversation by a fountain and an
//! audience at a stage; each is asked for by name, and the answer must be that group
//! and a pose the rules accept.

use groupjoin::geometry::math::Point2;
use groupjoin::prelude::*;
use groupjoin::social::{Group, JoinContext, Judge};
use std::f64::consts::PI;

fn square(cx: f64, cy: f64, half: f64) -> Vec<Point2> {
    vec![
        Point2::new(cx - half, cy - half),
        Point2::new(cx + half, cy - half),
        Point2::new(cx + half, cy + half),
        Point2::new(cx - half, cy + half),
    ]
}

struct Venue {
    observation: Observation,
    queue: Vec<Person>,
    conversation: Vec<Person>,
    audience: Vec<Person>,
    stage: Point2,
}

fn venue() -> Venue {
    // A queue of four facing +x towards a coffee stall at (5, 0).
    let queue: Vec<Person> =
        (0..4).map(|i| Person::new(i, Point2::new(4.0 - 0.8 * i as f64, 0.0), Some(0.0))).collect();
    // Four people around (0, 7), facing the centre.
    let conversation: Vec<Person> = (0..4)
        .map(|i| {
            let a = std::f64::consts::FRAC_PI_2 * i as f64 + 0.3;
            Person::new(10 + i, Point2::new(0.9 * a.cos(), 7.0 + 0.9 * a.sin()), Some(a + std::f64::consts::PI))
        })
        .collect();
    // Two rows of three facing a stage at (-8, 0).
    let stage = Point2::new(-8.0, 0.0);
    let audience: Vec<Person> = (0..6)
        .map(|i| {
            let (row, seat) = ((i / 3) as f64, (i % 3) as f64 - 1.0);
            let p = Point2::new(-6.0 + 0.9 * row, 1.0 * seat);
            let d = stage - p;
            Person::new(20 + i, p, Some(d.y.atan2(d.x)))
        })
        .collect();
    let everyone: Vec<Person> = queue.iter().chain(&conversation).chain(&audience).copied().collect();
    let observation = Observation::top_down(Pose2::new(-1.0, -4.0, 1.57), everyone)
        .with_landmark("coffee stall", square(5.0, 0.0, 0.4))
        .with_landmark("fountain", square(0.0, 8.6, 0.4))
        .with_landmark("stage", square(-8.5, 0.0, 0.6));
    Venue { observation, queue, conversation, audience, stage }
}

fn ids(people: &[Person]) -> Vec<PersonId> {
    people.iter().map(|p| p.id).collect()
}

fn check(pipeline: &Pipeline, venue: &Venue, text: &str, group: Group) {
    let goal = pipeline.join_goal(&venue.observation, text).unwrap();
    let mut want = ids(&group.members);
    want.sort_unstable();
    let mut got = goal.group.clone();
    got.sort_unstable();
    assert_eq!(got, want, "{text}");
    assert_eq!(goal.topology, Some(group.topology), "{text}");
    let members = want.clone();
    let others: Vec<Person> = venue
        .queue
        .iter()
        .chain(&venue.conversation)
        .chain(&venue.audience)
        .filter(|p| !members.contains(&p.id))
        .copied()
        .collect();
    let judge = Judge::new(&JoinContext::new(group).with_others(others)).unwrap();
    let best: &ScoredPose = goal.best().expect("a pose");
    let verdict = judge.judge(&best.pose);
    assert!(verdict.pose(), "{text}: {:?} breaks {:?}", best.pose, verdict.broken);
    let map: &EnergyMap = &goal.map;
    let channels = map.channels();
    assert_eq!(channels.energy.nrows(), map.frame().size);
    let hypotheses: &[RankedHypothesis] = &goal.hypotheses;
    assert!(hypotheses.windows(2).all(|w| w[0].score >= w[1].score));
}

#[test]
fn a_new_user_asks_for_each_group_of_a_venue() {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    let v = venue();
    check(&pipeline, &v, "Join the queue at the coffee stall.", Group::new(Topology::Queue, v.queue.clone()));
    check(
        &pipeline,
        &v,
        "Join the people chatting by the fountain.",
        Group::new(Topology::Conversation, v.conversation.clone()),
    );
    check(
        &pipeline,
        &v,
        "Join the audience watching the stage.",
        Group::new(Topology::Audience, v.audience.clone()).with_focal(v.stage),
    );
}

#[test]
fn the_k_best_groups_come_from_one_call() {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    let v = venue();
    let goals =
        pipeline.join_goals(&v.observation, "Join the queue at the coffee stall.", 3, &JoinOptions::default()).unwrap();
    assert_eq!(goals.len(), 3);
    let best = pipeline.join_goal(&v.observation, "Join the queue at the coffee stall.").unwrap();
    assert_eq!(goals[0].group, best.group);
    assert_eq!(goals[0].modes, best.modes);
    assert!(goals[1].topology.is_none() && goals[0].topology.is_some());
    assert_eq!(goals[1].group, goals[0].hypotheses[1].members);
}

#[test]
fn an_answer_serialises_whole_and_draws_itself() {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    let v = venue();
    let goal = pipeline.join_goal(&v.observation, "Join the queue at the coffee stall.").unwrap();
    let json = serde_json::to_value(&goal).unwrap();
    assert_eq!(json["group"], serde_json::json!(ids(&v.queue)));
    assert_eq!(json["topology"], "queue");
    let size = goal.map.frame().size;
    assert_eq!(json["map"]["energy"].as_array().unwrap().len(), size * size);
    assert_eq!(json["modes"][0]["pose"]["x"].as_f64().unwrap(), goal.modes[0].pose.x);
    assert_eq!(json["hypotheses"].as_array().unwrap().len(), goal.hypotheses.len());

    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("venue.svg");
    goal.save_picture(&v.observation, "Join the queue at the coffee stall.", &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("grounded group [0, 1, 2, 3], a queue"), "the subtitle names the group");
    let png = dir.path().join("venue.png");
    goal.save_picture(&v.observation, "Join the queue at the coffee stall.", &png).unwrap();
    let image = image::open(&png).unwrap();
    assert!(image.width().max(image.height()) >= 800);
}

#[test]
fn where_the_robot_faces_does_not_change_the_group_unless_the_instruction_says_so() {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    let v = venue();
    for text in [
        "Join the queue at the coffee stall.",
        "Join the people chatting by the fountain.",
        "Join the audience watching the stage.",
    ] {
        let groups: Vec<Vec<PersonId>> = (0..8)
            .map(|k| {
                let mut obs = v.observation.clone();
                obs.robot.yaw = -std::f64::consts::PI + f64::from(k) * std::f64::consts::FRAC_PI_4;
                pipeline.join_goal(&obs, text).unwrap().group
            })
            .collect();
        assert!(groups.windows(2).all(|w| w[0] == w[1]), "{text}: {groups:?}");
    }
}

#[test]
fn a_count_in_the_instruction_picks_the_group_of_that_size() {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    // A pair and a trio chatting, side by side, with no landmark to tell them apart.
    let circle = |first: u32, n: u32, cx: f64| -> Vec<Person> {
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * f64::from(i) / f64::from(n);
                Person::new(
                    first + i,
                    Point2::new(cx + 0.7 * a.cos(), 4.0 + 0.7 * a.sin()),
                    Some(a + std::f64::consts::PI),
                )
            })
            .collect()
    };
    let mut people = circle(0, 2, -2.5);
    people.extend(circle(10, 3, 2.5));
    let obs = Observation::top_down(Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2), people);
    let two = pipeline.join_goal(&obs, "Join the two people chatting.").unwrap();
    assert_eq!(two.group, vec![0, 1]);
    let three = pipeline.join_goal(&obs, "Join the three people chatting.").unwrap();
    assert_eq!(three.group, vec![10, 11, 12]);
    let grounding = three.grounding.expect("a ranked answer says how sure it is");
    assert!((0.0..=1.0).contains(&grounding.probability));
}

/// The shipped pipeline, and the venue's queue alone at its coffee stall.
fn the_queue_alone() -> (Pipeline, Observation) {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    let v = venue();
    let obs = Observation::top_down(v.observation.robot, v.queue.clone())
        .with_landmark("coffee stall", square(5.0, 0.0, 0.4));
    (pipeline, obs)
}

#[test]
fn asking_for_a_group_that_is_not_there_says_so() {
    // Only the queue at the coffee stall, and a request for a conversation by a fountain.
    let (pipeline, obs) = the_queue_alone();
    let goal = pipeline.join_goal(&obs, "Join the people chatting by the fountain.").unwrap();
    let grounding = goal.grounding.unwrap();
    assert_eq!(
        grounding.status,
        groupjoin::scene::GroundingStatus::NoGroupFits,
        "{grounding:?}, {:?}",
        goal.hypotheses[0]
    );
    assert!(goal.group.is_empty() && goal.modes.is_empty() && !goal.found());
    assert_eq!(goal.to_result("absent").poses.len(), 0);
    let asked = pipeline.join_goal(&obs, "Join the queue at the coffee stall.").unwrap();
    assert_eq!(asked.grounding.unwrap().status, groupjoin::scene::GroundingStatus::Ok);
    assert!(asked.grounding.unwrap().probability > 0.5);
}

#[test]
fn a_queue_at_a_place_not_in_view_is_not_there() {
    let (pipeline, obs) = the_queue_alone();
    // The right topology, at a place nobody in view is at.
    let elsewhere = pipeline.join_goal(&obs, "Join the queue at the fountain.").unwrap();
    assert_eq!(elsewhere.grounding.unwrap().status, groupjoin::scene::GroundingStatus::NoGroupFits);
    assert!(!elsewhere.found());
    // A typing slip in the place's name is still that place.
    let slipped = pipeline.join_goal(&obs, "Join the queue at the cofee stall.").unwrap();
    assert_eq!(slipped.grounding.unwrap().status, groupjoin::scene::GroundingStatus::Ok);
}

#[test]
fn a_queue_that_doubles_back_is_joined_at_its_tail() {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    // Six people from a ticket booth at (5, 0) back along -x, then the line turns round a
    // stanchion and comes back along +x one metre to the side: five more, facing +x's
    // opposite, each the back of the one ahead. A pair chats off to the side.
    let mut people: Vec<Person> =
        (0..6).map(|i| Person::new(i, Point2::new(4.0 - 0.7 * f64::from(i), 0.0), Some(0.0))).collect();
    people.push(Person::new(6, Point2::new(-0.1, -0.75), Some(1.2)));
    people.extend((0..4).map(|i| Person::new(7 + i, Point2::new(0.7 + 0.7 * f64::from(i), -1.1), Some(PI))));
    people.push(Person::new(20, Point2::new(1.5, 4.0), Some(0.0)));
    people.push(Person::new(21, Point2::new(2.3, 4.0), Some(PI)));
    let obs =
        Observation::top_down(Pose2::new(-2.0, -4.0, 0.8), people).with_landmark("ticket booth", square(5.0, 0.0, 0.4));
    let goal = pipeline.join_goal(&obs, "Join the queue at the ticket booth.").unwrap();
    assert_eq!(goal.group, (0..11).collect::<Vec<_>>(), "{:?}", &goal.hypotheses[..3]);
    // The joining pose is behind the last person of the line (2.8, -1.1), by the rules.
    let best = goal.modes[0];
    assert!(best.pose.x > 3.2 && best.check == PoseCheck::Valid, "{:?}", goal.modes);
}

#[test]
fn a_long_table_is_joined_as_one_conversation() {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    // Five a side of a 3.6 x 0.8 m standing table along x, 0.35 m from its long edges,
    // facing across; a pair chats a few metres off.
    let mut people: Vec<Person> = (0..5)
        .flat_map(|k| {
            let x = -1.4 + 0.7 * f64::from(k);
            [
                Person::new(k, Point2::new(x, 0.75), Some(-PI / 2.0)),
                Person::new(k + 5, Point2::new(x, -0.75), Some(PI / 2.0)),
            ]
        })
        .collect();
    people.push(Person::new(20, Point2::new(1.0, 5.0), Some(0.0)));
    people.push(Person::new(21, Point2::new(1.8, 5.0), Some(PI)));
    let table = vec![Point2::new(-1.8, -0.4), Point2::new(1.8, -0.4), Point2::new(1.8, 0.4), Point2::new(-1.8, 0.4)];
    let obs = Observation::top_down(Pose2::new(-4.0, -3.0, 0.6), people).with_landmark("high table", table);
    let goal = pipeline.join_goal(&obs, "Join the people chatting at the high table.").unwrap();
    assert_eq!(goal.group, (0..10).collect::<Vec<_>>(), "{:?}", &goal.hypotheses[..3]);
}
