//! `groupjoin eval ...`: every figure of `metrics.md` from the command line. Methods
//! reach `groupjoin-eval` as closures over scenes; the predictors come from
//! `groupjoin-data`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use groupjoin::eval::fformation::{Dataset, leave_one_out_scenes};
use groupjoin::eval::hypotheses::{markdown_table, recall_rows, weight_rows};
use groupjoin::eval::poses::{PoseReport, score, score_results};
use groupjoin::eval::table::{MARKDOWN_HEADER, markdown};
use groupjoin::goal::GoalModel;
use groupjoin::scene::{JoinResult, LoadedScene, Scene};
use groupjoin::text::TextEncoder;
use groupjoin_data::oracle::GoalPredictor;

use crate::join::baseline;
use crate::{WeightDirs, for_each_scene, load_dir, with_placed_people};

#[derive(clap::Subcommand, Debug)]
pub(crate) enum EvalCommand {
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
        /// Turn the robot where it stands before ranking, in every scene whose
        /// instruction is not relative to the robot (left / right cues keep their view):
        /// none (as simulated: looking at the middle of all groups), front (facing the
        /// target), side (the target 90 degrees to the left) or behind (facing away).
        #[arg(long, default_value = "none")]
        robot_turn: String,
        /// Keep only the scenes whose target is the only group of its size, and name it
        /// by its size alone ("Join the line of six."): the count prior at work.
        #[arg(long)]
        count_instructions: bool,
        /// Give every instruction typing slips: each word of four letters or more gets
        /// one with this probability (swapped, dropped, doubled or a neighbouring key),
        /// seeded by --seed.
        #[arg(long)]
        typos: Option<f64>,
        /// Add this many bystanders to every scene, facing anywhere, uniformly within
        /// --crowd-radius of the robot and 0.6 m from everyone (seeded by --seed): the
        /// grounding in a crowd.
        #[arg(long)]
        crowd: Option<usize>,
        /// The radius the --crowd bystanders stand within, metres.
        #[arg(long, default_value_t = 18.0)]
        crowd_radius: f64,
        #[command(flatten)]
        generator: crate::generator::GeneratorArgs,
        #[command(flatten)]
        weights: WeightDirs,
    },
    /// Grounding by clothing colour: simulated grounding scenes whose people the surround
    /// rig renders, ranked by the geometry alone and with the appearance cue fused, with
    /// instructions that name the target by colour and with the scenes' geometric ones.
    Appearance(crate::appearance::EvalAppearanceArgs),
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
        /// Also a row per target formation family, read from the `simulated.jsonl` that
        /// `groupjoin simulate` writes beside the scenes.
        #[arg(long)]
        by_family: bool,
        #[command(flatten)]
        weights: WeightDirs,
    },
    /// Grounding on the real F-formation recordings: every annotated group whose members
    /// all have a position is a target, named by a cue its frame supports (its size, side,
    /// distance, or clearly the most or fewest people), with the robot placed outside the
    /// gathering. Per dataset, per cue and per target size. Prints Markdown tables.
    RecordedGrounding {
        #[command(flatten)]
        recorded: crate::grounding::RecordedArgs,
        /// Seed of the robot placements and the phrasing.
        #[arg(long, default_value_t = 13)]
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
        /// Also write the leave-one-out scenes here.
        #[arg(long)]
        write: Option<PathBuf>,
        /// Also score the goal decoder (its lowest-energy mode); implied by --goal.
        #[arg(long)]
        model: bool,
        #[command(flatten)]
        weights: WeightDirs,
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
    /// Closed-loop navigation on the seeded scenario suite (static queue, dynamic queue,
    /// conversation, audience, passer-by, narrow passage), the method next to its
    /// baselines on the same trials: SR, CR, NT and PSV per scenario and overall, as
    /// Markdown.
    Navigation(crate::navigate::SuiteArgs),
    /// One online session over a long noisy stream of frames (dropouts, id swaps, people
    /// coming and going): failures, goal switches and memory, as one JSON line.
    Soak(crate::navigate::SoakArgs),
}

