//! The offline appearance cue (issue 15): which people an instruction describes by their
//! clothing ("the two people in red"), from each person's colour in the RGB-D frame
//! ([`groupjoin_geometry::appearance::person_colour`]), and how much that weighs on each
//! candidate group. The paper's section "Hypothesis Ranking" lets the SigLIP2 image tower
//! see what geometry cannot; this small model does that for clothing colours without any
//! external weights, and late-fuses with the GeoEncoder as a prior on the candidates'
//! scores, so the geometric ranker and its figures are unchanged where no colour is seen.
//!
//! The model reads the instruction's sentence embedding (the frozen MiniLM of
//! `groupjoin-text`) twice: a **gate**, the probability that the instruction names people
//! by their appearance at all, and a **query** that is matched against a key of each
//! person's [`colour_features`], giving the probability that the instruction describes
//! that person. A candidate's appearance score is the soft Dice overlap of its members
//! with the described people; its prior is `fusion_weight * gate * dice`.
//!
//! With [`AppearanceConfig::named_colour`], the instruction's colour word is also looked
//! up in a colour-name table ([`groupjoin_text::colours`]); where it is found, its RGB is
//! keyed like a person's colour and each person's match falls with their key's squared
//! distance from it, in place of the sentence embedding's query. The sentence embedding
//! still sets the gate (which also sees whether a colour word was found) and the match
//! bias. A sentence encoder does not know what an unseen colour name looks like; a table
//! does, and a distance in the key space carries over to colours the training language
//! never named.
//!
//! Variables, under the names `text.hidden`, `text.out`, `colour.hidden`, `colour.out`:
//! two small MLPs ([`AppearanceConfig`]). Trained by [`train`] on simulated scenes whose
//! people the surround rig rendered (`groupjoin train appearance`).

use std::path::Path;

use candle_core::{D, DType, Tensor};
use candle_nn::{Linear, Module, VarBuilder, VarMap, linear};
use groupjoin_geometry::PersonId;
use groupjoin_nn::train::{BatchLoss, EpochRecord, ReseedRules, TrainOptions, fit};
use serde::{Deserialize, Serialize};

use crate::{RankerError, Result};

/// Length of [`colour_features`].
pub const COLOUR_FEATURES: usize = 8;

/// Features of a colour (channels in `[0, 1]`) that shading barely moves: the chromaticity
/// (each channel over the brightest), the brightness, the saturation and the hue on the
/// unit circle scaled by the saturation (grey has no hue).
pub fn colour_features(rgb: [f32; 3]) -> [f32; COLOUR_FEATURES] {
    let [r, g, b] = rgb.map(|c| c.clamp(0.0, 1.0));
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let chroma = max - min;
    let sat = if max > 1e-4 { chroma / max } else { 0.0 };
    let hue = if chroma < 1e-4 {
        0.0
    } else if max == r {
        ((g - b) / chroma).rem_euclid(6.0)
    } else if max == g {
        (b - r) / chroma + 2.0
    } else {
        (r - g) / chroma + 4.0
    } * std::f32::consts::FRAC_PI_3;
    let norm = |c: f32| if max > 1e-4 { c / max } else { 0.0 };
    [norm(r), norm(g), norm(b), max, sat, chroma, sat * hue.cos(), sat * hue.sin()]
}

fn default_fusion_weight() -> f32 {
    1.0
}

/// The model's shape and its fusion strength.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AppearanceConfig {
    /// Width of the sentence embedding (default `384`).
    pub text_dim: usize,
    /// Hidden width of both MLPs (default `64`).
    pub hidden: usize,
    /// Width of the query and key (default `16`).
    pub key_dim: usize,
    /// How much a perfect appearance match adds to a candidate's score when the gate is
    /// sure (default `1.0`; the GeoEncoder's scores lie in `[-1, 1]`).
    #[serde(default = "default_fusion_weight")]
    pub fusion_weight: f32,
    /// Whether the model reads the colour a colour-name table gives for the instruction
    /// (default `false`, the first shipped model's shape; `text.hidden` then takes one
    /// more input, whether a colour word was found).
    #[serde(default)]
    pub named_colour: bool,
    /// "No group fits" when the gate is above one half and no seen person's match
    /// reaches this (an instruction naming a colour nobody in view wears); `None`: never
    /// (default). Set on validation scenes for a chosen share of false alarms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nobody_below: Option<f32>,
}

