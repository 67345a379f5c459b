//! Sentence embedding of one instruction (criterion). Run with
//! `RAYON_NUM_THREADS=2 cargo bench --bench text`.

use criterion::{Criterion, criterion_group, criterion_main};
use groupjoin::text::TextEncoder;

fn bench(c: &mut Criterion) {
    let enc = TextEncoder::from_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/weights/text-encoder")).unwrap();
    let mut group = c.benchmark_group("text");
    group.bench_function("embed one instruction", |b| {
        b.iter(|| enc.embed(std::hint::black_box("Join the queue at the coffee stall")).unwrap())
    });
    let long = "Take your place at the end of the line of students buying tickets at the ticket booth.";
    group.bench_function("embed a long instruction", |b| b.iter(|| enc.embed(std::hint::black_box(long)).unwrap()));
    group.bench_function("load the encoder", |b| {
        b.iter(|| TextEncoder::from_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/weights/text-encoder")).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
