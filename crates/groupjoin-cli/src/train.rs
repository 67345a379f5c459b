//! `groupjoin train goal|ranker|regression`: the data from `groupjoin-data`, the loops
//! from the model crates (on `groupjoin-nn`), written as a model directory.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;

use groupjoin::goal::{Config as GoalConfig, GoalModel};
use groupjoin::ranker::{Config as RankerConfig, Ranker};
use groupjoin::scene::Scene;
use groupjoin::text::TextEncoder;
use groupjoin_data::goal::{GoalValidation, embed_instructions, goal_samples, with_twins};
use groupjoin_data::ranker::{
    Labels, Prepared, broad_training_scenes, encode_all, grounding_scenes_with, samples, training_scenes,
};
use groupjoin_nn::train::{EpochRecord, TrainOptions};

use crate::{load_dir, weights_or};

#[derive(clap::Subcommand, Debug)]
pub(crate) enum TrainCommand {
    /// Train the goal decoder on simulated scenes (energy target: signed distance to the
    /// region the validity rules accept; see groupjoin-data's goal module). Checkpoints and
    /// log.jsonl go to --run; a rerun resumes from the newest checkpoint. The final weights
    /// are written to --out.
    Goal(TrainGoalArgs),
    /// Train the GeoEncoder ranker on simulated grounding scenes (one to three distractor
    /// groups, the robot looking at the whole scene, instructions by landmark, topology,
    /// side, distance or size), generated in memory from --seed. Checkpoints and log.jsonl
    /// go to --run; a rerun resumes from the newest checkpoint. The final weights are
    /// written to --out.
    Ranker(TrainRankerArgs),
    /// Fit the ranker's calibration (the probability that the grounded group is exactly
    /// right, and the "no group fits" threshold) on validation grounding scenes, report it
    /// on test scenes (as simulated, robot facing away, target removed) and write
    /// calibration.json beside the ranker's weights.
    Calibration(crate::calibrate::CalibrationArgs),
    /// Learn where real people join a conversation (the F-formation recordings, one
    /// member left out): an energy term added to the goal decoder's conversation maps.
    /// Reports the cross-dataset hold-out (trained without each dataset, tested on it),
    /// then trains on all of them and writes the weights to --out.
    Preference(crate::preference::TrainPreferenceArgs),
    /// Train the offline appearance cue: which people an instruction names by their
    /// clothing colour, read from the surround rig's rendered frames of simulated
    /// grounding scenes (half of them named by colour). Checkpoints and log.jsonl go to
    /// --run; the final weights to --out [default: WEIGHTS/appearance].
    Appearance(crate::appearance::TrainAppearanceArgs),
    /// Fit the per-size regression baseline on scenes with truth.joiner (the simulated
    /// training set) and write its weights.
    Regression {
        /// Directory of training scenes.
        #[arg(long)]
        data: PathBuf,
        /// Output directory [default: WEIGHTS/regression].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Ridge penalty.
        #[arg(long, default_value_t = 1e-3)]
        ridge: f64,
    },
    /// Blend two weight directories of one model (WiSE-FT): every tensor becomes
    /// (1 - T) * FROM + T * TO, written with their config.json to --out. Meant for a
    /// fine-tuned model (TO) and the one it started from (FROM). A ranker's calibration is
    /// not carried over: refit it with `train calibration --ranker OUT`.
    Blend {
        /// Which model the two directories hold (their configurations are compared as
        /// that model's).
        #[arg(long, value_enum)]
        model: BlendedModel,
        /// The model the fine-tuning started from.
        #[arg(long)]
        from: PathBuf,
        /// The fine-tuned model.
        #[arg(long)]
        to: PathBuf,
        /// How far towards --to, in [0, 1].
        #[arg(long)]
        t: f64,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
    },
}

/// The models `train blend` knows.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub(crate) enum BlendedModel {
    /// The GeoEncoder ranker.
    Ranker,
    /// The goal decoder.
    Goal,
    /// The offline appearance cue.
    Appearance,
}

/// What every training run shares; the defaults are each model's.
#[derive(clap::Args, Debug)]
pub(crate) struct RunArgs {
    /// Epochs [default: goal 12, ranker 8, preference 20].
    #[arg(long)]
    epochs: Option<usize>,
    /// Mini-batch size, samples or scenes [default: goal 32, ranker 16].
    #[arg(long)]
    batch: Option<usize>,
    /// Peak learning rate [default: goal 2e-3, ranker 1e-3].
    #[arg(long)]
    lr: Option<f64>,
    /// Run directory for checkpoints and the log [default: runs/goal or runs/ranker].
    #[arg(long)]
    run: Option<PathBuf>,
    /// Where the final weights go [default: WEIGHTS/goal, WEIGHTS/ranker or WEIGHTS/preference].
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// The text encoder [default: WEIGHTS/text-encoder].
    #[arg(long)]
    text: Option<PathBuf>,
    /// Fine-tune: start from this model directory's weights (its model.safetensors, the
    /// same names and shapes; variables it lacks keep the seeded initialisation, and a
    /// layer it holds with fewer input channels is widened with zeros) rather than from a
    /// random initialisation.
    #[arg(long)]
    pub(crate) init: Option<PathBuf>,
}