impl Default for AppearanceConfig {
    fn default() -> Self {
        Self {
            text_dim: groupjoin_nn::SENTENCE_DIM,
            hidden: 64,
            key_dim: 16,
            fusion_weight: 1.0,
            named_colour: false,
            nobody_below: None,
        }
    }
}

/// The appearance model.
#[derive(Debug, Clone)]
pub struct AppearanceModel {
    cfg: AppearanceConfig,
    text_hidden: Linear,
    text_out: Linear,
    colour_hidden: Linear,
    colour_out: Linear,
}

/// What an instruction says about the people of one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct AppearanceCue {
    /// Probability that the instruction names people by their appearance.
    pub gate: f32,
    /// Per person (the order given), the probability that the instruction describes
    /// them; `None` where no colour was seen.
    pub matches: Vec<Option<f32>>,
}

impl AppearanceModel {
    /// Builds the variables under `vb`.
    ///
    /// # Errors
    /// [`RankerError::AppearanceConfig`] naming a zero width or a negative weight,
    /// candle's.
    pub fn new(cfg: &AppearanceConfig, vb: VarBuilder) -> Result<Self> {
        let bad = [
            ("text_dim", cfg.text_dim == 0),
            ("hidden", cfg.hidden == 0),
            ("key_dim", cfg.key_dim == 0),
            ("fusion_weight", !(cfg.fusion_weight.is_finite() && cfg.fusion_weight >= 0.0)),
            ("nobody_below", cfg.nobody_below.is_some_and(|b| !(0.0..=1.0).contains(&b))),
        ];
        if let Some((field, _)) = bad.iter().find(|(_, b)| *b) {
            return Err(RankerError::AppearanceConfig { field });
        }
        Ok(Self {
            cfg: cfg.clone(),
            text_hidden: linear(cfg.text_dim + usize::from(cfg.named_colour), cfg.hidden, vb.pp("text.hidden"))?,
            // The query, the gate's logit and the match logits' bias.
            text_out: linear(cfg.hidden, cfg.key_dim + 2, vb.pp("text.out"))?,
            colour_hidden: linear(COLOUR_FEATURES, cfg.hidden, vb.pp("colour.hidden"))?,
            colour_out: linear(cfg.hidden, cfg.key_dim, vb.pp("colour.out"))?,
        })
    }

