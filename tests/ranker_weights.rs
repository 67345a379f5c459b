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
    let (f1, topology, no_fit) = fixed_set(&pipeline);
    eprintln!("F1 {f1:.4}, topology {topology:.4}, no group fits {no_fit}");
    assert_eq!(no_fit, NO_FIT);
    assert!((f1 - F1).abs() < 0.005, "F1 {f1:.4}, recorded {F1}");
    assert!((topology - TOPOLOGY).abs() < 0.005, "topology {topology:.4}, recorded {TOPOLOGY}");
}

/// The shared-readout candidate (`weights/ranker-shared/`, not shipped: see its
/// `PROVENANCE.md`): recorded there on the same fixed set.
const SHARED_F1: f64 = 0.9815;
const SHARED_TOPOLOGY: f64 = 0.9950;
const SHARED_NO_FIT: usize = 0;
const SHARED_NO_FIT_BELOW: f64 = -0.5458;
const SHARED_ABSENT_THRESHOLD: f64 = 0.8960;

#[test]
fn the_shared_readout_candidate_reproduces_its_recorded_figures() {
    let dir = groupjoin::default_weights_dir();
    let ranker = groupjoin::ranker::Ranker::from_dir(dir.join("ranker-shared")).unwrap();
    assert_eq!(ranker.model().config().readout, groupjoin::ranker::model::Readout::Shared);
    let confidence = ranker.confidence();
    assert!((confidence.no_fit_below - SHARED_NO_FIT_BELOW).abs() < 1e-4, "{confidence:?}");
    let absent = confidence.absent.as_ref().expect("the candidate's calibration has its evidence model");
    assert!((absent.threshold - SHARED_ABSENT_THRESHOLD).abs() < 1e-4, "{absent:?}");
    let text = groupjoin::text::TextEncoder::from_dir(dir.join("text-encoder")).unwrap();
    let goal = groupjoin::goal::GoalModel::from_dir(dir.join("goal")).unwrap();
    let pipeline = Pipeline::from_parts(text, ranker, goal);
    let (f1, topology, no_fit) = fixed_set(&pipeline);
    eprintln!("F1 {f1:.4}, topology {topology:.4}, no group fits {no_fit}");
    assert_eq!(no_fit, SHARED_NO_FIT);
    assert!((f1 - SHARED_F1).abs() < 0.005, "F1 {f1:.4}, recorded {SHARED_F1}");
    assert!((topology - SHARED_TOPOLOGY).abs() < 0.005, "topology {topology:.4}, recorded {SHARED_TOPOLOGY}");
}

/// F1, topology accuracy and "no group fits" answers of `pipeline` on the fixed set.
fn fixed_set(pipeline: &Pipeline) -> (f64, f64, usize) {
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
    (tally.prf().2, tally.topology_accuracy().unwrap(), no_fit)
}