/// A model's defaults for [`RunArgs`].
pub(crate) struct RunDefaults {
    pub(crate) epochs: usize,
    pub(crate) batch: usize,
    pub(crate) lr: f64,
    pub(crate) run: &'static str,
}

const GOAL_RUN: RunDefaults = RunDefaults { epochs: 12, batch: 32, lr: 2e-3, run: "runs/goal" };
const RANKER_RUN: RunDefaults = RunDefaults { epochs: 8, batch: 16, lr: 1e-3, run: "runs/ranker" };

impl RunArgs {
    pub(crate) fn options(&self, seed: u64, d: &RunDefaults) -> TrainOptions {
        TrainOptions {
            epochs: self.epochs.unwrap_or(d.epochs),
            batch_size: self.batch.unwrap_or(d.batch),
            learning_rate: self.lr.unwrap_or(d.lr),
            seed,
            init: self.init.as_ref().map(|d| d.join("model.safetensors")),
            ..TrainOptions::new(self.run.clone().unwrap_or_else(|| PathBuf::from(d.run)))
        }
    }
    pub(crate) fn text(&self) -> PathBuf {
        weights_or(self.text.as_deref(), "text-encoder")
    }
}

#[derive(clap::Args, Debug)]
pub(crate) struct TrainGoalArgs {
    /// Training scene directories (one or more: `--train A B`).
    #[arg(long, num_args = 1.., required = true)]
    train: Vec<PathBuf>,
    /// Validation scenes (the first --val-count are scored after every epoch).
    #[arg(long)]
    val: PathBuf,
    /// Validation scenes scored per epoch.
    #[arg(long, default_value_t = 300)]
    val_count: usize,
    /// Use only the first N scenes of each training directory.
    #[arg(long)]
    limit: Option<usize>,
    /// Seed (initialisation, twins and shuffling).
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// The network's configuration, a `config.json` (fields left out take their
    /// defaults) [default: `Config::default()`; with --init, that directory's].
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(clap::Args, Debug)]
pub(crate) struct TrainRankerArgs {
    /// Training grounding scenes.
    #[arg(long, default_value_t = 7000)]
    count: usize,
    /// Seed of the training grounding scenes.
    #[arg(long, default_value_t = 11)]
    seed: u64,
    /// Also the first N scenes of the goal decoder's training set (`simulate --seed 1`).
    #[arg(long, default_value_t = 2000)]
    goal_scenes: usize,
    /// Seed of the validation scenes scored after every epoch.
    #[arg(long, default_value_t = 12)]
    val_seed: u64,
    /// Validation scenes.
    #[arg(long, default_value_t = 300)]
    val_count: usize,
    /// Seed of the initialisation, negatives and shuffling.
    #[arg(long, default_value_t = 7)]
    train_seed: u64,
    /// The network's configuration, a `config.json` (fields left out take their file
    /// defaults) [default: `Config::default()`; with --init, that directory's]. With
    /// --init, variables the initial weights lack (a new readout, say) start from the
    /// seeded initialisation.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The scenes' generator (`--broad` for the broad one; the shifted split is refused).
    #[command(flatten)]
    generator: crate::generator::GeneratorArgs,
    #[command(flatten)]
    recorded: crate::grounding::RecordedArgs,
    /// Robot placements per recorded target group (each a scene of its own).
    #[arg(long, default_value_t = 3)]
    recorded_placements: u64,
    /// Also give every training scene its other groups as negatives (the lookalikes
    /// only the instruction's cue tells apart). Tried on 2026-12-22 and not shipped: see
    /// `weights/ranker/PROVENANCE.md`.
    #[arg(long)]
    other_groups: bool,
    /// Share of the simulated training scenes that get a crowd: 10 to --crowd-max
    /// bystanders facing anywhere within --crowd-radius of the robot, as `eval grounding
    /// --crowd` adds them (seeded by --train-seed).
    #[arg(long, default_value_t = 0.0)]
    crowd_share: f64,
    /// Most bystanders a --crowd-share scene gets.
    #[arg(long, default_value_t = 100)]
    crowd_max: usize,
    /// The radius the --crowd-share bystanders stand within, metres.
    #[arg(long, default_value_t = 18.0)]
    crowd_radius: f64,
    /// Teach the topology head only with the scenes whose target's landmark is labelled
    /// from its own topology's pool: with --mixed-labels, the ranking terms learn that a
    /// label alone does not say what a group does, while the topology head keeps reading
    /// what is at a group's middle (a juggler in a ring of people, a table in a circle).
    #[arg(long)]
    topology_from_own_labels: bool,
    #[command(flatten)]
    run: RunArgs,
}

