//! `groupjoin train calibration`: fits the ranker's [`Confidence`] (the calibrated
//! probability of the best candidate, and the "no group fits" threshold) on held-out
//! validation grounding scenes, reports it on test scenes, with the robot turned away
//! and with the target removed, and writes `calibration.json`.

use std::path::PathBuf;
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
    /// The ranker [default: WEIGHTS/ranker].
    #[arg(long)]
    ranker: Option<PathBuf>,
    /// The text encoder [default: WEIGHTS/text-encoder].
    #[arg(long)]
    text: Option<PathBuf>,
    /// Also write every ranked scene's evidence (set, target removed or not, cue, exact,
    /// features) to this JSON Lines file.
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
}

/// Ranks every scene as the pipeline does (its candidates, its viewpoint, the count
/// prior); with `absent`, the target's members are removed first (only scenes whose
/// instruction names the target by landmark or topology, which no other group has).
fn rank_all(ranker: &Ranker, encoder: &TextEncoder, sims: &[Simulated], absent: bool) -> anyhow::Result<Vec<Ranked>> {
    let labels = Labels::new(encoder);
    let cfg = ranker.model().config().clone();
    let sims: Vec<Simulated> = if absent {
        sims.iter()
            .filter(|s| matches!(s.cue, Cue::Landmark | Cue::Topology | Cue::Errand))
            .map(|s| {
                let mut s = s.clone();
                let members = s.groups[0].members.clone();
                s.scene.people.retain(|p| !members.contains(&p.id));
                s
            })
            .filter(|s| s.scene.people.len() >= 2)
            .collect()
    } else {
        sims.to_vec()
    };
    let texts = encode_all(encoder, &sims.iter().map(|s| s.scene.instruction.clone()).collect::<Vec<_>>())?;
    let bar =
        groupjoin_nn::train::progress_bar(sims.len() as u64, if absent { "scenes, target removed" } else { "scenes" });
    let mut out = Vec::with_capacity(sims.len());
    for (s, text) in sims.iter().zip(&texts) {
        bar.inc(1);
        let prep = Prepared::new(s, &labels, &cfg)?.linked()?;
        let ranking = prep.rank_instruction(ranker.model(), &s.scene.instruction, text)?;
        let exact = !absent && same_set(&prep.candidates[ranking.best], &s.groups[0].members);
        let evidence = prep.evidence(&ranking, &s.scene.instruction, text);
        out.push(Ranked { scores: ranking.scores, exact, evidence, cue: s.cue });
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
    let fit_set = rank_all(&ranker, &encoder, &val, false)?;
    let fit_absent = rank_all(&ranker, &encoder, &val, true)?;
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
        ("test", rank_all(&ranker, &encoder, &test, false)?),
        ("test, robot facing away", rank_all(&ranker, &encoder, &behind, false)?),
        ("test, target removed", rank_all(&ranker, &encoder, &test, true)?),
    ];
    if args.generator.broad {
        let shifted = SimParams::broad_grounding(Split::Shifted);
        let shifted = grounding_scenes_with(&shifted, args.test_seed, args.test_count, "ground_shifted_")?;
        sets.push(("shifted split", rank_all(&ranker, &encoder, &shifted, false)?));
        sets.push(("shifted split, target removed", rank_all(&ranker, &encoder, &shifted, true)?));
    }
    // The evidence model is fitted on the validation scenes with and without their target.
    let labelled: Vec<(&Evidence, bool)> =
        sets[0].1.iter().map(|r| (&r.evidence, false)).chain(sets[1].1.iter().map(|r| (&r.evidence, true))).collect();
    c.absent = Some(AbsentModel::fit(&labelled, args.false_no_fit));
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
        "\nThe thresholds' trade-off (validation scenes called no_group_fits -> test, and test with the target removed, called so; by the evidence model, and by the best score alone):\n"
    );
    println!(
        "| validation quantile | evidence: test | evidence: target removed | score threshold | score: test | score: target removed |"
    );
    println!("|---|---|---|---|---|---|");
    for q in [0.0025, 0.005, 0.01, 0.02, 0.05] {
        let k = ((q * bests.len() as f64).floor() as usize).min(bests.len().saturating_sub(1));
        let by_score = Confidence { no_fit_below: bests[k], absent: None, ..c.clone() };
        let by_evidence = Confidence { absent: Some(AbsentModel::fit(&labelled, q)), ..c.clone() };
        let share = |t: &Confidence, set: &[Ranked]| {
            100.0 * set.iter().filter(|r| !t.fits_evidence(&r.scores, &r.evidence)).count() as f64
                / set.len().max(1) as f64
        };
        println!(
            "| {:.2} % | {:.1} % | {:.1} % | {:+.3} | {:.1} % | {:.1} % |",
            100.0 * q,
            share(&by_evidence, &sets[2].1),
            share(&by_evidence, &sets[4].1),
            by_score.no_fit_below,
            share(&by_score, &sets[2].1),
            share(&by_score, &sets[4].1)
        );
    }
    if let Some(file) = &args.dump {
        let mut lines = String::new();
        for (name, set) in &sets {
            for r in set {
                let row = serde_json::json!({"set": name, "cue": format!("{:?}", r.cue), "exact": r.exact, "features": r.evidence.features});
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
