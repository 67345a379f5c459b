//! The shipped goal decoder (`weights/goal/`) loads, reproduces the validation figures
//! recorded in its provenance note on a fixed set, and listens to the instruction.

use std::path::{Path, PathBuf};

use groupjoin::geometry::{Person, math::Point2};
use groupjoin::goal::{GoalInput, GoalModel};
use groupjoin::text::TextEncoder;
use groupjoin_data::oracle::GoalPredictor;
use groupjoin_eval::poses::score;
use groupjoin_sim::{SimParams, scene_at};

/// Figures on the first 100 validation scenes (`groupjoin simulate --count 2000 --seed 2`),
/// as recorded in weights/goal/PROVENANCE.md: pose validity of the lowest-energy mode, and
/// of 10 samples (seed 0) as mean over the sample indices, each pose through the energy
/// cut-off and the clearance check as the pipeline returns them; and the lowest mode's
/// median distance to the simulator's joiner slot (m), which tells these weights from
/// any others that also score 100 %.
const MODE_POSE_100: f64 = 100.0;
const SAMPLE_POSE_100: f64 = 100.0;
const MODE_MEDIAN_100: f64 = 0.3396;

fn dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("weights").join(name)
}

fn predictor() -> GoalPredictor {
    GoalPredictor {
        model: GoalModel::from_dir(dir("goal")).expect("the shipped goal weights load"),
        text: TextEncoder::from_dir(dir("text-encoder")).unwrap(),
        preference: None,
        rule_filter: false,
    }
}

#[test]
fn shipped_goal_decoder_reproduces_its_recorded_figures() {
    let goal = predictor();
    let scenes: Vec<_> = (0..100).map(|i| scene_at(2, i, "sim_", &SimParams::default()).unwrap()).collect();
    let modes = score(&scenes, 1, |s| goal.poses(s, 1, false, 0).unwrap()).unwrap();
    let samples = score(&scenes, 10, |s| goal.poses(s, 10, true, 0).unwrap()).unwrap();
    let (m, s) = (modes.rows.last().unwrap().pose.mean, samples.rows.last().unwrap().pose.mean);
    let median = modes.agreement.median;
    eprintln!("lowest mode {m:.2} % (median to the joiner slot {median:.4} m), 10 samples {s:.2} %");
    assert!((m - MODE_POSE_100).abs() < 1e-6, "lowest mode: {m}");
    assert!((s - SAMPLE_POSE_100).abs() < 1e-6, "samples: {s}");
    assert!((median - MODE_MEDIAN_100).abs() < 1e-3, "median: {median}");
}

#[test]
fn one_line_of_people_is_a_queue_or_an_audience_as_the_instruction_says() {
    let goal = predictor();
    // Five people in a line along x, 0.8 m apart, all facing +x: the head at x = 0.
    let line: Vec<Person> = (0..5).map(|i| Person::new(i, Point2::new(-0.8 * i as f64, 0.0), Some(0.0))).collect();
    let map_for = |text: &str, in_line: bool| {
        let emb = goal.text.embed(text).unwrap();
        let input = GoalInput { in_line, ..GoalInput::new(&line, &[], &[], 0.3, &emb) };
        goal.model.predict(&input).unwrap()
    };
    // Given in line order, as a `JoinContext` of a queue gives it, the queue is joined
    // behind its tail (x = -3.2), on its axis.
    let q = map_for("Join the queue.", true).modes(1)[0].pose;
    assert!(q.x < -3.6 && q.y.abs() < 0.2, "queue in line order: {q:?}");
    // Not in line order, the decoder sees the group's frame, which training no longer
    // gives a queue: its map has two lobes beside the axis (0.4 to 0.5 m off it with the
    // weights of 2026-12-24 and before). The spot must still be behind the tail by the
    // rules: within 0.5 to 1.2 m of it and 60 degrees of the line's axis.
    let queue = map_for("Join the queue.", false);
    let audience = map_for("Join the audience watching the singer.", false);
    let q = queue.modes(1)[0].pose;
    let (dx, dy) = (q.x + 3.2, q.y);
    let (dist, off_axis) = (dx.hypot(dy), dy.atan2(-dx).abs().to_degrees());
    assert!(dx < 0.0 && (0.5..=1.2).contains(&dist) && off_axis <= 60.0, "queue: {q:?}");
    // An audience can also be joined beside its viewers; a queue cannot. Compare the two
    // maps beside the middle of the line.
    for y in [-0.9, 0.9] {
        let beside = Point2::new(-1.6, y);
        let (eq, ea) = (queue.energy_at(&beside).unwrap(), audience.energy_at(&beside).unwrap());
        eprintln!("beside the line at y = {y}: queue map {eq:.3}, audience map {ea:.3}");
        assert!(ea < 0.0, "the audience map should call the side of the line joinable: {ea}");
        assert!(eq > ea + 0.3, "the queue map should not: queue {eq}, audience {ea}");
    }
}
