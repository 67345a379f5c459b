//! Training data of the goal decoder: targets from a scene's truth and the validity rules
//! of `metrics.md` (the paper leaves the energy target open), the training set with its
//! queue-as-audience twins, and the per-epoch validation.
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

use std::collections::HashMap;

use groupjoin_geometry::Pose2;
use groupjoin_goal::features::{Features, GoalInput};
use groupjoin_goal::model::{Config, Model};
use groupjoin_goal::train::Sample;
use groupjoin_scene::Scene;
use groupjoin_social::{JoinContext, Judge};
use groupjoin_text::{EmbeddingCache, TextEncoder};
use rand::{RngExt, SeedableRng};

use crate::Result;

/// Depth inside the valid region at which the energy target reaches -1, metres.
pub const INSIDE_DEPTH: f32 = 0.4;
/// Distance outside the valid region at which the energy target reaches 1, metres.
pub const OUTSIDE_REACH: f32 = 2.0;
/// Cells within this distance of the valid region get the full heading weight, metres.
pub const HEADING_BAND: f32 = 0.5;
/// Heading weight of the cells farther out.
pub const FAR_HEADING_WEIGHT: f32 = 0.05;
/// Share of the training queues that also appear as an audience of the same people.
pub const TWIN_SHARE: f64 = 0.5;

/// Chamfer distance (in cells) from every cell to the nearest cell where `seed` is true.
fn distance_to(seed: &[bool], size: usize) -> Vec<f32> {
    const D: f32 = 1.0;
    const DD: f32 = std::f32::consts::SQRT_2;
    let mut d: Vec<f32> = seed.iter().map(|&s| if s { 0.0 } else { f32::INFINITY }).collect();
    let idx = |x: usize, y: usize| y * size + x;
    // Forward pass: left, up-left, up, up-right; backward pass mirrors it.
    let neighbours = |x: usize, y: usize, forward: bool| -> [(Option<(usize, usize)>, f32); 4] {
        let (xm, xp) = (x.checked_sub(1), (x + 1 < size).then_some(x + 1));
        if forward {
            let ym = y.checked_sub(1);
            [(xm.map(|a| (a, y)), D), (ym.map(|b| (x, b)), D), (xm.zip(ym), DD), (xp.zip(ym), DD)]
        } else {
            let yp = (y + 1 < size).then_some(y + 1);
            [(xp.map(|a| (a, y)), D), (yp.map(|b| (x, b)), D), (xp.zip(yp), DD), (xm.zip(yp), DD)]
        }
    };
    for forward in [true, false] {
        for k in 0..size * size {
            let k = if forward { k } else { size * size - 1 - k };
            let (x, y) = (k % size, k / size);
            let mut v = d[idx(x, y)];
            for (n, cost) in neighbours(x, y, forward) {
                if let Some((a, b)) = n {
                    v = v.min(d[idx(a, b)] + cost);
                }
            }
            d[idx(x, y)] = v;
        }
    }
    d
}

/// A training sample of a group in its surroundings: features, the instruction
/// embedding `text`, and the targets described in the module docs.
///
/// # Errors
/// [`crate::DataError::Social`] when the rules of `ctx` cannot be built.
pub fn goal_sample(ctx: &JoinContext, text: Vec<f32>, cfg: &Config) -> Result<Sample> {
    let judge = Judge::new(ctx)?;
    let features = Features::for_model(&GoalInput::from_context(ctx, &text), cfg);
    let (size, n) = (cfg.size, cfg.size * cfg.size);
    let mut valid = vec![false; n];
    let mut heading = vec![0.0f64; n];
    for (i, (v, h)) in valid.iter_mut().zip(heading.iter_mut()).enumerate() {
        let p = features.frame.cell_center(i % size, i / size);
        *h = judge.target_heading(&p);
        *v = judge.judge(&Pose2::new(p.x, p.y, *h)).pose();
    }
    let cell = features.frame.cell_metres() as f32;
    let invalid: Vec<bool> = valid.iter().map(|v| !v).collect();
    let d_out = distance_to(&valid, size);
    let d_in = distance_to(&invalid, size);
    let mut target = vec![0.0f32; 3 * n];
    let mut weight = vec![0.0f32; 2 * n];
    let yaw0 = features.frame.pose.yaw;
    for i in 0..n {
        target[i] = if valid[i] {
            // A cell next to an invalid one is half a cell inside the region.
            -((d_in[i] - 0.5).max(0.0) * cell + 0.5 * cell).min(INSIDE_DEPTH) / INSIDE_DEPTH
        } else if d_out[i].is_finite() {
            (d_out[i] * cell).min(OUTSIDE_REACH) / OUTSIDE_REACH
        } else {
            1.0
        };
        let local = heading[i] - yaw0;
        target[n + i] = local.cos() as f32;
        target[2 * n + i] = local.sin() as f32;
        weight[i] = if features.blocked(i) { 0.0 } else { 1.0 };
        weight[n + i] = if valid[i] || d_out[i] * cell <= HEADING_BAND { 1.0 } else { FAR_HEADING_WEIGHT };
    }
    Ok(Sample { features, text, target, weight })
}

