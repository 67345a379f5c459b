//! Joins the group a scene's instruction names: grounds it among the spectral candidates,
//! predicts the energy-orientation map, prints the group, the best-ranked candidates and
//! the best poses, and writes the map as a PNG.
//!
//! `cargo run --release --example join -- examples/scenes/two_groups.json`
//!
//! Sample scenes: `queue_coffee.json`, `conversation_fountain.json`,
//! `audience_stage.json`, `two_groups.json` (the instruction decides between a queue and
//! a conversation) and `queue_coffee_rgbd.json` (people placed from boxes and depth).

use anyhow::Context;
use groupjoin::prelude::*;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "examples/scenes/two_groups.json".to_owned());
    let t = std::time::Instant::now();
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir())?;
    println!("models loaded in {:.0} ms", t.elapsed().as_secs_f64() * 1e3);

    let loaded = LoadedScene::load(&path).with_context(|| format!("loading {path}"))?;
    let observation = Observation::from_scene(&loaded);
    let instruction = &loaded.scene.instruction;
    let goal = pipeline.join_goal(&observation, instruction)?;

    println!("\"{instruction}\"");
    let topology = goal.topology.map_or("unknown".to_owned(), |t| t.to_string());
    println!("grounded group {:?}, a {topology}", goal.group);
    println!("best candidates:");
    for h in goal.hypotheses.iter().take(3) {
        println!("  {:+.3}  {:?}", h.score, h.members);
    }
    println!("best joining poses (lowest energy first):");
    for p in goal.modes.iter().take(3) {
        println!("  x {:+.2} m  y {:+.2} m  yaw {:+.2} rad  energy {:+.3}", p.pose.x, p.pose.y, p.pose.yaw, p.energy);
    }
    let t = goal.timing;
    println!(
        "timing: project {:.1} ms, hypotheses {:.1} ms, text {:.1} ms, ranking {:.1} ms, goal {:.1} ms, total {:.1} ms",
        t.project, t.hypotheses, t.text, t.ranking, t.goal, t.total
    );

    let dir = std::path::Path::new("target/groupjoin-examples");
    std::fs::create_dir_all(dir)?;
    let file = dir.join(format!("{}.png", loaded.scene.name));
    goal.save_picture(&observation, &loaded.scene.instruction, &file)?;
    println!("picture: {}", file.display());
    Ok(())
}
