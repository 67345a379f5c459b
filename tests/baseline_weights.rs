//! The shipped regression baseline (`weights/regression/`) loads and reproduces the
//! figures recorded in its provenance note on a fixed set: the first 200 scenes of the
//! validation set (`groupjoin simulate --count 2000 --seed 2`), regenerated here.

use std::path::Path;

use groupjoin::goal::regression::Regression;
use groupjoin_data::oracle::Baseline;
use groupjoin_eval::poses::score;
use groupjoin_sim::{SimParams, scene_at};

/// Pose validity on the fixed set, percent, as recorded in weights/regression/PROVENANCE.md.
const REGRESSION_POSE_200: f64 = 29.5;
const HANDCRAFTED_POSE_200: f64 = 92.5;

#[test]
fn shipped_regression_reproduces_its_recorded_figures() {
    let weights = Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/regression");
    let model = Regression::load(&weights).expect("the shipped weights load");
    assert_eq!(model.models.iter().map(|(n, _)| *n).collect::<Vec<_>>(), (2..=12).collect::<Vec<_>>());
    let scenes: Vec<_> = (0..200).map(|i| scene_at(2, i, "sim_", &SimParams::default()).unwrap()).collect();
    let pose = |b: &Baseline| score(&scenes, 1, |s| b.poses(s, 1)).unwrap().rows.last().unwrap().pose.mean;
    let regression = pose(&Baseline::Regression(model));
    let handcrafted = pose(&Baseline::Handcrafted);
    eprintln!("regression {regression:.2} %, handcrafted {handcrafted:.2} %");
    assert!((regression - REGRESSION_POSE_200).abs() < 1e-9, "regression: {regression}");
    assert!((handcrafted - HANDCRAFTED_POSE_200).abs() < 1e-9, "handcrafted: {handcrafted}");
}
