//! `groupjoin`: the command line over the groupjoin crates (`scene-format.md`, "The
//! command-line contract").
//!
//! Models are found as the library finds them: `GROUPJOIN_WEIGHTS`, else the weights
//! folder of the checkout the binary was built from, so that the binary works from any
//! folder; each `--goal`, `--ranker`, ... flag overrides one model.

mod appearance;
mod calibrate;
mod evaluate;
mod generator;
mod grounding;
mod join;
mod navigate;
mod preference;
mod train;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use groupjoin::geometry::PlacementParams;
use groupjoin::scene::{LoadedScene, Scene};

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
        /// Grounding scenes (one to four other groups, the robot looking at the whole
        /// scene, referring instructions) rather than goal-prediction scenes.
        #[arg(long)]
        grounding: bool,
        #[command(flatten)]
        generator: generator::GeneratorArgs,
    },
    /// Ground the group each scene's instruction names and answer with joining poses, one
    /// groupjoin.result/1 JSON line per scene, in order (models loaded once). A scene that
    /// fails is reported on standard error; the others still run and the exit status is
    /// non-zero at the end.
    Join(join::JoinArgs),
    /// Drive to each scene's group in closed loop: perceive the people (moving along
    /// their path where given), ground the group, keep the goal current with the online
    /// rule and drive with the DWA planner until it stops or --max-time runs out. One
    /// groupjoin.trajectory/1 JSON line per scene, in order; a scene that fails is
    /// reported on standard error and the others still run.
    Navigate(navigate::NavigateArgs),
    /// Fit a model on simulated scenes.
    #[command(subcommand)]
    Train(train::TrainCommand),
    /// Evaluate against ground truth.
    #[command(subcommand)]
    Eval(evaluate::EvalCommand),
}

/// Where the shipped models are; each defaults to its folder under the weights directory
/// (`GROUPJOIN_WEIGHTS`, else the checkout's `weights/`).
#[derive(clap::Args, Debug, Clone)]
struct WeightDirs {
    /// The regression baseline's weights [default: WEIGHTS/regression].
    #[arg(long)]
    regression: Option<PathBuf>,
    /// The goal decoder's weights [default: WEIGHTS/goal].
    #[arg(long)]
    goal: Option<PathBuf>,
    /// The ranker's weights [default: WEIGHTS/ranker].
    #[arg(long)]
    ranker: Option<PathBuf>,
    /// The text encoder's weights [default: WEIGHTS/text-encoder].
    #[arg(long)]
    text: Option<PathBuf>,
    /// The joiners' preference added to conversations' energy maps [default:
    /// WEIGHTS/preference].
    #[arg(long)]
    preference: Option<PathBuf>,
    /// The goal decoder alone, without the learnt preference.
    #[arg(long, conflicts_with = "preference")]
    no_preference: bool,
}

/// A model folder: the flag's value, else `sub` under the weights directory.
fn weights_or(flag: Option<&Path>, sub: &str) -> PathBuf {
    flag.map_or_else(|| groupjoin::default_weights_dir().join(sub), Path::to_path_buf)
}