pub(crate) fn run(command: TrainCommand) -> anyhow::Result<ExitCode> {
    match command {
        TrainCommand::Goal(args) => train_goal(&args),
        TrainCommand::Ranker(args) => train_ranker(&args),
        TrainCommand::Calibration(args) => crate::calibrate::calibrate(&args),
        TrainCommand::Preference(args) => crate::preference::train_preference(&args),
        TrainCommand::Appearance(args) => crate::appearance::train_appearance(&args),
        TrainCommand::Regression { data, out, ridge } => {
            train_regression(&data, &weights_or(out.as_deref(), "regression"), ridge)
        }
        TrainCommand::Blend { model, from, to, t, out } => {
            let blend = match model {
                BlendedModel::Ranker => groupjoin_nn::dir::blend::<groupjoin::ranker::Config>,
                BlendedModel::Goal => groupjoin_nn::dir::blend::<groupjoin::goal::Config>,
                BlendedModel::Appearance => groupjoin_nn::dir::blend::<groupjoin::ranker::appearance::AppearanceConfig>,
            };
            blend(&from, &to, t, &out)?;
            eprintln!("wrote {} ({t} of the way from {} to {})", out.display(), from.display(), to.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

pub(crate) fn report(history: &[EpochRecord], t0: std::time::Instant, figure: &str, out: &Path) {
    let last = history.last();
    eprintln!(
        "trained {} epochs in {:.1} min; last loss {:.4}, {figure} {:.4}; wrote {}",
        history.len(),
        t0.elapsed().as_secs_f64() / 60.0,
        last.map_or(f64::NAN, |h| h.loss),
        last.map_or(f64::NAN, |h| h.validation),
        out.display()
    );
}

fn train_goal(args: &TrainGoalArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let mut train_scenes = Vec::new();
    for dir in &args.train {
        let scenes = load_dir(dir)?;
        train_scenes.extend(scenes.into_iter().take(args.limit.unwrap_or(usize::MAX)));
    }
    let (train_scenes, twins) = with_twins(train_scenes, args.seed);
    eprintln!("{} training scenes, of which {twins} queue-as-audience twins", train_scenes.len());
    let val_scenes: Vec<Scene> = load_dir(&args.val)?.into_iter().take(args.val_count).collect();
    let encoder = TextEncoder::from_dir(args.run.text())?;
    let embeddings = embed_instructions(&encoder, train_scenes.iter().chain(&val_scenes))?;
    eprintln!("embedded {} instructions in {:.1} s", embeddings.len(), t0.elapsed().as_secs_f64());
    let cfg: GoalConfig = model_config(args.config.as_deref(), args.run.init.as_deref(), "goal decoder")?;
    let samples = goal_samples(&train_scenes, &embeddings, &cfg)?;
    let validation = GoalValidation::new(&val_scenes, &embeddings, &cfg)?;
    eprintln!("built {} samples in {:.1} s", samples.len(), t0.elapsed().as_secs_f64());
    let mut varmap = groupjoin::goal::candle_nn::VarMap::new();
    let opts = args.run.options(args.seed, &GOAL_RUN);
    let (_, history) =
        groupjoin::goal::train::train(&cfg, &mut varmap, &samples, &opts, |model, _| validation.score(model))?;
    let out = weights_or(args.run.out.as_deref(), "goal");
    groupjoin_nn::dir::save(&out, &cfg, &varmap)?;
    GoalModel::from_dir(&out)?;
    report(&history, t0, "validation %", &out);
    Ok(ExitCode::SUCCESS)
}

/// `config`, else the `init` directory's configuration, else the defaults; `what` names
/// the model in errors.
fn model_config<C: serde::de::DeserializeOwned + Default>(
    config: Option<&Path>,
    init: Option<&Path>,
    what: &str,
) -> anyhow::Result<C> {
    let file = match (config, init) {
        (Some(file), _) => file.to_path_buf(),
        (None, Some(dir)) => dir.join("config.json"),
        (None, None) => return Ok(C::default()),
    };
    let text = std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a {what} configuration", file.display()))
}

fn train_ranker(args: &TrainRankerArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let encoder = TextEncoder::from_dir(args.run.text())?;
    let cfg: RankerConfig = model_config(args.config.as_deref(), args.run.init.as_deref(), "ranker")?;
    let labels = Labels::new(&encoder);
    let generator = &args.generator;
    anyhow::ensure!(
        !generator.shifted && !generator.shifted_queues,
        "the shifted split is never used for training or model selection: drop --shifted / --shifted-queues"
    );
    let mut sims = if generator.broad {
        broad_training_scenes(args.count, args.seed, args.goal_scenes, |v| generator.edit_variation(v))?
    } else {
        training_scenes(args.count, args.seed, args.goal_scenes)?
    };
    let crowded = add_training_crowds(&mut sims, args)?;
    if args.recorded.recorded.is_some() {
        let datasets = args.recorded.load()?;
        // Placement seeds from 100 on: the evaluation's default seed (13) places the robot
        // elsewhere.
        for p in 0..args.recorded_placements {
            sims.extend(datasets.iter().flat_map(|d| groupjoin::eval::fformation::grounding_scenes(d, 100 + p)));
        }
    }
    let mut train = samples(&sims, &labels, &cfg, args.train_seed, args.other_groups)?;
    if args.topology_from_own_labels {
        // `samples` gives one sample per scene, in order.
        for (sim, sample) in sims.iter().zip(train.iter_mut()) {
            let target = &sim.groups[0];
            if groupjoin::sim::phrasing::label_is_mixed(target.topology, target.kind.label) {
                sample.topology = None;
            }
        }
    }
    let rows: usize = train.iter().map(|s| s.hypotheses.len()).sum();
    eprintln!(
        "built {} samples ({rows} hypotheses; {}; {crowded} of them in a crowd) in {:.1} s",
        train.len(),
        generator.describe(),
        t0.elapsed().as_secs_f64()
    );
    let val = grounding_scenes_with(&generator.grounding(), args.val_seed, args.val_count, "ground_val_")?;
    let val_texts = encode_all(&encoder, &val.iter().map(|s| s.scene.instruction.clone()).collect::<Vec<_>>())?;
    let val_prep = val.iter().map(|s| Prepared::new(s, &labels, &cfg)).collect::<Result<Vec<_>, _>>()?;
    let mut varmap = groupjoin::ranker::candle_nn::VarMap::new();
    let opts = args.run.options(args.train_seed, &RANKER_RUN);
    let (_, history) = groupjoin::ranker::train::train(&cfg, &mut varmap, &train, &opts, |model, _| {
        let mut tally = groupjoin::eval::grounding::GroundingTally::default();
        for ((sim, prep), text) in val.iter().zip(&val_prep).zip(&val_texts) {
            let ranking = prep.rank(model, text)?;
            let truth = &sim.scene.truth.as_ref().expect("simulated scenes have truth").group;
            tally.add(&prep.candidates[ranking.best], truth, &prep.candidates, None);
        }
        Ok(tally.prf().2)
    })?;
    let out = weights_or(args.run.out.as_deref(), "ranker");
    groupjoin_nn::dir::save(&out, &cfg, &varmap)?;
    Ranker::from_dir(&out)?;
    report(&history, t0, "validation F1", &out);
    Ok(ExitCode::SUCCESS)
}

/// Gives `--crowd-share` of the simulated scenes a crowd; returns how many got one.
fn add_training_crowds(sims: &mut [groupjoin::sim::Simulated], args: &TrainRankerArgs) -> anyhow::Result<usize> {
    use rand::{RngExt, SeedableRng};
    anyhow::ensure!(
        (0.0..=1.0).contains(&args.crowd_share),
        "--crowd-share {}: a share between 0 and 1",
        args.crowd_share
    );
    crate::grounding::check_crowd_radius(args.crowd_radius)?;
    // Not the evaluation's stream (`add_crowd` seeds from the scene seed).
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(args.train_seed ^ 0x7C20_D5EED);
    let mut crowded = 0;
    for s in sims.iter_mut() {
        if args.crowd_share > 0.0 && rng.random_bool(args.crowd_share) {
            let count = rng.random_range(10..=args.crowd_max.max(10));
            crate::grounding::add_bystanders(s, (count, args.crowd_radius), &mut rng);
            crowded += 1;
        }
    }
    Ok(crowded)
}

fn train_regression(data: &Path, out: &Path, ridge: f64) -> anyhow::Result<ExitCode> {
    let scenes = load_dir(data)?;
    let examples: Vec<_> = scenes
        .iter()
        .filter_map(|s| {
            let j = s.truth.as_ref()?.joiner?;
            Some((s.join_context().ok()?, groupjoin::geometry::Pose2::new(j.x, j.y, j.yaw)))
        })
        .collect();
    let model = groupjoin::goal::regression::Regression::fit(&examples, ridge);
    model.save(out)?;
    let sizes: Vec<usize> = model.models.iter().map(|(n, _)| *n).collect();
    eprintln!("fitted sizes {sizes:?} on {} examples; wrote {}", examples.len(), out.display());
    Ok(ExitCode::SUCCESS)
}
