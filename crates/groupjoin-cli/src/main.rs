//! `groupjoin`: the command line over the groupjoin crates (`scene-format.md`, "The
//! command-line contract").

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use groupjoin::eval::fformation::Dataset;
use groupjoin::eval::hypotheses::{markdown_table, recall_rows, weight_rows};
use groupjoin::geometry::PlacementParams;
use groupjoin::partition::hypotheses;
use groupjoin::scene::LoadedScene;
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
    /// Evaluate against ground truth.
    #[command(subcommand)]
    Eval(EvalCommand),
}

#[derive(Subcommand, Debug)]
enum EvalCommand {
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
        Command::Eval(EvalCommand::ValidityMap { scenes, out }) => {
            std::fs::create_dir_all(&out)?;
            let mut failed = false;
            for path in &scenes {
                let result = LoadedScene::load(path).map_err(|e| e.to_string()).and_then(|s| {
                    let png = out.join(format!("{}.validity.png", s.scene.name));
                    groupjoin::eval::picture::validity_map(&s.scene, &[], &png)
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
