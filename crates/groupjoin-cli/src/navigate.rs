//! `groupjoin navigate` (the trajectory contract of `scene-format.md`), `groupjoin eval
//! navigation` (the seeded scenario suite with its baselines, `metrics.md`'s
//! closed-loop figures) and `groupjoin eval soak`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use groupjoin::Pipeline;
use groupjoin::eval::navigation::{NAV_HEADER, NavSummary, TrialOutcome, score_trial};
use groupjoin::eval::picture::trial_picture;
use groupjoin::navigation::scenarios::{Scenario, scenario};
use groupjoin::navigation::{Perception, Strategy, TrialConfig, TrialRecord, run_trial, soak};
use groupjoin::scene::{LoadedScene, Scene};
use groupjoin_data::name_hash;

use crate::{WeightDirs, answer_scenes, with_placed_people};

/// The options of `groupjoin navigate`.
#[derive(clap::Args, Debug)]
pub(crate) struct NavigateArgs {
    /// Use the scene's truth.group as the group instead of grounding it.
    #[arg(long)]
    oracle_group: bool,
    /// Seed of the perception noise and the people's sway (mixed with the scene name).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Time limit per trial, seconds.
    #[arg(long, default_value_t = 60.0)]
    max_time: f64,
    /// Write a PNG per trial into this directory: the path, the people's traces, the
    /// goal updates and the final pose.
    #[arg(long)]
    png: Option<PathBuf>,
    #[command(flatten)]
    weights: WeightDirs,
    /// Scene files.
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
}

/// The pipeline from the weight folders.
pub(crate) fn pipeline(w: &WeightDirs) -> anyhow::Result<Pipeline> {
    Ok(Pipeline::from_parts(
        groupjoin::text::TextEncoder::from_dir(w.text())?,
        groupjoin::ranker::Ranker::from_dir(w.ranker())
            .with_context(|| format!("loading the ranker from {}", w.ranker().display()))?,
        groupjoin::goal::GoalModel::from_dir(w.goal())
            .with_context(|| format!("loading the goal decoder from {}", w.goal().display()))?,
    )
    .with_preference(w.preference()?))
}

pub(crate) fn navigate_cmd(args: &NavigateArgs) -> anyhow::Result<ExitCode> {
    let pipeline = pipeline(&args.weights)?;
    answer_scenes(args.png.as_deref(), &args.scenes, |path| navigate_one(args, &pipeline, path))
}

fn navigate_one(args: &NavigateArgs, pipeline: &Pipeline, path: &Path) -> Result<String, String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let loaded = LoadedScene::load(path).map_err(|e| e.to_string())?;
    let scene = with_placed_people(&loaded).map_err(|e| e.to_string())?;
    if args.oracle_group && scene.truth.is_none() {
        return Err(format!("{}: truth: --oracle-group needs truth.group", path.display()));
    }
    let cfg = TrialConfig {
        max_time: args.max_time,
        seed: args.seed ^ name_hash(&scene.name),
        oracle_group: args.oracle_group,
        ..TrialConfig::default()
    };
    let record = run_trial(pipeline, &scene, &[], &cfg).map_err(|e| fail(&e))?;
    if let Some(dir) = &args.png {
        let file = dir.join(format!("{}.trial.png", scene.name));
        trial_picture(&scene, &record.trajectory, &record.people, &file).map_err(|e| fail(&e))?;
    }
    Ok(record.trajectory.to_json_line())
}

/// The options of `groupjoin eval navigation`.
#[derive(clap::Args, Debug)]
pub(crate) struct SuiteArgs {
    /// Trials per scenario.
    #[arg(long, default_value_t = 25)]
    trials: usize,
    /// Seed of the suite (scenes, noise, sway).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Methods: full (online rule, people-aware planner), dwb (DWB's critics only),
    /// fixed (the first goal kept), centroid (1 m from the group's centroid).
    #[arg(long, value_delimiter = ',', default_value = "full,dwb,fixed,centroid")]
    strategies: Vec<String>,
    /// Scenarios (default: all): static_queue, dynamic_queue, conversation, audience,
    /// passer_by, narrow_passage.
    #[arg(long, value_delimiter = ',')]
    scenarios: Vec<String>,
    /// Ground with the truth group.
    #[arg(long)]
    oracle_group: bool,
    /// The delay of each grounding answer, seconds: fixed, so that the suite repeats
    /// exactly on any machine (`groupjoin navigate` applies the measured one). The default
    /// is ten times the measured median query on 2 cores.
    #[arg(long, default_value_t = 0.2)]
    latency: f64,
    /// Write the scenes, one trajectory JSON line per trial and method, and a PNG per
    /// trial of the first method into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    weights: WeightDirs,
}

fn selected_scenarios(names: &[String]) -> anyhow::Result<Vec<Scenario>> {
    if names.is_empty() {
        return Ok(Scenario::ALL.to_vec());
    }
    names
        .iter()
        .map(|n| Scenario::ALL.into_iter().find(|s| s.as_str() == n).with_context(|| format!("unknown scenario {n:?}")))
        .collect()
}

