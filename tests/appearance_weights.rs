//! The shipped appearance cue (`weights/appearance/`) loads and reproduces the figures
//! its `PROVENANCE.md` records on a fixed set, end to end through `Pipeline::join_goal`:
//! the first 60 in-distribution broad grounding scenes of seed 13, dressed and named by
//! the target's clothing colour, and again named by a thing one member carries
//! (`groupjoin_data::appearance::seen_scenes`' streams), the robot turned to the target,
//! its one forward camera rendered, every person tracked and what they wear and carry
//! read from the frame; and the first 60 of the shifted split's (held-out templates,
//! colour and thing names, harsher light). The same in-distribution scenes with
//! their geometric instructions ground the same groups with the cue as without it, and
//! with an instruction naming a colour nobody wears they are answered "no group fits".

use groupjoin::geometry::render::render_rgbd;
use groupjoin::geometry::{PlacementParams, Pose2};
use groupjoin::scene::{GroundingStatus, LoadedScene};
use groupjoin::{Observation, Pipeline, Rgbd};
use groupjoin_data::appearance::unworn_colours;
use groupjoin_eval::grounding::GroundingTally;
use groupjoin_sim::appearance::{Lighting, Reference, Rig, dress, instruction, world};
use groupjoin_sim::{SimParams, Split, detailed_at};
use rand::{RngExt, SeedableRng};

/// Recorded in `weights/appearance/PROVENANCE.md`: F1 on the fixed sets by clothing
/// colour and by a carried thing, with the cue and without it, in distribution and on the
/// shifted split; and the least gain the cue must bring on each (held-out thing names
/// are where it helps least; on the shifted clothing set the gain is 0.199 over the
/// ranker's run 6, whose geometry alone does better there, so its bound is 0.19).
const RECORDED: [(Split, Reference, (f64, f64), f64); 4] = [
    (Split::InDistribution, Reference::Clothing, (0.9718, 0.7357), 0.2),
    (Split::Shifted, Reference::Clothing, (0.9049, 0.7059), 0.19),
    (Split::InDistribution, Reference::Carried, (0.8921, 0.5135), 0.2),
    (Split::Shifted, Reference::Carried, (0.6392, 0.5733), 0.05),
];

/// Recorded too: of the in-distribution scenes with a colour nobody wears, how many there
/// are and how many the cue answers "no group fits"; and how many of the 60 named by
/// their target's colour it wrongly answers so, in distribution and on the shifted split.
const RECORDED_ABSENT: (usize, usize, [usize; 2]) = (49, 40, [0, 3]);

/// One scene of a fixed set.
struct Case {
    observation: Observation,
    /// Naming the target by its appearance.
    by_look: String,
    /// The scene's own geometric instruction.
    geometric: String,
    /// Naming a colour nobody in the scene wears, where one is left.
    absent: Option<String>,
    truth: Vec<u32>,
}

fn fixed_set(split: Split, reference: Reference) -> Vec<Case> {
    let params = SimParams::broad_grounding(split);
    let camera = Rig { cameras: 1, width: 320, height: 240, ..Rig::default() }.cameras().unwrap()[0];
    (0..60)
        .map(|i| {
            let mut sim = detailed_at(13, i, "appearance_", &params).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13 ^ 0xA991_EA2A);
            rng.set_stream(i as u64);
            let dressed = dress(&mut rng, &sim, split, reference);
            let lighting = Lighting::random(&mut rng, split);
            let unworn = unworn_colours(&dressed.palette);
            let absent = (!unworn.is_empty()).then(|| {
                let colour = unworn[rng.random_range(0..unworn.len())];
                instruction(&mut rng, split, &sim, colour)
            });
            let truth = sim.scene.truth.clone().unwrap().group;
            let members: Vec<_> = sim.scene.people.iter().filter(|p| truth.contains(&p.id)).collect();
            let n = members.len() as f64;
            let (cx, cy) =
                members.iter().filter_map(|p| p.position()).fold((0.0, 0.0), |a, q| (a.0 + q.x / n, a.1 + q.y / n));
            let r = sim.scene.robot.pose();
            let robot = Pose2::new(r.x, r.y, (cy - r.y).atan2(cx - r.x));
            sim.scene.robot.yaw = robot.yaw;
            let frame = render_rgbd(&world(&sim.scene, &dressed, &lighting, 20.0), &camera, &robot, 0.001).unwrap();
            let geometric = sim.scene.instruction.clone();
            let loaded = LoadedScene::from_scene("memory.json", sim.scene).unwrap();
            let mut observation = Observation::from_scene(&loaded);
            observation.rgbd =
                Some(Rgbd { camera, depth: frame.depth, placement: PlacementParams::default(), rgb: Some(frame.rgb) });
            Case { observation, by_look: dressed.instruction.unwrap(), geometric, absent, truth }
        })
        .collect()
}

