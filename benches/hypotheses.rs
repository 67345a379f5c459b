//! Hypothesis generation for 4 to 64 people (criterion). Run with
//! `RAYON_NUM_THREADS=2 cargo bench --bench hypotheses`; the number of hypotheses per
//! scene size is printed before the timings.

use std::f64::consts::TAU;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use groupjoin::geometry::{Person, math::Point2};
use groupjoin::partition::HypothesisParams;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded crowd of `n` people in conversation circles of 2 to 5, spread over an area
/// that grows with `n` so that the density stays that of a busy hall.
fn crowd(n: usize, seed: u64) -> Vec<Person> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let side = (n as f64 * 4.0).sqrt();
    let mut people = Vec::with_capacity(n);
    while people.len() < n {
        let size = rng.random_range(2..=5).min(n - people.len());
        let c = Point2::new(rng.random_range(0.0..side), rng.random_range(0.0..side));
        let r = 0.4 + 0.15 * size as f64;
        let phase = rng.random_range(0.0..TAU);
        for k in 0..size {
            let a = phase + TAU * k as f64 / size as f64;
            let p = Point2::new(c.x + r * a.cos(), c.y + r * a.sin());
            let id = people.len() as u32;
            people.push(Person::new(id, p, Some(a + std::f64::consts::PI + rng.random_range(-0.3..0.3))));
        }
    }
    people
}

fn bench(c: &mut Criterion) {
    let params = HypothesisParams::new().check().unwrap();
    let mut group = c.benchmark_group("hypotheses");
    for n in [4, 8, 16, 20, 32, 64] {
        let people = crowd(n, 7);
        let count = params.generate(&people).unwrap().len();
        eprintln!("hypotheses/{n}: |H| = {count} ({:.2} per person)", count as f64 / n as f64);
        group.bench_with_input(BenchmarkId::from_parameter(n), &people, |b, people| {
            b.iter(|| params.generate(std::hint::black_box(people)).unwrap())
        });
    }
    // The paper's distance-only affinity at 20 people, for a same-run ratio.
    let paper = HypothesisParams::paper().check().unwrap();
    let people = crowd(20, 7);
    group.bench_function("20-paper", |b| b.iter(|| paper.generate(std::hint::black_box(&people)).unwrap()));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
