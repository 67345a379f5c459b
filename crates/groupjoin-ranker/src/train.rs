//! Training the ranker: AdamW over shuffled mini-batches of scenes, the dynamic-margin
//! ranking loss over hypothesis pairs and text pairs plus a topology cross-entropy, a
//! checkpoint per epoch that a later run resumes from, and a log line per epoch with a
//! validation figure supplied by the caller (this crate does not generate hypotheses).

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use groupjoin_nn::train::{BatchLoss, ReseedRules, fit};
pub use groupjoin_nn::train::{EpochRecord, TrainOptions};

use crate::features::{SceneFeatures, TextFeatures, hypothesis_features, membership_row, scene_batch};
use crate::model::{Config, GeoEncoder, HYPOTHESIS_FEATURES, text_loss};
use crate::{RankerError, Result};

/// Margin per unit of F1 gap for hypothesis pairs (the paper's 0.3).
pub const HYPOTHESIS_MARGIN: f32 = 0.3;
/// Fixed margin for text pairs (the paper's 0.2).
pub const TEXT_MARGIN: f64 = 0.2;
/// Smallest F1 gap for a hypothesis pair to count (the paper's 0.05).
pub const MIN_GAP: f32 = 0.05;
/// Weight of the topology cross-entropy.
pub const TOPOLOGY_WEIGHT: f64 = 0.5;
/// Weight of the listwise term (cross-entropy of the true group among a scene's
/// hypotheses, scores over [`LISTWISE_TEMPERATURE`]).
pub const LISTWISE_WEIGHT: f64 = 1.0;
/// Temperature of the listwise term.
pub const LISTWISE_TEMPERATURE: f64 = 0.1;

/// One training scene.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The scene.
    pub scene: SceneFeatures,
    /// Its instruction.
    pub text: TextFeatures,
    /// An instruction that describes another group, or another kind of group.
    pub mismatched: TextFeatures,
    /// Hypotheses as member token indices; the first is the true group.
    pub hypotheses: Vec<Vec<usize>>,
    /// F1 of each hypothesis with the true group (the first is 1).
    pub f1: Vec<f32>,
    /// Index of the true topology in `Topology::ALL`; `None` where the scene should not
    /// teach the topology head (its target's landmark labelled from another topology's
    /// pool, say), so that only the ranking terms read it.
    pub topology: Option<u32>,
}

/// The parts of a mini-batch's loss.
#[derive(Debug)]
pub struct Loss {
    /// Their weighted sum, to minimise.
    pub total: Tensor,
    /// Hypothesis-pair ranking term.
    pub hypothesis: f32,
    /// Text-pair ranking term.
    pub text: f32,
    /// Topology cross-entropy.
    pub topology: f32,
    /// Listwise cross-entropy of the true group.
    pub listwise: f32,
}

