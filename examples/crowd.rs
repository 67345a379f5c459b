//! A query in a crowd: a sample scene among `N` bystanders scattered within `R` metres
//! of the robot (seeded), answered with per-stage timings and the number of candidates.
//!
//! `cargo run --release --example crowd -- [N] [R] [REPEATS]` (defaults 200, 18 and 2; the
//! first query also encodes the instruction, later ones find it cached). Peak memory: run
//! it under `/usr/bin/time -v`.

use groupjoin::prelude::*;
use rand::SeedableRng;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(Ok(200), |a| a.parse())?;
    let radius: f64 = args.next().map_or(Ok(18.0), |a| a.parse())?;
    let repeats: usize = args.next().map_or(Ok(2), |a| a.parse())?;
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir())?;
    let loaded = LoadedScene::load("examples/scenes/two_groups.json")?;
    let mut observation = Observation::from_scene(&loaded);
    let mut placed: Vec<_> = observation.place()?.iter().map(|p| p.position).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let first = 1000 + placed.len() as u32;
    let missing = n.saturating_sub(placed.len());
    let crowd = groupjoin_sim::crowd::scatter(&mut rng, (observation.robot.position(), radius), &mut placed, missing);
    for (id, (p, yaw)) in (first..).zip(crowd) {
        observation.people.push(Detection::Tracked(Person::new(id, p, Some(yaw))));
    }
    let instruction = &loaded.scene.instruction;
    let scene_ids: Vec<u32> = loaded.scene.people.iter().map(|p| p.id).collect();
    for query in 0..repeats {
        match pipeline.join_goal(&observation, instruction) {
            Ok(goal) => {
                if query == 0 {
                    describe(&goal, &scene_ids);
                }
                let t = goal.timing;
                println!(
                    "{n} people: group {:?}, {} candidates; project {:.1} ms, hypotheses {:.1} ms, text {:.1} ms, ranking {:.1} ms, goal {:.1} ms, total {:.1} ms",
                    goal.group,
                    goal.hypotheses.len(),
                    t.project,
                    t.hypotheses,
                    t.text,
                    t.ranking,
                    t.goal,
                    t.total
                );
            }
            Err(e) => println!("{n} people: {e}"),
        }
    }
    Ok(())
}

/// The verdict, the best candidates, and the best-ranked candidate made only of the
/// sample scene's own people (the groups the instruction is about).
fn describe(goal: &JoinGoal, scene_ids: &[u32]) {
    let big = goal.hypotheses.iter().filter(|h| h.members.len() > 24).count();
    println!("candidates over 24 people (not ranked in a crowd): {big}");
    if let Some(g) = goal.grounding {
        println!("grounding: {:?}, probability {:.3}", g.status, g.probability);
    }
    for h in goal.hypotheses.iter().take(3) {
        println!("  score {:+.3}: {:?}", h.score, h.members);
    }
    let own = goal.hypotheses.iter().enumerate().find(|(_, h)| h.members.iter().all(|m| scene_ids.contains(m)));
    if let Some((rank, h)) = own {
        println!("best candidate of the sample scene's people: rank {rank}, score {:+.3}: {:?}", h.score, h.members);
    }
}
