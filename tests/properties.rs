//! Property tests of the public entry points: person order never matters, finite input
//! never panics, and out-of-range input is refused with an error that names the field.

use std::sync::OnceLock;

use groupjoin::geometry::math::Point2;
use groupjoin::geometry::{Person, PersonProblem, Pose2};
use groupjoin::prelude::*;
use proptest::prelude::*;

fn pipeline() -> &'static Pipeline {
    static PIPELINE: OnceLock<Pipeline> = OnceLock::new();
    PIPELINE.get_or_init(|| Pipeline::from_dir(groupjoin::default_weights_dir()).expect("the shipped weights load"))
}

/// Up to 12 people in a 12 m square with distinct ids, some without a facing.
fn crowd() -> impl Strategy<Value = Vec<Person>> {
    prop::collection::vec((-6.0..6.0f64, -6.0..6.0f64, prop::option::of(-3.1..3.1f64)), 2..12).prop_map(|v| {
        v.into_iter()
            .enumerate()
            .map(|(i, (x, y, yaw))| Person::new(i as u32 * 7 + 3, Point2::new(x, y), yaw))
            .collect()
    })
}

/// A permutation of `0..n` from a seed.
fn shuffled<T: Clone>(items: &[T], seed: u64) -> Vec<T> {
    let mut order: Vec<usize> = (0..items.len()).collect();
    let mut state = seed | 1;
    for i in (1..order.len()).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        order.swap(i, (state % (i as u64 + 1)) as usize);
    }
    order.into_iter().map(|i| items[i].clone()).collect()
}

fn sorted_set(mut hs: Vec<Vec<u32>>) -> Vec<Vec<u32>> {
    for h in &mut hs {
        h.sort_unstable();
    }
    hs.sort();
    hs
}

const INSTRUCTIONS: [&str; 3] =
    ["Join the queue at the coffee stall.", "Join the conversation.", "Join the audience watching the stage."];

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn hypotheses_do_not_depend_on_person_order(people in crowd(), seed in any::<u64>()) {
        let a = groupjoin::partition::hypotheses(&people).expect("valid people");
        let b = groupjoin::partition::hypotheses(&shuffled(&people, seed)).expect("valid people");
        prop_assert_eq!(sorted_set(a.as_slice().to_vec()), sorted_set(b.as_slice().to_vec()));
    }

    #[test]
    fn the_grounded_group_does_not_depend_on_person_order(
        people in crowd(), seed in any::<u64>(), which in 0..3usize,
    ) {
        let robot = Pose2::new(0.0, -8.0, 1.57);
        let obs = |p: Vec<Person>| Observation::top_down(robot, p).with_landmark("coffee stall", vec![Point2::new(5.0, 5.0)]);
        let a = pipeline().join_goal(&obs(people.clone()), INSTRUCTIONS[which]);
        let b = pipeline().join_goal(&obs(shuffled(&people, seed)), INSTRUCTIONS[which]);
        match (a, b) {
            (Ok(a), Ok(b)) => {
                let (mut ga, mut gb) = (a.group.clone(), b.group.clone());
                ga.sort_unstable();
                gb.sort_unstable();
                prop_assert_eq!(ga, gb);
                prop_assert_eq!(a.best().map(|p| p.pose), b.best().map(|p| p.pose));
            }
            (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
            (a, b) => prop_assert!(false, "one order answered, the other failed: {:?} / {:?}", a.is_ok(), b.is_ok()),
        }
    }

    #[test]
    fn finite_input_never_panics(
        coords in prop::collection::vec((prop::num::f64::NORMAL | prop::num::f64::ZERO, prop::num::f64::ANY), 0..8),
        yaw in prop::num::f64::NORMAL,
        radius in prop::num::f64::ANY,
    ) {
        let people: Vec<Person> = coords
            .iter()
            .enumerate()
            .map(|(i, (x, y))| Person::new(i as u32, Point2::new(*x, if y.is_finite() { *y } else { 0.0 }), Some(yaw)))
            .collect();
        let obs = Observation::top_down(Pose2::new(0.0, 0.0, 0.0), people.clone()).with_robot_radius(radius);
        // Any answer or any error, never a panic or a non-finite pose.
        if let Ok(goal) = pipeline().join_goal(&obs, "Join the queue.") {
            prop_assert!(goal.modes.iter().chain(&goal.samples).all(|p| p.pose.is_finite() && p.energy.is_finite()));
        }
        let _ = groupjoin::partition::hypotheses(&people);
        let ctx = JoinContext::new(Group::new(Topology::Queue, people)).with_robot_radius(radius);
        if let Ok(judge) = Judge::new(&ctx) {
            let _ = judge.judge(&Pose2::new(1.0, 1.0, 0.0));
        }
        let _ = groupjoin::social::handcrafted(&ctx);
    }

    #[test]
    fn coordinates_beyond_the_range_are_refused_by_name(big in 1.0e5f64..1.0e300, index in 0..4usize) {
        let mut people: Vec<Person> = (0..4).map(|i| Person::new(i, Point2::new(i as f64 * 0.8, 0.0), Some(0.0))).collect();
        people[index].position.x = big;
        let err = pipeline().join_goal(&Observation::top_down(Pose2::identity(), people), "Join the queue.").unwrap_err();
        match &err {
            JoinError::Observation { field, problem: ObservationProblem::Person(PersonProblem::OutOfRange { .. }) } => {
                prop_assert_eq!(field, &format!("people[{index}]"));
            }
            other => prop_assert!(false, "expected an out-of-range person, got {other}"),
        }
    }
}

