//! One DWA planning cycle in the reference configuration of the navigation issue: Nav2
//! DWB's 20 x 20 velocity samples, a 1.7 s horizon at 0.05 m steps, a 10 m local grid
//! of precomputed obstacle clearance and 20 people (a quarter of them walking), the
//! people-aware critics on; next to DWB's critics alone, and the path search that runs
//! once a second. After the criterion groups, p50 and p99 of single cycles are printed.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use groupjoin::dwa::{Agent, DwaConfig, GlobalPath, Keepout, LocalWorld, Planner, RobotState};
use groupjoin::geometry::math::{Point2, Vector2};
use groupjoin::geometry::{Obstacle, Pose2};

/// 20 people on a deterministic spiral around the goal, every fourth one walking.
fn world() -> LocalWorld {
    let people = (0..20)
        .map(|i| {
            let a = i as f64 * 2.4;
            let r = 1.2 + 0.18 * i as f64;
            let position = Point2::new(2.5 + r * a.cos(), r * a.sin());
            let velocity = if i % 4 == 0 { Vector2::new(-0.8 * a.sin(), 0.8 * a.cos()) } else { Vector2::zeros() };
            Agent { position, velocity, yaw: Some(a + std::f64::consts::PI) }
        })
        .collect();
    let obstacles = vec![
        Obstacle::circle(Point2::new(1.0, 1.5), 0.3).unwrap(),
        Obstacle::polygon(vec![
            Point2::new(-1.0, -2.5),
            Point2::new(3.0, -2.5),
            Point2::new(3.0, -2.3),
            Point2::new(-1.0, -2.3),
        ])
        .unwrap(),
    ];
    LocalWorld::new(obstacles)
        .with_clearance_field(Point2::new(0.0, 0.0), 10.0, 0.05)
        .unwrap()
        .with_people(people)
        .with_keepouts(vec![Keepout::Disc { center: Point2::new(2.5, 0.0), radius: 0.6 }])
}

fn setup(config: DwaConfig) -> (Planner, RobotState, Pose2, LocalWorld) {
    let world = world();
    let state = RobotState { pose: Pose2::new(-3.0, 0.8, 0.1), v: 0.3, w: 0.1 };
    let goal = Pose2::new(3.4, 1.6, -2.0);
    let mut planner = Planner::new(config).unwrap();
    planner.replan(&world, &state, &goal).unwrap();
    (planner, state, goal, world)
}

fn cycles(c: &mut Criterion) {
    let mut group = c.benchmark_group("dwa");
    for (name, config) in
        [("people-aware cycle", DwaConfig::default()), ("dwb critics cycle", DwaConfig::default().dwb_only())]
    {
        let (mut planner, state, goal, world) = setup(config);
        group.bench_function(name, |b| b.iter(|| black_box(planner.plan(&state, &goal, &world).unwrap())));
    }
    let (_, state, goal, world) = setup(DwaConfig::default());
    group.bench_function("path search", |b| {
        b.iter(|| {
            black_box(GlobalPath::plan(&world, state.pose.position(), goal.position(), &DwaConfig::default()).unwrap())
        })
    });
    group.finish();
    let (mut planner, state, goal, world) = setup(DwaConfig::default());
    let first = planner.plan(&state, &goal, &world).unwrap();
    let near = world.people.iter().filter(|a| (a.position - state.pose.position()).norm() < 4.0).count();
    eprintln!(
        "{} admissible rollouts (20 x 20 samples plus w = 0), {near} people within 4 m, chosen ({:.2}, {:.2})",
        first.admissible, first.v, first.w
    );
    let mut times: Vec<Duration> = (0..2000)
        .map(|_| {
            let t = Instant::now();
            black_box(planner.plan(&state, &goal, &world).unwrap());
            t.elapsed()
        })
        .collect();
    times.sort();
    eprintln!(
        "dwa people-aware cycle over 2000 single cycles: p50 {:.3} ms, p99 {:.3} ms",
        times[1000].as_secs_f64() * 1e3,
        times[1980].as_secs_f64() * 1e3
    );
}

criterion_group!(benches, cycles);
criterion_main!(benches);