/// F1 on `set` with the instructions `pick` chooses, the groups grounded, and how many
/// were answered "no group fits".
fn f1(pipeline: &Pipeline, set: &[Case], pick: impl Fn(&Case) -> &str) -> (f64, Vec<Vec<u32>>, usize) {
    let mut tally = GroundingTally::default();
    let (mut groups, mut no_fit) = (Vec::new(), 0);
    for case in set {
        let goal = pipeline.join_goal(&case.observation, pick(case)).unwrap();
        let candidates: Vec<Vec<u32>> = goal.hypotheses.iter().map(|h| h.members.clone()).collect();
        no_fit += usize::from(goal.grounding.is_some_and(|g| g.status == GroundingStatus::NoGroupFits));
        // "No group fits" grounds nobody: a miss here, as an empty group.
        tally.add(&goal.group, &case.truth, &candidates, None);
        groups.push(goal.group);
    }
    (tally.prf().2, groups, no_fit)
}

#[test]
fn shipped_appearance_cue_reproduces_its_recorded_figures() {
    let dir = groupjoin::default_weights_dir();
    let with = Pipeline::from_dir(&dir).unwrap();
    let without = Pipeline::from_dir(&dir).unwrap().with_appearance(None);
    let (mut failed, mut wrongly) = (Vec::new(), [0; 2]);
    for (split, reference, recorded, gain) in RECORDED {
        let set = fixed_set(split, reference);
        let (fused, _, no_fit) = f1(&with, &set, |c| &c.by_look);
        if reference == Reference::Clothing {
            wrongly[usize::from(split == Split::Shifted)] = no_fit;
        }
        let (geometry, ..) = f1(&without, &set, |c| &c.by_look);
        eprintln!("{split:?}, {reference:?}: F1 {fused:.4} with the cue, {geometry:.4} without");
        if (fused - recorded.0).abs() >= 1e-3 || (geometry - recorded.1).abs() >= 1e-3 || fused < geometry + gain {
            failed.push((split, reference, fused, geometry));
        }
    }
    assert!(failed.is_empty(), "recorded {RECORDED:?}, measured {failed:?}");
    let set = fixed_set(Split::InDistribution, Reference::Clothing);
    let (_, with_groups, _) = f1(&with, &set, |c| &c.geometric);
    let (_, without_groups, _) = f1(&without, &set, |c| &c.geometric);
    let same = with_groups.iter().zip(&without_groups).filter(|(a, b)| a == b).count();
    assert!(same >= 59, "geometric instructions: {same} of 60 ground the same group with the cue");
    let absent: Vec<Case> = set.into_iter().filter(|c| c.absent.is_some()).collect();
    let (.., caught) = f1(&with, &absent, |c| c.absent.as_deref().unwrap_or_default());
    eprintln!("a colour nobody wears: {caught} of {} answered no group fits; {wrongly:?} of 60 wrongly", absent.len());
    assert_eq!((absent.len(), caught, wrongly), RECORDED_ABSENT);
    assert!(caught * 10 >= absent.len() * 8, "most scenes naming an unworn colour are answered no group fits");
}