#[test]
fn unit_slips_are_named() {
    let queue = |scale: f64, yaw: f64| -> Vec<Person> {
        (0..4).map(|i| Person::new(i, Point2::new(i as f64 * 0.8 * scale, 0.0), Some(yaw))).collect()
    };
    let ask = |people| pipeline().join_goal(&Observation::top_down(Pose2::identity(), people), "Join the queue.");
    let degrees = ask(queue(1.0, -90.0)).unwrap_err();
    assert!(
        matches!(
            &degrees,
            JoinError::Observation { problem: ObservationProblem::Person(PersonProblem::YawOutOfRange { .. }), .. }
        ),
        "{degrees}"
    );
    assert!(degrees.to_string().contains("degrees"), "{degrees}");
    let centimetres = ask(queue(100.0, 0.0)).unwrap_err();
    assert!(
        matches!(&centimetres, JoinError::Observation { problem: ObservationProblem::Spacing { .. }, .. }),
        "{centimetres}"
    );
    assert!(ask(queue(1.0, 0.0)).is_ok());
}

#[test]
fn a_nan_landmark_is_an_observation_error_naming_it() {
    let people: Vec<Person> = (0..3).map(|i| Person::new(i, Point2::new(i as f64 * 0.8, 0.0), Some(0.0))).collect();
    let obs = Observation::top_down(Pose2::identity(), people).with_landmark("stall", vec![Point2::new(f64::NAN, 0.0)]);
    let err = pipeline().join_goal(&obs, "Join the queue at the stall.").unwrap_err();
    assert_eq!(err.to_string(), "observation: landmarks[0].outline: is empty or not finite");
}

#[test]
fn result_poses_are_lowest_energy_first() {
    let people: Vec<Person> =
        (0..4).map(|i| Person::new(i, Point2::new(4.0 - 0.8 * i as f64, 0.0), Some(0.0))).collect();
    let goal =
        pipeline().join_goal(&Observation::top_down(Pose2::new(0.0, -3.0, 0.5), people), "Join the queue.").unwrap();
    let result = goal.to_result("q");
    let energies: Vec<f64> = result.poses.iter().map(|p| p.energy.expect("model poses carry energy")).collect();
    assert!(energies.windows(2).all(|w| w[0] <= w[1]), "{energies:?}");
    assert_eq!(result.poses.len(), JoinOptions::default().samples);
}

#[test]
fn a_crowd_beyond_the_bound_is_refused_by_name_not_aborted() {
    // 3,000 people on a 0.5 m grid around the robot: thousands within range.
    let grid = |step: f64| -> Vec<Person> {
        (0..3000)
            .map(|i| Person::new(i, Point2::new(f64::from(i % 55) - 27.0, f64::from(i / 55) - 27.0) * step, Some(0.0)))
            .collect()
    };
    let err =
        pipeline().join_goal(&Observation::top_down(Pose2::identity(), grid(0.5)), "Join the queue.").unwrap_err();
    assert!(
        matches!(
            &err,
            JoinError::Observation {
                problem: ObservationProblem::TooManyPeople { max: groupjoin::MAX_PEOPLE, .. },
                ..
            }
        ),
        "{err}"
    );
    // The same 3,000 spread over 110 m: the few hundred within range are answered (a
    // lattice of people all facing one way may well be "no group fits"; either way the
    // candidates are ranked and any group lies within range).
    let spread = Observation::top_down(Pose2::identity(), grid(2.0));
    let goal = pipeline().join_goal(&spread, "Join the queue.").unwrap();
    assert!(goal.hypotheses.len() > 10 && goal.grounding.is_some());
    let people = grid(2.0);
    assert!(goal.group.iter().all(|&m| people[m as usize].position.coords.norm() <= groupjoin::GROUNDING_RANGE));
}