impl WeightDirs {
    fn regression(&self) -> PathBuf {
        weights_or(self.regression.as_deref(), "regression")
    }
    fn goal(&self) -> PathBuf {
        weights_or(self.goal.as_deref(), "goal")
    }
    fn ranker(&self) -> PathBuf {
        weights_or(self.ranker.as_deref(), "ranker")
    }
    fn text(&self) -> PathBuf {
        weights_or(self.text.as_deref(), "text-encoder")
    }
    /// The preference: `None` with `--no-preference`, else the flag's folder or the
    /// shipped one.
    fn preference(&self) -> anyhow::Result<Option<groupjoin::goal::Preference>> {
        if self.no_preference {
            return Ok(None);
        }
        let dir = weights_or(self.preference.as_deref(), "preference");
        let loaded = groupjoin::goal::Preference::from_dir(&dir);
        Ok(Some(loaded.with_context(|| format!("loading the joiners' preference from {}", dir.display()))?))
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Hypotheses { scenes } => Ok(join::hypotheses_cmd(&scenes)),
        Command::Simulate { count, seed, out, prefix, grounding, generator } => {
            let params = if grounding { generator.grounding() } else { generator.goal() };
            simulate(count, seed, &out, &prefix, (&params, generator.describe()))
        }
        Command::Join(args) => join::join_cmd(&args),
        Command::Navigate(args) => navigate::navigate_cmd(&args),
        Command::Train(command) => train::run(command),
        Command::Eval(command) => evaluate::run(command),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // Library errors carry their cause in the message; the chain would repeat it.
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Writes the scenes, and `simulated.jsonl` beside them: each scene's target family,
/// cue and number of people, which the per-family reports read.
fn simulate(
    count: usize,
    seed: u64,
    out: &Path,
    prefix: &str,
    (params, described): (&groupjoin::sim::SimParams, &str),
) -> anyhow::Result<ExitCode> {
    let bar = groupjoin_nn::train::progress_bar(count as u64, "scenes");
    let mut meta = String::new();
    groupjoin::sim::write_dataset_with(out, prefix, count, seed, params, |_, sim| {
        let line = serde_json::json!({
            "name": sim.scene.name,
            "family": sim.family,
            "cue": sim.cue,
            "people": sim.scene.people.len(),
        });
        meta.push_str(&format!("{line}\n"));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let path = out.join("simulated.jsonl");
    std::fs::write(&path, meta).with_context(|| path.display().to_string())?;
    eprintln!("wrote {count} scenes ({described}) to {}", out.display());
    Ok(ExitCode::SUCCESS)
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

/// Creates the picture folders, then answers every scene with `each` as
/// [`for_each_scene`] does.
fn answer_scenes<'a>(
    picture_dirs: impl IntoIterator<Item = &'a Path>,
    scenes: &[PathBuf],
    each: impl FnMut(&PathBuf) -> Result<String, String>,
) -> anyhow::Result<ExitCode> {
    for dir in picture_dirs {
        std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
    }
    Ok(for_each_scene(scenes, each))
}

/// Runs `each` over `items`, printing its line on standard output or its error on
/// standard error; the status is non-zero when any failed (the contract's per-scene
/// error handling).
fn for_each_scene<T>(items: &[T], mut each: impl FnMut(&T) -> Result<String, String>) -> ExitCode {
    use std::io::Write;
    let mut failed = 0;
    let mut out = std::io::stdout().lock();
    for item in items {
        match each(item) {
            // A reader that went away (`| head`) ends the run quietly, not with a panic.
            Ok(line) => {
                if writeln!(out, "{line}").is_err() {
                    break;
                }
            }
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    if failed > 0 { ExitCode::FAILURE } else { ExitCode::SUCCESS }
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::{CommandFactory, Parser};

    /// Two flattened argument structs can give one command two arguments with the same
    /// id. clap checks that only in debug builds, and the release build then refuses every
    /// command line of that subcommand ("required argument not provided"), so every
    /// subcommand is checked here, whatever the profile.
    #[test]
    fn no_subcommand_has_two_arguments_with_one_id() {
        fn walk(cmd: &clap::Command, path: &str) {
            let mut seen = std::collections::HashSet::new();
            for arg in cmd.get_arguments() {
                assert!(seen.insert(arg.get_id().as_str()), "{path}: two arguments named {}", arg.get_id());
            }
            for sub in cmd.get_subcommands() {
                walk(sub, &format!("{path} {}", sub.get_name()));
            }
        }
        walk(&Cli::command(), "groupjoin");
    }

    #[test]
    fn the_generator_knobs_parse_where_they_are_flattened() {
        for line in [
            "groupjoin train ranker --broad --long-tables 0.3 --mixed-labels 0.5",
            "groupjoin simulate --broad --mixed-labels 1 --count 1 --seed 1 --out x",
            "groupjoin eval grounding --shifted --mixed-labels 0.2",
        ] {
            if let Err(e) = Cli::try_parse_from(line.split(' ')) {
                panic!("{line}: {e}");
            }
        }
        assert!(Cli::try_parse_from("groupjoin train ranker --broad --mixed-labels 1.5".split(' ')).is_err());
        assert!(Cli::try_parse_from("groupjoin train ranker --mixed-labels 0.5".split(' ')).is_err());
    }
}
