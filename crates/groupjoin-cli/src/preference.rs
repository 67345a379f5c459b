//! `groupjoin train preference`: the joiners' preference (`groupjoin_goal::preference`)
//! learnt on the real leave-one-out scenes of the F-formation recordings, reported by
//! cross-dataset hold-out (trained without one dataset, tested on it, for each in turn)
//! and then trained on all of them for the shipped weights.
//!
//! Per held-out dataset and method: pose validity of the lowest mode, human agreement
//! (median distance from the lowest mode to where the person stood, the share within
//! 0.5 m, the best of the top 3 modes), and the negative log-likelihood of the real
//! position under each method's distribution (nats, a density per square metre), beside
//! two baselines: the handcrafted rule as an isotropic Gaussian around its pose (its
//! spread fitted on the training datasets) and uniform over the region the rules accept.
//! Every density is mixed with 1 % of uniform over the decoder's map, so a position a
//! method gives no mass (off the map, on a blocked cell, outside the valid region) costs a
//! finite, equal amount.

use std::path::PathBuf;
use std::process::ExitCode;

use groupjoin::eval::fformation::{Dataset, leave_one_out_scenes};
use groupjoin::eval::poses::{PoseReport, score};
use groupjoin::geometry::Person;
use groupjoin::geometry::Pose2;
use groupjoin::geometry::math::Point2;
use groupjoin::goal::clearance::Clearance;
use groupjoin::goal::preference::{PreferenceConfig, PreferenceNet, PreferenceSample, nll_loss, train};
use groupjoin::goal::{EnergyMap, GoalInput, GoalModel, Preference};
use groupjoin::scene::Scene;
use groupjoin::social::{JoinContext, Judge};
use groupjoin::text::TextEncoder;
use groupjoin_nn::train::TrainOptions;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::train::{RunArgs, RunDefaults};
use crate::weights_or;

/// Share of uniform over the map mixed into every density.
const FLOOR: f64 = 0.01;

pub(crate) const PREFERENCE_RUN: RunDefaults = RunDefaults { epochs: 20, batch: 32, lr: 3e-3, run: "runs/preference" };

#[derive(clap::Args, Debug)]
pub(crate) struct TrainPreferenceArgs {
    /// The F-formation recordings.
    #[arg(long, default_value = "../shared/data/fformation")]
    data: PathBuf,
    /// Only train the final model on every dataset (no cross-dataset hold-out report).
    #[arg(long)]
    skip_holdout: bool,
    /// The goal decoder whose maps the preference is added to [default: WEIGHTS/goal].
    #[arg(long)]
    goal: Option<PathBuf>,
    /// Width of the hidden layers.
    #[arg(long, default_value_t = PreferenceConfig::default().hidden)]
    hidden: usize,
    /// How much of the decoder's energy the combined energy keeps (1: added to it; 0: the
    /// learnt term alone, reading it as a feature).
    #[arg(long, default_value_t = 1.0)]
    decoder_weight: f32,
    /// Features without the members' facings.
    #[arg(long)]
    no_facings: bool,
    /// Smooth the combined distribution with a Gaussian of this many metres.
    #[arg(long, default_value_t = 0.0)]
    smooth: f32,
    /// Poses only from cells whose decoder energy is this far below the cut-off, where
    /// any is (0: the cut-off itself).
    #[arg(long, default_value_t = 0.0)]
    margin: f32,
    /// Train on a second copy of every scene whose facings (members' and everyone else's)
    /// are rounded to the nearest quarter turn of a frame turned at random: CoffeeBreak's
    /// and GDet's annotations know a head's direction only that well, and a preference that
    /// learnt fine facings from the other datasets misreads them. The decoder's map of the
    /// copy is predicted from the rounded facings. Evaluation always uses the scenes as
    /// recorded.
    #[arg(long)]
    quarter_turn_copies: bool,
    /// Seed of the initialisation and shuffles (and of the quarter-turn copies' frames).
    #[arg(long, default_value_t = 7)]
    seed: u64,
    #[command(flatten)]
    run: RunArgs,
}

