//! The shipped appearance cue (`weights/appearance/`) loads and reproduces the figures
//! its `PROVENANCE.md` records on a fixed set, end to end through `Pipeline::join_goal`:
//! the first 60 in-distribution broad grounding scenes of seed 13, dressed and named by
//! the target's clothing colour (`groupjoin_data::appearance::seen_scenes`' streams), the
//! robot turned to the target, its one forward camera rendered, every person tracked and
//! their colour read from the frame; and the first 60 of the shifted split's (held-out
//! templates and colour names, harsher light). The same in-distribution scenes with
//! their geometric instructions ground the same groups with the cue as without it.

use groupjoin::geometry::render::render_rgbd;
use groupjoin::geometry::{PlacementParams, Pose2};
use groupjoin::scene::LoadedScene;
use groupjoin::{Observation, Pipeline, Rgbd};
use groupjoin_eval::grounding::GroundingTally;
use groupjoin_sim::appearance::{Lighting, Rig, dress, world};
use groupjoin_sim::{SimParams, Split, detailed_at};
use rand::SeedableRng;

/// Recorded in `weights/appearance/PROVENANCE.md`: F1 on the fixed sets by clothing
/// colour, with the cue and without it, in distribution and on the shifted split.
const RECORDED: [(Split, (f64, f64)); 2] =
    [(Split::InDistribution, (0.9587, 0.6400)), (Split::Shifted, (0.9296, 0.6386))];

/// The fixed set's observations: (observation, colour instruction, geometric instruction,
/// truth).
fn fixed_set(split: Split) -> Vec<(Observation, String, String, Vec<u32>)> {
    let params = SimParams::broad_grounding(split);
    let camera = Rig { cameras: 1, width: 320, height: 240, ..Rig::default() }.cameras().unwrap()[0];
    (0..60)
        .map(|i| {
            let mut sim = detailed_at(13, i, "appearance_", &params).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13 ^ 0xA991_EA2A);
            rng.set_stream(i as u64);
            let dressed = dress(&mut rng, &sim, split, true);
            let lighting = Lighting::random(&mut rng, split);
            let truth = sim.scene.truth.clone().unwrap().group;
            let members: Vec<_> = sim.scene.people.iter().filter(|p| truth.contains(&p.id)).collect();
            let n = members.len() as f64;
            let (cx, cy) =
                members.iter().filter_map(|p| p.position()).fold((0.0, 0.0), |a, q| (a.0 + q.x / n, a.1 + q.y / n));
            let r = sim.scene.robot.pose();
            let robot = Pose2::new(r.x, r.y, (cy - r.y).atan2(cx - r.x));
            sim.scene.robot.yaw = robot.yaw;
            let frame =
                render_rgbd(&world(&sim.scene, &dressed.colours, &lighting, 20.0), &camera, &robot, 0.001).unwrap();
            let geometric = sim.scene.instruction.clone();
            let loaded = LoadedScene::from_scene("memory.json", sim.scene).unwrap();
            let mut observation = Observation::from_scene(&loaded);
            observation.rgbd =
                Some(Rgbd { camera, depth: frame.depth, placement: PlacementParams::default(), rgb: Some(frame.rgb) });
            (observation, dressed.instruction.unwrap(), geometric, truth)
        })
        .collect()
}

fn f1(pipeline: &Pipeline, set: &[(Observation, String, String, Vec<u32>)], colour: bool) -> (f64, Vec<Vec<u32>>) {
    let mut tally = GroundingTally::default();
    let mut groups = Vec::new();
    for (observation, by_colour, geometric, truth) in set {
        let text = if colour { by_colour } else { geometric };
        let goal = pipeline.join_goal(observation, text).unwrap();
        let candidates: Vec<Vec<u32>> = goal.hypotheses.iter().map(|h| h.members.clone()).collect();
        tally.add(&goal.group, truth, &candidates, None);
        groups.push(goal.group);
    }
    (tally.prf().2, groups)
}

#[test]
fn shipped_appearance_cue_reproduces_its_recorded_figures() {
    let dir = groupjoin::default_weights_dir();
    let with = Pipeline::from_dir(&dir).unwrap();
    let without = Pipeline::from_dir(&dir).unwrap().with_appearance(None);
    let mut failed = Vec::new();
    for (split, recorded) in RECORDED {
        let set = fixed_set(split);
        let (fused, _) = f1(&with, &set, true);
        let (geometry, _) = f1(&without, &set, true);
        eprintln!("{split:?}, by clothing colour: F1 {fused:.4} with the cue, {geometry:.4} without");
        if (fused - recorded.0).abs() >= 1e-3 || (geometry - recorded.1).abs() >= 1e-3 || fused < geometry + 0.1 {
            failed.push((split, fused, geometry));
        }
    }
    assert!(failed.is_empty(), "recorded {RECORDED:?}, measured {failed:?}");
    let set = fixed_set(Split::InDistribution);
    let (_, with_groups) = f1(&with, &set, false);
    let (_, without_groups) = f1(&without, &set, false);
    let same = with_groups.iter().zip(&without_groups).filter(|(a, b)| a == b).count();
    assert!(same >= 59, "geometric instructions: {same} of 60 ground the same group with the cue");
}
