//! Where people join: an energy term learnt on real joiners (issue 13; the paper's
//! human study compares the predicted distribution with where people stood).
//!
//! The goal decoder learnt the validity rules, which accept every valid spot of every gap
//! of a conversation alike; real people pick one. The F-formation recordings hold
//! thousands of such choices (a member left out of a real group is the joiner), so a
//! small network reads per-cell features of the group's geometry (how far the cell is
//! from the circle the members stand on, which gap of the circle it lies in and how wide
//! that gap is, who looks at it, the decoder's own energy) and adds a learnt term to the
//! decoder's energy:
//!
//! `E'(cell) = w E(cell) + T * s(features(cell))`, so that `p(cell) ~ exp(-E'/T)` is
//! `exp(-w E/T - s)`: `s` is in nats, and the whole map stays a distribution at the
//! decoder's temperature `T` (`w` is [`PreferenceConfig::decoder_weight`]). It is trained by the negative log-likelihood of the real
//! joiner's cell under that distribution, over the map's free cells.
//!
//! The validity constraint is kept outside the term: modes and samples come only from
//! cells whose raw decoder energy is below the cut-off ([`crate::energy::ENERGY_CUTOFF`]),
//! by [`PreferenceConfig::margin`] (the term alone spreads its mass to the edge of the
//! region the decoder calls valid, where the decoder is least sure), and a caller that
//! knows the rules restricts them to the cells the rules accept
//! ([`EnergyMap::restricted_to_rules`]), so the learnt term chooses among valid spots. The
//! recordings are conversations only, so the term is applied to conversations
//! ([`Preference::applies`]).

use candle_core::{D, DType, Device, Tensor};
use candle_nn::{Linear, Module, VarBuilder, VarMap, linear};
use groupjoin_geometry::Person;
use groupjoin_geometry::math::{Point2, Vector2};
use groupjoin_nn::train::{BatchLoss, ReseedRules, fit};
use groupjoin_social::group::{centroid, mean_distance, mean_radius};
use groupjoin_social::{Group, JoinContext, Topology, handcrafted};
use serde::{Deserialize, Serialize};

use crate::train::{EpochRecord, TrainOptions};
use crate::{EnergyMap, Result};

/// Features per cell ([`cell_features`]).
pub const FEATURES: usize = 14;
/// Smallest radius the features divide by, metres (a tight pair).
const MIN_RADIUS: f64 = 0.3;
/// Distances to bystanders are clipped here, metres.
const BYSTANDER_REACH: f64 = 3.0;
/// Distances to the handcrafted joiner's pose are clipped here, metres.
const RULE_REACH: f64 = 3.0;
/// The features that read the members' facings ([`cell_features`]).
const FACING_FEATURES: [usize; 3] = [1, 7, 8];

/// The shape of the preference network.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PreferenceConfig {
    /// Inputs per cell; must be [`FEATURES`].
    pub features: usize,
    /// Width of the two hidden layers.
    pub hidden: usize,
    /// How much of the decoder's `E / T` the combined energy keeps: 1 adds the term to
    /// the decoder's energy, 0 lets the term alone (which reads the decoder's energy as a
    /// feature) decide.
    #[serde(default = "one")]
    pub decoder_weight: f32,
    /// Whether the features read the members' facings (1, 7 and 8 of
    /// [`cell_features`]); some recordings quantise them to four values.
    #[serde(default = "yes")]
    pub facings: bool,
    /// Standard deviation of the Gaussian the combined distribution is smoothed with
    /// over the free cells, metres (0: none). Real joiners scatter around the spot a
    /// cell-level argmin picks; the smoothed mode is the centre of the likeliest region.
    #[serde(default)]
    pub smooth: f32,
    /// How far below the decoder's cut-off ([`crate::energy::ENERGY_CUTOFF`]) a cell's own
    /// decoder energy must be for the combined map to return a pose from it (0: the
    /// cut-off itself), where any cell is. The term decides among the cells the decoder
    /// calls valid, and with `decoder_weight` 0 it spreads its mass up to the edge of
    /// that region, where the decoder is least sure; the margin keeps it inside.
    #[serde(default)]
    pub margin: f32,
}

fn yes() -> bool {
    true
}

fn one() -> f32 {
    1.0
}

impl Default for PreferenceConfig {
    fn default() -> Self {
        Self { features: FEATURES, hidden: 16, decoder_weight: 1.0, facings: true, smooth: 0.0, margin: 0.0 }
    }
}

