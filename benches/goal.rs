//! One goal-decoder prediction for a 20-person scene (criterion): features, forward pass,
//! modes and ten samples; the joiners' preference and the restriction to the cells the
//! rules accept, which the pipeline adds. Run with
//! `RAYON_NUM_THREADS=2 cargo bench --bench goal`.

use std::f64::consts::PI;

use criterion::{Criterion, criterion_group, criterion_main};
use groupjoin::geometry::{Obstacle, Person, math::Point2};
use groupjoin::goal::{GoalInput, GoalModel, Preference};
use groupjoin::social::{Group, JoinContext, Judge, Topology};
use rand::SeedableRng;

fn bench(c: &mut Criterion) {
    let model = GoalModel::from_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/weights/goal")).unwrap();
    // A conversation of six and fourteen others around it.
    let members: Vec<Person> = (0..6)
        .map(|i| {
            let a = i as f64 * PI / 3.0;
            Person::new(i, Point2::new(1.2 * a.cos(), 1.2 * a.sin()), Some(a + PI))
        })
        .collect();
    let others: Vec<Person> = (0..14)
        .map(|i| {
            let a = i as f64 * 0.45;
            Person::new(10 + i, Point2::new(4.0 * a.cos() + 0.3 * i as f64, 4.0 * a.sin()), Some(a))
        })
        .collect();
    let obstacles = vec![Obstacle::circle(Point2::new(2.5, 0.5), 0.4).unwrap()];
    let text: Vec<f32> = (0..384).map(|i| ((i as f32) * 0.1).sin() / 20.0).collect();
    let input = GoalInput::new(&members, &others, &obstacles, 0.3, &text);
    let mut group = c.benchmark_group("goal");
    group.bench_function("predict 20 people (features + network)", |b| {
        b.iter(|| model.predict(std::hint::black_box(&input)).unwrap())
    });
    let map = model.predict(&input).unwrap();
    group.bench_function("modes(5) + sample(10)", |b| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        b.iter(|| (map.modes(5), map.sample(10, &mut rng)))
    });
    let preference = Preference::from_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/weights/preference")).unwrap();
    group.bench_function("preference (features, network, smoothing)", |b| {
        b.iter(|| preference.apply(&members, &others, std::hint::black_box(&map)).unwrap())
    });
    let ctx = JoinContext::new(Group::new(Topology::Conversation, members.clone()))
        .with_others(others.clone())
        .with_obstacles(obstacles.clone());
    let judge = Judge::new(&ctx).unwrap();
    group.bench_function("restricted to the cells the rules accept", |b| {
        b.iter(|| map.restricted_to_rules(std::hint::black_box(&judge), false))
    });
    group.bench_function("features only", |b| b.iter(|| model.features(std::hint::black_box(&input)).unwrap()));
    group.bench_function("load the model", |b| {
        b.iter(|| GoalModel::from_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/weights/goal")).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