/// The loss of a mini-batch: every scene is encoded with its instruction and with the
/// mismatched one; all its hypotheses are scored with the first, the true group with the
/// second. Besides the paper's pairwise terms, a listwise cross-entropy asks for the true
/// group to be the best of its scene outright: the pairwise margins of near misses
/// (one person too many in a group of eight: F1 gap 0.06, margin 0.018) are too small to
/// make the exact group win.
///
/// # Errors
/// [`RankerError::BadSample`] for a sample without hypotheses or without one F1 each,
/// [`RankerError::BatchMismatch`] for an empty batch.
pub fn batch_loss(model: &GeoEncoder, samples: &[&Sample], device: &Device) -> Result<Loss> {
    if let Some(index) = samples.iter().position(|s| s.hypotheses.is_empty() || s.hypotheses.len() != s.f1.len()) {
        return Err(RankerError::BadSample { index });
    }
    let cfg = model.config();
    let scenes: Vec<&SceneFeatures> = samples.iter().flat_map(|s| [&s.scene, &s.scene]).collect();
    let texts: Vec<&TextFeatures> = samples.iter().flat_map(|s| [&s.text, &s.mismatched]).collect();
    let batch = scene_batch(&scenes, &texts, cfg.text_dim, device)?;
    let (p, l) = (batch.people.dim(1)?, batch.landmarks.dim(1)?);
    let enc = model.encode(&batch)?;
    let (mut rows, mut membership, mut stats) = (Vec::new(), Vec::new(), Vec::new());
    let (mut better, mut worse, mut margins) = (Vec::new(), Vec::new(), Vec::new());
    let (mut truth_rows, mut mismatched_rows) = (Vec::new(), Vec::new());
    let (mut topology_rows, mut labels) = (Vec::new(), Vec::new());
    let mut spans = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let offset = rows.len() as u32;
        for h in &s.hypotheses {
            rows.push(2 * i as u32);
            membership.extend(membership_row(&s.scene, h, p, l));
            stats.extend(hypothesis_features(&s.scene, h));
        }
        for (a, &fa) in s.f1.iter().enumerate() {
            for (b, &fb) in s.f1.iter().enumerate() {
                if fa - fb > MIN_GAP {
                    better.push(offset + a as u32);
                    worse.push(offset + b as u32);
                    margins.push(HYPOTHESIS_MARGIN * (fa - fb));
                }
            }
        }
        truth_rows.push(offset);
        spans.push((offset as usize, s.hypotheses.len()));
        mismatched_rows.push(rows.len() as u32);
        rows.push(2 * i as u32 + 1);
        membership.extend(membership_row(&s.scene, &s.hypotheses[0], p, l));
        stats.extend(hypothesis_features(&s.scene, &s.hypotheses[0]));
        if let Some(t) = s.topology {
            topology_rows.push(offset);
            labels.push(t);
        }
    }
    let r = rows.len();
    let ids = |v: Vec<u32>| {
        let n = v.len();
        Tensor::from_vec(v, n, device)
    };
    let stats = Tensor::from_vec(stats, (r, HYPOTHESIS_FEATURES), device)?;
    let (scores, topology) =
        model.score(&enc, &ids(rows)?, &Tensor::from_vec(membership, (r, p + l), device)?, &stats)?;
    let hypothesis = if better.is_empty() {
        Tensor::zeros((), DType::F32, device)?
    } else {
        let n = margins.len();
        let gap = (scores.index_select(&ids(better)?, 0)? - scores.index_select(&ids(worse)?, 0)?)?;
        (Tensor::from_vec(margins, n, device)? - gap)?.relu()?.mean_all()?
    };
    let truth_rows = ids(truth_rows)?;
    let text = text_loss(
        &scores.index_select(&truth_rows, 0)?,
        &scores.index_select(&ids(mismatched_rows)?, 0)?,
        TEXT_MARGIN,
    )?;
    let topo = if labels.is_empty() {
        Tensor::zeros((), DType::F32, device)?
    } else {
        candle_nn::loss::cross_entropy(&topology.index_select(&ids(topology_rows)?, 0)?, &ids(labels)?)?
    };
    let mut listwise = Vec::with_capacity(spans.len());
    for &(start, len) in &spans {
        let logits = (scores.narrow(0, start, len)? / LISTWISE_TEMPERATURE)?;
        let max = logits.max(0)?.detach();
        let lse = (logits.broadcast_sub(&max)?.exp()?.sum(0)?.log()? + &max)?;
        listwise.push((lse - logits.get(0)?)?);
    }
    let listwise = Tensor::stack(&listwise, 0)?.mean(0)?;
    let total = (((&hypothesis + &text)? + (&topo * TOPOLOGY_WEIGHT)?)? + (&listwise * LISTWISE_WEIGHT)?)?;
    Ok(Loss {
        hypothesis: hypothesis.to_scalar()?,
        text: text.to_scalar()?,
        topology: topo.to_scalar()?,
        listwise: listwise.to_scalar()?,
        total,
    })
}

/// How the ranker's variables are initialised: membership and image embeddings from
/// normal(0, 1), layer norms as built, the rest uniform at candle's spread.
pub const RESEED: ReseedRules<'static> = ReseedRules { normal: &["membership", "image"], keep: &["norm"] };

/// Re-draws every variable of a freshly built ranker from `seed` ([`RESEED`]).
///
/// # Errors
/// candle's.
pub fn reseed(varmap: &VarMap, seed: u64) -> Result<()> {
    Ok(groupjoin_nn::train::reseed(varmap, seed, RESEED)?)
}