/// The geometry of a group that every cell's features are read against.
struct GroupShape {
    members: Vec<(Point2, Option<Vector2>)>,
    centroid: Point2,
    radius: f64,
    /// Where the members' lines of sight meet: the o-space centre, estimated as the mean
    /// of `m + R * facing(m)` (the centroid for members of unknown facing). Facings are
    /// coarse in some recordings (four quantised values), so the gaps are read around
    /// the centroid, as the handcrafted joiner reads them.
    ospace: Point2,
    ospace_radius: f64,
    /// Member bearings around the centroid, ascending, with the member index.
    bearings: Vec<(f64, usize)>,
    largest_gap: f64,
    /// The handcrafted joiner's position (the widest gap's bisector at radius R).
    rule: Option<Point2>,
}

impl GroupShape {
    fn new(members: &[Person], others: &[Person]) -> Self {
        let pts: Vec<Point2> = members.iter().map(|m| m.position).collect();
        let c = centroid(&pts);
        let radius = mean_radius(&pts).max(MIN_RADIUS);
        let ends: Vec<Point2> = members.iter().map(|m| m.facing().map_or(c, |f| m.position + f * radius)).collect();
        let ospace = centroid(&ends);
        let ospace_radius = mean_distance(&pts, &ospace).max(MIN_RADIUS);
        let mut bearings: Vec<(f64, usize)> =
            pts.iter().enumerate().map(|(i, m)| ((m.y - c.y).atan2(m.x - c.x), i)).collect();
        bearings.sort_by(|a, b| a.0.total_cmp(&b.0));
        let largest_gap = (0..bearings.len()).map(|k| gap_width(&bearings, k)).fold(0.0, f64::max);
        let ctx = JoinContext::new(Group::new(Topology::Conversation, members.to_vec())).with_others(others.to_vec());
        Self {
            members: members.iter().map(|m| (m.position, m.facing())).collect(),
            centroid: c,
            radius,
            ospace,
            ospace_radius,
            bearings,
            largest_gap,
            rule: handcrafted(&ctx).map(|p| p.position()),
        }
    }

    /// The gap of the circle that the bearing of `p` falls in: its width, how central
    /// `p` is in it (1 on the bisector, 0 at a member), and the two members bounding it.
    fn gap_of(&self, p: &Point2) -> (f64, f64, usize, usize) {
        let n = self.bearings.len();
        let b = (p.y - self.centroid.y).atan2(p.x - self.centroid.x);
        // Gap k runs from bearing k to bearing k + 1 (wrapping); find the one holding b.
        let k = self.bearings.iter().rposition(|(a, _)| *a <= b).unwrap_or(n - 1);
        let w = gap_width(&self.bearings, k);
        let from = self.bearings[k].0;
        let offset = (b - from).rem_euclid(std::f64::consts::TAU);
        let u = if w > 0.0 { (offset / w).clamp(0.0, 1.0) } else { 0.5 };
        (w, 1.0 - (2.0 * u - 1.0).abs(), self.bearings[k].1, self.bearings[(k + 1) % n].1)
    }

    fn looks_at(&self, i: usize, p: &Point2) -> f64 {
        let (m, f) = self.members[i];
        f.zip((p - m).try_normalize(1e-9)).map_or(0.0, |(f, d)| f.dot(&d))
    }
}

/// Angular width of gap `k` (from bearing `k` to the next, wrapping; a lone member's
/// gap is the whole turn).
fn gap_width(bearings: &[(f64, usize)], k: usize) -> f64 {
    let n = bearings.len();
    if n < 2 {
        return std::f64::consts::TAU;
    }
    (bearings[(k + 1) % n].0 - bearings[k].0).rem_euclid(std::f64::consts::TAU)
}

