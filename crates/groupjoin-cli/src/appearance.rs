//! `groupjoin train appearance` and `groupjoin eval appearance`: the offline appearance
//! cue (issue 15) on simulated grounding scenes whose people wear clothing colours and
//! carry umbrellas and suitcases (`groupjoin-sim::appearance`), rendered by the surround
//! rig and read back from the frames, never from the simulator's colours.

use std::path::PathBuf;
use std::process::ExitCode;

use groupjoin::eval::grounding::GroundingTally;
use groupjoin::ranker::appearance::{
    AppearanceConfig, AppearanceCue, AppearanceModel, AppearanceSample, MARKED_GROUP_INSTRUCTION, drop_named, train,
};
use groupjoin::ranker::{Ranker, TextFeatures};
use groupjoin::sim::Split;
use groupjoin::sim::appearance::Reference;
use groupjoin::text::TextEncoder;
use groupjoin_data::appearance::{Seen, absent_carried_scenes, absent_colour_scenes, rank, samples, seen_scenes};
use groupjoin_data::ranker::{Labels, encode_all};

use crate::train::{RunArgs, RunDefaults};
use crate::weights_or;

const APPEARANCE_RUN: RunDefaults = RunDefaults { epochs: 30, batch: 32, lr: 2e-3, run: "runs/appearance" };

fn texts(encoder: &TextEncoder, scenes: &[Seen]) -> anyhow::Result<Vec<TextFeatures>> {
    Ok(encode_all(encoder, &scenes.iter().map(|s| s.sim.scene.instruction.clone()).collect::<Vec<_>>())?)
}

/// The share of scenes whose gate is right and, when the instruction refers, whose
/// people above one half are exactly the described ones.
fn exact_reads(model: &AppearanceModel, samples: &[AppearanceSample]) -> groupjoin::ranker::Result<f64> {
    let mut right = 0usize;
    for s in samples {
        let cue = model.read(&s.embedding, s.named, &s.looks)?;
        let gate_ok = (cue.gate > 0.5) == s.refers;
        let people_ok =
            !s.refers || cue.matches.iter().zip(&s.described).all(|(m, &d)| m.is_none_or(|p| (p > 0.5) == d));
        right += usize::from(gate_ok && people_ok);
    }
    Ok(right as f64 / samples.len().max(1) as f64)
}

#[derive(clap::Args, Debug)]
pub(crate) struct TrainAppearanceArgs {
    /// Training scenes (half keep their geometric instruction; with `--carried`, a
    /// quarter name the target by its clothing and a quarter by a thing one member
    /// carries, else half by its clothing).
    #[arg(long, default_value_t = 4000)]
    count: usize,
    /// Seed of the training scenes (the broad generator's in-distribution split).
    #[arg(long, default_value_t = 11)]
    seed: u64,
    /// Seed of the validation scenes scored after every epoch.
    #[arg(long, default_value_t = 12)]
    val_seed: u64,
    /// Validation scenes.
    #[arg(long, default_value_t = 400)]
    val_count: usize,
    /// Seed of the initialisation and the shuffles.
    #[arg(long, default_value_t = 7)]
    train_seed: u64,
    /// Read the colour the instruction names by the xkcd colour-name table
    /// (`--named-colour false`: the sentence embedding alone, the first model's shape).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    named_colour: bool,
    /// See people in three slots, clothing, overhead and beside, and learn instructions
    /// that name a carried thing ("the group with the yellow umbrella";
    /// `--carried false`: clothing colours only, the shape of models before it).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    carried: bool,
    /// Share of training scenes whose named colour is withheld, so that the sentence
    /// embedding's own query keeps learning (for names the table lacks).
    #[arg(long, default_value_t = 0.2)]
    named_dropout: f64,
    #[command(flatten)]
    run: RunArgs,
}

