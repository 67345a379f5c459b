//! The shipped ranker (`weights/ranker/`) loads and reproduces the figures its
//! `PROVENANCE.md` records on a fixed set: the first 200 held-out grounding scenes
//! (seed 13), grounded end to end through `Pipeline::join_goal` (its candidates, the
//! viewpoint, the count prior and the calibration's "no group fits", which answers
//! with an empty group), and the recorded calibration loads.

use groupjoin::scene::LoadedScene;
use groupjoin::{Observation, Pipeline};
use groupjoin_eval::grounding::GroundingTally;
use groupjoin_sim::{SimParams, detailed_at};

/// Recorded in `weights/ranker/PROVENANCE.md`.
const F1: f64 = 0.9670;
const TOPOLOGY: f64 = 0.9900;
/// Of the 200, how many the calibration calls "no group fits" (all have their group).
const NO_FIT: usize = 1;
/// The calibration's best-score threshold, and its evidence model's threshold on the
/// probability of absence (`calibration.json`).
const NO_FIT_BELOW: f64 = -0.4727;
const ABSENT_THRESHOLD: f64 = 0.9382;

#[test]
fn shipped_ranker_reproduces_its_recorded_figures() {
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir()).unwrap();
    let ranker = groupjoin::ranker::Ranker::from_dir(groupjoin::default_weights_dir().join("ranker")).unwrap();
    let confidence = ranker.confidence();
    assert!(confidence.fitted && (confidence.no_fit_below - NO_FIT_BELOW).abs() < 1e-4, "{confidence:?}");
    let absent = confidence.absent.as_ref().expect("the shipped calibration has its evidence model");
    assert!((absent.threshold - ABSENT_THRESHOLD).abs() < 1e-4, "{absent:?}");
    let params = SimParams::grounding();
    let mut tally = GroundingTally::default();
    let mut no_fit = 0;
    for i in 0..200 {
        let sim = detailed_at(13, i, "ground_test_", &params).unwrap();
        let truth = sim.scene.truth.clone().unwrap();
        let loaded = LoadedScene::from_scene("memory.json", sim.scene).unwrap();
        let goal = pipeline.join_goal(&Observation::from_scene(&loaded), &loaded.scene.instruction).unwrap();
        let candidates: Vec<Vec<u32>> = goal.hypotheses.iter().map(|h| h.members.clone()).collect();
        no_fit += usize::from(!goal.found());
        tally.add(&goal.group, &truth.group, &candidates, goal.topology.map(|t| (t, truth.topology)));
    }
    let f1 = tally.prf().2;
    let topology = tally.topology_accuracy().unwrap();
    eprintln!("F1 {f1:.4}, topology {topology:.4}, no group fits {no_fit}");
    assert_eq!(no_fit, NO_FIT);
    assert!((f1 - F1).abs() < 0.005, "F1 {f1:.4}, recorded {F1}");
    assert!((topology - TOPOLOGY).abs() < 0.005, "topology {topology:.4}, recorded {TOPOLOGY}");
}
