//! The shipped joiners' preference (`weights/preference/`) loads and reproduces the
//! figures its `PROVENANCE.md` records: on the first simulated validation conversations
//! (regenerated here, so the check runs anywhere), and on CoffeeBreak's real
//! leave-one-out scenes when the F-formation recordings lie beside the repository
//! (`../shared/data/fformation`, as on the machines that trained it).

use std::path::{Path, PathBuf};

use groupjoin::eval::fformation::{Dataset, leave_one_out_scenes};
use groupjoin::goal::{GoalModel, Preference};
use groupjoin::scene::{Scene, Topology};
use groupjoin::text::TextEncoder;
use groupjoin_data::oracle::GoalPredictor;
use groupjoin_eval::poses::score;
use groupjoin_sim::{SimParams, scene_at};

/// Of the first 100 validation scenes (`groupjoin simulate --count 2000 --seed 2`), the
/// conversations: how many, the lowest mode's pose validity (%) with the rule filter,
/// and its median distance to the simulator's joiner slot (m).
const SIM_CONVERSATIONS: usize = 34;
const SIM_POSE: f64 = 100.0;
const SIM_MEDIAN: f64 = 0.1358;
/// CoffeeBreak's 459 leave-one-out scenes (in the training set of the shipped weights):
/// the lowest mode's median distance to the real person (m).
const COFFEEBREAK_MEDIAN: f64 = 0.6331;

fn dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("weights").join(name)
}

fn predictor() -> GoalPredictor {
    GoalPredictor {
        model: GoalModel::from_dir(dir("goal")).unwrap(),
        text: TextEncoder::from_dir(dir("text-encoder")).unwrap(),
        preference: Some(Preference::from_dir(dir("preference")).expect("the shipped preference loads")),
        rule_filter: true,
    }
}

fn lowest_modes(goal: &GoalPredictor, scenes: &[Scene]) -> (f64, f64) {
    let report = score(scenes, 1, |s| goal.poses(s, 3, false, 0).unwrap()).unwrap();
    (report.rows.last().unwrap().pose.mean, report.agreement.median)
}

#[test]
fn shipped_preference_reproduces_its_recorded_figures() {
    let goal = predictor();
    let scenes: Vec<Scene> = (0..100)
        .map(|i| scene_at(2, i, "sim_", &SimParams::default()).unwrap())
        .filter(|s| s.truth.as_ref().is_some_and(|t| t.topology == Topology::Conversation))
        .collect();
    let (pose, median) = lowest_modes(&goal, &scenes);
    eprintln!(
        "{} simulated conversations: lowest mode {pose:.2} %, median to the joiner slot {median:.4} m",
        scenes.len()
    );
    assert_eq!(scenes.len(), SIM_CONVERSATIONS);
    assert!((pose - SIM_POSE).abs() < 1e-6, "{pose}");
    assert!((median - SIM_MEDIAN).abs() < 1e-3, "{median}");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/fformation/coffeebreak.json");
    if !data.exists() {
        eprintln!("{} is not here: the real-data figure is not checked", data.display());
        return;
    }
    let real = leave_one_out_scenes(&Dataset::load(&data).unwrap());
    let (_, median) = lowest_modes(&goal, &real);
    eprintln!("CoffeeBreak: median to the real person {median:.4} m");
    assert!((median - COFFEEBREAK_MEDIAN).abs() < 1e-3, "{median}");
}