    /// Loads `config.json` and `model.safetensors` from `dir`.
    ///
    /// # Errors
    /// [`RankerError::Model`] naming the file that is missing or malformed,
    /// [`RankerError::Candle`] for a weight of the wrong shape.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let (cfg, vb) = groupjoin_nn::dir::load::<AppearanceConfig>(dir.as_ref())?;
        Self::new(&cfg, vb)
    }

    /// The configuration.
    pub fn config(&self) -> &AppearanceConfig {
        &self.cfg
    }

    /// The logits: the gate's `(B,)` and the matches' `(B, P)`, from sentence
    /// embeddings `(B, text_dim)`, colour features `(B, P, COLOUR_FEATURES)` and, with
    /// [`AppearanceConfig::named_colour`], the named colours' features
    /// `(B, COLOUR_FEATURES)` with `(B, 1)` flags, 1 where a colour was named.
    ///
    /// # Errors
    /// candle's, for tensors of the wrong shape; [`RankerError::AppearanceConfig`] when
    /// `named` is given to a model without the named-colour path or withheld from one
    /// with it.
    pub fn forward(
        &self,
        text: &Tensor,
        colours: &Tensor,
        named: Option<(&Tensor, &Tensor)>,
    ) -> Result<(Tensor, Tensor)> {
        let k = self.cfg.key_dim;
        if named.is_some() != self.cfg.named_colour {
            return Err(RankerError::AppearanceConfig { field: "named_colour" });
        }
        let input = match named {
            Some((_, flag)) => Tensor::cat(&[text, flag], 1)?,
            None => text.clone(),
        };
        let t = self.text_out.forward(&self.text_hidden.forward(&input)?.relu()?)?;
        let query = t.narrow(1, 0, k)?;
        let gate = t.narrow(1, k, 1)?.squeeze(1)?;
        let bias = t.narrow(1, k + 1, 1)?;
        let key = self.key(colours)?;
        let scale = 1.0 / (k as f64).sqrt();
        let by_text = (key.broadcast_mul(&query.unsqueeze(1)?)?.sum(D::Minus1)? * scale)?;
        let matches = match named {
            None => by_text,
            Some((feats, flag)) => {
                let named_key = self.key(feats)?.unsqueeze(1)?;
                let by_name = (key.broadcast_sub(&named_key)?.sqr()?.sum(D::Minus1)? * -scale)?;
                // The flag picks one of the two per scene: (B, 1) broadcast over people.
                (by_name.broadcast_mul(flag)? + by_text.broadcast_mul(&flag.affine(-1.0, 1.0)?)?)?
            }
        };
        Ok((gate, matches.broadcast_add(&bias)?))
    }

    /// Whether `cue` (this model's reading) finds nobody in view who looks as described,
    /// by [`AppearanceConfig::nobody_below`]; `false` when the config sets no threshold.
    pub fn describes_nobody(&self, cue: &AppearanceCue) -> bool {
        self.cfg.nobody_below.is_some_and(|b| cue.describes_nobody(b))
    }

    fn key(&self, feats: &Tensor) -> Result<Tensor> {
        Ok(self.colour_out.forward(&self.colour_hidden.forward(feats)?.relu()?)?)
    }

    /// What `embedding` (the instruction's sentence embedding) says about people whose
    /// colours are `colours` (`None` where unseen). `named` is the colour the instruction
    /// names by the colour-name table (channels in `[0, 1]`); models without
    /// [`AppearanceConfig::named_colour`] ignore it.
    ///
    /// # Errors
    /// [`RankerError::EmbeddingWidth`] for an embedding of the wrong width,
    /// [`RankerError::Colour`] for a colour that is not finite (it would make every match
    /// NaN), candle's.
    pub fn read(
        &self,
        embedding: &[f32],
        named: Option<[f32; 3]>,
        colours: &[Option<[f32; 3]>],
    ) -> Result<AppearanceCue> {
        if embedding.len() != self.cfg.text_dim {
            let (expected, found) = (self.cfg.text_dim, embedding.len());
            return Err(RankerError::EmbeddingWidth { what: "instruction".to_owned(), expected, found });
        }
        let finite = |c: &[f32; 3]| c.iter().all(|v| v.is_finite());
        if named.is_some_and(|c| !finite(&c)) {
            return Err(RankerError::Colour { what: "named".to_owned() });
        }
        if let Some(i) = colours.iter().position(|c| c.is_some_and(|c| !finite(&c))) {
            return Err(RankerError::Colour { what: format!("colours[{i}]") });
        }
        let device = groupjoin_nn::device();
        let text = Tensor::from_slice(embedding, (1, self.cfg.text_dim), &device)?;
        let feats: Vec<f32> = colours.iter().flat_map(|c| colour_features(c.unwrap_or([0.0; 3]))).collect();
        let feats = Tensor::from_vec(feats, (1, colours.len(), COLOUR_FEATURES), &device)?;
        let named_t = if self.cfg.named_colour {
            let f = colour_features(named.unwrap_or([0.0; 3]));
            let flag = f32::from(u8::from(named.is_some()));
            Some((Tensor::from_slice(&f, (1, COLOUR_FEATURES), &device)?, Tensor::new(&[[flag]], &device)?))
        } else {
            None
        };
        let (gate, matches) = self.forward(&text, &feats, named_t.as_ref().map(|(f, m)| (f, m)))?;
        let gate = candle_nn::ops::sigmoid(&gate)?.to_vec1::<f32>()?[0];
        let probs = candle_nn::ops::sigmoid(&matches)?.squeeze(0)?.to_vec1::<f32>()?;
        let matches = colours.iter().zip(probs).map(|(c, p)| c.map(|_| p)).collect();
        Ok(AppearanceCue { gate, matches })
    }
}

