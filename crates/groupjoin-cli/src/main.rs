//! `groupjoin`: the command line over the groupjoin crates (`scene-format.md`, "The
//! command-line contract").

mod grounding;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use groupjoin::eval::baselines::{OracleInput, Regression};
use groupjoin::eval::fformation::Dataset;
use groupjoin::eval::fformation::leave_one_out_scenes;
use groupjoin::eval::hypotheses::{markdown_table, recall_rows, weight_rows};
use groupjoin::eval::poses::{Baseline, GoalPredictor, name_hash, score, score_baseline, score_results};
use groupjoin::eval::table::{MARKDOWN_HEADER, markdown};
use groupjoin::geometry::PlacementParams;
use groupjoin::geometry::Pose2;
use groupjoin::goal::GoalModel;
use groupjoin::partition::hypotheses;
use groupjoin::ranker::Ranker;
use groupjoin::scene::LoadedScene;
use groupjoin::scene::{JoinResult, RESULT_SCHEMA, ResultPose, Scene, Timing};
use groupjoin::text::TextEncoder;
use groupjoin::{JoinOptions, Observation, Pipeline};
use serde::Serialize;

/// Robot group joining from language: which people form the group, and where to stand.
#[derive(Parser, Debug)]
#[command(name = "groupjoin", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print the candidate groups of each scene, one JSON line per scene:
    /// {"scene": NAME, "hypotheses": [[id, ...], ...]}, default parameters, in the
    /// generator's order. A scene that cannot be read is reported on standard error and
    /// the others still run; the exit status is non-zero if any failed.
    Hypotheses {
        /// Scene files (groupjoin.scene/1).
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
    },
    /// Write N simulated scenes (groupjoin.scene/1 with truth) into DIR, scene i seeded
    /// from S on stream i. The paper's sets: --count 10000 --seed 1 for training,
    /// --count 2000 --seed 2 for validation.
    Simulate {
        /// Number of scenes.
        #[arg(long)]
        count: usize,
        /// Seed of the set.
        #[arg(long)]
        seed: u64,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// File name prefix (scene i is PREFIX{i:05}.json).
        #[arg(long, default_value = "sim_")]
        prefix: String,
    },
    /// Ground the group each scene's instruction names and answer with joining poses, one
    /// groupjoin.result/1 JSON line per scene, in order (models loaded once). A scene that fails is reported on standard error; the others still run and
    /// the exit status is non-zero at the end.
    Join {
        /// The joining-pose predictor: model (the trained pipeline: spectral and
        /// single-linkage candidates, the GeoEncoder ranker, the goal decoder), handcrafted
        /// or regression (the paper's oracle-group baselines, which need --oracle-group).
        #[arg(long, default_value = "model")]
        method: String,
        /// Use the scene's truth.group as the group instead of grounding it.
        #[arg(long)]
        oracle_group: bool,
        /// Poses per scene sampled from the predicted distribution (repeats allowed); 0
        /// gives the distinct low-energy modes, lowest first. The baselines repeat their one
        /// pose.
        #[arg(long, default_value_t = 0)]
        samples: usize,
        /// Seed for sampling.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write a PNG per scene into this directory: the energy map with the chosen poses
        /// (model), or the validity map with the pose (baselines).
        #[arg(long)]
        png: Option<PathBuf>,
        #[command(flatten)]
        weights: WeightDirs,
        /// Scene files.
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
    },
    /// Fit a model on simulated scenes.
    #[command(subcommand)]
    Train(TrainCommand),
    /// Evaluate against ground truth.
    #[command(subcommand)]
    Eval(EvalCommand),
}

/// Where the shipped models are.
#[derive(clap::Args, Debug)]
struct WeightDirs {
    /// The regression baseline's weights.
    #[arg(long, default_value = "weights/regression")]
    regression: PathBuf,
    /// The goal decoder's weights.
    #[arg(long, default_value = "weights/goal")]
    goal: PathBuf,
    /// The ranker's weights.
    #[arg(long, default_value = "weights/ranker")]
    ranker: PathBuf,
    /// The text encoder's weights.
    #[arg(long, default_value = "weights/text-encoder")]
    text: PathBuf,
}