/// One leave-one-out scene, ready for every method.
struct Prepared {
    scene: Scene,
    ctx: JoinContext,
    joiner: Point2,
    map: EnergyMap,
    sample: Option<PreferenceSample>,
    /// The sample of the scene's quarter-turn copy (`--quarter-turn-copies`).
    copy: Option<PreferenceSample>,
}

impl Prepared {
    /// What training reads of this scene: its sample and its copy's.
    fn training_samples(&self) -> impl Iterator<Item = PreferenceSample> + '_ {
        self.sample.iter().chain(&self.copy).cloned()
    }
}

struct Fold {
    name: String,
    scenes: Vec<Prepared>,
}

/// `people` with every known facing rounded to the nearest quarter turn from `offset`.
fn quarter_turns(people: &[Person], offset: f64) -> Vec<Person> {
    let q = std::f64::consts::FRAC_PI_2;
    people
        .iter()
        .map(|p| Person::new(p.id, p.position, p.yaw.map(|y| offset + ((y - offset) / q).round() * q)))
        .collect()
}

/// The scene's quarter-turn copy's sample, in a frame turned by `offset`.
fn quarter_turn_sample(
    ctx: &JoinContext,
    joiner: &Point2,
    offset: f64,
    goal: &GoalModel,
    text: &[f32],
    cfg: &PreferenceConfig,
) -> anyhow::Result<Option<PreferenceSample>> {
    let mut copy = ctx.clone();
    copy.group.members = quarter_turns(&ctx.group.members, offset);
    copy.others = quarter_turns(&ctx.others, offset);
    let map = goal.predict(&GoalInput::from_context(&copy, text))?;
    Ok(PreferenceSample::new(&copy.group.members, &copy.others, &map, joiner, cfg))
}

/// The dataset's leave-one-out scenes with their maps and samples; with `copies`, each
/// also gets a quarter-turn copy in a frame drawn from `rng`.
fn prepare(
    ds: &Dataset,
    goal: &GoalModel,
    text: &[f32],
    cfg: &PreferenceConfig,
    mut copies: Option<&mut ChaCha8Rng>,
) -> anyhow::Result<Fold> {
    let scenes = leave_one_out_scenes(ds);
    let bar = groupjoin_nn::train::progress_bar(scenes.len() as u64, &format!("{} scenes", ds.name));
    let mut out = Vec::with_capacity(scenes.len());
    for scene in scenes {
        bar.inc(1);
        let ctx = scene.join_context()?;
        let j = scene.truth.as_ref().and_then(|t| t.joiner).expect("leave-one-out scenes have a joiner");
        let joiner = Point2::new(j.x, j.y);
        let map = goal.predict(&GoalInput::from_context(&ctx, text))?;
        let sample = PreferenceSample::new(&ctx.group.members, &ctx.others, &map, &joiner, cfg);
        let copy = match copies.as_deref_mut() {
            Some(rng) => {
                let offset = rng.random_range(0.0..std::f64::consts::FRAC_PI_2);
                quarter_turn_sample(&ctx, &joiner, offset, goal, text, cfg)?
            }
            None => None,
        };
        out.push(Prepared { scene, ctx, joiner, map, sample, copy });
    }
    bar.finish_and_clear();
    Ok(Fold { name: ds.name.clone(), scenes: out })
}