/// `train appearance`: renders the scenes, trains, writes config.json and
/// model.safetensors to --out [default: WEIGHTS/appearance].
pub(crate) fn train_appearance(args: &TrainAppearanceArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let encoder = TextEncoder::from_dir(args.run.text())?;
    let split = Split::InDistribution;
    let carried = args.carried;
    let reference = move |i: usize| match (i % 4, carried) {
        (1, true) | (1 | 3, false) => Reference::Clothing,
        (3, true) => Reference::Carried,
        _ => Reference::None,
    };
    let train_scenes = seen_scenes(split, args.seed, args.count, reference)?;
    let val_scenes = seen_scenes(split, args.val_seed, args.val_count, reference)?;
    let mut train_set = samples(&train_scenes, &texts(&encoder, &train_scenes)?);
    drop_named(&mut train_set, args.named_dropout, args.train_seed);
    let val_set = samples(&val_scenes, &texts(&encoder, &val_scenes)?);
    eprintln!(
        "rendered and encoded {} + {} scenes in {:.1} s",
        train_set.len(),
        val_set.len(),
        t0.elapsed().as_secs_f64()
    );
    let cfg = AppearanceConfig { named_colour: args.named_colour, carried, ..AppearanceConfig::default() };
    let mut varmap = groupjoin::ranker::candle_nn::VarMap::new();
    let opts = args.run.options(args.train_seed, &APPEARANCE_RUN);
    let (_, history) = train(&cfg, &mut varmap, &train_set, &opts, |model, _| exact_reads(model, &val_set))?;
    let out = weights_or(args.run.out.as_deref(), "appearance");
    groupjoin_nn::dir::save(&out, &cfg, &varmap)?;
    AppearanceModel::from_dir(&out)?;
    crate::train::report(&history, t0, "validation exact reads", &out);
    Ok(ExitCode::SUCCESS)
}

#[derive(clap::Args, Debug)]
pub(crate) struct EvalAppearanceArgs {
    /// Seed of the test scenes.
    #[arg(long, default_value_t = 13)]
    seed: u64,
    /// Test scenes.
    #[arg(long, default_value_t = 1000)]
    count: usize,
    /// The shifted split (held-out templates, colour names, formation families, harsher
    /// lighting), never used for training or model selection.
    #[arg(long)]
    shifted: bool,
    /// Score with these fusion weights instead of the model's own (a comma list: the
    /// selection of `fusion_weight` on validation scenes).
    #[arg(long, value_delimiter = ',')]
    fusion_weights: Vec<f32>,
    /// Also rank the scenes with an instruction naming a colour nobody in them wears,
    /// and (for a model with carried things) a thing in a colour nobody's thing has
    /// (the right answer: "no group fits").
    #[arg(long)]
    absent_colour: bool,
    /// The appearance model [default: WEIGHTS/appearance].
    #[arg(long)]
    appearance: Option<PathBuf>,
    /// The ranker [default: WEIGHTS/ranker].
    #[arg(long)]
    ranker: Option<PathBuf>,
    /// The text encoder [default: WEIGHTS/text-encoder].
    #[arg(long)]
    text: Option<PathBuf>,
}

/// The tallies of one evaluation: the geometry-only ranker and the fused one, per fusion
/// weight, on the appearance instructions and on the geometric ones.
struct Tallies {
    geometry: GroundingTally,
    fused: Vec<GroundingTally>,
    /// The first fusion weight's, by whether a basic colour word names the colour.
    by_word: [GroundingTally; 2],
    gate_right: usize,
    /// Scenes whose instruction the colour-name table found a colour word in.
    named: usize,
    /// The ranker's calibrated probability and whether the pick was exact, and whether
    /// it answered "no group fits": geometry alone, then with the cue at the first weight.
    calibration: [(Vec<f64>, Vec<bool>, usize); 2],
    /// Per scene, what the cue read.
    reads: Vec<AppearanceCue>,
    seen: usize,
    people: usize,
    /// The encoding a marked group is ranked with.
    marked: TextFeatures,
}

