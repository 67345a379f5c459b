//! Ranking every candidate (spectral + single-linkage) of a 20-person scene in one batched pass, with the
//! shipped (shared-readout) ranker and with the previous, per-hypothesis one
//! (`weights/ranker-per-hypothesis`), and how the time grows with the number of
//! hypotheses (criterion). The instruction is encoded once
//! outside the loop (it is shared with the goal decoder; `benches/text.rs` times it).
//! Group `appearance`: the offline clothing-colour cue on the same scene.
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

/// The offline appearance cue on the same scene: every person's colour read from a
/// rendered 320 x 240 frame, then the cue's gate, matches and the prior on every candidate.
fn appearance(c: &mut Criterion) {
    use groupjoin::geometry::appearance::{BODY_HEIGHT, BODY_RADIUS};
    use groupjoin::geometry::render::{Cylinder, RenderScene, render_rgbd};
    use groupjoin::geometry::{Camera, Intrinsics, Mount, PlacementParams};
    let dir = groupjoin::default_weights_dir();
    let model = groupjoin::ranker::appearance::AppearanceModel::from_dir(dir.join("appearance")).unwrap();
    let text = TextEncoder::from_dir(dir.join("text-encoder")).unwrap();
    let (mut obs, _) = common::scene(20);
    let people = obs.place().unwrap();
    let cands = spectral_and_linkage(&HypothesisParams::new().check().unwrap(), &people).unwrap();
    let centre = people.iter().fold(obs.robot.position(), |a, p| a + (p.position - obs.robot.position()) / 20.0);
    obs.robot.yaw = (centre.y - obs.robot.y).atan2(centre.x - obs.robot.x);
    let k = Intrinsics { width: 320, height: 240, fx: 120.0, fy: 120.0, cx: 159.5, cy: 119.5 };
    let camera = Camera::try_new(k, Mount { z: 1.3, pitch: 0.05, ..Mount::default() }).unwrap();
    let palette = [[205, 35, 35], [35, 70, 210], [35, 160, 60], [235, 215, 45]];
    let cylinders = people
        .iter()
        .enumerate()
        .map(|(i, p)| Cylinder {
            center: p.position,
            radius: BODY_RADIUS,
            base: 0.0,
            height: BODY_HEIGHT,
            color: palette[i % 4],
        })
        .collect();
    let world = RenderScene { cylinders, walls: vec![], floor_color: [150; 3], sky_color: [200; 3], max_range: 20.0 };
    let frame = render_rgbd(&world, &camera, &obs.robot, 0.001).unwrap();
    obs.rgbd = Some(groupjoin::Rgbd {
        camera,
        depth: frame.depth,
        placement: PlacementParams::default(),
        rgb: Some(frame.rgb),
    });
    let instruction = "Join the people in scarlet.";
    let embedding = text.embed(instruction).unwrap();
    let lexicon = groupjoin::text::colours::ColourLexicon::shared();
    let ids: Vec<u32> = people.iter().map(|p| p.id).collect();
    let seen = obs.looks(&people);
    let mut group = c.benchmark_group("appearance");
    group.bench_function(
        format!(
            "read the clothing and carried things of 20 people ({} seen) from a 320x240 frame",
            seen.iter().flatten().count()
        ),
        |b| b.iter(|| obs.looks(black_box(&people))),
    );
    group.bench_function("the colour an instruction names, by the xkcd table", |b| {
        b.iter(|| groupjoin::ranker::appearance::named_colour(lexicon, black_box(instruction)))
    });
    group.bench_function("a typing slip in the colour word", |b| {
        b.iter(|| groupjoin::ranker::appearance::named_colour(lexicon, black_box("Join the people in scralet.")))
    });
    let named = groupjoin::ranker::appearance::named_colour(lexicon, instruction);
    group.bench_function(format!("gate, matches and the prior on {} candidates", cands.len()), |b| {
        b.iter(|| {
            let cue = model.read(black_box(&embedding), named, &seen).unwrap();
            cue.prior(&ids, &cands, model.config().fusion_weight)
        })
    });
    group.finish();
}

criterion_group!(benches, bench, appearance);
criterion_main!(benches);