pub(crate) fn train_preference(args: &TrainPreferenceArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let goal = GoalModel::from_dir(weights_or(args.goal.as_deref(), "goal"))?;
    let text = TextEncoder::from_dir(args.run.text())?.embed("Join the conversation.")?;
    let cfg = PreferenceConfig {
        hidden: args.hidden,
        decoder_weight: args.decoder_weight,
        facings: !args.no_facings,
        smooth: args.smooth,
        margin: args.margin,
        ..PreferenceConfig::default()
    };
    let mut rng = args.quarter_turn_copies.then(|| ChaCha8Rng::seed_from_u64(args.seed ^ 0x90DE6));
    let folds: Vec<Fold> = Dataset::load_dir(&args.data)?
        .iter()
        .map(|ds| prepare(ds, &goal, &text, &cfg, rng.as_mut()))
        .collect::<anyhow::Result<_>>()?;
    let t = goal.config().temperature;
    for f in &folds {
        let samples = f.scenes.iter().filter(|s| s.sample.is_some()).count();
        let copies = f.scenes.iter().filter(|s| s.copy.is_some()).count();
        eprintln!(
            "{}: {} leave-one-out scenes, {samples} with the person on a free cell ({copies} of their quarter-turn copies)",
            f.name,
            f.scenes.len()
        );
    }
    let base = args.run.options(args.seed, &PREFERENCE_RUN);
    let mut table = String::from(HEADER);
    if !args.skip_holdout {
        let mut held: Vec<(Preference, f64)> = Vec::new();
        for k in 0..folds.len() {
            let train_on: Vec<&Fold> = folds.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, f)| f).collect();
            let run = TrainOptions { run_dir: base.run_dir.join(format!("without_{}", folds[k].name)), ..base.clone() };
            let net = fit(&cfg, &train_on, &folds[k], t, &run)?;
            held.push((Preference::from_net(net), rule_sigma(&train_on)));
            let (pref, sigma) = &held[k];
            let scenes: Vec<&Prepared> = folds[k].scenes.iter().collect();
            rows(&mut table, &folds[k].name, &scenes, &vec![(pref, *sigma); scenes.len()])?;
            eprintln!("held out {} after {:.1} min", folds[k].name, t0.elapsed().as_secs_f64() / 60.0);
        }
        // Every scene answered by the model that did not see its dataset.
        let (scenes, models): (Vec<&Prepared>, Vec<(&Preference, f64)>) =
            folds.iter().zip(&held).flat_map(|(f, (p, s))| f.scenes.iter().map(move |x| (x, (p, *s)))).unzip();
        rows(&mut table, "all, each held out", &scenes, &models)?;
    }
    let all: Vec<&Fold> = folds.iter().collect();
    let run = TrainOptions { run_dir: base.run_dir.join("all"), ..base.clone() };
    let mut varmap = groupjoin::goal::candle_nn::VarMap::new();
    let samples: Vec<PreferenceSample> =
        all.iter().flat_map(|f| f.scenes.iter().flat_map(Prepared::training_samples)).collect();
    let (net, history) = train(&cfg, &mut varmap, &samples, t, &run, |_, _| Ok(f64::NAN))?;
    drop(net);
    let out = weights_or(args.run.out.as_deref(), "preference");
    groupjoin_nn::dir::save(&out, &cfg, &varmap)?;
    let net = Preference::from_dir(&out)?;
    let sigma = rule_sigma(&all);
    let scenes: Vec<&Prepared> = folds.iter().flat_map(|f| f.scenes.iter()).collect();
    rows(&mut table, "all (in-sample)", &scenes, &vec![(&net, sigma); scenes.len()])?;
    print!("{table}");
    crate::train::report(&history, t0, "-", &out);
    Ok(ExitCode::SUCCESS)
}

/// Trains on the folds' samples, logging the held-out fold's NLL per epoch (a report
/// only: the last epoch is kept whatever it says).
fn fit(
    cfg: &PreferenceConfig,
    train_on: &[&Fold],
    held: &Fold,
    t: f64,
    run: &TrainOptions,
) -> anyhow::Result<PreferenceNet> {
    let samples: Vec<PreferenceSample> =
        train_on.iter().flat_map(|f| f.scenes.iter().flat_map(Prepared::training_samples)).collect();
    let held_samples: Vec<&PreferenceSample> = held.scenes.iter().filter_map(|s| s.sample.as_ref()).collect();
    let device = groupjoin_nn::device();
    let mut varmap = groupjoin::goal::candle_nn::VarMap::new();
    let (net, _) = train(cfg, &mut varmap, &samples, t, run, |net, _| {
        let mut total = 0.0;
        for chunk in held_samples.chunks(64) {
            total += f64::from(nll_loss(net, chunk, t, &device)?.to_scalar::<f32>()?) * chunk.len() as f64;
        }
        Ok(total / held_samples.len().max(1) as f64)
    })?;
    Ok(net)
}

