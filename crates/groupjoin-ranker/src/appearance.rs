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
//! With [`AppearanceConfig::carried`], each person is seen in three **slots**: their
//! clothing, what they hold overhead (an open umbrella) and what stands beside them (a
//! suitcase), each a colour and how much of its place it fills
//! ([`groupjoin_geometry::appearance::Look`]). The sentence embedding picks the slot the
//! instruction speaks of (a softmax over the three), and the match, by name or by query,
//! is the chosen slots' key. It also says whether the instruction **marks** the group by
//! one member ("the group with the yellow umbrella") rather than describing all of them
//! ("the people in red"); a marked group's prior is whether a candidate *contains* the
//! described person, not its Dice overlap with them, which would favour that person alone.
//!
//! Variables, under the names `text.hidden`, `text.out`, `colour.hidden`, `colour.out`:
//! two small MLPs ([`AppearanceConfig`]). Trained by [`train`] on simulated scenes whose
//! people the surround rig rendered (`groupjoin train appearance`).

use std::path::Path;

use candle_core::{D, DType, Tensor};
use candle_nn::{Linear, Module, VarBuilder, VarMap, linear};
use groupjoin_geometry::PersonId;
use groupjoin_geometry::appearance::{Carried, Look};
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

/// Slots a person is seen in with [`AppearanceConfig::carried`]: clothing, overhead,
/// beside.
pub const SLOTS: usize = 3;

/// Width of one slot's features: its [`colour_features`] and its fill.
pub const SLOT_FEATURES: usize = COLOUR_FEATURES + 1;

/// A look's features for a model with (`carried`) or without carried things: the
/// clothing's [`colour_features`] alone (`COLOUR_FEATURES` wide), or [`SLOTS`] slots of
/// [`SLOT_FEATURES`], the clothing's with fill 1, and each carried place's colour and
/// fill (zeros where nothing is seen).
pub fn look_features(look: &Look, carried: bool) -> Vec<f32> {
    if !carried {
        return colour_features(look.clothing).to_vec();
    }
    let slot = |c: Option<Carried>| {
        let (colour, fill) = c.map_or(([0.0; 3], 0.0), |c| (c.colour, c.fill.clamp(0.0, 1.0)));
        let mut f = colour_features(colour).to_vec();
        f.push(fill);
        f
    };
    let clothing = Carried { colour: look.clothing, fill: 1.0 };
    [Some(clothing), look.overhead, look.beside].into_iter().flat_map(slot).collect()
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
    /// Whether people are seen in [`SLOTS`] slots, clothing and carried things, with the
    /// slot chosen and the group's marking read from the instruction (default `false`,
    /// the colour-only shape of models written before it; `colour.hidden` then takes
    /// [`SLOT_FEATURES`] inputs and `text.out` gives `SLOTS + 1` more outputs).
    #[serde(default)]
    pub carried: bool,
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
            carried: false,
        }
    }
}

impl AppearanceConfig {
    /// Width of a person's features ([`look_features`]).
    pub fn person_features(&self) -> usize {
        if self.carried { SLOTS * SLOT_FEATURES } else { COLOUR_FEATURES }
    }

