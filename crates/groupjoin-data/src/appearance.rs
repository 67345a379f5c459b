//! Inputs of the offline appearance cue (issue 15; `groupjoin_ranker::appearance`):
//! simulated grounding scenes whose people wear clothing colours and carry things
//! ([`groupjoin_sim::appearance::dress`]), rendered by the surround rig and read back from
//! the frames ([`groupjoin_sim::appearance::observe`]), never from the simulator's
//! colours; the training samples; and one scene ranked by the geometry alone and with
//! the cue fused, as `groupjoin eval appearance` and the shipped weights' test score it.

use groupjoin_geometry::appearance::Look;
use groupjoin_ranker::appearance::{AppearanceCue, AppearanceModel, AppearanceSample, named_colour};
use groupjoin_ranker::{GeoEncoder, Ranking, TextFeatures};
use groupjoin_sim::appearance::{
    CarriedKind, Colour, Lighting, PALETTE, Reference, Rig, carried_instruction, dress, instruction, observe,
};
use groupjoin_sim::{SimParams, Simulated, Split};
use groupjoin_text::colours::ColourLexicon;
use rand::{RngExt, SeedableRng};

use crate::Result;
use crate::ranker::{Labels, Prepared, grounding_scenes_with};

/// A grounding scene dressed and seen by the rig.
#[derive(Debug, Clone)]
pub struct Seen {
    /// The scene; its instruction names the target by its appearance as `reference`
    /// says.
    pub sim: Simulated,
    /// Per person, in the scene's order, what was read from the frames.
    pub looks: Vec<Option<Look>>,
    /// How the instruction names the target.
    pub reference: Reference,
    /// Ids of the people the instruction describes: the target's members, or the one
    /// holding the named thing.
    pub described: Vec<u32>,
    /// The colour the instruction names: the target's clothing or the thing's, or with
    /// `absent` one nobody wears.
    pub colour: Option<groupjoin_sim::appearance::Colour>,
    /// The instruction names a colour nobody in the scene wears, so no group fits.
    pub absent: bool,
}

impl Seen {
    /// Whether the instruction names the target by its appearance at all.
    pub fn refers(&self) -> bool {
        self.reference != Reference::None
    }

    /// Whether the instruction names the colour with a basic colour word (one of the
    /// palette's plain names: "red", "royal blue", "jet black") rather than another
    /// ("scarlet", "cobalt"); `None` when it names no colour or typing slips hide the name.
    pub fn basic_colour_word(&self) -> Option<bool> {
        let colour = self.colour?;
        let text = self.sim.scene.instruction.to_lowercase();
        let mut names: Vec<&str> = colour.names.iter().chain(colour.shifted_names).copied().collect();
        names.sort_by_key(|n| std::cmp::Reverse(n.len()));
        let used = names.into_iter().find(|n| text.contains(n))?;
        let basic = |word: &str| groupjoin_sim::appearance::PALETTE.iter().any(|c| c.name == word);
        Some(used.split([' ', '-']).any(basic))
    }
}

/// The broad generator's grounding scenes `0..count` of `seed` on `split`, each dressed
/// and lit on its own random stream (so any scene can be regenerated alone); scene `i`'s
/// instruction names the target by its appearance as `reference(i)` says, or keeps its
/// geometric one ([`Reference::None`]).
///
/// # Errors
/// The simulator's, and the renderer's as [`crate::DataError::Geometry`].
pub fn seen_scenes(split: Split, seed: u64, count: usize, reference: impl Fn(usize) -> Reference) -> Result<Vec<Seen>> {
    seen_scenes_with(split, seed, count, reference, false)
}

/// As [`seen_scenes`], but every instruction names a palette colour nobody in the scene
/// wears (the target's count and group noun kept: "Join the three people in blue." where
/// no one wears blue), so that the right answer is "no group fits". Scenes where every
/// palette colour is worn are left out.
///
/// # Errors
/// As [`seen_scenes`].
pub fn absent_colour_scenes(split: Split, seed: u64, count: usize) -> Result<Vec<Seen>> {
    seen_scenes_with(split, seed, count, |_| Reference::Clothing, true)
}

/// As [`absent_colour_scenes`], for a carried thing: every instruction names a thing in a
/// palette colour no carried thing in the scene has ("Join the group with the purple
/// umbrella." where nobody's umbrella or suitcase is purple), the scenes dressed as for
/// [`Reference::Carried`].
///
/// # Errors
/// As [`seen_scenes`].
pub fn absent_carried_scenes(split: Split, seed: u64, count: usize) -> Result<Vec<Seen>> {
    seen_scenes_with(split, seed, count, |_| Reference::Carried, true)
}