/// The spread of an isotropic Gaussian around the handcrafted pose that fits the real
/// positions best (maximum likelihood: `sigma^2 = mean d^2 / 2`).
fn rule_sigma(folds: &[&Fold]) -> f64 {
    let d2: Vec<f64> = folds
        .iter()
        .flat_map(|f| f.scenes.iter())
        .filter_map(|s| groupjoin::social::handcrafted(&s.ctx).map(|p| (p.position() - s.joiner).norm_squared()))
        .collect();
    (d2.iter().sum::<f64>() / (2.0 * d2.len().max(1) as f64)).sqrt()
}

const HEADER: &str = "| held out | method | scenes | pose % | median to real (m) | within 0.5 m | best of top 3 (m) | NLL mean | NLL median |\n|---|---|---|---|---|---|---|---|---|\n";

/// The negative log of a density per square metre, mixed with [`FLOOR`] of uniform over
/// the map.
fn nll(density: Option<f64>, map: &EnergyMap) -> f64 {
    let area = map.frame().len() as f64 * map.frame().cell_metres().powi(2);
    -((1.0 - FLOOR) * density.unwrap_or(0.0) + FLOOR / area).ln()
}

/// The density of uniform over the free cells whose centres the rules accept as a
/// position.
fn uniform_valid(s: &Prepared) -> anyhow::Result<Option<f64>> {
    let judge = Judge::new(&s.ctx)?;
    let frame = s.map.frame();
    let ok = |p: &Point2| judge.judge(&Pose2::new(p.x, p.y, judge.target_heading(p))).position();
    let valid = (0..frame.len())
        .filter(|&i| s.map.is_free(i) && ok(&frame.cell_center(i % frame.size, i / frame.size)))
        .count();
    let inside = frame
        .world_to_cell(&s.joiner)
        .is_some_and(|(ix, iy)| s.map.is_free(iy * frame.size + ix) && ok(&frame.cell_center(ix, iy)));
    Ok((inside && valid > 0).then(|| 1.0 / (valid as f64 * frame.cell_metres().powi(2))))
}

/// The poses and the density at the real position of one method on one scene.
type Answer = (Vec<Pose2>, Option<f64>);

fn decoder_answer(s: &Prepared, map: &EnergyMap) -> Answer {
    let clearance = Clearance::of_context(&s.ctx);
    let poses = clearance.modes(map, map.modes(3)).into_iter().map(|m| m.pose).collect();
    (poses, map.log_density(&s.joiner).map(f64::exp))
}

fn rule_answer(s: &Prepared, sigma: f64) -> Answer {
    let pose = groupjoin::social::handcrafted(&s.ctx);
    let density = pose.map(|p| {
        let d2 = (p.position() - s.joiner).norm_squared();
        (-d2 / (2.0 * sigma * sigma)).exp() / (std::f64::consts::TAU * sigma * sigma)
    });
    (pose.into_iter().collect(), density)
}