impl Tallies {
    fn new(weights: usize, marked: TextFeatures) -> Self {
        Self {
            marked,
            geometry: GroundingTally::default(),
            fused: vec![GroundingTally::default(); weights],
            by_word: Default::default(),
            gate_right: 0,
            named: 0,
            calibration: Default::default(),
            reads: Vec::new(),
            seen: 0,
            people: 0,
        }
    }

    fn add(
        &mut self,
        s: &Seen,
        text: &TextFeatures,
        models: (&Ranker, &AppearanceModel, &Labels<'_>),
        weights: &[f32],
    ) -> anyhow::Result<()> {
        let (ranker, appearance, labels) = models;
        let truth = s.sim.scene.truth.as_ref().expect("simulated scenes have truth");
        let r = rank(s, (text, &self.marked), (ranker.model(), appearance, labels), weights)?;
        let c = &r.prepared.candidates;
        let tally = |t: &mut GroundingTally, k: &groupjoin::ranker::Ranking| {
            t.add(&c[k.best], &truth.group, c, Some((k.topology, truth.topology)));
        };
        tally(&mut self.geometry, &r.geometry);
        let confidence = ranker.confidence();
        let instruction = &s.sim.scene.instruction;
        let place = labels.place(instruction)?;
        for ((slot, k), cue) in self
            .calibration
            .iter_mut()
            .zip([Some(&r.geometry), r.fused.first()])
            .zip([false, appearance.describes_nobody(&r.cue)])
        {
            let Some(k) = k else { continue };
            slot.0.push(confidence.probability(&k.scores));
            slot.1.push(!s.absent && groupjoin::eval::grounding::same_set(&c[k.best], &truth.group));
            let evidence = r.prepared.evidence(k, instruction, text, place.as_ref());
            slot.2 += usize::from(cue || !confidence.fits_evidence(&k.scores, &evidence));
        }
        self.gate_right += usize::from((r.cue.gate > 0.5) == s.refers());
        self.fused.iter_mut().zip(&r.fused).for_each(|(t, k)| tally(t, k));
        if let (Some(basic), Some(k)) = (s.basic_colour_word(), r.fused.first()) {
            tally(&mut self.by_word[usize::from(basic)], k);
        }
        self.reads.push(r.cue);
        self.named += usize::from(r.named);
        self.seen += r.seen.0;
        self.people += r.seen.1;
        Ok(())
    }

    fn print(&self, what: &str, weights: &[f32]) {
        let row = |name: &str, t: &GroundingTally| {
            let (p, r, f) = t.prf();
            let topo = t.topology_accuracy().unwrap_or(f64::NAN) * 100.0;
            println!(
                "| {what} | {name} | {} | {p:.3} | {r:.3} | {f:.3} | {:.1} % | {topo:.1} % |",
                t.scenes,
                100.0 * t.exact_rate()
            );
        };
        row("geometry only (the ranker)", &self.geometry);
        for (w, t) in weights.iter().zip(&self.fused) {
            row(&format!("ranker + appearance, fusion weight {w}"), t);
        }
        for (k, t) in self.by_word.iter().enumerate().filter(|(_, t)| t.scenes > 0) {
            let word = if k == 1 {
                "a basic colour word (\"red\", \"royal blue\")"
            } else {
                "another word (\"scarlet\", \"cobalt\")"
            };
            row(&format!("ranker + appearance, fusion weight {}, the colour named by {word}", weights[0]), t);
        }
        let n = self.geometry.scenes.max(1) as f64;
        let below = |t: f32| self.reads.iter().filter(|cue| cue.describes_nobody(t)).count();
        let shares: Vec<String> =
            NOBODY_BELOW.iter().map(|&t| format!("{t}: {:.1} %", 100.0 * below(t) as f64 / n)).collect();
        println!("| {what} | gate above 1/2 and every seen match below ... | {} | | | | | |", shares.join(", "));
        for ((probs, exact, no_fit), name) in self.calibration.iter().zip(["geometry only", "with the cue"]) {
            let ece = groupjoin::ranker::confidence::expected_calibration_error(probs, exact, 10);
            println!(
                "| {what} | calibration, {name}: mean probability {:.3}, exact {:.3}, ECE {ece:.3}, called no_group_fits {:.1} % | | | | | | |",
                probs.iter().sum::<f64>() / n,
                exact.iter().filter(|&&e| e).count() as f64 / n,
                100.0 * *no_fit as f64 / n
            );
        }
        println!(
            "| {what} | gate right {:.1} %, a colour word found in {:.1} %, colours read for {:.1} % of people | | | | | | |",
            100.0 * self.gate_right as f64 / n,
            100.0 * self.named as f64 / n,
            100.0 * self.seen as f64 / self.people.max(1) as f64
        );
    }
}

/// The thresholds on the best match whose "nobody looks so" rates `eval appearance`
/// prints, for choosing `nobody_below` on validation scenes.
const NOBODY_BELOW: [f32; 6] = [0.02, 0.05, 0.1, 0.2, 0.3, 0.5];

/// `eval appearance`: the same scenes with an appearance instruction and with their
/// geometric one, ranked by the geometry alone and with the appearance cue fused.
pub(crate) fn eval_appearance(args: &EvalAppearanceArgs) -> anyhow::Result<ExitCode> {
    let encoder = TextEncoder::from_dir(weights_or(args.text.as_deref(), "text-encoder"))?;
    let ranker = Ranker::from_dir(weights_or(args.ranker.as_deref(), "ranker"))?;
    let appearance = AppearanceModel::from_dir(weights_or(args.appearance.as_deref(), "appearance"))?;
    let weights = if args.fusion_weights.is_empty() {
        vec![appearance.config().fusion_weight]
    } else {
        args.fusion_weights.clone()
    };
    let split = if args.shifted { Split::Shifted } else { Split::InDistribution };
    let labels = Labels::new(&encoder);
    println!(
        "Appearance grounding, {split:?} split, {} scenes of seed {} (surround rig, colours read from the frames):\n",
        args.count, args.seed
    );
    println!(
        "| instructions | ranking | scenes | precision | recall | F1 | exact | topology |\n|---|---|---|---|---|---|---|---|"
    );
    let carried = appearance.config().carried;
    let mut passes = vec![("by clothing colour", Reference::Clothing, false)];
    if carried {
        passes.push(("by a thing one member carries", Reference::Carried, false));
    }
    passes.push(("geometric (the scene's own)", Reference::None, false));
    if args.absent_colour {
        passes.push(("by a colour nobody wears (none fits)", Reference::Clothing, true));
        if carried {
            passes.push(("by a thing in a colour nobody's thing has (none fits)", Reference::Carried, true));
        }
    }
    let marked = encode_all(&encoder, &[MARKED_GROUP_INSTRUCTION.to_owned()])?.remove(0);
    for (what, reference, absent) in passes {
        let scenes = match (reference, absent) {
            (_, false) => seen_scenes(split, args.seed, args.count, |_| reference)?,
            (Reference::Carried, true) => absent_carried_scenes(split, args.seed, args.count)?,
            (_, true) => absent_colour_scenes(split, args.seed, args.count)?,
        };
        let encoded = texts(&encoder, &scenes)?;
        let mut tallies = Tallies::new(weights.len(), marked.clone());
        let bar = groupjoin_nn::train::progress_bar(scenes.len() as u64, "scenes ranked");
        for (s, t) in scenes.iter().zip(&encoded) {
            tallies.add(s, t, (&ranker, &appearance, &labels), &weights)?;
            bar.inc(1);
        }
        bar.finish_and_clear();
        tallies.print(what, &weights);
    }
    Ok(ExitCode::SUCCESS)
}
