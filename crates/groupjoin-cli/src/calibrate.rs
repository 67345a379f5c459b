//! `groupjoin train calibration`: fits the ranker's [`Confidence`] (the calibrated
//! probability of the best candidate, and the "no group fits" threshold) on held-out
//! validation grounding scenes, reports it on test scenes, with the robot turned away
//! with the target removed and with the target and its landmark removed (the
//! instruction names a place not in view), and writes `calibration.json`.

use std::path::PathBuf;

use anyhow::Context;
use std::process::ExitCode;

use groupjoin::eval::grounding::same_set;
use groupjoin::ranker::Ranker;
use groupjoin::ranker::confidence::{AbsentModel, Confidence, expected_calibration_error};
use groupjoin::ranker::evidence::Evidence;
use groupjoin::sim::Simulated;
use groupjoin::sim::language::Cue;
use groupjoin::sim::{SimParams, Split};
use groupjoin::text::TextEncoder;
use groupjoin_data::ranker::{Labels, Prepared, encode_all, grounding_scenes_with};

use crate::weights_or;

/// The options of `groupjoin train calibration`.
#[derive(clap::Args, Debug)]
pub(crate) struct CalibrationArgs {
    /// Seed of the validation scenes it is fitted on (the ranker's validation seed).
    #[arg(long, default_value_t = 12)]
    seed: u64,
    /// Validation scenes.
    #[arg(long, default_value_t = 2000)]
    count: usize,
    /// Seed of the test scenes it is reported on (never used to fit).
    #[arg(long, default_value_t = 13)]
    test_seed: u64,
    /// Test scenes.
    #[arg(long, default_value_t = 1000)]
    test_count: usize,
    /// Share of validation scenes (with their group present) that may be called "no group
    /// fits": the threshold is this quantile of their best scores.
    #[arg(long, default_value_t = 0.01)]
    false_no_fit: f64,
    /// Keep the ranker's calibration, its evidence model's logistic part and threshold
    /// included, and fit only the named place's threshold (how the shipped file was
    /// made on 2026-12-21: refitted whole, the logistic part called more of the first
    /// generator's validation scenes "no group fits").
    #[arg(long)]
    place_only: bool,
    /// The ranker [default: WEIGHTS/ranker].
    #[arg(long)]
    ranker: Option<PathBuf>,
    /// The text encoder [default: WEIGHTS/text-encoder].
    #[arg(long)]
    text: Option<PathBuf>,
    /// Also write every ranked scene's evidence (set, cue, exact, features, instruction,
    /// best candidate, the target's topology, what the best candidate is among the true
    /// groups) to this JSON Lines file.
    #[arg(long)]
    dump: Option<PathBuf>,
    /// Where calibration.json goes [default: the ranker's directory].
    #[arg(long)]
    out: Option<PathBuf>,
    /// The scenes' generator: `--broad` fits on the broad generator's validation scenes
    /// and also reports on its shifted split (never fitted on). `--shifted` is refused.
    #[command(flatten)]
    generator: crate::generator::GeneratorArgs,
}

/// One ranked scene: the scores, whether the best candidate is exactly the truth, and
/// the evidence on whether the asked-for group is in view.
struct Ranked {
    scores: Vec<f32>,
    exact: bool,
    evidence: Evidence,
    cue: Cue,
    /// The instruction, the best candidate and the truth's topology, for the dump.
    instruction: String,
    best: Vec<u32>,
    topology: String,
    picked: String,
}

/// What the best candidate is among the scene's true groups (for the dump).
fn picked(best: &[u32], s: &Simulated) -> String {
    for g in &s.groups {
        let inside = best.iter().filter(|id| g.members.contains(id)).count();
        if inside == best.len() {
            let whole = if inside == g.members.len() { "whole" } else { "part of" };
            return format!("{whole} a {:?}", g.topology);
        }
    }
    let grouped = best.iter().filter(|id| s.groups.iter().any(|g| g.members.contains(id))).count();
    format!("{grouped} of {} in groups", best.len())
}

/// Which scenes [`rank_all`] ranks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Absence {
    /// As generated.
    None,
    /// The target's members removed (scenes whose instruction names the target by
    /// landmark, topology or errand, which no other group has).
    Target,
    /// The target's members and its landmark's label removed (scenes naming the target
    /// by landmark or errand): the instruction names a place not in view.
    TargetAndLandmark,
}

/// `sims` with their target (and its landmark) removed, as `absence` says.
fn without_target(sims: &[Simulated], absence: Absence) -> Vec<Simulated> {
    let cues: &[Cue] = match absence {
        Absence::None => return sims.to_vec(),
        Absence::Target => &[Cue::Landmark, Cue::Topology, Cue::Errand],
        Absence::TargetAndLandmark => &[Cue::Landmark, Cue::Errand],
    };
    sims.iter()
        .filter(|s| cues.contains(&s.cue))
        .map(|s| {
            let mut s = s.clone();
            let members = s.groups[0].members.clone();
            s.scene.people.retain(|p| !members.contains(&p.id));
            // The scene's landmarks follow its groups, the target's first.
            if absence == Absence::TargetAndLandmark && !s.scene.landmarks.is_empty() {
                s.scene.landmarks.remove(0);
            }
            s
        })
        .filter(|s| s.scene.people.len() >= 2)
        .collect()
}