/// Builds a ranker in `varmap`, seeds it from `opts.seed` and trains it on `train`,
/// calling `validate` after every epoch; resumes from the newest checkpoint in
/// `opts.run_dir`. Returns the model and the per-epoch records.
///
/// # Errors
/// I/O errors on the run directory, tensor errors, and the validation's own.
pub fn train<V>(
    cfg: &Config,
    varmap: &mut VarMap,
    train: &[Sample],
    opts: &TrainOptions,
    mut validate: V,
) -> Result<(GeoEncoder, Vec<EpochRecord>)>
where
    V: FnMut(&GeoEncoder, usize) -> Result<f64>,
{
    let device = groupjoin_nn::device();
    let model = GeoEncoder::new(cfg, VarBuilder::from_varmap(varmap, DType::F32, &device))?;
    reseed(varmap, opts.seed)?;
    let history = fit(
        varmap,
        train.len(),
        opts,
        |chunk| {
            let samples: Vec<&Sample> = chunk.iter().map(|&i| &train[i]).collect();
            let loss = batch_loss(&model, &samples, &device)?;
            let parts = vec![
                ("hypothesis", loss.hypothesis),
                ("text", loss.text),
                ("topology", loss.topology),
                ("listwise", loss.listwise),
            ];
            Ok(BatchLoss { total: loss.total, parts })
        },
        |epoch| validate(&model, epoch),
    )?;
    Ok((model, history))
}

