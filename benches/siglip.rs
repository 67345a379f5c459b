//! Time per frame to embed every hypothesis of a frame with the SigLIP2 image tower at
//! 224 px, the base configuration's shapes (ViT-B/16; random weights: the time does not
//! depend on them), for 10 and 50 hypotheses, both highlighting methods (criterion).
//! Run with `RAYON_NUM_THREADS=2 cargo bench --features siglip --bench siglip`.

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use candle_transformers::models::siglip::Config;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use groupjoin::siglip::{PixelBox, VisionTower, highlight};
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
    let side = cfg.image_size / cfg.patch_size;
    let mut group = c.benchmark_group("siglip frame");
    group.sample_size(10);
    for n in [10usize, 50] {
        let hyps = boxes(n);
        group.bench_with_input(BenchmarkId::new("dim outside the members", n), &hyps, |b, hyps| {
            b.iter(|| {
                let batch = highlight::dim_outside(&pixels, hyps, 0.3).unwrap();
                black_box(tower.forward(&batch).unwrap())
            })
        });
        group.bench_with_input(BenchmarkId::new("bias the pooling head", n), &hyps, |b, hyps| {
            b.iter(|| {
                let hidden = tower.encode(&tower.embed(&pixels.unsqueeze(0).unwrap()).unwrap(), None).unwrap();
                let hidden = hidden.broadcast_as((hyps.len(), hidden.dim(1).unwrap(), hidden.dim(2).unwrap())).unwrap();
                let bias = highlight::pool_bias(hyps, side, cfg.patch_size, 4.0, &Device::Cpu).unwrap();
                black_box(tower.pool(&hidden.contiguous().unwrap(), Some(&bias)).unwrap())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
