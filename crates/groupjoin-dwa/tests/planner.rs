//! The window, admissibility, each critic, the hard rules, the near-goal mode and the
//! stop rule.

use groupjoin_dwa::critics::{
    GoalDistCritic, ObstacleCritic, OscillationCritic, PathAlignCritic, PathDistCritic, PersonalSpaceCritic,
    PreferForwardCritic, TwirlingCritic,
};
use groupjoin_dwa::rollout::unicycle;
use groupjoin_dwa::{
    Agent, Critic, CriticContext, DwaConfig, DwaError, DynamicWindow, GlobalPath, Keepout, Limits, LocalWorld, Mode,
    Planner, RobotState, Rollout, admissible,
};
use groupjoin_geometry::math::{Point2, Vector2};
use groupjoin_geometry::{Obstacle, Pose2};

fn drive(
    planner: &mut Planner,
    goal: &Pose2,
    world: &LocalWorld,
    start: Pose2,
    steps: usize,
) -> (RobotState, Vec<Mode>) {
    let mut state = RobotState::at_rest(start);
    let mut modes = Vec::new();
    for _ in 0..steps {
        let cmd = planner.plan(&state, goal, world).expect("plan");
        modes.push(cmd.mode);
        if cmd.mode == Mode::Arrived {
            break;
        }
        state = RobotState { pose: unicycle(&state.pose, cmd.v, cmd.w, 0.1), v: cmd.v, w: cmd.w };
    }
    (state, modes)
}

#[test]
fn the_window_is_reachable_and_within_limits() {
    let l = Limits::default();
    let w = DynamicWindow::new(&l, 0.55, 1.4, 0.1);
    assert!((w.v.1 - 0.6).abs() < 1e-12, "capped by max_v: {:?}", w.v);
    assert!((w.v.0 - 0.45).abs() < 1e-12, "one period of braking: {:?}", w.v);
    assert!((w.w.1 - 1.5).abs() < 1e-12 && (w.w.0 - 1.1).abs() < 1e-12, "{:?}", w.w);
    let samples = DynamicWindow::new(&l, 0.0, 0.0, 0.1).samples(20, 20);
    assert!(samples.contains(&(0.0, 0.0)), "stopping is always a candidate");
    assert!(samples.iter().all(|&(v, w)| v.abs() <= 0.1 + 1e-9 && w.abs() <= 0.3 + 1e-9));
}

#[test]
fn admissibility_is_the_braking_distance() {
    // v^2 / (2 dec): 0.5 m/s brakes within 0.125 m at 1 m/s^2.
    assert!(admissible(0.5, 0.13, 1.0));
    assert!(!admissible(0.5, 0.12, 1.0));
    assert!(admissible(0.0, 0.0, 1.0));
}

#[test]
fn a_wall_ahead_stops_the_robot_before_contact() {
    let wall = Obstacle::polygon(vec![
        Point2::new(1.0, -5.0),
        Point2::new(1.2, -5.0),
        Point2::new(1.2, 5.0),
        Point2::new(1.0, 5.0),
    ])
    .unwrap();
    let world = LocalWorld::new(vec![wall]);
    let mut planner = Planner::new(DwaConfig::default()).unwrap();
    let goal = Pose2::new(3.0, 0.0, 0.0);
    let (state, _) = drive(&mut planner, &goal, &world, Pose2::new(0.0, 0.0, 0.0), 100);
    assert!(world.clearance(&state.pose.position()) >= 0.3 - 1e-6, "the footprint never touches the wall: {state:?}");
}

#[test]
fn the_path_leads_around_an_obstacle() {
    let block = Obstacle::polygon(vec![
        Point2::new(1.5, -1.0),
        Point2::new(2.0, -1.0),
        Point2::new(2.0, 1.0),
        Point2::new(1.5, 1.0),
    ])
    .unwrap();
    let world = LocalWorld::new(vec![block]);
    let path = GlobalPath::plan(&world, Point2::new(0.0, 0.0), Point2::new(3.5, 0.0), &DwaConfig::default()).unwrap();
    assert!(path.is_searched());
    assert!(path.points().iter().all(|p| world.clearance(p) >= 0.3 - 1e-9));
    assert!(path.distance_to_goal(&Point2::new(0.0, 0.0)) > 4.0, "around, not through");
    let mut planner = Planner::new(DwaConfig::default()).unwrap();
    let goal = Pose2::new(3.5, 0.0, 0.0);
    let (state, modes) = drive(&mut planner, &goal, &world, Pose2::new(0.0, 0.0, 0.0), 600);
    assert_eq!(modes.last(), Some(&Mode::Arrived), "{state:?}");
}

