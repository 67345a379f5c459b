//! Training targets of the goal decoder, from a scene's truth and the validity rules of
//! `metrics.md` (the paper leaves the energy target open).
//!
//! **The energy target** is a signed distance to the region the rules accept, in metres,
//! clipped: inside the valid region `-min(d_in, 0.4) / 0.4` (down to -1 at 0.4 m from its
//! edge), outside `min(d_out, 2) / 2` (up to 1 at 2 m away), where a cell is valid when a
//! pose at its centre with the heading the rule asks for is valid. Why:
//! - it is **multimodal by construction**: every valid spot of every gap of a
//!   conversation, and every free spot of an audience, inner ones included, is low. The
//!   paper's failure (preferring the outermost arc of an audience when inner spots were
//!   free) came from imitating where people stood; the rules, not demonstrations, define
//!   the target here;
//! - the **deepest** point of each valid region is the minimum, so the argmin and
//!   low-temperature samples sit away from the region's edges, where small errors would
//!   make a pose invalid;
//! - outside, the slope points towards the nearest valid region, which gives the network a
//!   gradient everywhere and not only on a thin band.
//!
//! **The heading target** is the rule's own heading at every cell (along the queue,
//! towards the centroid, towards the focal point), weighted fully inside and within
//! 0.5 m of the valid region and lightly elsewhere. Blocked cells (obstacles, people) get
//! no energy weight: inference masks them out anyway.

use groupjoin_geometry::{Obstacle, Person, Pose2};
use groupjoin_goal::features::{Features, GoalInput};
use groupjoin_goal::model::Config;
use groupjoin_goal::train::Sample;
use groupjoin_scene::Scene;

use crate::error::{EvalError, Result};
use crate::validity::Judge;

/// The group, the others and the obstacles of a scene with truth and positions.
pub fn scene_parts(scene: &Scene) -> Result<(Vec<Person>, Vec<Person>, Vec<Obstacle>)> {
    let truth = scene.truth.as_ref().ok_or_else(|| EvalError::Invalid {
        file: scene.name.clone().into(),
        field: "truth".into(),
        reason: "is missing".into(),
    })?;
    let mut members = Vec::new();
    let mut others = Vec::new();
    for p in &scene.people {
        let position = p.position().ok_or_else(|| EvalError::Invalid {
            file: scene.name.clone().into(),
            field: format!("people id {}", p.id),
            reason: "has no position".into(),
        })?;
        let person = Person::new(p.id, position, p.yaw);
        if truth.group.contains(&p.id) { members.push(person) } else { others.push(person) }
    }
    // Members in truth order (a queue's line order).
    members.sort_by_key(|m| truth.group.iter().position(|id| *id == m.id));
    let obstacles = scene.obstacles.iter().filter_map(|o| o.to_obstacle().ok()).collect();
    Ok((members, others, obstacles))
}

/// Chamfer distance (in cells) from every cell to the nearest cell where `seed` is true.
fn distance_to(seed: &[bool], size: usize) -> Vec<f32> {
    const D: f32 = 1.0;
    const DD: f32 = std::f32::consts::SQRT_2;
    let mut d: Vec<f32> = seed.iter().map(|&s| if s { 0.0 } else { f32::INFINITY }).collect();
    let idx = |x: usize, y: usize| y * size + x;
    for y in 0..size {
        for x in 0..size {
            let mut v = d[idx(x, y)];
            if x > 0 {
                v = v.min(d[idx(x - 1, y)] + D);
            }
            if y > 0 {
                v = v.min(d[idx(x, y - 1)] + D);
                if x > 0 {
                    v = v.min(d[idx(x - 1, y - 1)] + DD);
                }
                if x + 1 < size {
                    v = v.min(d[idx(x + 1, y - 1)] + DD);
                }
            }
            d[idx(x, y)] = v;
        }
    }
    for y in (0..size).rev() {
        for x in (0..size).rev() {
            let mut v = d[idx(x, y)];
            if x + 1 < size {
                v = v.min(d[idx(x + 1, y)] + D);
            }
            if y + 1 < size {
                v = v.min(d[idx(x, y + 1)] + D);
                if x + 1 < size {
                    v = v.min(d[idx(x + 1, y + 1)] + DD);
                }
                if x > 0 {
                    v = v.min(d[idx(x - 1, y + 1)] + DD);
                }
            }
            d[idx(x, y)] = v;
        }
    }
    d
}

/// A training sample of a scene with truth: features, the instruction embedding `text`,
/// and the targets described in the module docs.
pub fn goal_sample(scene: &Scene, text: Vec<f32>, cfg: &Config) -> Result<Sample> {
    let judge = Judge::from_scene(scene)?;
    let (members, others, obstacles) = scene_parts(scene)?;
    let input = GoalInput {
        members: &members,
        others: &others,
        obstacles: &obstacles,
        robot_radius: scene.robot.radius,
        text: &text,
    };
    let features = Features::new(&input, cfg.half, cfg.size, cfg.max_people);
    let (size, n) = (cfg.size, cfg.size * cfg.size);
    let mut valid = vec![false; n];
    let mut heading = vec![0.0f64; n];
    for iy in 0..size {
        for ix in 0..size {
            let i = iy * size + ix;
            let p = features.frame.cell_center(ix, iy);
            heading[i] = judge.target_heading(&p);
            valid[i] = judge.judge(&Pose2::new(p.x, p.y, heading[i])).pose();
        }
    }
    let cell = features.frame.cell_metres() as f32;
    let invalid: Vec<bool> = valid.iter().map(|v| !v).collect();
    let d_out = distance_to(&valid, size);
    let d_in = distance_to(&invalid, size);
    let mut target = vec![0.0f32; 3 * n];
    let mut weight = vec![0.0f32; 2 * n];
    let yaw0 = features.frame.pose.yaw;
    for i in 0..n {
        let e = if valid[i] {
            // A cell next to an invalid one is half a cell inside the region.
            -((d_in[i] - 0.5).max(0.0) * cell + 0.5 * cell).min(0.4) / 0.4
        } else if d_out[i].is_finite() {
            (d_out[i] * cell).min(2.0) / 2.0
        } else {
            1.0
        };
        target[i] = e;
        let local = heading[i] - yaw0;
        target[n + i] = local.cos() as f32;
        target[2 * n + i] = local.sin() as f32;
        weight[i] = if features.blocked(i) { 0.0 } else { 1.0 };
        weight[n + i] = if valid[i] || d_out[i] * cell <= 0.5 { 1.0 } else { 0.05 };
    }
    Ok(Sample { features, text, target, weight })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chamfer_distances_match_hand_counts() {
        let mut seed = vec![false; 25];
        seed[12] = true; // the centre of a 5 x 5 grid
        let d = distance_to(&seed, 5);
        assert_eq!(d[12], 0.0);
        assert_eq!(d[13], 1.0);
        assert!((d[18] - std::f32::consts::SQRT_2).abs() < 1e-6);
        assert!((d[0] - 2.0 * std::f32::consts::SQRT_2).abs() < 1e-6);
        assert!(distance_to(&[false; 4], 2).iter().all(|v| v.is_infinite()));
    }
}
