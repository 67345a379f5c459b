//! Places the people of a scene on the ground plane (from tracker positions, or from
//! their boxes and the depth image) and prints them with the scene's truth.
//!
//! `cargo run --release --example place_people -- examples/scenes/queue_coffee_rgbd.json`

use anyhow::Context;
use groupjoin::geometry::PlacementParams;
use groupjoin::scene::{LoadedScene, PlacementSource};

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).unwrap_or_else(|| "examples/scenes/queue_coffee_rgbd.json".to_owned());
    let loaded = LoadedScene::load(&path).with_context(|| format!("loading {path}"))?;
    let scene = &loaded.scene;
    println!("scene {:?}: \"{}\"", scene.name, scene.instruction);
    println!("{} people, {} obstacles, {} landmarks", scene.people.len(), scene.obstacles.len(), scene.landmarks.len());
    println!("{:>4}  {:>7}  {:>7}  {:>7}  source", "id", "x [m]", "y [m]", "yaw");
    for p in loaded.place_people(&PlacementParams::default())? {
        let yaw = p.person.yaw.map_or_else(|| "unknown".to_owned(), |y| format!("{y:+.2}"));
        let source = match p.source {
            PlacementSource::Given => "given".to_owned(),
            PlacementSource::Depth(pl) => {
                format!(
                    "depth {:.2} m ({} of {} readings in the person's cluster)",
                    pl.depth, pl.cluster_pixels, pl.valid_pixels
                )
            }
        };
        let (x, y) = (p.person.position.x, p.person.position.y);
        println!("{:>4}  {x:>7.2}  {y:>7.2}  {yaw:>7}  {source}", p.person.id);
    }
    if let Some(truth) = &scene.truth {
        println!("truth: {} {:?}", truth.topology, truth.group);
    }
    Ok(())
}