/// The features of every cell of `map` (row-major, [`FEATURES`] per cell) for joining
/// `members` among `others`:
/// 0. `|p - c| / R - 1` (c the centroid, R the mean radius);
/// 1. `|p - o| / R_o - 1` (o the o-space centre the facings point at);
/// 2. and 3. the nearest and second-nearest member's distance, metres;
/// 4. the width of the circle's gap (around c) the cell lies in, in turns;
/// 5. how central the cell is in that gap (1 on its bisector);
/// 6. 1 when that gap is the widest;
/// 7. the mean over members of `cos` between their facing and the direction to the cell;
/// 8. the same for the two members bounding the gap;
/// 9. the nearest bystander's distance / 3 m, clipped to 1;
/// 10. the decoder's energy;
/// 11. `1 / members`;
/// 12. the distance to the handcrafted joiner's pose, metres, clipped to 3 m;
/// 13. `|p - c| - R`, metres.
///
/// Without `facings`, 1, 7 and 8 are 0.
pub fn cell_features(members: &[Person], others: &[Person], map: &EnergyMap, facings: bool) -> Vec<f32> {
    let frame = map.frame();
    let shape = GroupShape::new(members, others);
    let energy = map.raw_energies();
    let mut out = Vec::with_capacity(frame.len() * FEATURES);
    for (i, &e) in energy.iter().enumerate() {
        let p = frame.cell_center(i % frame.size, i / frame.size);
        let (mut d1, mut d2) = (f64::INFINITY, f64::INFINITY);
        for (m, _) in &shape.members {
            let d = (m - p).norm();
            if d < d1 {
                d2 = d1;
                d1 = d;
            } else if d < d2 {
                d2 = d;
            }
        }
        let d2 = if d2.is_finite() { d2 } else { d1 };
        let (w, central, a, b) = shape.gap_of(&p);
        let n = shape.members.len() as f64;
        let attention = (0..shape.members.len()).map(|k| shape.looks_at(k, &p)).sum::<f64>() / n;
        let bystander = others.iter().map(|o| (o.position - p).norm()).fold(BYSTANDER_REACH, f64::min);
        let dc = (p - shape.centroid).norm();
        let mut values = [
            dc / shape.radius - 1.0,
            (p - shape.ospace).norm() / shape.ospace_radius - 1.0,
            d1,
            d2,
            w / std::f64::consts::TAU,
            central,
            if (w - shape.largest_gap).abs() < 1e-9 { 1.0 } else { 0.0 },
            attention,
            0.5 * (shape.looks_at(a, &p) + shape.looks_at(b, &p)),
            bystander / BYSTANDER_REACH,
            f64::from(e),
            1.0 / n,
            shape.rule.map_or(RULE_REACH, |r| (r - p).norm().min(RULE_REACH)),
            dc - shape.radius,
        ];
        if !facings {
            for k in FACING_FEATURES {
                values[k] = 0.0;
            }
        }
        out.extend(values.iter().map(|&v| v as f32));
    }
    out
}

/// The preference network: a per-cell MLP, `FEATURES -> hidden -> hidden -> 1`.
#[derive(Debug, Clone)]
pub struct PreferenceNet {
    layers: [Linear; 3],
    config: PreferenceConfig,
}