/// The table rows of every method on `scenes`, scene `i` answered by `models[i]` (the
/// preference and the rule's spread fitted without its dataset).
fn rows(table: &mut String, name: &str, scenes: &[&Prepared], models: &[(&Preference, f64)]) -> anyhow::Result<()> {
    let methods = [
        "decoder",
        "decoder, rule-filtered",
        "decoder + preference",
        "decoder + preference, rule-filtered",
        "handcrafted",
        "uniform over valid",
        "real person",
    ];
    // Each scene's map with its preference, computed once for both rows that read it.
    let preferred: Vec<EnergyMap> = scenes
        .iter()
        .zip(models)
        .map(|(s, (pref, _))| pref.apply(&s.ctx.group.members, &s.ctx.others, &s.map))
        .collect::<Result<_, _>>()?;
    for method in methods {
        let mut answers: Vec<Answer> = Vec::with_capacity(scenes.len());
        for ((s, &(_, sigma)), with_pref) in scenes.iter().zip(models).zip(&preferred) {
            let filtered = |map: &EnergyMap| -> anyhow::Result<Answer> {
                let (poses, _) = decoder_answer(s, &map.restricted_to_rules(&Judge::new(&s.ctx)?, true));
                // The density stays the model's own: the filter only picks the poses.
                Ok((poses, map.log_density(&s.joiner).map(f64::exp)))
            };
            answers.push(match method {
                "decoder" => decoder_answer(s, &s.map),
                "decoder, rule-filtered" => filtered(&s.map)?,
                "decoder + preference" => decoder_answer(s, with_pref),
                "decoder + preference, rule-filtered" => filtered(with_pref)?,
                "handcrafted" => rule_answer(s, sigma),
                "uniform over valid" => (Vec::new(), uniform_valid(s)?),
                _ => (vec![Pose2::new(s.joiner.x, s.joiner.y, truth_yaw(&s.scene))], None),
            });
        }
        let truths: Vec<Scene> = scenes.iter().map(|s| s.scene.clone()).collect();
        let mut next = answers.iter();
        let report: PoseReport = score(&truths, 1, |_| next.next().map(|a| a.0.clone()).unwrap_or_default())?;
        let mut nlls: Vec<f64> = scenes.iter().zip(&answers).map(|(s, a)| nll(a.1, &s.map)).collect();
        let density = !matches!(method, "real person");
        let poses = !matches!(method, "uniform over valid");
        let line = row(name, method, &report, poses, density.then_some(&mut nlls[..]));
        eprint!("{line}");
        if poses {
            eprintln!("  rules broken by the lowest mode: {:?}", report.broken);
        }
        table.push_str(&line);
    }
    Ok(())
}

fn truth_yaw(scene: &Scene) -> f64 {
    scene.truth.as_ref().and_then(|t| t.joiner).map_or(0.0, |j| j.yaw)
}

fn row(name: &str, method: &str, report: &PoseReport, poses: bool, nlls: Option<&mut [f64]>) -> String {
    let all = report.rows.last().expect("an overall row");
    let a = report.agreement;
    let dash = || "-".to_owned();
    let (pose, median, within, best) = if poses {
        (
            format!("{:.2}", all.pose.mean),
            format!("{:.3}", a.median),
            format!("{:.1} %", 100.0 * a.within_half_metre),
            format!("{:.3}", a.median_best_of_3),
        )
    } else {
        (dash(), dash(), dash(), dash())
    };
    let (mean, med) = nlls.map_or((dash(), dash()), |v| {
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        v.sort_by(f64::total_cmp);
        (format!("{mean:.2}"), format!("{:.2}", v.get(v.len() / 2).copied().unwrap_or(f64::NAN)))
    });
    format!("| {name} | {method} | {} | {pose} | {median} | {within} | {best} | {mean} | {med} |\n", all.scenes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn quarter_turns_round_known_facings_in_the_turned_frame_only() {
        let at = Point2::new(1.0, 2.0);
        let people = [Person::new(1, at, Some(0.1)), Person::new(2, at, Some(1.4)), Person::new(3, at, None)];
        let plain = quarter_turns(&people, 0.0);
        assert!(plain[0].yaw.unwrap().abs() < 1e-12);
        assert!((plain[1].yaw.unwrap() - FRAC_PI_2).abs() < 1e-12);
        assert_eq!(plain[2].yaw, None);
        assert!(plain.iter().zip(&people).all(|(a, b)| a.id == b.id && a.position == b.position));
        let turned = quarter_turns(&people, 0.3);
        assert!((turned[0].yaw.unwrap() - 0.3).abs() < 1e-12);
        assert!((turned[1].yaw.unwrap() - (0.3 + FRAC_PI_2)).abs() < 1e-12);
    }
}