/// The colour `text` names by the colour-name table, with channels in `[0, 1]`, as
/// [`AppearanceModel::read`] and [`AppearanceSample::named`] take it.
///
/// ```
/// use groupjoin_ranker::appearance::named_colour;
/// use groupjoin_text::colours::ColourLexicon;
/// let [r, _, b] = named_colour(ColourLexicon::shared(), "Join the people in cobalt.").unwrap();
/// assert!(b > r);
/// assert_eq!(named_colour(ColourLexicon::shared(), "Join the queue."), None);
/// ```
pub fn named_colour(lexicon: &groupjoin_text::colours::ColourLexicon, text: &str) -> Option<[f32; 3]> {
    lexicon.find(text).map(|n| n.rgb.map(|c| f32::from(c) / 255.0))
}

impl AppearanceCue {
    /// The highest match among the people whose colour was seen.
    pub fn best_match(&self) -> Option<f32> {
        self.matches.iter().flatten().copied().reduce(f32::max)
    }

    /// Whether the instruction names people by appearance (gate above one half) and no
    /// seen person's match reaches `below`: nobody in view looks as described. `false`
    /// when nobody's colour was seen.
    pub fn describes_nobody(&self, below: f32) -> bool {
        self.gate > 0.5 && self.best_match().is_some_and(|m| m < below)
    }

    /// The prior on each hypothesis (member ids) among people `ids` (the cue's order):
    /// `weight * gate * dice`, where `dice` is the soft Dice overlap of the hypothesis's
    /// seen members with the people the instruction describes. Zero everywhere when
    /// nobody's colour was seen.
    pub fn prior(&self, ids: &[PersonId], hypotheses: &[Vec<PersonId>], weight: f32) -> Vec<f32> {
        let described: f32 = self.matches.iter().flatten().sum();
        // Looked up by id once per member: a crowd has hundreds of people and candidates.
        let seen_match: std::collections::HashMap<PersonId, f32> =
            ids.iter().zip(&self.matches).filter_map(|(&id, m)| Some((id, (*m)?))).collect();
        hypotheses
            .iter()
            .map(|h| {
                let (mut hit, mut seen) = (0.0f32, 0usize);
                for p in h.iter().filter_map(|m| seen_match.get(m)) {
                    hit += p;
                    seen += 1;
                }
                let denom = seen as f32 + described;
                if denom > 0.0 { weight * self.gate * 2.0 * hit / denom } else { 0.0 }
            })
            .collect()
    }
}

/// One training scene: the instruction's sentence embedding, each person's observed
/// colour, whether the instruction names people by appearance, and who it describes.
#[derive(Debug, Clone, PartialEq)]
pub struct AppearanceSample {
    /// The sentence embedding.
    pub embedding: Vec<f32>,
    /// The colour the instruction names by the colour-name table ([`named_colour`]);
    /// read only by models with [`AppearanceConfig::named_colour`].
    pub named: Option<[f32; 3]>,
    /// Per person, the colour seen (`None`: unseen; left out of the loss).
    pub colours: Vec<Option<[f32; 3]>>,
    /// The instruction names people by appearance.
    pub refers: bool,
    /// Per person, whether the instruction describes them (all false when it does not
    /// refer).
    pub described: Vec<bool>,
}

/// How the model's variables are initialised: every one uniform at candle's spread.
pub const RESEED: ReseedRules<'static> = ReseedRules { normal: &[], keep: &[] };

/// A batch's tensors.
struct Batch {
    text: Tensor,
    feats: Tensor,
    /// The named colours' features and their flags.
    named: (Tensor, Tensor),
    gate: Tensor,
    target: Tensor,
    /// Seen people of referring scenes.
    mask: Tensor,
}