#[test]
fn near_the_goal_it_latches_turns_in_place_and_stops() {
    let world = LocalWorld::new(Vec::new());
    let mut planner = Planner::new(DwaConfig::default()).unwrap();
    let goal = Pose2::new(2.0, 0.5, 2.5);
    let (state, modes) = drive(&mut planner, &goal, &world, Pose2::new(0.0, 0.0, 0.0), 400);
    assert_eq!(modes.last(), Some(&Mode::Arrived));
    let first_rotate = modes.iter().position(|m| *m == Mode::Rotate).expect("a turn in place");
    assert!(modes[first_rotate..].iter().all(|m| matches!(m, Mode::Rotate | Mode::Arrived)), "no dither back");
    assert!((state.pose.position() - goal.position()).norm() < 0.08 * 3.0);
    assert!(groupjoin_geometry::math::angle_between(state.pose.yaw, goal.yaw) <= 0.1);
    // The stop rule: once arrived it stays arrived.
    let again = planner.plan(&RobotState::at_rest(state.pose), &goal, &world).unwrap();
    assert_eq!(again.mode, Mode::Arrived);
    assert_eq!((again.v, again.w), (0.0, 0.0));
}

#[test]
fn the_latch_is_released_only_beyond_the_hysteresis() {
    let world = LocalWorld::new(Vec::new());
    let mut planner = Planner::new(DwaConfig::default()).unwrap();
    let goal = Pose2::new(0.0, 0.0, 0.0);
    planner.plan(&RobotState::at_rest(Pose2::new(0.05, 0.0, 0.0)), &goal, &world).unwrap();
    assert!(planner.is_latched());
    planner.plan(&RobotState::at_rest(Pose2::new(0.2, 0.0, 0.0)), &goal, &world).unwrap();
    assert!(planner.is_latched(), "0.2 m is within 3 x 0.08 m");
    planner.plan(&RobotState::at_rest(Pose2::new(0.3, 0.0, 0.0)), &goal, &world).unwrap();
    assert!(!planner.is_latched());
}

#[test]
fn nobody_is_driven_into_even_when_walking() {
    // Someone walks across the robot's straight line; the predicted position rejects
    // the rollouts that meet them.
    let walker = Agent { position: Point2::new(2.0, -2.0), velocity: Vector2::new(0.0, 1.0), yaw: Some(1.57) };
    let mut people = vec![walker];
    let mut state = RobotState::at_rest(Pose2::new(0.0, 0.0, 0.0));
    let goal = Pose2::new(4.0, 0.0, 0.0);
    let mut planner = Planner::new(DwaConfig::default()).unwrap();
    let mut closest = f64::INFINITY;
    for step in 0..200 {
        let world = LocalWorld::new(Vec::new()).with_people(people.clone());
        let cmd = planner.plan(&state, &goal, &world).unwrap();
        state = RobotState { pose: unicycle(&state.pose, cmd.v, cmd.w, 0.1), v: cmd.v, w: cmd.w };
        people[0].position = walker.at(0.1 * (step + 1) as f64);
        closest = closest.min((state.pose.position() - people[0].position).norm());
    }
    assert!(closest >= 0.4, "closest approach {closest}");
}

#[test]
fn keepouts_are_not_crossed_by_the_people_aware_planner() {
    // A conversation's o-space straight between the robot and its goal.
    let disc = Keepout::Disc { center: Point2::new(2.0, 0.0), radius: 0.6 };
    let world = LocalWorld::new(Vec::new()).with_keepouts(vec![disc]);
    let mut planner = Planner::new(DwaConfig::default()).unwrap();
    let goal = Pose2::new(4.0, 0.0, 0.0);
    let mut state = RobotState::at_rest(Pose2::new(0.0, 0.0, 0.0));
    for _ in 0..300 {
        let cmd = planner.plan(&state, &goal, &world).unwrap();
        state = RobotState { pose: unicycle(&state.pose, cmd.v, cmd.w, 0.1), v: cmd.v, w: cmd.w };
        assert!(disc.depth(&state.pose.position()) <= 0.0, "entered the o-space at {state:?}");
    }
    assert!((state.pose.position() - goal.position()).norm() < 0.25);
    // DWB's critics alone drive straight through.
    let mut dwb = Planner::new(DwaConfig::default().dwb_only()).unwrap();
    let mut state = RobotState::at_rest(Pose2::new(0.0, 0.0, 0.0));
    let mut entered = false;
    for _ in 0..100 {
        let cmd = dwb.plan(&state, &goal, &world).unwrap();
        state = RobotState { pose: unicycle(&state.pose, cmd.v, cmd.w, 0.1), v: cmd.v, w: cmd.w };
        entered |= disc.depth(&state.pose.position()) > 0.0;
    }
    assert!(entered);
}