fn seen_scenes_with(
    split: Split,
    seed: u64,
    count: usize,
    reference: impl Fn(usize) -> Reference,
    absent: bool,
) -> Result<Vec<Seen>> {
    let sims = grounding_scenes_with(&SimParams::broad_grounding(split), seed, count, "appearance_")?;
    let rig = Rig::default();
    let mut out = Vec::with_capacity(sims.len());
    for (i, mut sim) in sims.into_iter().enumerate() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xA991_EA2A);
        rng.set_stream(i as u64);
        let reference = reference(i);
        let mut dressed = dress(&mut rng, &sim, split, reference);
        let lighting = Lighting::random(&mut rng, split);
        if absent {
            let carried = reference == Reference::Carried;
            let used: Vec<usize> = if carried {
                dressed.carried.iter().flatten().map(|c| c.palette).collect()
            } else {
                dressed.palette.clone()
            };
            let unworn = unworn_colours(&used);
            if unworn.is_empty() {
                continue;
            }
            let mut words = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x00AB_5E17);
            words.set_stream(i as u64);
            let unworn = unworn[words.random_range(0..unworn.len())];
            dressed.instruction = Some(if carried {
                let kind = CarriedKind::random(&mut words);
                carried_instruction(&mut words, split, &sim, kind, Some(unworn))
            } else {
                instruction(&mut words, split, &sim, unworn)
            });
            dressed.colour = Some(unworn);
            dressed.described.clear();
        }
        let looks = observe(&sim.scene, &dressed, &lighting, &rig)?;
        if let Some(text) = dressed.instruction.take() {
            sim.scene.instruction = text;
        }
        let (described, colour) = (dressed.described, dressed.colour);
        out.push(Seen { sim, looks, reference, described, colour, absent });
    }
    Ok(out)
}

/// The palette colours nobody wears, from each person's palette index
/// ([`groupjoin_sim::appearance::Dressed::palette`]; or any list of palette indices in
/// use, such as the carried things').
pub fn unworn_colours(worn: &[usize]) -> Vec<Colour> {
    PALETTE.iter().enumerate().filter(|(k, _)| !worn.contains(k)).map(|(_, c)| *c).collect()
}

/// Training samples: each scene's sentence embedding (`texts`, in order), the colour its
/// instruction names by the xkcd colour-name table, its looks, and who the instruction
/// describes (the target's members, or the one holding the named thing).
pub fn samples(scenes: &[Seen], texts: &[TextFeatures]) -> Vec<AppearanceSample> {
    scenes
        .iter()
        .zip(texts)
        .map(|(s, t)| {
            let described = s.sim.scene.people.iter().map(|p| s.described.contains(&p.id)).collect();
            let named = named_colour(ColourLexicon::shared(), &s.sim.scene.instruction);
            let (embedding, looks) = (t.embedding.clone(), s.looks.clone());
            let marks = s.reference == Reference::Carried;
            AppearanceSample { embedding, named, looks, refers: s.refers(), marks, described }
        })
        .collect()
}

/// One scene ranked as the pipeline ranks it, by the geometry alone and with the
/// appearance cue's prior at each fusion weight.
#[derive(Debug, Clone)]
pub struct Ranked {
    /// The scene's people and candidates (spectral, single-linkage and chains).
    pub prepared: Prepared,
    /// The GeoEncoder's ranking.
    pub geometry: Ranking,
    /// With the cue's prior, one per fusion weight.
    pub fused: Vec<Ranking>,
    /// What the cue read: its gate (the probability that the instruction names people by
    /// appearance) and every person's match.
    pub cue: AppearanceCue,
    /// People whose colour was read, and people in all.
    pub seen: (usize, usize),
    /// Whether the colour-name table found a colour word in the instruction.
    pub named: bool,
}

/// Ranks `s` (its instruction encoded as `text`) with `ranker`, then with `appearance`'s
/// prior at each of `weights`; where the cue marks the group by one member, the fused
/// rankings take their embedding from `marked` (the encoding of
/// [`groupjoin_ranker::appearance::MARKED_GROUP_INSTRUCTION`]), as the pipeline does.
///
/// # Errors
/// The ranker's and the appearance model's.
pub fn rank(
    s: &Seen,
    (text, marked): (&TextFeatures, &TextFeatures),
    (ranker, appearance, labels): (&GeoEncoder, &AppearanceModel, &Labels<'_>),
    weights: &[f32],
) -> Result<Ranked> {
    let prepared = Prepared::new(&s.sim, labels, ranker.config())?.linked()?;
    let instruction = &s.sim.scene.instruction;
    let geometry = prepared.rank_instruction(ranker, instruction, text)?;
    let by_id = |id: u32| s.sim.scene.people.iter().position(|p| p.id == id).and_then(|k| s.looks[k]);
    let colours: Vec<Option<Look>> = prepared.people.iter().map(|p| by_id(p.id)).collect();
    let ids: Vec<u32> = prepared.people.iter().map(|p| p.id).collect();
    let named = named_colour(ColourLexicon::shared(), instruction);
    let cue = appearance.read(&text.embedding, named, &colours)?;
    let fused_text = if cue.marks_group() { marked } else { text };
    let fused = weights
        .iter()
        .map(|w| {
            let prior = cue.prior(&ids, &prepared.candidates, *w);
            prepared.rank_instruction_with_prior(ranker, instruction, fused_text, Some(&prior))
        })
        .collect::<groupjoin_ranker::Result<Vec<_>>>()?;
    let seen = (colours.iter().flatten().count(), colours.len());
    Ok(Ranked { prepared, geometry, fused, cue, seen, named: named.is_some() })
}
