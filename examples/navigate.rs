//! Drives the robot to the group a scene's instruction names, in closed loop: noisy
//! perception of the people, grounding twice a second with the online update rule, the
//! people-aware DWA planner at 10 Hz, until the stop rule holds. Prints the goal
//! updates and the trial's metrics, and writes the trial picture.
//!
//! `cargo run --release --example navigate -- examples/scenes/conversation_fountain.json`

use anyhow::Context;
use groupjoin::navigation::{TrialConfig, run_trial};
use groupjoin::prelude::*;
use groupjoin_eval::navigation::score_trial;
use groupjoin_eval::picture::trial_picture;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "examples/scenes/conversation_fountain.json".to_owned());
    let pipeline = Pipeline::from_dir(groupjoin::default_weights_dir())?;
    let loaded = LoadedScene::load(&path).with_context(|| format!("loading {path}"))?;
    // Everyone on the ground plane: RGB-D people are placed from their boxes first.
    let mut scene = loaded.scene.clone();
    for (spec, p) in scene.people.iter_mut().zip(loaded.place_people(&PlacementParams::default())?) {
        (spec.x, spec.y) = (Some(p.person.position.x), Some(p.person.position.y));
    }

    let record = run_trial(&pipeline, &scene, &[], &TrialConfig::default())?;
    let t = &record.trajectory;
    println!("\"{}\"", scene.instruction);
    for g in &t.goal_updates {
        println!("  t {:5.1} s  goal x {:+.2} y {:+.2} yaw {:+.2}  ({})", g.t, g.x, g.y, g.yaw, g.reason);
    }
    let f = t.final_pose;
    println!(
        "group {:?}; {} after {:.1} s at x {:+.2} y {:+.2} yaw {:+.2}",
        t.group,
        if t.stopped { "stopped" } else { "time ran out" },
        t.time_s,
        f.x,
        f.y,
        f.yaw
    );
    println!(
        "planning p50 {:.2} ms, p99 {:.2} ms; grounding p50 {:.1} ms",
        t.timing_ms.plan_p50, t.timing_ms.plan_p99, t.timing_ms.perceive_p50
    );
    if scene.truth.is_some() {
        let o = score_trial(&scene, t, &record.people)?;
        println!(
            "success {}, collision {}, personal-space violation {:.1} s, closest approach {:.2} m",
            o.success, o.collision, o.psv, o.min_distance
        );
    }
    let dir = std::path::Path::new("target/groupjoin-examples");
    std::fs::create_dir_all(dir)?;
    let file = dir.join(format!("{}.trial.png", scene.name));
    trial_picture(&scene, t, &record.people, &file)?;
    println!("wrote {}", file.display());
    Ok(())
}