pub(crate) fn run(command: EvalCommand) -> anyhow::Result<ExitCode> {
    match command {
        EvalCommand::RecordedGrounding { recorded, seed, weights } => {
            crate::grounding::eval_recorded(&recorded, seed, &weights.ranker(), &weights.text())
        }
        EvalCommand::Grounding {
            seed,
            count,
            robot_turn,
            count_instructions,
            typos,
            crowd,
            crowd_radius,
            generator,
            weights,
        } => {
            let turn = crate::grounding::robot_turn(&robot_turn)?;
            let crowd = crowd.map(|n| (n, crowd_radius));
            let variant = crate::grounding::Variant { counts: count_instructions, typos, crowd, generator: &generator };
            crate::grounding::eval_grounding(seed, count, turn, variant, &weights.ranker(), &weights.text())
        }
        EvalCommand::Appearance(args) => crate::appearance::eval_appearance(&args),
        EvalCommand::Poses { scenes, results, method, samples, seed, by_family, weights } => {
            let all = load_dir(&scenes)?;
            let mut sets = vec![(String::new(), all.clone())];
            if by_family {
                sets.extend(by_families(&scenes, all)?);
            }
            for (suffix, set) in &sets {
                eval_poses(set, suffix, results.as_deref(), &method, (samples, seed), &weights)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        EvalCommand::Loo { data, write, model, weights } => eval_loo(&data, write.as_deref(), model, &weights),
        EvalCommand::ValidityMap { scenes, out } => validity_maps(&scenes, &out),
        EvalCommand::Navigation(args) => crate::navigate::suite_cmd(&args),
        EvalCommand::Soak(args) => crate::navigate::soak_cmd(&args),
        EvalCommand::Hypotheses { data, intervals, weights } => {
            let datasets = Dataset::load_dir(&data)?;
            let (mut all, mut sweep) = (Vec::new(), Vec::new());
            let bar = groupjoin_nn::train::progress_bar(datasets.len() as u64, "datasets");
            for ds in &datasets {
                bar.set_message(ds.name.clone());
                all.extend(recall_rows(ds, &intervals)?);
                sweep.extend(weight_rows(ds, &weights)?);
                bar.inc(1);
            }
            bar.finish_and_clear();
            println!("{}", markdown_table(&all));
            println!("{}", markdown_table(&sweep));
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn goal_predictor(weights: &WeightDirs) -> anyhow::Result<GoalPredictor> {
    Ok(GoalPredictor {
        model: GoalModel::from_dir(weights.goal())?,
        text: TextEncoder::from_dir(weights.text())?,
        preference: weights.preference()?,
        rule_filter: false,
    })
}

/// The scenes split by their target's formation family (` [family]` as the label
/// suffix), from `dir/simulated.jsonl`.
fn by_families(dir: &Path, scenes: Vec<Scene>) -> anyhow::Result<Vec<(String, Vec<Scene>)>> {
    let path = dir.join("simulated.jsonl");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{} (written by groupjoin simulate)", path.display()))?;
    let mut family = std::collections::HashMap::new();
    for (i, line) in text.lines().enumerate() {
        let v: serde_json::Value =
            serde_json::from_str(line).with_context(|| format!("{}:{}", path.display(), i + 1))?;
        let name = v["name"].as_str().with_context(|| format!("{}:{}: field name", path.display(), i + 1))?;
        let f = v["family"].as_str().with_context(|| format!("{}:{}: field family", path.display(), i + 1))?;
        family.insert(name.to_owned(), f.to_owned());
    }
    let mut groups: std::collections::BTreeMap<String, Vec<Scene>> = std::collections::BTreeMap::new();
    for s in scenes {
        if let Some(f) = family.get(&s.name) {
            groups.entry(format!(" [{f}]")).or_default().push(s);
        }
    }
    Ok(groups.into_iter().collect())
}

fn eval_poses(
    scenes: &[Scene],
    suffix: &str,
    results: Option<&Path>,
    methods: &[String],
    (samples, seed): (usize, u64),
    weights: &WeightDirs,
) -> anyhow::Result<ExitCode> {
    print!("{MARKDOWN_HEADER}");
    if let Some(path) = results {
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        let parsed: Vec<JoinResult> = text
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| JoinResult::from_json(path, l))
            .collect::<Result<_, _>>()?;
        let report = score_results(scenes, samples, &parsed)?;
        print!("{}", markdown(&format!("{}{suffix}", path.display()), &report.rows));
        results_summary(scenes, &parsed);
    }
    for name in methods {
        if name == "model" {
            // The model's raw poses first, then filtered by the truth's rules as the
            // pipeline filters by the rules it infers.
            let mut goal = goal_predictor(weights)?;
            for (filter, label) in [(false, "model"), (true, "model, rule-filtered")] {
                goal.rule_filter = filter;
                model_rows(&goal, scenes, samples, seed, &format!("{label}{suffix}"))?;
            }
            continue;
        }
        let b = baseline(name, &weights.regression())?;
        let report = score(scenes, samples, |s| b.poses(s, samples))?;
        print!("{}", markdown(&format!("{name}{suffix}"), &report.rows));
        eprintln!("{name}: rules broken by the first pose: {:?}", report.broken);
    }
    Ok(ExitCode::SUCCESS)
}

fn model_rows(goal: &GoalPredictor, scenes: &[Scene], samples: usize, seed: u64, label: &str) -> anyhow::Result<()> {
    let bar = groupjoin_nn::train::progress_bar(2 * scenes.len() as u64, label);
    let report = score(scenes, samples, |s| {
        bar.inc(1);
        goal.poses(s, samples, true, seed).unwrap_or_default()
    })?;
    bar.suspend(|| {
        print!("{}", markdown(label, &report.rows));
        eprintln!("{label}: rules broken by the first sample: {:?}", report.broken);
    });
    let modes = score(scenes, 1, |s| {
        bar.inc(1);
        goal.poses(s, 1, false, seed).unwrap_or_default()
    })?;
    bar.finish_and_clear();
    print!("{}", markdown(&format!("{label} (lowest-energy mode)"), &modes.rows));
    Ok(())
}

const LOO_HEADER: &str = "| dataset | method | scenes | position % | orientation % | pose % | median to real (m) | within 0.5 m | best of top 3 (m) |\n|---|---|---|---|---|---|---|---|---|\n";

fn eval_loo(data: &Path, write: Option<&Path>, model: bool, weights: &WeightDirs) -> anyhow::Result<ExitCode> {
    let datasets = Dataset::load_dir(data)?;
    let mut table = String::from(LOO_HEADER);
    let goal = if model || weights.goal.is_some() { Some(goal_predictor(weights)?) } else { None };
    let regression = weights.regression();
    let mut all = Vec::new();
    for ds in &datasets {
        let scenes = leave_one_out_scenes(ds);
        loo_rows(&mut table, &ds.name, &scenes, &regression, goal.as_ref())?;
        all.extend(scenes);
    }
    loo_rows(&mut table, "all", &all, &regression, goal.as_ref())?;
    print!("{table}");
    if let Some(dir) = write {
        std::fs::create_dir_all(dir)?;
        for s in &all {
            std::fs::write(dir.join(format!("{}.json", s.name)), serde_json::to_string(s)?)?;
        }
        eprintln!("wrote {} scenes to {}", all.len(), dir.display());
    }
    Ok(ExitCode::SUCCESS)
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
        let report: PoseReport = match (method, goal) {
            // The lowest-energy mode is scored; the top 3 modes give the best-of-3 distance.
            ("model", Some(g)) => {
                let bar = groupjoin_nn::train::progress_bar(scenes.len() as u64, &format!("{name} scenes"));
                let report = score(scenes, 1, |s| {
                    bar.inc(1);
                    g.poses(s, 3, false, 0).unwrap_or_default()
                })?;
                bar.finish_and_clear();
                report
            }
            _ => {
                let b = baseline(method, regression)?;
                score(scenes, 1, |s| b.poses(s, 1))?
            }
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

fn validity_maps(scenes: &[PathBuf], out: &Path) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(out)?;
    let bar = groupjoin_nn::train::progress_bar(scenes.len() as u64, "scenes");
    let status = for_each_scene(scenes, |path| {
        bar.inc(1);
        let s = LoadedScene::load(path).map_err(|e| e.to_string())?;
        let scene = with_placed_people(&s).map_err(|e| e.to_string())?;
        let png = out.join(format!("{}.validity.png", scene.name));
        groupjoin::eval::picture::validity_map(&scene, &[], &png).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(png.display().to_string())
    });
    bar.finish_and_clear();
    Ok(status)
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