/// Ranks every scene as the pipeline does (its candidates, its viewpoint, the count
/// prior), after [`without_target`].
fn rank_all(
    ranker: &Ranker,
    encoder: &TextEncoder,
    sims: &[Simulated],
    absence: Absence,
) -> anyhow::Result<Vec<Ranked>> {
    let labels = Labels::new(encoder);
    let cfg = ranker.model().config().clone();
    let absent = absence != Absence::None;
    let sims = without_target(sims, absence);
    let texts = encode_all(encoder, &sims.iter().map(|s| s.scene.instruction.clone()).collect::<Vec<_>>())?;
    let bar = groupjoin_nn::train::progress_bar(
        sims.len() as u64,
        match absence {
            Absence::None => "scenes",
            Absence::Target => "scenes, target removed",
            Absence::TargetAndLandmark => "scenes, target and landmark removed",
        },
    );
    let mut out = Vec::with_capacity(sims.len());
    for (s, text) in sims.iter().zip(&texts) {
        bar.inc(1);
        let prep = Prepared::new(s, &labels, &cfg)?.linked()?;
        let ranking = prep.rank_instruction(ranker.model(), &s.scene.instruction, text)?;
        let exact = !absent && same_set(&prep.candidates[ranking.best], &s.groups[0].members);
        let evidence =
            prep.evidence(&ranking, &s.scene.instruction, text, labels.place(&s.scene.instruction)?.as_ref());
        out.push(Ranked {
            scores: ranking.scores,
            exact,
            evidence,
            cue: s.cue,
            instruction: s.scene.instruction.clone(),
            best: prep.candidates[ranking.best].clone(),
            topology: format!("{:?}", s.groups[0].topology),
            picked: picked(&prep.candidates[ranking.best], s),
        });
    }
    bar.finish_and_clear();
    Ok(out)
}

fn best(r: &Ranked) -> f64 {
    r.scores.iter().map(|&s| f64::from(s)).fold(f64::NEG_INFINITY, f64::max)
}

/// ECE, mean probability and accuracy of a set, and how many it calls "no group fits".
fn report(name: &str, c: &Confidence, set: &[Ranked]) -> String {
    let probs: Vec<f64> = set.iter().map(|r| c.probability(&r.scores)).collect();
    let exact: Vec<bool> = set.iter().map(|r| r.exact).collect();
    let n = set.len().max(1) as f64;
    let no_fit = set.iter().filter(|r| !c.fits_evidence(&r.scores, &r.evidence)).count();
    let by_score = set.iter().filter(|r| !c.fits(&r.scores)).count();
    format!(
        "| {name} | {} | {:.3} | {:.3} | {:.3} | {:.1} % | {:.1} % |",
        set.len(),
        expected_calibration_error(&probs, &exact, 10),
        probs.iter().sum::<f64>() / n,
        exact.iter().filter(|&&e| e).count() as f64 / n,
        100.0 * no_fit as f64 / n,
        100.0 * by_score as f64 / n,
    )
}

