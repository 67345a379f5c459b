//! `groupjoin`: the command line over the groupjoin crates (`scene-format.md`, "The
//! command-line contract").

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use groupjoin::eval::baselines::{OracleInput, Regression};
use groupjoin::eval::fformation::Dataset;
use groupjoin::eval::fformation::leave_one_out_scenes;
use groupjoin::eval::hypotheses::{markdown_table, recall_rows, weight_rows};
use groupjoin::eval::poses::{Baseline, score_baseline, score_results};
use groupjoin::eval::table::{MARKDOWN_HEADER, markdown};
use groupjoin::geometry::PlacementParams;
use groupjoin::geometry::Pose2;
use groupjoin::partition::hypotheses;
use groupjoin::scene::LoadedScene;
use groupjoin::scene::{JoinResult, RESULT_SCHEMA, ResultPose, Scene, Timing};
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
    /// Answer scenes with joining poses, one groupjoin.result/1 JSON line per scene, in
    /// order. A scene that fails is reported on standard error; the others still run and
    /// the exit status is non-zero at the end.
    Join {
        /// The joining-pose predictor: handcrafted or regression (the paper's
        /// oracle-group baselines); the trained pipeline (model) comes with the facade.
        #[arg(long, default_value = "model")]
        method: String,
        /// Use the scene's truth.group as the group instead of grounding it.
        #[arg(long)]
        oracle_group: bool,
        /// Poses per scene (samples); the baselines repeat their one pose.
        #[arg(long, default_value_t = 1)]
        samples: usize,
        /// Seed for sampling.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write a validity-map PNG per scene with the poses into this directory.
        #[arg(long)]
        png: Option<PathBuf>,
        /// The regression baseline's weights.
        #[arg(long, default_value = "weights/regression")]
        regression: PathBuf,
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

#[derive(Subcommand, Debug)]
enum TrainCommand {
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
        /// Baselines to score: handcrafted, regression, real (the recorded joiner).
        #[arg(long, value_delimiter = ',')]
        method: Vec<String>,
        /// Samples per scene.
        #[arg(long, default_value_t = 10)]
        samples: usize,
        /// The regression baseline's weights.
        #[arg(long, default_value = "weights/regression")]
        regression: PathBuf,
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
        Command::Join { method, oracle_group, samples, seed: _, png, regression, scenes } => {
            join_cmd(&method, oracle_group, samples, png.as_deref(), &regression, &scenes)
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
        Command::Eval(EvalCommand::Poses { scenes, results, method, samples, regression }) => {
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
            }
            for name in &method {
                let baseline = baseline(name, &regression)?;
                let report = score_baseline(&scenes, samples, &baseline)?;
                print!("{}", markdown(name, &report.rows));
                eprintln!("{name}: rules broken by the first pose: {:?}", report.broken);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Eval(EvalCommand::Loo { data, regression, write }) => {
            let datasets = Dataset::load_dir(&data)?;
            let mut table = String::from(
                "| dataset | method | scenes | position % | orientation % | pose % | median to real (m) | within 0.5 m |\n|---|---|---|---|---|---|---|---|\n",
            );
            let mut all = Vec::new();
            for ds in &datasets {
                let scenes = leave_one_out_scenes(ds);
                loo_rows(&mut table, &ds.name, &scenes, &regression)?;
                all.extend(scenes);
            }
            loo_rows(&mut table, "all", &all, &regression)?;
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

fn loo_rows(table: &mut String, name: &str, scenes: &[Scene], regression: &Path) -> anyhow::Result<()> {
    for method in ["handcrafted", "regression", "real"] {
        let report = score_baseline(scenes, 1, &baseline(method, regression)?)?;
        let all = report.rows.last().expect("an overall row");
        let a = report.agreement;
        table.push_str(&format!(
            "| {name} | {method} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {:.1} % |\n",
            all.scenes,
            all.position.mean,
            all.orientation.mean,
            all.pose.mean,
            a.median,
            100.0 * a.within_half_metre
        ));
    }
    Ok(())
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

fn join_cmd(
    method: &str,
    oracle: bool,
    samples: usize,
    png: Option<&Path>,
    regression: &Path,
    scenes: &[PathBuf],
) -> anyhow::Result<ExitCode> {
    if method == "model" {
        anyhow::bail!(
            "--method model needs the trained pipeline, which is not built yet; use --method handcrafted or regression with --oracle-group"
        );
    }
    if !oracle {
        anyhow::bail!("--method {method} is an oracle-group baseline: pass --oracle-group");
    }
    if method == "real" {
        anyhow::bail!("unknown method \"real\": expected model, handcrafted or regression");
    }
    let predictor = baseline(method, regression)?;
    if let Some(dir) = png {
        std::fs::create_dir_all(dir)?;
    }
    let mut failed = 0;
    for path in scenes {
        let answer = (|| -> Result<String, String> {
            let loaded = LoadedScene::load(path).map_err(|e| e.to_string())?;
            let scene = &with_placed_people(&loaded).map_err(|e| e.to_string())?;
            let truth = scene
                .truth
                .as_ref()
                .ok_or_else(|| format!("{}: truth: --oracle-group needs truth.group", path.display()))?;
            let start = std::time::Instant::now();
            let pose = predictor.predict(scene);
            let ms = start.elapsed().as_secs_f64() * 1e3;
            let poses: Vec<ResultPose> = pose
                .map(|p| vec![ResultPose { x: p.x, y: p.y, yaw: p.yaw, energy: None }; samples.max(1)])
                .unwrap_or_default();
            if let Some(dir) = png {
                let picked: Vec<Pose2> = pose.into_iter().collect();
                groupjoin::eval::picture::validity_map(
                    scene,
                    &picked,
                    &dir.join(format!("{}.{method}.png", scene.name)),
                )
                .map_err(|e| format!("{}: {e}", path.display()))?;
            }
            let result = JoinResult {
                schema: RESULT_SCHEMA.to_owned(),
                scene: scene.name.clone(),
                group: truth.group.clone(),
                topology: Some(truth.topology),
                poses,
                hypotheses: Vec::new(),
                timing_ms: Timing { goal: Some(ms), total: ms, ..Timing::default() },
            };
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