impl PreferenceNet {
    /// Builds the network's variables under `vb`.
    ///
    /// # Errors
    /// candle's; [`crate::GoalError::Preference`] for a `features` other than
    /// [`FEATURES`], or a `smooth` or `margin` that is not a finite number >= 0.
    pub fn new(config: &PreferenceConfig, vb: VarBuilder) -> Result<Self> {
        if config.features != FEATURES {
            return Err(crate::GoalError::Preference { field: "features", reason: format!("must be {FEATURES}") });
        }
        for (field, v) in [("smooth", config.smooth), ("margin", config.margin)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(crate::GoalError::Preference {
                    field,
                    reason: format!("must be a finite number >= 0, got {v}"),
                });
            }
        }
        let h = config.hidden;
        Ok(Self {
            layers: [linear(FEATURES, h, vb.pp("l0"))?, linear(h, h, vb.pp("l1"))?, linear(h, 1, vb.pp("l2"))?],
            config: *config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PreferenceConfig {
        &self.config
    }

    /// `s` of `(..., FEATURES)` features, shape `(...)`: nats added to `E / T`.
    ///
    /// # Errors
    /// candle's.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let h = self.layers[0].forward(x)?.gelu_erf()?;
        let h = self.layers[1].forward(&h)?.gelu_erf()?;
        Ok(self.layers[2].forward(&h)?.squeeze(D::Minus1)?)
    }
}

/// One real joiner: the features of the map's cells, which cells may be chosen, the
/// decoder's energy and the cell where the person stood.
#[derive(Debug, Clone)]
pub struct PreferenceSample {
    /// `cells x FEATURES`.
    pub features: Vec<f32>,
    /// The decoder's energy per cell.
    pub energy: Vec<f32>,
    /// Free cells: the support of the distribution.
    pub free: Vec<bool>,
    /// The real joiner's cell.
    pub target: usize,
}

impl PreferenceSample {
    /// The sample of a decoder map, `None` when the joiner stood off the map or on a
    /// blocked cell (no distribution over free cells can explain that spot).
    pub fn new(
        members: &[Person],
        others: &[Person],
        map: &EnergyMap,
        joiner: &Point2,
        cfg: &PreferenceConfig,
    ) -> Option<Self> {
        let (ix, iy) = map.frame().world_to_cell(joiner)?;
        let target = iy * map.frame().size + ix;
        let free: Vec<bool> = (0..map.frame().len()).map(|i| map.is_free(i)).collect();
        free[target].then(|| Self {
            features: cell_features(members, others, map, cfg.facings),
            energy: map.energies().to_vec(),
            free,
            target,
        })
    }
}

/// Mean negative log-likelihood (nats per scene, over cells) of the joiners' cells under
/// `exp(-E/T - s)` restricted to free cells.
///
/// # Errors
/// candle's, for samples of different map sizes.
pub fn nll_loss(
    net: &PreferenceNet,
    samples: &[&PreferenceSample],
    temperature: f64,
    device: &Device,
) -> Result<Tensor> {
    let (b, cells) = (samples.len(), samples.first().map_or(0, |s| s.energy.len()));
    let x: Vec<f32> = samples.iter().flat_map(|s| s.features.iter().copied()).collect();
    let x = Tensor::from_vec(x, (b, cells, FEATURES), device)?;
    let w = net.config().decoder_weight / temperature as f32;
    let e: Vec<f32> = samples.iter().flat_map(|s| s.energy.iter().map(|&v| v * w)).collect();
    let e = Tensor::from_vec(e, (b, cells), device)?;
    // Blocked cells get a large energy rather than -inf: the gradient stays finite.
    let blocked: Vec<f32> = samples.iter().flat_map(|s| s.free.iter().map(|&f| if f { 0.0 } else { 1e4 })).collect();
    let blocked = Tensor::from_vec(blocked, (b, cells), device)?;
    let logits = (net.forward(&x)? + e + blocked)?.neg()?;
    let max = logits.max_keepdim(D::Minus1)?.detach();
    let lse = (logits.broadcast_sub(&max)?.exp()?.sum_keepdim(D::Minus1)?.log()? + &max)?.squeeze(D::Minus1)?;
    let idx: Vec<u32> = samples.iter().map(|s| s.target as u32).collect();
    let idx = Tensor::from_vec(idx, (b, 1), device)?;
    let picked = logits.gather(&idx, D::Minus1)?.squeeze(D::Minus1)?;
    Ok((lse - picked)?.mean_all()?)
}

/// The preference variables are drawn uniformly at candle's spread.
pub const RESEED: ReseedRules<'static> = ReseedRules { normal: &[], keep: &[] };

/// Trains a preference network on real joiners (seeded from `opts.seed`, resuming from
/// the newest checkpoint of `opts.run_dir`), with `validate` after each epoch.
///
/// # Errors
/// I/O errors on the run directory, tensor errors, the validation's own.
pub fn train<V>(
    cfg: &PreferenceConfig,
    varmap: &mut VarMap,
    samples: &[PreferenceSample],
    temperature: f64,
    opts: &TrainOptions,
    mut validate: V,
) -> Result<(PreferenceNet, Vec<EpochRecord>)>
where
    V: FnMut(&PreferenceNet, usize) -> Result<f64>,
{
    let device = groupjoin_nn::device();
    let net = PreferenceNet::new(cfg, VarBuilder::from_varmap(varmap, DType::F32, &device))?;
    groupjoin_nn::train::reseed(varmap, opts.seed, RESEED)?;
    let history = fit(
        varmap,
        samples.len(),
        opts,
        |chunk| {
            let batch: Vec<&PreferenceSample> = chunk.iter().map(|&i| &samples[i]).collect();
            Ok(BatchLoss { total: nll_loss(&net, &batch, temperature, &device)?, parts: Vec::new() })
        },
        |epoch| validate(&net, epoch),
    )?;
    Ok((net, history))
}

/// The trained preference, loaded once.
#[derive(Debug, Clone)]
pub struct Preference {
    net: PreferenceNet,
    device: Device,
}

impl Preference {
    /// Loads `config.json` and `model.safetensors` from a directory, on the CPU.
    ///
    /// # Errors
    /// [`crate::GoalError::Model`] naming the file that is missing or malformed.
    pub fn from_dir(dir: impl AsRef<std::path::Path>) -> Result<Self> {
        let (cfg, vb) = groupjoin_nn::dir::load::<PreferenceConfig>(dir.as_ref())?;
        Ok(Self { net: PreferenceNet::new(&cfg, vb)?, device: groupjoin_nn::device() })
    }