fn batch(samples: &[&AppearanceSample], text_dim: usize) -> Result<Batch> {
    let device = groupjoin_nn::device();
    let (b, p) = (samples.len(), samples.iter().map(|s| s.colours.len()).max().unwrap_or(0).max(1));
    let (mut text, mut feats) = (Vec::with_capacity(b * text_dim), vec![0.0f32; b * p * COLOUR_FEATURES]);
    let (mut target, mut mask) = (vec![0.0f32; b * p], vec![0.0f32; b * p]);
    let (mut named, mut flags) = (Vec::with_capacity(b * COLOUR_FEATURES), Vec::with_capacity(b));
    for (i, s) in samples.iter().enumerate() {
        if s.embedding.len() != text_dim || s.described.len() != s.colours.len() {
            return Err(RankerError::BadSample { index: i });
        }
        text.extend_from_slice(&s.embedding);
        named.extend(colour_features(s.named.unwrap_or([0.0; 3])));
        flags.push(f32::from(u8::from(s.named.is_some())));
        for (j, c) in s.colours.iter().enumerate() {
            let Some(c) = c else { continue };
            let at = (i * p + j) * COLOUR_FEATURES;
            feats[at..at + COLOUR_FEATURES].copy_from_slice(&colour_features(*c));
            target[i * p + j] = f32::from(u8::from(s.described[j]));
            mask[i * p + j] = f32::from(u8::from(s.refers));
        }
    }
    let gate: Vec<f32> = samples.iter().map(|s| f32::from(u8::from(s.refers))).collect();
    Ok(Batch {
        text: Tensor::from_vec(text, (b, text_dim), &device)?,
        feats: Tensor::from_vec(feats, (b, p, COLOUR_FEATURES), &device)?,
        named: (Tensor::from_vec(named, (b, COLOUR_FEATURES), &device)?, Tensor::from_vec(flags, (b, 1), &device)?),
        gate: Tensor::from_vec(gate, b, &device)?,
        target: Tensor::from_vec(target, (b, p), &device)?,
        mask: Tensor::from_vec(mask, (b, p), &device)?,
    })
}

/// Forgets the named colour of a share `rate` of `samples` (each by a seeded coin), so
/// that the sentence embedding's own query keeps learning for instructions whose colour
/// word the table does not hold or a typing slip hides.
pub fn drop_named(samples: &mut [AppearanceSample], rate: f64, seed: u64) {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for s in samples {
        if rng.random_bool(rate.clamp(0.0, 1.0)) {
            s.named = None;
        }
    }
}

/// Binary cross-entropy of `logits` against `targets`, weighted by `weights`, averaged
/// over the weights (written with softplus, which has a backward pass).
fn bce(logits: &Tensor, targets: &Tensor, weights: &Tensor) -> Result<Tensor> {
    // log(1 + e^x) - t x, stable for large |x|: max(x, 0) + log(1 + e^-|x|) - t x.
    let softplus = (logits.relu()? + logits.abs()?.neg()?.exp()?.affine(1.0, 1.0)?.log()?)?;
    let per = (softplus - (targets * logits)?)?;
    let total = (per * weights)?.sum_all()?;
    let count = weights.sum_all()?.affine(1.0, 1e-6)?;
    Ok(total.div(&count)?)
}

/// The loss of one batch: the gate's cross-entropy plus the matches'.
///
/// # Errors
/// [`RankerError::BadSample`] for a malformed sample, candle's.
pub fn batch_loss(model: &AppearanceModel, samples: &[&AppearanceSample]) -> Result<(Tensor, f32, f32)> {
    let b = batch(samples, model.cfg.text_dim)?;
    let named = model.cfg.named_colour.then_some((&b.named.0, &b.named.1));
    let (gate, matches) = model.forward(&b.text, &b.feats, named)?;
    let gate_loss = bce(&gate, &b.gate, &b.gate.ones_like()?)?;
    let match_loss = bce(&matches, &b.target, &b.mask)?;
    let total = (&gate_loss + &match_loss)?;
    Ok((total, gate_loss.to_scalar()?, match_loss.to_scalar()?))
}