/// Test models: the gaze maps, which start at zero (a fine-tune starts from the model it
/// came from, and [`reseed`] keeps a zero variable zero), drawn uniform in (-0.5, 0.5),
/// seeded, so that tests exercise them.
#[cfg(test)]
pub(crate) fn stir_zeros(varmap: &VarMap, seed: u64) {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5717);
    let data = varmap.data().lock().expect("lock");
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names.into_iter().filter(|n| n.contains("gaze")) {
        let var = &data[name];
        let values: Vec<f32> = (0..var.elem_count()).map(|_| rng.random_range(-0.5..0.5)).collect();
        var.set(&Tensor::from_vec(values, var.shape(), var.device()).expect("tensor")).expect("set");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{LandmarkInput, SceneInput, scene_features};
    use crate::model::Readout;
    use groupjoin_geometry::math::Point2;
    use groupjoin_geometry::{Person, Pose2};
    use rand::{RngExt, SeedableRng};

    fn sample(
        rng: &mut rand_chacha::ChaCha8Rng,
        cfg: &Config,
        people: usize,
        tokens: usize,
        topology: Option<u32>,
    ) -> Sample {
        let persons: Vec<Person> = (0..people as u32)
            .map(|i| {
                let yaw = if i % 3 == 0 { None } else { Some(rng.random_range(-3.0..3.0)) };
                Person::new(i, Point2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)), yaw)
            })
            .collect();
        let label: Vec<f32> = (0..cfg.text_dim).map(|_| rng.random_range(-0.1..0.1)).collect();
        let landmarks =
            [LandmarkInput { label_embedding: label, outline: vec![Point2::new(1.0, 2.0), Point2::new(1.5, 2.5)] }];
        let scene = SceneInput { robot: Pose2::new(0.5, -0.5, 0.3), people: &persons, landmarks: &landmarks };
        let scene = scene_features(&scene, cfg.scale, cfg.text_dim).expect("valid scene");
        let text = TextFeatures::random(rng, tokens, cfg.text_dim);
        let mismatched = TextFeatures::random(rng, tokens + 2, cfg.text_dim);
        Sample {
            scene,
            text,
            mismatched,
            hypotheses: vec![vec![0, 1, 2], vec![0, 1], vec![1, 2, 3], vec![3, 4]],
            f1: vec![1.0, 0.8, 0.667, 0.0],
            topology,
        }
    }

    fn tiny(layers: usize, readout: Readout) -> Config {
        Config {
            dim: 16,
            heads: 2,
            layers,
            embed_dim: 24,
            text_dim: 12,
            scale: 4.0,
            readout,
            readout_queries: 2,
            ..Config::default()
        }
    }

    #[test]
    fn every_variable_gets_a_gradient() {
        for readout in [Readout::PerHypothesis, Readout::Shared] {
            every_variable_gets_a_gradient_with(&tiny(2, readout));
        }
        every_variable_gets_a_gradient_with(&Config { gaze_features: true, ..tiny(2, Readout::Shared) });
    }

    fn every_variable_gets_a_gradient_with(cfg: &Config) {
        let cfg = cfg.clone();
        let varmap = VarMap::new();
        let device = Device::Cpu;
        let model = GeoEncoder::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &device)).expect("model");
        reseed(&varmap, 3).expect("reseed");
        stir_zeros(&varmap, 3);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let samples = [sample(&mut rng, &cfg, 6, 5, Some(0)), sample(&mut rng, &cfg, 8, 7, Some(2))];
        let refs: Vec<&Sample> = samples.iter().collect();
        let loss = batch_loss(&model, &refs, &device).expect("loss");
        assert!(loss.hypothesis > 0.0 && loss.text > 0.0 && loss.topology > 0.0 && loss.listwise > 0.0, "{loss:?}");
        let grads = loss.total.backward().expect("backward");
        let data = varmap.data().lock().expect("lock");
        assert!(data.len() > 40, "{} variables", data.len());
        for (name, var) in data.iter() {
            let g = grads.get(var.as_tensor()).unwrap_or_else(|| panic!("{name} has no gradient"));
            let norm: f32 = g.sqr().and_then(|t| t.sum_all()).and_then(|t| t.to_scalar()).expect("norm");
            assert!(norm > 0.0 && norm.is_finite(), "{name}: gradient norm {norm}");
        }
    }

    #[test]
    fn scenes_without_a_topology_target_leave_the_topology_term_to_the_others() {
        let cfg = tiny(1, Readout::Shared);
        let varmap = VarMap::new();
        let device = Device::Cpu;
        let model = GeoEncoder::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &device)).expect("model");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let (known, unknown) = (sample(&mut rng, &cfg, 6, 5, Some(2)), sample(&mut rng, &cfg, 7, 6, None));
        let both = batch_loss(&model, &[&known, &unknown], &device).expect("loss");
        let alone = batch_loss(&model, &[&known], &device).expect("loss");
        // The topology term is the known scene's alone; the ranking terms read both.
        assert!((both.topology - alone.topology).abs() < 1e-5, "{both:?} / {alone:?}");
        assert!(both.topology > 0.0);
        let none = batch_loss(&model, &[&unknown], &device).expect("loss");
        assert!(none.topology == 0.0 && none.listwise > 0.0, "{none:?}");
        none.total.backward().expect("a batch without topology targets still trains");
    }

    #[test]
    fn scores_do_not_depend_on_padding_or_batch_neighbours() {
        for readout in [Readout::PerHypothesis, Readout::Shared] {
            scores_do_not_depend_on_padding_with(&tiny(1, readout));
        }
        scores_do_not_depend_on_padding_with(&Config { gaze_features: true, ..tiny(1, Readout::Shared) });
    }

    fn scores_do_not_depend_on_padding_with(cfg: &Config) {
        let cfg = cfg.clone();
        let varmap = VarMap::new();
        let device = Device::Cpu;
        let model = GeoEncoder::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &device)).expect("model");
        stir_zeros(&varmap, 9);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (small, big) = (sample(&mut rng, &cfg, 5, 4, Some(1)), sample(&mut rng, &cfg, 11, 9, Some(1)));
        let ranker = crate::Ranker::from_model(model);
        let alone = ranker.rank_features(&small.scene, &small.text, &small.hypotheses).expect("rank");
        // The same scene padded next to a bigger one.
        let model = ranker.model();
        let batch =
            scene_batch(&[&big.scene, &small.scene], &[&big.text, &small.text], cfg.text_dim, &device).expect("batch");
        let (p, l) = (batch.people.dim(1).expect("dim"), batch.landmarks.dim(1).expect("dim"));
        let enc = model.encode(&batch).expect("encode");
        let membership: Vec<u32> =
            small.hypotheses.iter().flat_map(|h| membership_row(&small.scene, h, p, l)).collect();
        let r = small.hypotheses.len();
        let rows = Tensor::from_vec(vec![1u32; r], r, &device).expect("rows");
        let membership = Tensor::from_vec(membership, (r, p + l), &device).expect("membership");
        let stats: Vec<f32> = small.hypotheses.iter().flat_map(|h| hypothesis_features(&small.scene, h)).collect();
        let stats = Tensor::from_vec(stats, (r, HYPOTHESIS_FEATURES), &device).expect("stats");
        let (scores, _) = model.score(&enc, &rows, &membership, &stats).expect("score");
        let padded: Vec<f32> = scores.to_vec1().expect("scores");
        for (a, b) in alone.scores.iter().zip(&padded) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        assert!(ranker.rank_features(&small.scene, &small.text, &[]).is_err());
        assert!(ranker.rank_features(&small.scene, &small.text, &[vec![99]]).is_err());
    }
}