fn ctx_parts() -> (RobotState, Pose2, GlobalPath, LocalWorld, DwaConfig) {
    let state = RobotState::at_rest(Pose2::new(0.0, 0.0, 0.0));
    let goal = Pose2::new(3.0, 0.0, 0.0);
    let path = GlobalPath::straight(Point2::new(0.0, 0.0), Point2::new(3.0, 0.0));
    let obstacle = Obstacle::circle(Point2::new(1.0, 0.8), 0.2).unwrap();
    let world = LocalWorld::new(vec![obstacle]).with_people(vec![Agent::standing(Point2::new(1.0, -1.0), Some(1.57))]);
    (state, goal, path, world, DwaConfig::default())
}

fn roll(v: f64, w: f64) -> Rollout {
    Rollout::new(&Pose2::new(0.0, 0.0, 0.0), v, w, 1.7, 0.05, 0.1)
}

#[test]
fn each_critic_prefers_what_it_should() {
    let (state, goal, path, world, config) = ctx_parts();
    let ctx = CriticContext {
        state: &state,
        goal: &goal,
        path: &path,
        world: &world,
        people: &world.people,
        config: &config,
        previous: Some((0.3, 0.5)),
        goal_personal: 0.0,
    };
    let cost = |c: &dyn Critic, v: f64, w: f64| c.cost(&roll(v, w), &ctx).unwrap();
    assert!(cost(&GoalDistCritic, 0.6, 0.0) < cost(&GoalDistCritic, 0.1, 0.0));
    assert!(cost(&PathDistCritic, 0.6, 0.0) < cost(&PathDistCritic, 0.6, 1.0));
    assert!(cost(&PathAlignCritic, 0.3, 0.0) < cost(&PathAlignCritic, 0.3, 1.0));
    assert!(cost(&OscillationCritic, 0.3, -0.5) > cost(&OscillationCritic, 0.3, 0.5));
    assert!(cost(&PreferForwardCritic, -0.1, 0.0) > cost(&PreferForwardCritic, 0.1, 0.0));
    assert!(cost(&TwirlingCritic, 0.3, 1.2) > cost(&TwirlingCritic, 0.3, 0.2));
    // Left turns towards the obstacle at (1, 0.8), right turns towards the person at (1, -1).
    assert!(cost(&ObstacleCritic, 0.6, 0.6) > cost(&ObstacleCritic, 0.6, 0.0));
    assert!(cost(&PersonalSpaceCritic, 0.6, -0.8) > cost(&PersonalSpaceCritic, 0.6, 0.0));
}

#[test]
fn personal_space_is_larger_in_front() {
    let a = Agent::standing(Point2::new(0.0, 0.0), Some(0.0));
    let front = groupjoin_dwa::personal_space(&a, &Point2::new(0.8, 0.0), 0.0, 0.9, 0.45);
    let behind = groupjoin_dwa::personal_space(&a, &Point2::new(-0.8, 0.0), 0.0, 0.9, 0.45);
    let side = groupjoin_dwa::personal_space(&a, &Point2::new(0.0, 0.8), 0.0, 0.9, 0.45);
    assert!(front > 3.0 * behind && front > 3.0 * side, "{front} {behind} {side}");
}

#[test]
fn invalid_parameters_and_inputs_are_named() {
    let mut config = DwaConfig::default();
    config.limits.max_v = f64::NAN;
    match Planner::new(config) {
        Err(DwaError::Config { field, .. }) => assert_eq!(field, "limits.max_v"),
        other => panic!("{other:?}"),
    }
    let mut planner = Planner::new(DwaConfig::default()).unwrap();
    let world = LocalWorld::new(Vec::new()).with_people(vec![Agent::standing(Point2::new(f64::NAN, 0.0), None)]);
    let err = planner.plan(&RobotState::at_rest(Pose2::new(0.0, 0.0, 0.0)), &Pose2::new(1.0, 0.0, 0.0), &world);
    assert!(matches!(err, Err(DwaError::Input { ref field, .. }) if field == "people[0].position.x"), "{err:?}");
}