pub(crate) fn suite_cmd(args: &SuiteArgs) -> anyhow::Result<ExitCode> {
    let pipeline = pipeline(&args.weights)?;
    let strategies: Vec<Strategy> = args
        .strategies
        .iter()
        .map(|s| {
            Strategy::parse(s).with_context(|| format!("unknown strategy {s:?}: expected full, dwb, fixed or centroid"))
        })
        .collect::<anyhow::Result<_>>()?;
    let scenarios = selected_scenarios(&args.scenarios)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)?;
    }
    let mut all: Vec<Vec<TrialOutcome>> = vec![Vec::new(); strategies.len()];
    let mut rows = Vec::new();
    let bar = groupjoin_nn::train::progress_bar((scenarios.len() * args.trials) as u64, "trials");
    let mut arrived = 0;
    for kind in &scenarios {
        let mut per: Vec<Vec<TrialOutcome>> = vec![Vec::new(); strategies.len()];
        for i in 0..args.trials {
            let trial = scenario(*kind, args.seed, i).with_context(|| format!("no {} scene {i}", kind.as_str()))?;
            for (s, strategy) in strategies.iter().enumerate() {
                let cfg = TrialConfig {
                    perception: Perception { latency: Some(args.latency), ..Perception::default() },
                    strategy: *strategy,
                    seed: args.seed ^ name_hash(&trial.scene.name),
                    oracle_group: args.oracle_group,
                    ..TrialConfig::default()
                };
                let record = run_trial(&pipeline, &trial.scene, &trial.walkers, &cfg)?;
                let outcome = score_trial(&trial.scene, &record.trajectory, &record.people)?;
                if s == 0 {
                    arrived += usize::from(outcome.success);
                    bar.set_message(format!("| {} arrived {arrived}/{}", strategy.as_str(), bar.position() + 1));
                }
                if let Some(dir) = &args.out {
                    write_trial(dir, &trial.scene, *strategy, &record, s == 0)?;
                }
                if !outcome.success || outcome.collision {
                    bar.suspend(|| {
                        eprintln!(
                            "{} / {}: success {}, collision at {:?} s, closest {:.2} m, stopped {} after {:.1} s",
                            trial.scene.name,
                            strategy.as_str(),
                            outcome.success,
                            outcome.collision_at,
                            outcome.min_distance,
                            record.trajectory.stopped,
                            record.trajectory.time_s
                        )
                    });
                }
                per[s].push(outcome);
            }
            bar.inc(1);
        }
        for (s, strategy) in strategies.iter().enumerate() {
            rows.push(NavSummary::of(&per[s]).markdown_row(&format!("{} / {}", kind.as_str(), strategy.as_str())));
            all[s].extend(per[s].iter().copied());
        }
    }
    bar.finish_and_clear();
    println!("{NAV_HEADER}");
    for r in rows {
        println!("{r}");
    }
    for (s, strategy) in strategies.iter().enumerate() {
        println!("{}", NavSummary::of(&all[s]).markdown_row(&format!("**all** / {}", strategy.as_str())));
    }
    Ok(ExitCode::SUCCESS)
}

fn write_trial(
    dir: &Path,
    scene: &Scene,
    strategy: Strategy,
    record: &TrialRecord,
    picture: bool,
) -> anyhow::Result<()> {
    use std::io::Write;
    std::fs::write(dir.join(format!("{}.json", scene.name)), serde_json::to_string_pretty(scene)?)?;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join(format!("trajectories.{}.jsonl", strategy.as_str())))?;
    writeln!(f, "{}", record.trajectory.to_json_line())?;
    if picture {
        trial_picture(
            scene,
            &record.trajectory,
            &record.people,
            &dir.join(format!("{}.{}.png", scene.name, strategy.as_str())),
        )?;
    }
    Ok(())
}

/// The options of `groupjoin eval soak`.
#[derive(clap::Args, Debug)]
pub(crate) struct SoakArgs {
    /// Frames (10 Hz).
    #[arg(long, default_value_t = 10_000)]
    frames: usize,
    /// Seed of the scene and the noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    weights: WeightDirs,
}

fn rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status.lines().find(|l| l.starts_with("VmRSS:"))?.split_whitespace().nth(1)?.parse().ok()
}

pub(crate) fn soak_cmd(args: &SoakArgs) -> anyhow::Result<ExitCode> {
    let pipeline = pipeline(&args.weights)?;
    let trial = scenario(Scenario::Conversation, args.seed, 0).context("no soak scene")?;
    let before = rss_kb();
    let report = soak(&pipeline, &trial.scene, args.frames, args.seed)?;
    let after = rss_kb();
    println!(
        "{}",
        serde_json::json!({
            "frames": report.frames,
            "failed_frames": report.failed,
            "goal_switches": report.switches,
            "membership_switches": report.membership_switches,
            "max_tracked": report.max_tracked,
            "max_logged_switches": report.max_logged,
            "bad_commands": report.bad_commands,
            "rss_kb_before": before,
            "rss_kb_after": after,
        })
    );
    Ok(ExitCode::SUCCESS)
}
