//! `join_goal` stage by stage and end to end for 5, 10, 20 and 40 people, and the model
//! loading time (criterion). Run with `RAYON_NUM_THREADS=2 cargo bench --bench pipeline`.

mod common;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use groupjoin::partition::{HypothesisParams, spectral_and_linkage};
use groupjoin::ranker::{LandmarkInput, SceneInput};
use groupjoin::{JoinOptions, Pipeline};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let dir = groupjoin::default_weights_dir();
    let pipeline = Pipeline::from_dir(&dir).unwrap();
    let ranker = groupjoin::ranker::Ranker::from_dir(dir.join("ranker")).unwrap();
    let opts = JoinOptions::default();
    let params = HypothesisParams::new().check().unwrap();
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(30);
    group.bench_function("load all models", |b| b.iter(|| Pipeline::from_dir(&dir).unwrap()));
    for n in [5, 10, 20, 40] {
        let (obs, text) = common::scene(n);
        let people = obs.place().unwrap();
        group.bench_with_input(BenchmarkId::new("join_goal", n), &n, |b, _| {
            b.iter(|| pipeline.join_goal_with(black_box(&obs), &text, &opts).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("stage: hypotheses (spectral + single-linkage)", n), &n, |b, _| {
            b.iter(|| spectral_and_linkage(&params, black_box(&people)).unwrap())
        });
        let labels: Vec<&str> = obs.landmarks.iter().map(|l| l.label.as_str()).collect();
        let mut texts = vec![text.as_str()];
        texts.extend(&labels);
        // A robot's landmarks are static: the pipeline caches their label embeddings, so a
        // query encodes only its instruction. The first query also encodes the labels.
        group.bench_with_input(BenchmarkId::new("stage: text (instruction)", n), &n, |b, _| {
            b.iter(|| pipeline.text_encoder().encode(black_box(&text)).unwrap())
        });
        group.bench_with_input(BenchmarkId::new("stage: text (instruction + uncached labels)", n), &n, |b, _| {
            b.iter(|| pipeline.text_encoder().encode_batch(black_box(&texts)).unwrap())
        });
        let mut enc = pipeline.text_encoder().encode_batch(&texts).unwrap().into_iter();
        let instruction = enc.next().unwrap();
        let landmarks: Vec<LandmarkInput> = obs
            .landmarks
            .iter()
            .zip(enc)
            .map(|(l, e)| LandmarkInput { label_embedding: e.embedding, outline: l.outline.clone() })
            .collect();
        let cands = spectral_and_linkage(&params, &people).unwrap();
        let scene = SceneInput { robot: obs.robot, people: &people, landmarks: &landmarks };
        group.bench_with_input(
            BenchmarkId::new(format!("stage: ranking ({} candidates)", cands.len()), n),
            &n,
            |b, _| b.iter(|| ranker.rank(black_box(&scene), &instruction, &cands).unwrap()),
        );
        let group_ids = &cands[0];
        group.bench_with_input(BenchmarkId::new("stage: goal (join_group)", n), &n, |b, _| {
            b.iter(|| pipeline.join_group(black_box(&obs), &text, group_ids, &opts).unwrap())
        });
    }
    group.finish();
}

/// Crowds: the 20-person scene among bystanders, 200 people within 18 m of the robot;
/// 3,000 people within 110 m, of whom the few hundred within range are grounded among;
/// and 3,000 within 25 m, refused by name.
fn crowds(c: &mut Criterion) {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    let opts = JoinOptions::default();
    let mut group = c.benchmark_group("pipeline crowd");
    group.sample_size(10);
    for (n, radius) in [(200, 18.0), (3000, 110.0)] {
        let (obs, text) = common::crowd(n, radius);
        group.bench_function(format!("join_goal, {n} people within {radius} m"), |b| {
            b.iter(|| pipeline.join_goal_with(black_box(&obs), &text, &opts).unwrap())
        });
    }
    let (dense, text) = common::crowd(3000, 25.0);
    group.bench_function("join_goal, 3000 people within 25 m (refused)", |b| {
        b.iter(|| pipeline.join_goal_with(black_box(&dense), &text, &opts).unwrap_err())
    });
    group.finish();
}

/// Throughput of concurrent queries: 8 queries of the 20-person scene per iteration, by
/// one thread, by 4 threads sharing one `Pipeline` (its model passes take turns), and by 4
/// threads with a `Pipeline` each (nothing stops their model passes from running at once,
/// which is what oversubscribes the cores).
fn shared(c: &mut Criterion) {
    const QUERIES: usize = 8;
    const THREADS: usize = 4;
    let dir = groupjoin::default_weights_dir();
    let pipeline = Pipeline::from_dir(&dir).unwrap();
    let own: Vec<Pipeline> = (0..THREADS).map(|_| Pipeline::from_dir(&dir).unwrap()).collect();
    let (obs, text) = common::scene(20);
    let opts = JoinOptions::default();
    let ask = |p: &Pipeline| p.join_goal_with(black_box(&obs), &text, &opts).unwrap();
    let mut group = c.benchmark_group("pipeline shared");
    group.sample_size(10);
    group.bench_function("8 queries, 1 thread", |b| b.iter(|| (0..QUERIES).for_each(|_| drop(ask(&pipeline)))));
    group.bench_function("8 queries, 4 threads, one shared Pipeline", |b| {
        b.iter(|| {
            std::thread::scope(|s| {
                for _ in 0..THREADS {
                    s.spawn(|| (0..QUERIES / THREADS).for_each(|_| drop(ask(&pipeline))));
                }
            })
        })
    });
    group.bench_function("8 queries, 4 threads, a Pipeline each", |b| {
        b.iter(|| {
            std::thread::scope(|s| {
                for p in &own {
                    s.spawn(move || (0..QUERIES / THREADS).for_each(|_| drop(ask(p))));
                }
            })
        })
    });
    group.finish();
}

criterion_group!(benches, bench, crowds, shared);
criterion_main!(benches);
