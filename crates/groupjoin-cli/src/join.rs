//! `groupjoin join` and `groupjoin hypotheses`: the command-line contract of
//! `scene-format.md`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use groupjoin::eval::picture::validity_map;
use groupjoin::geometry::{PlacementParams, Pose2};
use groupjoin::partition::hypotheses;
use groupjoin::scene::{JoinResult, LoadedScene, RESULT_SCHEMA, ResultPose, Timing};
use groupjoin::{JoinOptions, Observation, Pipeline};
use groupjoin_data::name_hash;
use groupjoin_data::oracle::Baseline;
use serde::Serialize;

use crate::{WeightDirs, for_each_scene, with_placed_people};

/// The options of `groupjoin join`.
#[derive(clap::Args, Debug)]
pub(crate) struct JoinArgs {
    /// The joining-pose predictor: model (the trained pipeline: spectral and
    /// single-linkage candidates, the GeoEncoder ranker, the goal decoder), handcrafted
    /// or regression (the paper's oracle-group baselines, which need --oracle-group).
    #[arg(long, default_value = "model")]
    method: String,
    /// Use the scene's truth.group as the group instead of grounding it.
    #[arg(long)]
    oracle_group: bool,
    /// Poses per scene sampled from the predicted distribution (repeats allowed), lowest
    /// energy first; 0 gives the distinct low-energy modes, lowest first. The baselines
    /// repeat their one pose.
    #[arg(long, default_value_t = 0)]
    samples: usize,
    /// Seed for sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write a PNG per scene into this directory: the whole scene with the grounded group,
    /// the other candidates and their scores, the energy map, the numbered modes and the
    /// samples (model), or the validity map with the pose (baselines).
    #[arg(long)]
    png: Option<PathBuf>,
    /// Write the same picture as SVG into this directory.
    #[arg(long)]
    svg: Option<PathBuf>,
    #[command(flatten)]
    weights: WeightDirs,
    /// Scene files.
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
}

/// The predictor `--method` names.
enum Predictor {
    Model(Box<Pipeline>),
    Baseline(Baseline),
}

/// The named baseline; the regression loads from `regression`.
pub(crate) fn baseline(name: &str, regression: &Path) -> anyhow::Result<Baseline> {
    Ok(match name {
        "handcrafted" => Baseline::Handcrafted,
        "regression" => Baseline::Regression(
            groupjoin::goal::regression::Regression::load(regression)
                .with_context(|| format!("loading the regression from {}", regression.display()))?,
        ),
        "real" => Baseline::RealJoiner,
        other => anyhow::bail!("unknown method {other:?}: expected handcrafted, regression or real"),
    })
}

fn predictor(args: &JoinArgs) -> anyhow::Result<Predictor> {
    let w = &args.weights;
    Ok(match args.method.as_str() {
        "model" => Predictor::Model(Box::new(crate::navigate::pipeline(w)?)),
        "handcrafted" | "regression" if !args.oracle_group => anyhow::bail!(
            "--method {} is one of the paper's oracle-group baselines: pass --oracle-group (or use --method model)",
            args.method
        ),
        "handcrafted" | "regression" => Predictor::Baseline(baseline(&args.method, &w.regression())?),
        other => anyhow::bail!("unknown method {other:?}: expected model, handcrafted or regression"),
    })
}

pub(crate) fn join_cmd(args: &JoinArgs) -> anyhow::Result<ExitCode> {
    let predictor = predictor(args)?;
    crate::answer_scenes(args.png.iter().chain(&args.svg).map(PathBuf::as_path), &args.scenes, |path| {
        join_one(args, &predictor, path)
    })
}

/// One scene's result line; errors name the file.
fn join_one(args: &JoinArgs, predictor: &Predictor, path: &Path) -> Result<String, String> {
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
    let result = match predictor {
        Predictor::Model(pipeline) => {
            let obs = Observation::from_scene(&loaded);
            let instruction = &loaded.scene.instruction;
            // Each scene samples from its own stream, so results do not depend on which
            // other scenes are in the same call.
            let mut opts = JoinOptions {
                modes: 5,
                samples: args.samples,
                seed: args.seed ^ name_hash(&loaded.scene.name),
                ..JoinOptions::default()
            };
            let goal = if args.oracle_group {
                // The oracle knows the topology too: the poses are checked against it.
                opts.topology = loaded.scene.truth.as_ref().map(|t| t.topology);
                pipeline.join_group(&obs, instruction, &truth_group()?, &opts)
            } else {
                pipeline.join_goal_with(&obs, instruction, &opts)
            }
            .map_err(|e| fail(&e))?;
            for file in picture_files(args, &loaded) {
                goal.save_picture(&obs, instruction, &file).map_err(|e| fail(&e))?;
            }
            goal.to_result(&loaded.scene.name)
        }
        Predictor::Baseline(b) => {
            let result = baseline_result(b, &loaded, truth_group()?, args.samples)?;
            let scene = with_placed_people(&loaded).map_err(|e| e.to_string())?;
            let picked: Vec<Pose2> = result.poses.iter().map(|p| Pose2::new(p.x, p.y, p.yaw)).collect();
            for file in picture_files(args, &loaded) {
                validity_map(&scene, &picked, &file).map_err(|e| fail(&e))?;
            }
            result
        }
    };
    Ok(result.to_json_line())
}

fn baseline_result(b: &Baseline, loaded: &LoadedScene, group: Vec<u32>, samples: usize) -> Result<JoinResult, String> {
    let scene = with_placed_people(loaded).map_err(|e| e.to_string())?;
    let start = std::time::Instant::now();
    let pose = b.predict(&scene);
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let poses =
        pose.map(|p| vec![ResultPose { x: p.x, y: p.y, yaw: p.yaw, energy: None }; samples.max(1)]).unwrap_or_default();
    Ok(JoinResult {
        schema: RESULT_SCHEMA.to_owned(),
        scene: scene.name.clone(),
        group,
        topology: scene.truth.as_ref().map(|t| t.topology),
        poses,
        hypotheses: Vec::new(),
        timing_ms: Timing { goal: Some(ms), total: ms, ..Timing::default() },
        grounding: None,
    })
}

/// The pictures `--png` and `--svg` ask for, one per scene and format.
fn picture_files(args: &JoinArgs, loaded: &LoadedScene) -> Vec<PathBuf> {
    let stem = format!("{}.{}", loaded.scene.name, args.method);
    let png = args.png.iter().map(|dir| dir.join(format!("{stem}.png")));
    png.chain(args.svg.iter().map(|dir| dir.join(format!("{stem}.svg")))).collect()
}

/// One line of `groupjoin hypotheses`, fields in the contract's order.
#[derive(Serialize)]
struct HypothesesLine<'a> {
    scene: &'a str,
    hypotheses: &'a [Vec<u32>],
}

pub(crate) fn hypotheses_cmd(scenes: &[PathBuf]) -> ExitCode {
    // Library errors already name the file (and the field); print them as they are.
    for_each_scene(scenes, |path| {
        let loaded = LoadedScene::load(path).map_err(|e| e.to_string())?;
        let placed = loaded.place_people(&PlacementParams::default()).map_err(|e| e.to_string())?;
        let people: Vec<_> = placed.into_iter().map(|p| p.person).collect();
        let set = hypotheses(&people).map_err(|e| format!("{}: {e}", path.display()))?;
        let line = HypothesesLine { scene: &loaded.scene.name, hypotheses: set.as_slice() };
        Ok(serde_json::to_string(&line).expect("plain data serialises"))
    })
}