pub(crate) fn calibrate(args: &CalibrationArgs) -> anyhow::Result<ExitCode> {
    let dir = weights_or(args.ranker.as_deref(), "ranker");
    let ranker = Ranker::from_dir(&dir)?;
    let encoder = TextEncoder::from_dir(weights_or(args.text.as_deref(), "text-encoder"))?;
    anyhow::ensure!(!args.generator.shifted, "calibration is never fitted on the shifted split: drop --shifted");
    let params = args.generator.grounding();
    let val = grounding_scenes_with(&params, args.seed, args.count, "ground_val_")?;
    let fit_set = rank_all(&ranker, &encoder, &val, Absence::None)?;
    let fit_absent = rank_all(&ranker, &encoder, &val, Absence::Target)?;
    let fit_no_place = rank_all(&ranker, &encoder, &val, Absence::TargetAndLandmark)?;
    let mut c = Confidence::default();
    let examples: Vec<([f64; 3], bool)> = fit_set.iter().map(|r| (c.features(&r.scores), r.exact)).collect();
    c.fit(&examples);
    let mut bests: Vec<f64> = fit_set.iter().map(best).collect();
    bests.sort_by(f64::total_cmp);
    let k = ((args.false_no_fit * bests.len() as f64).floor() as usize).min(bests.len().saturating_sub(1));
    c.no_fit_below = bests.get(k).copied().unwrap_or(f64::NEG_INFINITY);

    let test = grounding_scenes_with(&params, args.test_seed, args.test_count, "ground_test_")?;
    let mut behind = test.clone();
    crate::grounding::turn_robots(&mut behind, std::f64::consts::PI);
    let mut sets = vec![
        ("validation (fitted on)", fit_set),
        ("validation, target removed", fit_absent),
        ("validation, target and its landmark removed", fit_no_place),
        ("test", rank_all(&ranker, &encoder, &test, Absence::None)?),
        ("test, robot facing away", rank_all(&ranker, &encoder, &behind, Absence::None)?),
        ("test, target removed", rank_all(&ranker, &encoder, &test, Absence::Target)?),
        ("test, target and its landmark removed", rank_all(&ranker, &encoder, &test, Absence::TargetAndLandmark)?),
    ];
    if args.generator.broad {
        let shifted = SimParams::broad_grounding(Split::Shifted);
        let shifted = grounding_scenes_with(&shifted, args.test_seed, args.test_count, "ground_shifted_")?;
        for (name, absence) in [
            ("shifted split", Absence::None),
            ("shifted split, target removed", Absence::Target),
            ("shifted split, target and its landmark removed", Absence::TargetAndLandmark),
        ] {
            sets.push((name, rank_all(&ranker, &encoder, &shifted, absence)?));
        }
    }
    // The evidence model is fitted on the validation scenes with and without their
    // target; those without its landmark too are only reported: the place threshold
    // catches them (fitted on them as well, the logistic part caught fewer of the
    // others, 41 % of the test scenes without their target against 55 %).
    let labelled: Vec<(&Evidence, bool)> =
        sets[0].1.iter().map(|r| (&r.evidence, false)).chain(sets[1].1.iter().map(|r| (&r.evidence, true))).collect();
    if args.place_only {
        c = ranker.confidence().clone();
        let mut kept =
            c.absent.clone().context("--place-only: the ranker's calibration has no evidence model to keep")?;
        let present: Vec<&Evidence> = sets[0].1.iter().map(|r| &r.evidence).collect();
        kept.fit_place(&present, args.false_no_fit);
        c.absent = Some(kept);
    } else {
        c.absent = Some(AbsentModel::fit(&labelled, args.false_no_fit));
    }
    println!(
        "Calibration ({}, seed {} x {}; test seed {} x {}): {c:?}\n",
        args.generator.describe(),
        args.seed,
        args.count,
        args.test_seed,
        args.test_count
    );
    println!(
        "| scenes | count | ECE (10 bins) | mean probability | exact | called no_group_fits | by the best score alone |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (name, set) in &sets {
        println!("{}", report(name, &c, set));
    }
    println!(
        "\nThe thresholds' trade-off (validation scenes called no_group_fits -> test scenes called so; by the evidence model, and by the best score alone):\n"
    );
    let shifted = sets.len() > 7;
    let mut header =
        "| validation quantile | evidence: test | target removed | target and landmark removed |".to_owned();
    if shifted {
        header.push_str(" shifted | shifted, target removed |");
    }
    println!("{header} score threshold | score: test | score: target removed |");
    println!("{}", "|---".repeat(header.matches('|').count() + 2) + "|");
    for q in [0.0025, 0.005, 0.01, 0.02, 0.05] {
        let k = ((q * bests.len() as f64).floor() as usize).min(bests.len().saturating_sub(1));
        let by_score = Confidence { no_fit_below: bests[k], absent: None, ..c.clone() };
        let by_evidence = Confidence { absent: Some(AbsentModel::fit(&labelled, q)), ..c.clone() };
        let share = |t: &Confidence, set: &[Ranked]| {
            100.0 * set.iter().filter(|r| !t.fits_evidence(&r.scores, &r.evidence)).count() as f64
                / set.len().max(1) as f64
        };
        let evidence_sets: &[usize] = if shifted { &[3, 5, 6, 7, 8] } else { &[3, 5, 6] };
        let cells: String =
            evidence_sets.iter().map(|&i| format!(" {:.1} % |", share(&by_evidence, &sets[i].1))).collect();
        println!(
            "| {:.2} % |{cells} {:+.3} | {:.1} % | {:.1} % |",
            100.0 * q,
            by_score.no_fit_below,
            share(&by_score, &sets[3].1),
            share(&by_score, &sets[5].1)
        );
    }
    if let Some(file) = &args.dump {
        let mut lines = String::new();
        for (name, set) in &sets {
            for r in set {
                let row = serde_json::json!({"set": name, "cue": format!("{:?}", r.cue), "exact": r.exact, "features": r.evidence.features, "instruction": r.instruction, "best": r.best, "topology": r.topology, "picked": r.picked});
                lines.push_str(&format!("{row}\n"));
            }
        }
        std::fs::write(file, lines)?;
    }
    let out = args.out.clone().unwrap_or(dir);
    c.save(&out)?;
    println!("\nwrote {}", out.join(groupjoin::ranker::confidence::CALIBRATION_FILE).display());
    Ok(ExitCode::SUCCESS)
}
