//! The shipped ranker (`weights/ranker/`) and the previous one
//! (`weights/ranker-per-hypothesis/`) load and reproduce the figures their
//! `PROVENANCE.md` records on a fixed set: the first 200 held-out grounding scenes
//! (seed 13), grounded end to end through `Pipeline::join_goal` (its candidates, the
//! viewpoint, the count prior and the calibration's "no group fits", which answers
//! with an empty group), and the recorded calibration loads.

use groupjoin::ranker::model::Readout;
use groupjoin::scene::LoadedScene;
use groupjoin::{Observation, Pipeline};
use groupjoin_eval::grounding::GroundingTally;
use groupjoin_sim::{SimParams, detailed_at};

/// Figures a ranker's `PROVENANCE.md` records on the fixed set, and its calibration's
/// thresholds (`calibration.json`).
struct Recorded {
    f1: f64,
    topology: f64,
    /// Of the 200, how many the calibration calls "no group fits" (all have their group).
    no_fit: usize,
    /// The best-score threshold.
    no_fit_below: f64,
    /// The evidence model's threshold on the probability of absence.
    absent_threshold: f64,
}

/// Recorded in `weights/ranker/PROVENANCE.md`.
const SHIPPED: Recorded =
    Recorded { f1: 0.9825, topology: 0.9900, no_fit: 0, no_fit_below: -0.5488, absent_threshold: 0.9551 };

#[test]
fn shipped_ranker_reproduces_its_recorded_figures() {
    reproduces("ranker", Readout::Shared, &SHIPPED);
}

/// Recorded in `weights/ranker-per-hypothesis/PROVENANCE.md`: the ranker shipped before
/// the shared readout, kept as the baseline the benches and notes compare with.
const PER_HYPOTHESIS: Recorded =
    Recorded { f1: 0.9670, topology: 0.9900, no_fit: 1, no_fit_below: -0.4727, absent_threshold: 0.9382 };

#[test]
fn the_previous_per_hypothesis_ranker_reproduces_its_recorded_figures() {
    reproduces("ranker-per-hypothesis", Readout::PerHypothesis, &PER_HYPOTHESIS);
}

/// Loads `weights/<name>/` into a pipeline with the shipped text encoder and goal
/// decoder, and checks its readout, its calibration and its figures on the fixed set.
fn reproduces(name: &str, readout: Readout, recorded: &Recorded) {
    let dir = groupjoin::default_weights_dir();
    let ranker = groupjoin::ranker::Ranker::from_dir(dir.join(name)).unwrap();
    assert_eq!(ranker.model().config().readout, readout);
    let confidence = ranker.confidence();
    assert!(confidence.fitted && (confidence.no_fit_below - recorded.no_fit_below).abs() < 1e-4, "{confidence:?}");
    let absent = confidence.absent.as_ref().expect("the calibration has its evidence model");
    assert!((absent.threshold - recorded.absent_threshold).abs() < 1e-4, "{absent:?}");
    let text = groupjoin::text::TextEncoder::from_dir(dir.join("text-encoder")).unwrap();
    let goal = groupjoin::goal::GoalModel::from_dir(dir.join("goal")).unwrap();
    let pipeline = Pipeline::from_parts(text, ranker, goal);
    let (f1, topology, no_fit) = fixed_set(&pipeline);
    eprintln!("{name}: F1 {f1:.4}, topology {topology:.4}, no group fits {no_fit}");
    assert_eq!(no_fit, recorded.no_fit);
    assert!((f1 - recorded.f1).abs() < 0.005, "F1 {f1:.4}, recorded {}", recorded.f1);
    assert!((topology - recorded.topology).abs() < 0.005, "topology {topology:.4}, recorded {}", recorded.topology);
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
