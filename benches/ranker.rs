//! Ranking every candidate (spectral + single-linkage) of a 20-person scene in one batched pass, with the
//! shipped (shared-readout) ranker and with the previous, per-hypothesis one
//! (`weights/ranker-per-hypothesis`), and how the time grows with the number of
//! hypotheses (criterion). The instruction is encoded once
//! outside the loop (it is shared with the goal decoder; `benches/text.rs` times it).
//! Run with `RAYON_NUM_THREADS=2 cargo bench --bench ranker`.

mod common;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use groupjoin::partition::{HypothesisParams, spectral_and_linkage};
use groupjoin::ranker::{LandmarkInput, Ranker, SceneInput};
use groupjoin::text::TextEncoder;
use rand::SeedableRng;
use rand::seq::IndexedRandom;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let dir = groupjoin::default_weights_dir();
    let ranker = Ranker::from_dir(dir.join("ranker")).unwrap();
    let text = TextEncoder::from_dir(dir.join("text-encoder")).unwrap();
    let (obs, instruction) = common::scene(20);
    let people = obs.place().unwrap();
    let landmarks: Vec<LandmarkInput> = obs
        .landmarks
        .iter()
        .map(|l| LandmarkInput { label_embedding: text.embed(&l.label).unwrap(), outline: l.outline.clone() })
        .collect();
    let instruction = text.encode(&instruction).unwrap();
    let scene = SceneInput { robot: obs.robot, people: &people, landmarks: &landmarks };
    let cands = spectral_and_linkage(&HypothesisParams::new().check().unwrap(), &people).unwrap();
    // The previous ranker, for a same-run ratio.
    let previous = Ranker::from_dir(dir.join("ranker-per-hypothesis")).unwrap();
    let mut group = c.benchmark_group("ranker");
    group.bench_function(format!("rank all {} candidates, 20 people", cands.len()), |b| {
        b.iter(|| ranker.rank(black_box(&scene), &instruction, &cands).unwrap())
    });
    group.bench_function(
        format!("rank all {} candidates, 20 people, previous per-hypothesis ranker", cands.len()),
        |b| b.iter(|| previous.rank(black_box(&scene), &instruction, &cands).unwrap()),
    );
    // Growth: random subsets of everyone as extra hypotheses.
    let ids: Vec<u32> = people.iter().map(|p| p.id).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let many: Vec<Vec<u32>> = (0..256).map(|i| ids.sample(&mut rng, 2 + i % 8).copied().collect()).collect();
    for k in [1, 16, 64, 256] {
        group.bench_with_input(BenchmarkId::new("hypotheses", k), &k, |b, &k| {
            b.iter(|| ranker.rank(black_box(&scene), &instruction, &many[..k]).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