#[derive(Subcommand, Debug)]
enum TrainCommand {
    /// Train the goal decoder on simulated scenes (energy target: signed distance to the
    /// region the validity rules accept; see groupjoin-eval's goal_targets). Checkpoints and
    /// log.jsonl go to --run; a rerun resumes from the newest checkpoint. The final weights
    /// are written to --out.
    Goal {
        /// Training scenes.
        #[arg(long)]
        train: PathBuf,
        /// Validation scenes (the first --val-count are scored after every epoch).
        #[arg(long)]
        val: PathBuf,
        /// Validation scenes scored per epoch.
        #[arg(long, default_value_t = 300)]
        val_count: usize,
        /// Use only the first N training scenes.
        #[arg(long)]
        limit: Option<usize>,
        /// Epochs.
        #[arg(long, default_value_t = 12)]
        epochs: usize,
        /// Mini-batch size.
        #[arg(long, default_value_t = 32)]
        batch: usize,
        /// Learning rate.
        #[arg(long, default_value_t = 2e-3)]
        lr: f64,
        /// Seed (initialisation and shuffling).
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Run directory for checkpoints and the log.
        #[arg(long, default_value = "runs/goal")]
        run: PathBuf,
        /// Where the final weights go.
        #[arg(long, default_value = "weights/goal")]
        out: PathBuf,
        /// The text encoder.
        #[arg(long, default_value = "weights/text-encoder")]
        text: PathBuf,
    },
    /// Train the GeoEncoder ranker on simulated grounding scenes (one to three distractor
    /// groups, the robot looking at the whole scene, instructions by landmark, topology,
    /// side, distance or size), generated in memory from --seed. Checkpoints and log.jsonl
    /// go to --run; a rerun resumes from the newest checkpoint. The final weights are
    /// written to --out.
    Ranker {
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
        /// Epochs.
        #[arg(long, default_value_t = 8)]
        epochs: usize,
        /// Scenes per mini-batch.
        #[arg(long, default_value_t = 16)]
        batch: usize,
        /// Learning rate.
        #[arg(long, default_value_t = 1e-3)]
        lr: f64,
        /// Seed of the initialisation, negatives and shuffling.
        #[arg(long, default_value_t = 7)]
        train_seed: u64,
        /// Run directory for checkpoints and the log.
        #[arg(long, default_value = "runs/ranker")]
        run: PathBuf,
        /// Where the final weights go.
        #[arg(long, default_value = "weights/ranker")]
        out: PathBuf,
        /// The text encoder.
        #[arg(long, default_value = "weights/text-encoder")]
        text: PathBuf,
    },
    /// Fit the per-size regression baseline on scenes with truth.joiner (the simulated
    /// training set) and write weights/regression.
    Regression {
        /// Directory of training scenes.
        #[arg(long)]
        data: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "weights/regression")]
        out: PathBuf,
        /// Ridge penalty.
        #[arg(long, default_value_t = 1e-3)]
        ridge: f64,
    },
}