    /// Width of one key input: a slot's features, or the clothing colour's alone.
    fn key_input(&self) -> usize {
        if self.carried { SLOT_FEATURES } else { COLOUR_FEATURES }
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
    /// Probability that the instruction marks the group by one member's thing ("the
    /// group with the yellow umbrella") rather than describing every member; `0` for a
    /// model without [`AppearanceConfig::carried`].
    pub marks: f32,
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
            // The query, the gate's logit and the match logits' bias; with carried things
            // also the slots' logits and the marking's.
            text_out: linear(cfg.hidden, cfg.key_dim + 2 + usize::from(cfg.carried) * (SLOTS + 1), vb.pp("text.out"))?,
            colour_hidden: linear(cfg.key_input(), cfg.hidden, vb.pp("colour.hidden"))?,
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

    /// The logits: the gate's `(B,)`, the matches' `(B, P)` and, with
    /// [`AppearanceConfig::carried`], the marking's `(B,)`; from sentence embeddings
    /// `(B, text_dim)`, person features `(B, P, person_features)` ([`look_features`])
    /// and, with [`AppearanceConfig::named_colour`], the named colours' features
    /// `(B, COLOUR_FEATURES)` with `(B, 1)` flags, 1 where a colour was named.
    ///
    /// # Errors
    /// candle's, for tensors of the wrong shape; [`RankerError::AppearanceConfig`] when
    /// `named` is given to a model without the named-colour path or withheld from one
    /// with it.
    pub fn forward(
        &self,
        text: &Tensor,
        people: &Tensor,
        named: Option<(&Tensor, &Tensor)>,
    ) -> Result<(Tensor, Tensor, Option<Tensor>)> {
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
        let (b, p, _) = people.dims3()?;
        // Keys per slot (B, P, S, K), and each slot's weight (B, 1, S, 1).
        let (keys, weights, marks) = if self.cfg.carried {
            let keys = self.key(&people.reshape((b, p, SLOTS, SLOT_FEATURES))?)?;
            let logits = t.narrow(1, k + 2, SLOTS)?;
            let e = logits.broadcast_sub(&logits.max_keepdim(1)?.detach())?.exp()?;
            let w = e.broadcast_div(&e.sum_keepdim(1)?)?.reshape((b, 1, SLOTS, 1))?;
            (keys, w, Some(t.narrow(1, k + 2 + SLOTS, 1)?.squeeze(1)?))
        } else {
            (self.key(people)?.unsqueeze(2)?, Tensor::ones((b, 1, 1, 1), DType::F32, people.device())?, None)
        };
        let scale = 1.0 / (k as f64).sqrt();
        let chosen = keys.broadcast_mul(&weights)?.sum(2)?;
        let by_text = (chosen.broadcast_mul(&query.unsqueeze(1)?)?.sum(D::Minus1)? * scale)?;
        let matches = match named {
            None => by_text,
            Some((feats, flag)) => {
                let named_key = self.key(&self.named_input(feats)?)?.reshape((b, 1, 1, k))?;
                let dist = keys.broadcast_sub(&named_key)?.sqr()?.sum_keepdim(D::Minus1)?;
                let by_name = (dist.broadcast_mul(&weights)?.sum(2)?.squeeze(D::Minus1)? * -scale)?;
                // The flag picks one of the two per scene: (B, 1) broadcast over people.
                (by_name.broadcast_mul(flag)? + by_text.broadcast_mul(&flag.affine(-1.0, 1.0)?)?)?
            }
        };
        Ok((gate, matches.broadcast_add(&bias)?, marks))
    }

    /// The named colour's key input: its features, with a full fill for a slot model (a
    /// named thing is there).
    fn named_input(&self, feats: &Tensor) -> Result<Tensor> {
        if !self.cfg.carried {
            return Ok(feats.clone());
        }
        let ones = Tensor::ones((feats.dim(0)?, 1), DType::F32, feats.device())?;
        Ok(Tensor::cat(&[feats, &ones], 1)?)
    }

    /// Whether `cue` (this model's reading) finds nobody in view who looks as described,
    /// by [`AppearanceConfig::nobody_below`]; `false` when the config sets no threshold.
    pub fn describes_nobody(&self, cue: &AppearanceCue) -> bool {
        self.cfg.nobody_below.is_some_and(|b| cue.describes_nobody(b))
    }

    fn key(&self, feats: &Tensor) -> Result<Tensor> {
        Ok(self.colour_out.forward(&self.colour_hidden.forward(feats)?.relu()?)?)
    }

    /// What `embedding` (the instruction's sentence embedding) says about people seen
    /// as `looks` (`None` where unseen; a colour-only model reads their clothing alone).
    /// `named` is the colour the instruction names by the colour-name table (channels in
    /// `[0, 1]`); models without [`AppearanceConfig::named_colour`] ignore it.
    ///
    /// # Errors
    /// [`RankerError::EmbeddingWidth`] for an embedding of the wrong width,
    /// [`RankerError::Colour`] for a colour or fill that is not finite (it would make
    /// every match NaN), candle's.
    pub fn read(&self, embedding: &[f32], named: Option<[f32; 3]>, looks: &[Option<Look>]) -> Result<AppearanceCue> {
        if embedding.len() != self.cfg.text_dim {
            let (expected, found) = (self.cfg.text_dim, embedding.len());
            return Err(RankerError::EmbeddingWidth { what: "instruction".to_owned(), expected, found });
        }
        let finite = |c: &[f32; 3]| c.iter().all(|v| v.is_finite());
        if named.is_some_and(|c| !finite(&c)) {
            return Err(RankerError::Colour { what: "named".to_owned() });
        }
        let carried_ok = |c: &Option<Carried>| c.is_none_or(|c| finite(&c.colour) && c.fill.is_finite());
        let bad = |l: &Look| !finite(&l.clothing) || !carried_ok(&l.overhead) || !carried_ok(&l.beside);
        if let Some(i) = looks.iter().position(|l| l.as_ref().is_some_and(bad)) {
            return Err(RankerError::Colour { what: format!("colours[{i}]") });
        }
        let device = groupjoin_nn::device();
        let text = Tensor::from_slice(embedding, (1, self.cfg.text_dim), &device)?;
        let width = self.cfg.person_features();
        let unseen = Look::clothing([0.0; 3]);
        let feats: Vec<f32> =
            looks.iter().flat_map(|l| look_features(l.as_ref().unwrap_or(&unseen), self.cfg.carried)).collect();
        let feats = Tensor::from_vec(feats, (1, looks.len(), width), &device)?;
        let named_t = if self.cfg.named_colour {
            let f = colour_features(named.unwrap_or([0.0; 3]));
            let flag = f32::from(u8::from(named.is_some()));
            Some((Tensor::from_slice(&f, (1, COLOUR_FEATURES), &device)?, Tensor::new(&[[flag]], &device)?))
        } else {
            None
        };
        let (gate, matches, marks) = self.forward(&text, &feats, named_t.as_ref().map(|(f, m)| (f, m)))?;
        let gate = candle_nn::ops::sigmoid(&gate)?.to_vec1::<f32>()?[0];
        let probs = candle_nn::ops::sigmoid(&matches)?.squeeze(0)?.to_vec1::<f32>()?;
        let marks = match marks {
            Some(m) => candle_nn::ops::sigmoid(&m)?.to_vec1::<f32>()?[0],
            None => 0.0,
        };
        let matches = looks.iter().zip(probs).map(|(c, p)| c.map(|_| p)).collect();
        Ok(AppearanceCue { gate, matches, marks })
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

/// The instruction whose sentence embedding the GeoEncoder ranks with when the cue marks
/// the group by one member ([`AppearanceCue::marks_group`]); the instruction's own words
/// still give the count, topology and viewpoint cues. An instruction that names a thing
/// ("the group with the yellow umbrella") is far from every training instruction of the
/// GeoEncoder, which then misjudges a group's extent around the marked person: on 200
/// validation scenes (seed 12) with the marked person found, the candidates holding them
/// ranked by the instruction's own embedding gave the exact group in 71 of 109, by this
/// one in 93.
pub const MARKED_GROUP_INSTRUCTION: &str = "Join the people.";

impl AppearanceCue {
    /// Whether the instruction names people by appearance and marks the group by one
    /// member's thing (gate and marking both above one half).
    pub fn marks_group(&self) -> bool {
        self.gate > 0.5 && self.marks > 0.5
    }

    /// The highest match among the people whose colour was seen.
    pub fn best_match(&self) -> Option<f32> {
        self.matches.iter().flatten().copied().reduce(f32::max)
    }

    /// Whether the instruction names people by appearance (gate above one half) and no
    /// seen person's match reaches `below`: nobody in view looks as described. `false`
    /// when nobody's colour was seen, and for a group marked by one member's thing
    /// ([`AppearanceCue::marks_group`]): a suitcase can stand behind its holder, so not
    /// seeing the thing is no sign that it is absent (on validation scenes, every match
    /// stayed below 0.05 in 19.5 % of the scenes whose named thing was there).
    pub fn describes_nobody(&self, below: f32) -> bool {
        self.gate > 0.5 && !self.marks_group() && self.best_match().is_some_and(|m| m < below)
    }

    /// The prior on each hypothesis (member ids) among people `ids` (the cue's order):
    /// `weight * gate * ((1 - marks) * dice + marks * contains)`, where `dice` is the
    /// soft Dice overlap of the hypothesis's seen members with the people the instruction
    /// describes, and `contains` the highest match among its members (a group marked by
    /// one member's thing). Zero everywhere when nobody's colour was seen.
    pub fn prior(&self, ids: &[PersonId], hypotheses: &[Vec<PersonId>], weight: f32) -> Vec<f32> {
        let described: f32 = self.matches.iter().flatten().sum();
        // Looked up by id once per member: a crowd has hundreds of people and candidates.
        let seen_match: std::collections::HashMap<PersonId, f32> =
            ids.iter().zip(&self.matches).filter_map(|(&id, m)| Some((id, (*m)?))).collect();
        hypotheses
            .iter()
            .map(|h| {
                let (mut hit, mut seen, mut best) = (0.0f32, 0usize, 0.0f32);
                for p in h.iter().filter_map(|m| seen_match.get(m)) {
                    hit += p;
                    seen += 1;
                    best = best.max(*p);
                }
                let denom = seen as f32 + described;
                let dice = if denom > 0.0 { 2.0 * hit / denom } else { 0.0 };
                weight * self.gate * ((1.0 - self.marks) * dice + self.marks * best)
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
    /// Per person, what was seen of them (`None`: unseen; left out of the loss).
    pub looks: Vec<Option<Look>>,
    /// The instruction names people by appearance.
    pub refers: bool,
    /// The instruction marks the group by one member's thing ("the group with the yellow
    /// umbrella"); read only by models with [`AppearanceConfig::carried`].
    pub marks: bool,
    /// Per person, whether the instruction describes them (all false when it does not
    /// refer; for a marked group, the member holding the thing).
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
    /// Whether each scene marks its group by one member, and which scenes refer.
    marks: (Tensor, Tensor),
    target: Tensor,
    /// Seen people of referring scenes.
    mask: Tensor,
}

fn batch(samples: &[&AppearanceSample], cfg: &AppearanceConfig) -> Result<Batch> {
    let device = groupjoin_nn::device();
    let (text_dim, width) = (cfg.text_dim, cfg.person_features());
    let (b, p) = (samples.len(), samples.iter().map(|s| s.looks.len()).max().unwrap_or(0).max(1));
    let (mut text, mut feats) = (Vec::with_capacity(b * text_dim), vec![0.0f32; b * p * width]);
    let (mut target, mut mask) = (vec![0.0f32; b * p], vec![0.0f32; b * p]);
    let (mut named, mut flags) = (Vec::with_capacity(b * COLOUR_FEATURES), Vec::with_capacity(b));
    for (i, s) in samples.iter().enumerate() {
        if s.embedding.len() != text_dim || s.described.len() != s.looks.len() {
            return Err(RankerError::BadSample { index: i });
        }
        text.extend_from_slice(&s.embedding);
        named.extend(colour_features(s.named.unwrap_or([0.0; 3])));
        flags.push(f32::from(u8::from(s.named.is_some())));
        for (j, l) in s.looks.iter().enumerate() {
            let Some(l) = l else { continue };
            let at = (i * p + j) * width;
            feats[at..at + width].copy_from_slice(&look_features(l, cfg.carried));
            target[i * p + j] = f32::from(u8::from(s.described[j]));
            mask[i * p + j] = f32::from(u8::from(s.refers));
        }
    }
    let flag =
        |f: fn(&AppearanceSample) -> bool| -> Vec<f32> { samples.iter().map(|s| f32::from(u8::from(f(s)))).collect() };
    Ok(Batch {
        text: Tensor::from_vec(text, (b, text_dim), &device)?,
        feats: Tensor::from_vec(feats, (b, p, width), &device)?,
        named: (Tensor::from_vec(named, (b, COLOUR_FEATURES), &device)?, Tensor::from_vec(flags, (b, 1), &device)?),
        gate: Tensor::from_vec(flag(|s| s.refers), b, &device)?,
        marks: (Tensor::from_vec(flag(|s| s.marks), b, &device)?, Tensor::from_vec(flag(|s| s.refers), b, &device)?),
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

/// The losses of one batch: the gate's cross-entropy, the matches' and, for a model
/// with [`AppearanceConfig::carried`], the marking's on the referring scenes; the total
/// first.
///
/// # Errors
/// [`RankerError::BadSample`] for a malformed sample, candle's.
pub fn batch_loss(model: &AppearanceModel, samples: &[&AppearanceSample]) -> Result<(Tensor, [f32; 3])> {
    let b = batch(samples, &model.cfg)?;
    let named = model.cfg.named_colour.then_some((&b.named.0, &b.named.1));
    let (gate, matches, marks) = model.forward(&b.text, &b.feats, named)?;
    let gate_loss = bce(&gate, &b.gate, &b.gate.ones_like()?)?;
    let match_loss = bce(&matches, &b.target, &b.mask)?;
    let mut total = (&gate_loss + &match_loss)?;
    let mut mark_loss = 0.0;
    if let Some(m) = marks {
        let loss = bce(&m, &b.marks.0, &b.marks.1)?;
        mark_loss = loss.to_scalar()?;
        total = (total + loss)?;
    }
    Ok((total, [gate_loss.to_scalar()?, match_loss.to_scalar()?, mark_loss]))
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
            let (total, [gate, matches, marks]) = batch_loss(&model, &samples)?;
            let mut parts = vec![("gate", gate), ("matches", matches)];
            if model.cfg.carried {
                parts.push(("marks", marks));
            }
            Ok(BatchLoss { total, parts })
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
        AppearanceConfig {
            text_dim: 6,
            hidden: 8,
            key_dim: 4,
            fusion_weight: 1.0,
            named_colour,
            nobody_below: None,
            carried: false,
        }
    }

    fn sample(rng: &mut rand_chacha::ChaCha8Rng, refers: bool) -> AppearanceSample {
        let n = rng.random_range(2..6);
        let mut colour = || -> [f32; 3] { std::array::from_fn(|_| rng.random_range(0.0..1.0)) };
        let looks: Vec<Option<Look>> = (0..n)
            .map(|i| {
                let overhead = (i == 2).then(|| Carried { colour: colour(), fill: 0.6 });
                (i != 1).then(|| Look { clothing: colour(), overhead, beside: None })
            })
            .collect();
        let described = (0..n).map(|i| refers && i % 2 == 0).collect();
        let mut embedding = vec![0.0; 6];
        embedding[usize::from(refers)] = 1.0;
        AppearanceSample { embedding, named: None, looks, refers, marks: refers && n % 2 == 0, described }
    }

    #[test]
    fn every_variable_gets_a_gradient() {
        for named_colour in [false, true] {
            for carried in [false, true] {
                every_variable_gets_a_gradient_with(AppearanceConfig { carried, ..tiny(named_colour) });
            }
        }
    }

    fn every_variable_gets_a_gradient_with(cfg: AppearanceConfig) {
        let varmap = VarMap::new();
        let device = groupjoin_nn::device();
        let model = AppearanceModel::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &device)).unwrap();
        groupjoin_nn::train::reseed(&varmap, 1, RESEED).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut samples: Vec<AppearanceSample> = (0..6).map(|i| sample(&mut rng, i % 2 == 0)).collect();
        // Referring scenes with and without a named colour, marked and not: every path.
        samples[0].named = Some([0.9, 0.1, 0.1]);
        samples[0].marks = true;
        samples[2].marks = false;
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
        let colours = [Some([0.1, 0.2, 0.8]), Some(red), None, Some([0.9, 0.9, 0.9])].map(|c| c.map(Look::clothing));
        let cue = model.read(&[0.0, 1.0, 0.0, 0.0, 0.0, 0.0], Some(red), &colours).unwrap();
        assert_eq!(cue.marks, 0.0, "a colour-only model never marks");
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
        assert!(!cfg.named_colour && !cfg.carried);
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
        let fine = [Some(Look::clothing([0.2, 0.4, 0.6])), None];
        assert!(model.read(&text, Some([0.9, 0.1, 0.1]), &fine).is_ok());
        let what = |r: Result<AppearanceCue>| match r {
            Err(RankerError::Colour { what }) => what,
            other => panic!("{other:?}"),
        };
        assert_eq!(what(model.read(&text, Some([f32::NAN, 0.1, 0.1]), &fine)), "named");
        assert_eq!(
            what(model.read(&text, None, &[None, Some(Look::clothing([0.1, f32::INFINITY, 0.1]))])),
            "colours[1]"
        );
        let nan_fill =
            Look { overhead: Some(Carried { colour: [0.5; 3], fill: f32::NAN }), ..Look::clothing([0.5; 3]) };
        assert_eq!(what(model.read(&text, None, &[Some(nan_fill)])), "colours[0]");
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
        let cue = AppearanceCue { gate: 1.0, matches: vec![Some(0.95), Some(0.9), Some(0.05), None], marks: 0.0 };
        let ids = [10, 11, 12, 13];
        let prior = cue.prior(&ids, &[vec![10, 11], vec![10, 11, 12], vec![12, 13]], 1.0);
        assert!(prior[0] > prior[1] && prior[1] > prior[2], "{prior:?}");
        assert_eq!(cue.best_match(), Some(0.95));
        assert!(!cue.describes_nobody(0.5) && cue.describes_nobody(0.99));
        let quiet = AppearanceCue { gate: 0.0, ..cue };
        assert!(!quiet.describes_nobody(0.99));
        let unseen = AppearanceCue { gate: 1.0, matches: vec![None, None], marks: 0.0 };
        let marked = AppearanceCue { gate: 1.0, matches: vec![Some(0.01)], marks: 0.9 };
        assert!(marked.marks_group() && !marked.describes_nobody(0.5), "a hidden thing is not an absent one");
        assert!(!unseen.describes_nobody(0.99));
        assert!(quiet.prior(&ids, &[vec![10, 11]], 1.0).iter().all(|&p| p == 0.0));
    }

    #[test]
    fn a_marked_group_is_any_candidate_that_holds_the_marked_person() {
        // Person 10 holds the named umbrella; the group is 10, 11, 12.
        let cue =
            AppearanceCue { gate: 1.0, matches: vec![Some(0.95), Some(0.05), Some(0.05), Some(0.02)], marks: 1.0 };
        let ids = [10, 11, 12, 13];
        let prior = cue.prior(&ids, &[vec![10], vec![10, 11, 12], vec![11, 12, 13]], 1.0);
        assert!((prior[0] - prior[1]).abs() < 1e-6 && prior[1] > prior[2] + 0.8, "{prior:?}");
        // Described as all members, the lone holder would be the best candidate.
        let dice = AppearanceCue { marks: 0.0, ..cue }.prior(&ids, &[vec![10], vec![10, 11, 12]], 1.0);
        assert!(dice[0] > dice[1], "{dice:?}");
    }

    #[test]
    fn slot_features_hold_the_clothing_and_what_is_carried() {
        let look = Look {
            clothing: [0.8, 0.1, 0.1],
            overhead: Some(Carried { colour: [0.9, 0.9, 0.1], fill: 0.5 }),
            beside: None,
        };
        assert_eq!(look_features(&look, false), colour_features(look.clothing).to_vec());
        let f = look_features(&look, true);
        assert_eq!(f.len(), SLOTS * SLOT_FEATURES);
        assert_eq!(&f[..COLOUR_FEATURES], &colour_features(look.clothing));
        assert_eq!((f[COLOUR_FEATURES], f[2 * SLOT_FEATURES - 1], f[3 * SLOT_FEATURES - 1]), (1.0, 0.5, 0.0));
        assert!(f[2 * SLOT_FEATURES..3 * SLOT_FEATURES - 1].iter().all(|&v| v == 0.0));
    }
}