    /// Wraps a network (for example one just trained).
    pub fn from_net(net: PreferenceNet) -> Self {
        Self { net, device: groupjoin_nn::device() }
    }

    /// The configuration.
    pub fn config(&self) -> &PreferenceConfig {
        self.net.config()
    }

    /// Whether the term applies to a group of this topology: the recordings it learnt
    /// from are conversations.
    pub fn applies(topology: Option<Topology>) -> bool {
        topology == Some(Topology::Conversation)
    }

    /// `s` per cell of `map` for joining `members` among `others`.
    ///
    /// # Errors
    /// candle's.
    pub fn scores(&self, members: &[Person], others: &[Person], map: &EnergyMap) -> Result<Vec<f32>> {
        let cells = map.frame().len();
        let x = Tensor::from_vec(
            cell_features(members, others, map, self.config().facings),
            (cells, FEATURES),
            &self.device,
        )?;
        Ok(self.net.forward(&x)?.to_vec1()?)
    }

    /// The map with the learnt term added to its energy (`w E + T * s`); the decoder's own
    /// energy stays the map's [`EnergyMap::raw_energies`], which the cut-off reads.
    ///
    /// # Errors
    /// candle's.
    pub fn apply(&self, members: &[Person], others: &[Person], map: &EnergyMap) -> Result<EnergyMap> {
        let s = self.scores(members, others, map)?;
        let t = map.temperature() as f32;
        let w = self.net.config().decoder_weight;
        let combined: Vec<f32> = map.raw_energies().iter().zip(&s).map(|(e, s)| w * e + t * s).collect();
        let sigma = f64::from(self.net.config().smooth) / map.frame().cell_metres();
        let combined = if sigma > 0.0 { smoothed(map, &combined, sigma) } else { combined };
        let out = map.with_energy(combined);
        let margin = self.net.config().margin;
        if margin <= 0.0 {
            return Ok(out);
        }
        let cut = crate::energy::ENERGY_CUTOFF - margin;
        let inside = (0..map.frame().len()).map(|i| map.is_free(i) && map.raw_energies()[i] <= cut).collect();
        Ok(out.restricted(inside).unwrap_or(out))
    }
}

/// `-T ln` of `exp(-E / T)` over the free cells blurred by a Gaussian of `sigma` cells
/// (separable, truncated at 3 sigma); blocked cells keep their energy.
fn smoothed(map: &EnergyMap, energy: &[f32], sigma: f64) -> Vec<f32> {
    let (n, t) = (map.frame().size, map.temperature().max(1e-6));
    let emin = (0..energy.len()).filter(|&i| map.is_free(i)).map(|i| energy[i]).fold(f32::INFINITY, f32::min);
    let p: Vec<f64> = (0..energy.len())
        .map(|i| if map.is_free(i) { (-f64::from(energy[i] - emin) / t).exp() } else { 0.0 })
        .collect();
    let reach = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-reach..=reach).map(|d| (-((d * d) as f64) / (2.0 * sigma * sigma)).exp()).collect();
    let blur = |src: &[f64], along_x: bool| -> Vec<f64> {
        let mut out = vec![0.0; src.len()];
        for iy in 0..n as isize {
            for ix in 0..n as isize {
                let mut acc = 0.0;
                for (k, w) in kernel.iter().enumerate() {
                    let d = k as isize - reach;
                    let (x, y) = if along_x { (ix + d, iy) } else { (ix, iy + d) };
                    if x >= 0 && y >= 0 && x < n as isize && y < n as isize {
                        acc += w * src[y as usize * n + x as usize];
                    }
                }
                out[iy as usize * n + ix as usize] = acc;
            }
        }
        out
    };
    let q = blur(&blur(&p, true), false);
    (0..energy.len())
        .map(|i| if map.is_free(i) { emin - (t * (q[i].max(1e-300)).ln()) as f32 } else { energy[i] })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle_without_one() -> Vec<Person> {
        // Four of five people on a 1 m circle facing its centre; the one at angle 0 left.
        (1..5)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 5.0;
                Person::new(k, Point2::new(a.cos(), a.sin()), Some(a + std::f64::consts::PI))
            })
            .collect()
    }

    fn flat_map(members: &[Person]) -> EnergyMap {
        let frame = crate::frame::of_group(members, 3.0, 24);
        let n = frame.len();
        EnergyMap::new(frame, vec![-0.5; n], vec![1.0; n], vec![0.0; n], vec![true; n], 0.05)
    }

    #[test]
    fn the_gap_the_person_left_is_the_widest_and_its_bisector_central() {
        let members = circle_without_one();
        let map = flat_map(&members);
        let f = cell_features(&members, &[], &map, true);
        let cell = map.frame().world_to_cell(&Point2::new(1.0, 0.0)).expect("on the map");
        let i = cell.1 * map.frame().size + cell.0;
        let row = &f[i * FEATURES..(i + 1) * FEATURES];
        // Around the four's centroid (shifted away from the gap) the gap spans a third of
        // the turn, more than any other.
        assert!(row[4] > 0.3 && row[6] == 1.0, "the widest gap: {row:?}");
        assert!(row[5] > 0.9, "on its bisector: {row:?}");
        assert!(row[1].abs() < 0.05, "on the circle the facings meet at: {row:?}");
        assert!(row[12] < 0.3, "near the handcrafted joiner's pose: {row:?}");
    }

    #[test]
    fn every_variable_gets_a_gradient_and_the_loss_is_finite() {
        let members = circle_without_one();
        let map = flat_map(&members);
        let cfg = PreferenceConfig::default();
        let sample = PreferenceSample::new(&members, &[], &map, &Point2::new(1.0, 0.0), &cfg).expect("a free cell");
        let varmap = VarMap::new();
        let device = Device::Cpu;
        let net = PreferenceNet::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &device)).expect("built");
        groupjoin_nn::train::reseed(&varmap, 3, RESEED).expect("seeded");
        let loss = nll_loss(&net, &[&sample, &sample], 0.05, &device).expect("a loss");
        let v = loss.to_scalar::<f32>().expect("scalar");
        // A flat map over the free cells: before training the loss is near ln(cells),
        // off by what the untrained term's spread over the cells adds.
        assert!(v.is_finite() && (v - (map.frame().len() as f32).ln()).abs() < 3.0, "{v}");
        let grads = loss.backward().expect("backward");
        for var in varmap.all_vars() {
            let g = grads.get(&var).expect("a gradient for every variable");
            assert!(g.abs().unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap() > 0.0);
        }
    }

    #[test]
    fn a_margin_keeps_poses_off_the_edge_of_the_decoders_valid_region() {
        let members = circle_without_one();
        let frame = crate::frame::of_group(&members, 3.0, 24);
        let n = frame.len();
        // The decoder calls every cell valid, the left half only just (energy -0.1).
        let energy: Vec<f32> = (0..n).map(|i| if i % 24 < 12 { -0.1 } else { -0.9 }).collect();
        let map = EnergyMap::new(frame, energy, vec![1.0; n], vec![0.0; n], vec![true; n], 0.05);
        let with = |margin: f32| {
            let cfg = PreferenceConfig { margin, decoder_weight: 0.0, ..PreferenceConfig::default() };
            let varmap = VarMap::new();
            let net = PreferenceNet::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
            groupjoin_nn::train::reseed(&varmap, 3, RESEED).unwrap();
            Preference::from_net(net).apply(&members, &[], &map).unwrap()
        };
        let (none, kept) = (with(0.0), with(0.5));
        assert_eq!((0..n).filter(|&i| none.is_candidate(i)).count(), n);
        assert!((0..n).all(|i| kept.is_candidate(i) == (i % 24 >= 12)));
        // Past every cell's depth the margin gives way rather than leave no pose.
        let all = with(2.0);
        assert_eq!((0..n).filter(|&i| all.is_candidate(i)).count(), n);
        let bad = PreferenceConfig { margin: -0.1, ..PreferenceConfig::default() };
        let varmap = VarMap::new();
        let err = PreferenceNet::new(&bad, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).err();
        assert!(err.is_some_and(|e| e.to_string().contains("margin")));
    }
}