#[derive(Subcommand, Debug)]
enum EvalCommand {
    /// Grounding on held-out simulated grounding scenes (generated from --seed, never used
    /// in training): precision / recall / F1 of the ranker's pick among the spectral
    /// candidates, how often the true group is not a candidate, topology accuracy, the two
    /// heuristics, per-cue figures, and the 50 hand-written free-form instructions
    /// against the templated ones on the same scenes. Prints Markdown tables.
    Grounding {
        /// Seed of the test scenes.
        #[arg(long, default_value_t = 13)]
        seed: u64,
        /// Number of test scenes.
        #[arg(long, default_value_t = 2000)]
        count: usize,
        /// The ranker's weights.
        #[arg(long, default_value = "weights/ranker")]
        ranker: PathBuf,
        /// The text encoder's weights.
        #[arg(long, default_value = "weights/text-encoder")]
        text: PathBuf,
    },
    /// Joining-pose validity over a directory of scenes with truth, in the paper's
    /// Table II layout (mean ± std over sample indices), per topology and overall, for
    /// a results file (JSON Lines of groupjoin.result/1) or named baselines.
    Poses {
        /// Directory of scenes with truth.
        #[arg(long)]
        scenes: PathBuf,
        /// Results to score (JSON Lines), matched to scenes by name.
        #[arg(long)]
        results: Option<PathBuf>,
        /// Methods to score: model (the goal decoder, sampled, and its lowest mode),
        /// handcrafted, regression, real (the recorded joiner).
        #[arg(long, value_delimiter = ',')]
        method: Vec<String>,
        /// Samples per scene.
        #[arg(long, default_value_t = 10)]
        samples: usize,
        /// Sampling seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[command(flatten)]
        weights: WeightDirs,
    },
    /// The baselines on leave-one-out scenes from the real F-formation recordings (a
    /// member of a group of 3 or more removed; truth = the rest), next to the held-out
    /// person's own pose scored by the same rules, with human agreement.
    Loo {
        /// Directory holding the four F-formation JSON files.
        #[arg(long)]
        data: PathBuf,
        /// The regression baseline's weights.
        #[arg(long, default_value = "weights/regression")]
        regression: PathBuf,
        /// Also write the leave-one-out scenes here.
        #[arg(long)]
        write: Option<PathBuf>,
        /// Also score the goal decoder (its lowest-energy mode) from these weights.
        #[arg(long)]
        goal: Option<PathBuf>,
        /// The text encoder's weights.
        #[arg(long, default_value = "weights/text-encoder")]
        text: PathBuf,
    },
    /// Draw the validity map of scenes with truth as PNG: green where the rules of
    /// metrics.md accept a pose (with the heading the rule asks for), the members blue,
    /// bystanders grey, obstacles dark, landmarks orange, the truth's joiner magenta.
    ValidityMap {
        /// Scene files with truth.
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
        /// Output directory; each map is NAME.validity.png.
        #[arg(long)]
        out: PathBuf,
    },
    /// Hypothesis recall on the F-formation datasets (GCFF matching at T = 2/3 and T = 1)
    /// for the spectral generator with both affinities, the connected-components baseline
    /// at the same budget, and the exhaustive ceiling. Prints Markdown tables.
    Hypotheses {
        /// Directory holding coffeebreak.json, cocktailparty.json, gdet.json, synth.json.
        #[arg(long)]
        data: PathBuf,
        /// Sweep intervals to compare.
        #[arg(long, value_delimiter = ',', default_values_t = [2, 4, 6, 8])]
        intervals: Vec<usize>,
        /// Orientation blend weights to compare at the default intervals (0 = distance only).
        #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.25, 0.5, 0.75, 1.0])]
        weights: Vec<f64>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(code) => code,
        Err(e) => {
            // Library errors carry their cause in the message; the chain would repeat it.
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Hypotheses { scenes } => Ok(hypotheses_cmd(&scenes)),
        Command::Simulate { count, seed, out, prefix } => {
            groupjoin::sim::write_dataset(&out, &prefix, count, seed, &groupjoin::sim::SimParams::default())?;
            eprintln!("wrote {count} scenes to {}", out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Join { method, oracle_group, samples, seed, png, weights, scenes } => {
            let args = JoinArgs {
                method: &method,
                oracle: oracle_group,
                samples,
                seed,
                png: png.as_deref(),
                weights: &weights,
            };
            join_cmd(&args, &scenes)
        }
        Command::Train(TrainCommand::Goal {
            train,
            val,
            val_count,
            limit,
            epochs,
            batch,
            lr,
            seed,
            run,
            out,
            text,
        }) => train_goal(&train, &val, val_count, limit, epochs, batch, lr, seed, &run, &out, &text),
        Command::Train(TrainCommand::Ranker {
            count,
            seed,
            goal_scenes,
            val_seed,
            val_count,
            epochs,
            batch,
            lr,
            train_seed,
            run,
            out,
            text,
        }) => grounding::train_ranker(
            count,
            seed,
            goal_scenes,
            val_seed,
            val_count,
            epochs,
            batch,
            lr,
            train_seed,
            &run,
            &out,
            &text,
        ),
        Command::Eval(EvalCommand::Grounding { seed, count, ranker, text }) => {
            grounding::eval_grounding(seed, count, &ranker, &text)
        }
        Command::Train(TrainCommand::Regression { data, out, ridge }) => {
            let scenes = load_dir(&data)?;
            let examples: Vec<_> = scenes
                .iter()
                .filter_map(|s| {
                    let j = s.truth.as_ref()?.joiner?;
                    Some((OracleInput::from_scene(s).ok()?, Pose2::new(j.x, j.y, j.yaw)))
                })
                .collect();
            let model = Regression::fit(&examples, ridge);
            model.save(&out)?;
            let sizes: Vec<usize> = model.models.iter().map(|(n, _)| *n).collect();
            eprintln!("fitted sizes {sizes:?} on {} examples; wrote {}", examples.len(), out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Eval(EvalCommand::Poses { scenes, results, method, samples, seed, weights }) => {
            let WeightDirs { regression, goal, text, .. } = weights;
            let scenes = load_dir(&scenes)?;
            print!("{MARKDOWN_HEADER}");
            if let Some(path) = results {
                let text = std::fs::read_to_string(&path).with_context(|| path.display().to_string())?;
                let parsed: Vec<JoinResult> = text
                    .lines()
                    .filter(|l| !l.trim().is_empty())
                    .map(|l| JoinResult::from_json(&path, l))
                    .collect::<Result<_, _>>()?;
                let report = score_results(&scenes, samples, &parsed)?;
                print!("{}", markdown(&path.display().to_string(), &report.rows));
                results_summary(&scenes, &parsed);
            }
            for name in &method {
                if name == "model" {
                    let goal =
                        GoalPredictor { model: GoalModel::from_dir(&goal)?, text: TextEncoder::from_dir(&text)? };
                    let report = score(&scenes, samples, |s| goal.poses(s, samples, true, seed).unwrap_or_default())?;
                    print!("{}", markdown("model", &report.rows));
                    eprintln!("model: rules broken by the first sample: {:?}", report.broken);
                    let modes = score(&scenes, 1, |s| goal.poses(s, 1, false, seed).unwrap_or_default())?;
                    print!("{}", markdown("model (lowest-energy mode)", &modes.rows));
                    continue;
                }
                let baseline = baseline(name, &regression)?;
                let report = score_baseline(&scenes, samples, &baseline)?;
                print!("{}", markdown(name, &report.rows));
                eprintln!("{name}: rules broken by the first pose: {:?}", report.broken);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Eval(EvalCommand::Loo { data, regression, write, goal, text }) => {
            let datasets = Dataset::load_dir(&data)?;
            let mut table = String::from(
                "| dataset | method | scenes | position % | orientation % | pose % | median to real (m) | within 0.5 m | best of top 3 (m) |\n|---|---|---|---|---|---|---|---|---|\n",
            );
            let goal = match goal {
                Some(dir) => {
                    Some(GoalPredictor { model: GoalModel::from_dir(&dir)?, text: TextEncoder::from_dir(&text)? })
                }
                None => None,
            };
            let mut all = Vec::new();
            for ds in &datasets {
                let scenes = leave_one_out_scenes(ds);
                loo_rows(&mut table, &ds.name, &scenes, &regression, goal.as_ref())?;
                all.extend(scenes);
            }
            loo_rows(&mut table, "all", &all, &regression, goal.as_ref())?;
            print!("{table}");
            if let Some(dir) = write {
                std::fs::create_dir_all(&dir)?;
                for s in &all {
                    std::fs::write(dir.join(format!("{}.json", s.name)), serde_json::to_string(s)?)?;
                }
                eprintln!("wrote {} scenes to {}", all.len(), dir.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Eval(EvalCommand::ValidityMap { scenes, out }) => {
            std::fs::create_dir_all(&out)?;
            let mut failed = false;
            for path in &scenes {
                let result = LoadedScene::load(path).map_err(|e| e.to_string()).and_then(|s| {
                    let scene = with_placed_people(&s).map_err(|e| e.to_string())?;
                    let png = out.join(format!("{}.validity.png", scene.name));
                    groupjoin::eval::picture::validity_map(&scene, &[], &png)
                        .map(|()| png)
                        .map_err(|e| format!("{}: {e}", path.display()))
                });
                match result {
                    Ok(png) => println!("{}", png.display()),
                    Err(e) => {
                        eprintln!("error: {e}");
                        failed = true;
                    }
                }
            }
            Ok(if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS })
        }
        Command::Eval(EvalCommand::Hypotheses { data, intervals, weights }) => {
            let datasets = Dataset::load_dir(&data)?;
            let mut all = Vec::new();
            let mut sweep = Vec::new();
            for ds in &datasets {
                all.extend(recall_rows(ds, &intervals)?);
                sweep.extend(weight_rows(ds, &weights)?);
            }
            println!("{}", markdown_table(&all));
            println!("{}", markdown_table(&sweep));
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn loo_rows(
    table: &mut String,
    name: &str,
    scenes: &[Scene],
    regression: &Path,
    goal: Option<&GoalPredictor>,
) -> anyhow::Result<()> {
    let methods: &[&str] = if goal.is_some() {
        &["model", "handcrafted", "regression", "real"]
    } else {
        &["handcrafted", "regression", "real"]
    };
    for &method in methods {
        let report = match (method, goal) {
            // The lowest-energy mode is scored; the top 3 modes give the best-of-3 distance.
            ("model", Some(g)) => score(scenes, 1, |s| g.poses(s, 3, false, 0).unwrap_or_default())?,
            _ => score_baseline(scenes, 1, &baseline(method, regression)?)?,
        };
        let all = report.rows.last().expect("an overall row");
        let a = report.agreement;
        table.push_str(&format!(
            "| {name} | {method} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {:.1} % | {:.3} |\n",
            all.scenes,
            all.position.mean,
            all.orientation.mean,
            all.pose.mean,
            a.median,
            100.0 * a.within_half_metre,
            a.median_best_of_3
        ));
    }
    Ok(())
}

#[expect(clippy::too_many_arguments, reason = "one argument per command-line flag")]
fn train_goal(
    train: &Path,
    val: &Path,
    val_count: usize,
    limit: Option<usize>,
    epochs: usize,
    batch: usize,
    lr: f64,
    seed: u64,
    run: &Path,
    out: &Path,
    text: &Path,
) -> anyhow::Result<ExitCode> {
    use groupjoin::goal::train::{Sample, TrainOptions};
    use groupjoin::goal::{Config, GoalModel};
    let t0 = std::time::Instant::now();
    let mut train_scenes = load_dir(train)?;
    if let Some(n) = limit {
        train_scenes.truncate(n);
    }
    // Half the queues also appear as audiences with the same people (see
    // groupjoin_sim::queue_as_audience): without such pairs the decoder can read the
    // topology off the geometry alone and would ignore the instruction.
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    let mut twins: Vec<Scene> = Vec::new();
    for s in &train_scenes {
        if rand::RngExt::random_bool(&mut rng, 0.5) {
            twins.extend(groupjoin::sim::queue_as_audience(s, &mut rng));
        }
    }
    eprintln!("{} training scenes plus {} queue-as-audience twins", train_scenes.len(), twins.len());
    train_scenes.extend(twins);
    let val_scenes: Vec<Scene> = load_dir(val)?.into_iter().take(val_count).collect();
    let encoder = groupjoin::text::TextEncoder::from_dir(text)?;
    let cfg = Config::default();
    let mut cache: std::collections::HashMap<String, Vec<f32>> = std::collections::HashMap::new();
    let mut unique: Vec<&str> = train_scenes.iter().chain(&val_scenes).map(|s| s.instruction.as_str()).collect();
    unique.sort_unstable();
    unique.dedup();
    for chunk in unique.chunks(64) {
        for (t, e) in chunk.iter().zip(encoder.encode_batch(chunk)?) {
            cache.insert((*t).to_owned(), e.embedding);
        }
    }
    eprintln!("embedded {} instructions in {:.1} s", unique.len(), t0.elapsed().as_secs_f64());
    let samples: Vec<Sample> = train_scenes
        .iter()
        .map(|s| groupjoin::eval::goal_targets::goal_sample(s, cache[&s.instruction].clone(), &cfg))
        .collect::<Result<_, _>>()?;
    eprintln!("built {} samples in {:.1} s", samples.len(), t0.elapsed().as_secs_f64());
    let device = groupjoin::goal::candle_core::Device::Cpu;
    let mut varmap = groupjoin::goal::candle_nn::VarMap::new();
    let opts = TrainOptions { epochs, batch_size: batch, learning_rate: lr, seed, run_dir: run.to_owned() };
    let val_inputs: Vec<(Scene, Vec<f32>)> =
        val_scenes.iter().map(|s| (s.clone(), cache[&s.instruction].clone())).collect();
    let history = groupjoin::goal::train::train(&cfg, &mut varmap, &samples, &opts, |model, _epoch| {
        // Pose validity of the lowest-energy mode on the validation slice.
        let mut ok = 0;
        for (scene, emb) in &val_inputs {
            let judge = groupjoin::eval::validity::Judge::from_scene(scene)
                .map_err(|e| groupjoin::goal::GoalError::Validation(e.to_string()))?;
            let (m, o, obs) = groupjoin::eval::goal_targets::scene_parts(scene)
                .map_err(|e| groupjoin::goal::GoalError::Validation(e.to_string()))?;
            let input = groupjoin::goal::GoalInput {
                members: &m,
                others: &o,
                obstacles: &obs,
                robot_radius: scene.robot.radius,
                text: emb,
            };
            let f = groupjoin::goal::Features::new(&input, cfg.half, cfg.size, cfg.max_people);
            let map = groupjoin::goal::predict_maps(model, &[&f], &[emb.as_slice()], &device)?.remove(0);
            if map.modes(1).first().is_some_and(|p| judge.judge(&p.pose).pose()) {
                ok += 1;
            }
        }
        Ok(100.0 * ok as f64 / val_inputs.len().max(1) as f64)
    })?;
    std::fs::create_dir_all(out)?;
    varmap.save(out.join("model.safetensors"))?;
    std::fs::write(out.join("config.json"), serde_json::to_string_pretty(&cfg)? + "\n")?;
    GoalModel::from_dir(out)?;
    eprintln!(
        "trained {} epochs in {:.1} min; last loss {:.4}, validation {:.2} %; wrote {}",
        history.len(),
        t0.elapsed().as_secs_f64() / 60.0,
        history.last().map_or(f64::NAN, |h| h.0),
        history.last().map_or(f64::NAN, |h| h.1),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Grounding figures and latency of a results file, on standard error (the table on
/// standard output stays one table).
fn results_summary(scenes: &[Scene], results: &[JoinResult]) {
    let by_name: std::collections::HashMap<&str, &JoinResult> = results.iter().map(|r| (r.scene.as_str(), r)).collect();
    let mut tally = groupjoin::eval::grounding::GroundingTally::default();
    let mut totals = Vec::new();
    for s in scenes {
        let (Some(truth), Some(r)) = (&s.truth, by_name.get(s.name.as_str())) else { continue };
        let candidates: Vec<Vec<u32>> = r.hypotheses.iter().map(|h| h.members.clone()).collect();
        tally.add(&r.group, &truth.group, &candidates, r.topology.map(|t| (t, truth.topology)));
        totals.push(r.timing_ms.total);
    }
    let (p, rc, f) = tally.prf();
    eprintln!(
        "grounding over {} scenes: precision {p:.3}, recall {rc:.3}, F1 {f:.3}, exact {:.1} %, topology {}",
        tally.scenes,
        100.0 * tally.exact_rate(),
        tally.topology_accuracy().map_or("-".to_owned(), |a| format!("{:.1} %", 100.0 * a))
    );
    totals.sort_by(f64::total_cmp);
    if let Some(median) = totals.get(totals.len() / 2) {
        let mean = totals.iter().sum::<f64>() / totals.len() as f64;
        eprintln!("timing_ms.total: mean {mean:.1} ms, median {median:.1} ms over {} results", totals.len());
    }
}

fn baseline(name: &str, regression: &Path) -> anyhow::Result<Baseline> {
    Ok(match name {
        "handcrafted" => Baseline::Handcrafted,
        "regression" => Baseline::Regression(
            Regression::load(regression)
                .with_context(|| format!("loading the regression from {}", regression.display()))?,
        ),
        "real" => Baseline::RealJoiner,
        other => anyhow::bail!("unknown method {other:?}: expected handcrafted, regression or real"),
    })
}

/// The scene with every person's position filled in (RGB-D people placed from depth),
/// which is what the baselines and the judge read.
fn with_placed_people(loaded: &LoadedScene) -> Result<Scene, groupjoin::scene::SceneError> {
    let placed = loaded.place_people(&PlacementParams::default())?;
    let mut scene = loaded.scene.clone();
    for (spec, p) in scene.people.iter_mut().zip(placed) {
        spec.x = Some(p.person.position.x);
        spec.y = Some(p.person.position.y);
    }
    Ok(scene)
}

/// Every `*.json` scene in a directory, by file name, validated.
fn load_dir(dir: &Path) -> anyhow::Result<Vec<Scene>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| dir.display().to_string())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    paths.iter().map(|p| Ok(with_placed_people(&LoadedScene::load(p)?)?)).collect()
}

fn join_cmd(args: &JoinArgs<'_>, scenes: &[PathBuf]) -> anyhow::Result<ExitCode> {
    let w = args.weights;
    let pipeline = match args.method {
        "model" => Some(Pipeline::from_parts(
            TextEncoder::from_dir(&w.text)?,
            Ranker::from_dir(&w.ranker).with_context(|| format!("loading the ranker from {}", w.ranker.display()))?,
            GoalModel::from_dir(&w.goal)
                .with_context(|| format!("loading the goal decoder from {}", w.goal.display()))?,
        )),
        "handcrafted" | "regression" if !args.oracle => anyhow::bail!(
            "--method {} is one of the paper's oracle-group baselines: pass --oracle-group (or use --method model)",
            args.method
        ),
        "handcrafted" | "regression" => None,
        other => anyhow::bail!("unknown method {other:?}: expected model, handcrafted or regression"),
    };
    let predictor = if pipeline.is_none() { Some(baseline(args.method, &w.regression)?) } else { None };
    if let Some(dir) = args.png {
        std::fs::create_dir_all(dir)?;
    }
    let opts = JoinOptions { modes: 5, samples: args.samples, seed: args.seed };
    let mut failed = 0;
    for path in scenes {
        let answer = (|| -> Result<String, String> {
            let fail = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
            let loaded = LoadedScene::load(path).map_err(|e| e.to_string())?;
            let truth_group = || {
                loaded
                    .scene
                    .truth
                    .as_ref()
                    .map(|t| t.group.clone())
                    .ok_or_else(|| format!("{}: truth: --oracle-group needs truth.group", path.display()))
            };
            let (result, map) = match (&pipeline, &predictor) {
                (Some(pipeline), _) => {
                    let obs = Observation::from_scene(&loaded);
                    let instruction = &loaded.scene.instruction;
                    // Each scene samples from its own stream, so results do not depend on
                    // which other scenes are in the same call.
                    let opts = JoinOptions { seed: args.seed ^ name_hash(&loaded.scene.name), ..opts };
                    let goal = if args.oracle {
                        pipeline.join_group(&obs, instruction, &truth_group()?, &opts)
                    } else {
                        pipeline.join_goal_with(&obs, instruction, &opts)
                    }
                    .map_err(|e| fail(&e))?;
                    let mut result = goal.to_result(&loaded.scene.name);
                    if args.samples == 0 {
                        result.poses.truncate(5);
                    }
                    (result, Some((goal.map, goal.group)))
                }
                (None, Some(b)) => {
                    let scene = with_placed_people(&loaded).map_err(|e| e.to_string())?;
                    let group = truth_group()?;
                    let start = std::time::Instant::now();
                    let pose = b.predict(&scene);
                    let ms = start.elapsed().as_secs_f64() * 1e3;
                    let poses = pose
                        .map(|p| vec![ResultPose { x: p.x, y: p.y, yaw: p.yaw, energy: None }; args.samples.max(1)])
                        .unwrap_or_default();
                    let result = JoinResult {
                        schema: RESULT_SCHEMA.to_owned(),
                        scene: scene.name.clone(),
                        group,
                        topology: scene.truth.as_ref().map(|t| t.topology),
                        poses,
                        hypotheses: Vec::new(),
                        timing_ms: Timing { goal: Some(ms), total: ms, ..Timing::default() },
                    };
                    (result, None)
                }
                (None, None) => unreachable!("one predictor is always built"),
            };
            if let Some(dir) = args.png {
                let scene = with_placed_people(&loaded).map_err(|e| e.to_string())?;
                let picked: Vec<Pose2> = result.poses.iter().map(|p| Pose2::new(p.x, p.y, p.yaw)).collect();
                let file = dir.join(format!("{}.{}.png", scene.name, args.method));
                let drawn = match &map {
                    Some((map, group)) => groupjoin::eval::picture::energy_map(&scene, group, map, &picked, &file),
                    None => groupjoin::eval::picture::validity_map(&scene, &picked, &file),
                };
                drawn.map_err(|e| fail(&e))?;
            }
            Ok(result.to_json_line())
        })();
        match answer {
            Ok(line) => println!("{line}"),
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    Ok(if failed > 0 { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

/// The options of `groupjoin join`.
struct JoinArgs<'a> {
    method: &'a str,
    oracle: bool,
    samples: usize,
    seed: u64,
    png: Option<&'a Path>,
    weights: &'a WeightDirs,
}

/// One line of `groupjoin hypotheses`, fields in the contract's order.
#[derive(Serialize)]
struct HypothesesLine<'a> {
    scene: &'a str,
    hypotheses: &'a [Vec<u32>],
}

fn hypotheses_cmd(scenes: &[PathBuf]) -> ExitCode {
    let mut failed = 0;
    for path in scenes {
        // Library errors already name the file (and the field); print them as they are.
        let line = (|| -> Result<String, String> {
            let loaded = LoadedScene::load(path).map_err(|e| e.to_string())?;
            let placed = loaded.place_people(&PlacementParams::default()).map_err(|e| e.to_string())?;
            let people: Vec<_> = placed.into_iter().map(|p| p.person).collect();
            let set = hypotheses(&people).map_err(|e| format!("{}: {e}", path.display()))?;
            let line = HypothesesLine { scene: &loaded.scene.name, hypotheses: set.as_slice() };
            Ok(serde_json::to_string(&line).expect("plain data serialises"))
        })();
        match line {
            Ok(line) => println!("{line}"),
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    if failed > 0 { ExitCode::FAILURE } else { ExitCode::SUCCESS }
}
