//! Time per frame to embed every hypothesis of a frame with the SigLIP2 image tower at
//! 224 px, the base configuration's shapes (ViT-B/16; random weights: the time does not
//! depend on them), for 10 and 50 hypotheses, both highlighting methods (criterion).
//! Run with `RAYON_NUM_THREADS=2 cargo bench --features siglip --bench siglip`.

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use candle_transformers::models::siglip::Config;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use groupjoin::siglip::{Highlight, PixelBox, VisionTower};
use std::hint::black_box;

fn boxes(n: usize) -> Vec<Vec<PixelBox>> {
    (0..n)
        .map(|k| {
            let x = (k * 37 % 180) as f32;
            vec![[x, 40.0, x + 30.0, 200.0], [(x + 60.0) % 190.0, 50.0, (x + 60.0) % 190.0 + 30.0, 210.0]]
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let cfg = Config::base_patch16_224().vision_config;
    let varmap = VarMap::new();
    let tower = VisionTower::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
    let pixels = Tensor::rand(-1f32, 1f32, (3, 224, 224), &Device::Cpu).unwrap();
    let mut group = c.benchmark_group("siglip frame");
    group.sample_size(10);
    for n in [10usize, 50] {
        let hyps = boxes(n);
        for (name, method) in [
            ("dim outside the members", Highlight::Dim { keep: 0.3 }),
            ("bias the pooling head", Highlight::PoolBias { strength: 4.0 }),
        ] {
            group.bench_with_input(BenchmarkId::new(name, n), &hyps, |b, hyps| {
                b.iter(|| black_box(tower.hypothesis_features(&pixels, hyps, method).unwrap()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