/// The training scenes plus, for [`TWIN_SHARE`] of the queues, the same people as an
/// audience (`groupjoin_sim::queue_as_audience`): without such pairs the decoder can read
/// the topology off the geometry alone and would ignore the instruction. Returns the
/// scenes and how many twins were added.
pub fn with_twins(mut scenes: Vec<Scene>, seed: u64) -> (Vec<Scene>, usize) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut twins: Vec<Scene> = Vec::new();
    for s in &scenes {
        if rng.random_bool(TWIN_SHARE) {
            twins.extend(groupjoin_sim::queue_as_audience(s, &mut rng));
        }
    }
    let added = twins.len();
    scenes.extend(twins);
    (scenes, added)
}

/// The sentence embedding of every distinct instruction of `scenes`.
///
/// # Errors
/// The encoder's.
pub fn embed_instructions<'a>(
    encoder: &TextEncoder,
    scenes: impl IntoIterator<Item = &'a Scene>,
) -> Result<HashMap<String, Vec<f32>>> {
    let mut unique: Vec<&str> = scenes.into_iter().map(|s| s.instruction.as_str()).collect();
    unique.sort_unstable();
    unique.dedup();
    let cache = EmbeddingCache::with_capacity(unique.len());
    let embedded = cache.embed_all(encoder, &unique)?;
    Ok(unique.into_iter().map(str::to_owned).zip(embedded).collect())
}

/// Training samples of scenes with truth, their instructions looked up in `embeddings`.
///
/// # Errors
/// [`crate::DataError::Scene`] for a scene without truth or positions.
pub fn goal_samples(scenes: &[Scene], embeddings: &HashMap<String, Vec<f32>>, cfg: &Config) -> Result<Vec<Sample>> {
    scenes.iter().map(|s| goal_sample(&s.join_context()?, embeddings[&s.instruction].clone(), cfg)).collect()
}

/// The validation of a training run: the share of scenes whose lowest-energy mode is a
/// valid pose, in percent.
#[derive(Debug)]
pub struct GoalValidation {
    cases: Vec<(Judge, Features, Vec<f32>)>,
}

impl GoalValidation {
    /// The validation of `scenes` (with truth), at `cfg`'s map size.
    ///
    /// # Errors
    /// [`crate::DataError::Scene`] for a scene that cannot be judged.
    pub fn new(scenes: &[Scene], embeddings: &HashMap<String, Vec<f32>>, cfg: &Config) -> Result<Self> {
        let mut cases = Vec::with_capacity(scenes.len());
        for s in scenes {
            let ctx = s.join_context()?;
            let text = embeddings[&s.instruction].clone();
            let f = Features::for_model(&GoalInput::from_context(&ctx, &text), cfg);
            cases.push((s.judge()?, f, text));
        }
        Ok(Self { cases })
    }

    /// Pose validity of the lowest-energy mode, percent.
    ///
    /// # Errors
    /// The model's.
    pub fn score(&self, model: &Model) -> groupjoin_goal::Result<f64> {
        let device = groupjoin_goal::candle_core::Device::Cpu;
        let mut ok = 0;
        for (judge, f, text) in &self.cases {
            let map = groupjoin_goal::predict_maps(model, &[f], &[text.as_slice()], &device)?.remove(0);
            if map.modes(1).first().is_some_and(|p| judge.judge(&p.pose).pose()) {
                ok += 1;
            }
        }
        Ok(100.0 * ok as f64 / self.cases.len().max(1) as f64)
    }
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
        // A corner seed reaches the far corner along the diagonal.
        let mut corner = vec![false; 16];
        corner[0] = true;
        assert!((distance_to(&corner, 4)[15] - 3.0 * std::f32::consts::SQRT_2).abs() < 1e-6);
    }
}