/// Builds an appearance model in `varmap`, seeds it from `opts.seed` and trains it on
/// `train`, calling `validate` after every epoch; resumes from the newest checkpoint in
/// `opts.run_dir`.
///
/// # Errors
/// I/O errors on the run directory, tensor errors, and the validation's own.
pub fn train<V>(
    cfg: &AppearanceConfig,
    varmap: &mut VarMap,
    train: &[AppearanceSample],
    opts: &TrainOptions,
    mut validate: V,
) -> Result<(AppearanceModel, Vec<EpochRecord>)>
where
    V: FnMut(&AppearanceModel, usize) -> Result<f64>,
{
    let device = groupjoin_nn::device();
    let model = AppearanceModel::new(cfg, VarBuilder::from_varmap(varmap, DType::F32, &device))?;
    groupjoin_nn::train::reseed(varmap, opts.seed, RESEED)?;
    let history = fit(
        varmap,
        train.len(),
        opts,
        |chunk| {
            let samples: Vec<&AppearanceSample> = chunk.iter().map(|&i| &train[i]).collect();
            let (total, gate, matches) = batch_loss(&model, &samples)?;
            Ok(BatchLoss { total, parts: vec![("gate", gate), ("matches", matches)] })
        },
        |epoch| validate(&model, epoch),
    )?;
    Ok((model, history))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn tiny(named_colour: bool) -> AppearanceConfig {
        AppearanceConfig { text_dim: 6, hidden: 8, key_dim: 4, fusion_weight: 1.0, named_colour, nobody_below: None }
    }

    fn sample(rng: &mut rand_chacha::ChaCha8Rng, refers: bool) -> AppearanceSample {
        let n = rng.random_range(2..6);
        let colours: Vec<Option<[f32; 3]>> =
            (0..n).map(|i| (i != 1).then(|| std::array::from_fn(|_| rng.random_range(0.0..1.0)))).collect();
        let described = (0..n).map(|i| refers && i % 2 == 0).collect();
        let mut embedding = vec![0.0; 6];
        embedding[usize::from(refers)] = 1.0;
        AppearanceSample { embedding, named: None, colours, refers, described }
    }

    #[test]
    fn every_variable_gets_a_gradient() {
        for named_colour in [false, true] {
            every_variable_gets_a_gradient_with(named_colour);
        }
    }

    fn every_variable_gets_a_gradient_with(named_colour: bool) {
        let varmap = VarMap::new();
        let device = groupjoin_nn::device();
        let model =
            AppearanceModel::new(&tiny(named_colour), VarBuilder::from_varmap(&varmap, DType::F32, &device)).unwrap();
        groupjoin_nn::train::reseed(&varmap, 1, RESEED).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut samples: Vec<AppearanceSample> = (0..6).map(|i| sample(&mut rng, i % 2 == 0)).collect();
        // Referring scenes with and without a named colour: both match paths are used.
        samples[0].named = Some([0.9, 0.1, 0.1]);
        let refs: Vec<&AppearanceSample> = samples.iter().collect();
        let (loss, ..) = batch_loss(&model, &refs).unwrap();
        let grads = loss.backward().unwrap();
        let vars = varmap.all_vars();
        assert_eq!(vars.len(), 8);
        for v in &vars {
            let g = grads.get(v).expect("every variable has a gradient");
            let norm = g.sqr().unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(norm > 0.0, "zero gradient");
        }
    }

    #[test]
    fn a_named_colour_matches_its_own_colour_best_even_untrained() {
        let varmap = VarMap::new();
        let device = groupjoin_nn::device();
        let model = AppearanceModel::new(&tiny(true), VarBuilder::from_varmap(&varmap, DType::F32, &device)).unwrap();
        groupjoin_nn::train::reseed(&varmap, 3, RESEED).unwrap();
        let red = [0.8, 0.1, 0.1];
        let colours = [Some([0.1, 0.2, 0.8]), Some(red), None, Some([0.9, 0.9, 0.9])];
        let cue = model.read(&[0.0, 1.0, 0.0, 0.0, 0.0, 0.0], Some(red), &colours).unwrap();
        let m: Vec<f32> = cue.matches.iter().map(|m| m.unwrap_or(-1.0)).collect();
        assert!(m[1] > m[0] && m[1] > m[3], "{m:?}");
        assert_eq!(cue.matches[2], None);
        // A model without the path refuses the named colour's tensors.
        let plain =
            AppearanceModel::new(&tiny(false), VarBuilder::from_varmap(&VarMap::new(), DType::F32, &device)).unwrap();
        let t = Tensor::zeros((1, 6), DType::F32, &device).unwrap();
        let f = Tensor::zeros((1, 2, COLOUR_FEATURES), DType::F32, &device).unwrap();
        let (n, flag) = (
            Tensor::zeros((1, COLOUR_FEATURES), DType::F32, &device).unwrap(),
            Tensor::ones((1, 1), DType::F32, &device).unwrap(),
        );
        assert!(matches!(
            plain.forward(&t, &f, Some((&n, &flag))),
            Err(RankerError::AppearanceConfig { field: "named_colour" })
        ));
    }

    #[test]
    fn a_config_from_before_the_colour_table_reads_as_without_it() {
        let old = r#"{"text_dim": 384, "hidden": 64, "key_dim": 16, "fusion_weight": 4.0}"#;
        let cfg: AppearanceConfig = serde_json::from_str(old).unwrap();
        assert!(!cfg.named_colour);
        assert_eq!((cfg.fusion_weight, cfg.nobody_below), (4.0, None));
        let bad = AppearanceConfig { nobody_below: Some(1.5), ..tiny(false) };
        let vb = VarBuilder::from_varmap(&VarMap::new(), DType::F32, &groupjoin_nn::device());
        assert!(matches!(AppearanceModel::new(&bad, vb), Err(RankerError::AppearanceConfig { field: "nobody_below" })));
    }

    #[test]
    fn colours_that_are_not_finite_are_refused_by_name() {
        let vb = VarBuilder::from_varmap(&VarMap::new(), DType::F32, &groupjoin_nn::device());
        let model = AppearanceModel::new(&tiny(true), vb).unwrap();
        let text = [0.0f32; 6];
        let fine = [Some([0.2, 0.4, 0.6]), None];
        assert!(model.read(&text, Some([0.9, 0.1, 0.1]), &fine).is_ok());
        let what = |r: Result<AppearanceCue>| match r {
            Err(RankerError::Colour { what }) => what,
            other => panic!("{other:?}"),
        };
        assert_eq!(what(model.read(&text, Some([f32::NAN, 0.1, 0.1]), &fine)), "named");
        assert_eq!(what(model.read(&text, None, &[None, Some([0.1, f32::INFINITY, 0.1])])), "colours[1]");
    }

    #[test]
    fn colour_features_ignore_brightness_and_grey_has_no_hue() {
        let red = colour_features([0.8, 0.1, 0.1]);
        let dark_red = colour_features([0.4, 0.05, 0.05]);
        for k in [0, 1, 2, 4, 6, 7] {
            assert!((red[k] - dark_red[k]).abs() < 1e-5, "feature {k}");
        }
        let grey = colour_features([0.5, 0.5, 0.5]);
        assert_eq!((grey[4], grey[6], grey[7]), (0.0, 0.0, 0.0));
        assert!(colour_features([0.0; 3]).iter().all(|f| f.is_finite()));
    }

    #[test]
    fn the_prior_favours_the_described_group_and_is_zero_without_a_gate() {
        let cue = AppearanceCue { gate: 1.0, matches: vec![Some(0.95), Some(0.9), Some(0.05), None] };
        let ids = [10, 11, 12, 13];
        let prior = cue.prior(&ids, &[vec![10, 11], vec![10, 11, 12], vec![12, 13]], 1.0);
        assert!(prior[0] > prior[1] && prior[1] > prior[2], "{prior:?}");
        assert_eq!(cue.best_match(), Some(0.95));
        assert!(!cue.describes_nobody(0.5) && cue.describes_nobody(0.99));
        let quiet = AppearanceCue { gate: 0.0, ..cue };
        assert!(!quiet.describes_nobody(0.99));
        let unseen = AppearanceCue { gate: 1.0, matches: vec![None, None] };
        assert!(!unseen.describes_nobody(0.99));
        assert!(quiet.prior(&ids, &[vec![10, 11]], 1.0).iter().all(|&p| p == 0.0));
    }
}
