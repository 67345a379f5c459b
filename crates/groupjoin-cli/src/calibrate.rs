//! `groupjoin train calibration`: fits the ranker's [`Confidence`] (the calibrated
//! probability of the best candidate, and the "no group fits" threshold) on held-out
//! validation grounding scenes, reports it on test scenes, with the robot turned away
//! with the target removed and with the target and its landmark removed (the
//! instruction names a place not in view), and writes `calibration.json`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use groupjoin::eval::grounding::same_set;
use groupjoin::ranker::Ranker;
use groupjoin::ranker::confidence::{AbsentModel, Confidence, expected_calibration_error};
use groupjoin::ranker::evidence::Evidence;
use groupjoin::sim::Simulated;
use groupjoin::sim::language::Cue;
use groupjoin::sim::{SimParams, Split};
use groupjoin::social::Topology;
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
    picked: Picked,
}

/// The kinds of [`Picked`] that [`print_misses`] tells apart, by [`Picked::kind`].
const MISS_KINDS: [&str; 4] =
    ["another whole group", "part of another group", "bystanders only", "bystanders with group members"];

/// What the best candidate is among the scene's true groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Picked {
    /// Every member of one true group, and only them.
    Whole(Topology),
    /// Some members of one true group, and only them.
    Part(Topology),
    /// People of no single group: `grouped` of `of` belong to some group.
    Mixed { grouped: usize, of: usize },
}

impl Picked {
    /// What `best` is among the true groups of `s`.
    fn of(best: &[u32], s: &Simulated) -> Self {
        for g in &s.groups {
            let inside = best.iter().filter(|id| g.members.contains(id)).count();
            if inside == best.len() {
                return if inside == g.members.len() { Self::Whole(g.topology) } else { Self::Part(g.topology) };
            }
        }
        let grouped = best.iter().filter(|id| s.groups.iter().any(|g| g.members.contains(id))).count();
        Self::Mixed { grouped, of: best.len() }
    }

    /// The column of [`print_misses`] (an index into [`MISS_KINDS`]) a miss falls in.
    fn kind(self) -> usize {
        match self {
            Self::Whole(_) => 0,
            Self::Part(_) => 1,
            Self::Mixed { grouped: 0, .. } => 2,
            Self::Mixed { .. } => 3,
        }
    }
}

impl std::fmt::Display for Picked {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Whole(t) => write!(f, "whole a {t:?}"),
            Self::Part(t) => write!(f, "part of a {t:?}"),
            Self::Mixed { grouped, of } => write!(f, "{grouped} of {of} in groups"),
        }
    }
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
            picked: Picked::of(&prep.candidates[ranking.best], s),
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

/// Where [`ranked_sets`] puts each set.
const VALIDATION: usize = 0;
const VALIDATION_ABSENT: usize = 1;
const TEST: usize = 3;
const TEST_ABSENT: usize = 5;
const TEST_NO_PLACE: usize = 6;
const SHIFTED: usize = 7;
const SHIFTED_ABSENT: usize = 8;

/// The `q` quantile of sorted `values` (the last for `q` near 1, -inf for none).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * sorted.len() as f64).floor() as usize).min(sorted.len().saturating_sub(1));
    sorted.get(k).copied().unwrap_or(f64::NEG_INFINITY)
}

/// Every set the command fits on and reports, ranked as the pipeline does, in the order
/// of the constants above: validation (as generated, target removed, target and landmark
/// removed), test (the same and the robot facing away) and, with `--broad`, the shifted
/// split's three.
fn ranked_sets(
    args: &CalibrationArgs,
    ranker: &Ranker,
    encoder: &TextEncoder,
) -> anyhow::Result<Vec<(&'static str, Vec<Ranked>)>> {
    let params = args.generator.grounding();
    let val = grounding_scenes_with(&params, args.seed, args.count, "ground_val_")?;
    let test = grounding_scenes_with(&params, args.test_seed, args.test_count, "ground_test_")?;
    let mut behind = test.clone();
    crate::grounding::turn_robots(&mut behind, std::f64::consts::PI);
    let mut plan = vec![
        ("validation (fitted on)", &val, Absence::None),
        ("validation, target removed", &val, Absence::Target),
        ("validation, target and its landmark removed", &val, Absence::TargetAndLandmark),
        ("test", &test, Absence::None),
        ("test, robot facing away", &behind, Absence::None),
        ("test, target removed", &test, Absence::Target),
        ("test, target and its landmark removed", &test, Absence::TargetAndLandmark),
    ];
    let shifted = if args.generator.broad {
        let shifted = SimParams::broad_grounding(Split::Shifted);
        grounding_scenes_with(&shifted, args.test_seed, args.test_count, "ground_shifted_")?
    } else {
        Vec::new()
    };
    if args.generator.broad {
        plan.push(("shifted split", &shifted, Absence::None));
        plan.push(("shifted split, target removed", &shifted, Absence::Target));
        plan.push(("shifted split, target and its landmark removed", &shifted, Absence::TargetAndLandmark));
    }
    plan.into_iter().map(|(name, sims, absence)| Ok((name, rank_all(ranker, encoder, sims, absence)?))).collect()
}

/// The validation scenes' evidence, labelled absent or not: with their target, and
/// without it. Those without its landmark too are only reported: the place threshold
/// catches them (fitted on them as well, the logistic part caught fewer of the others,
/// 41 % of the test scenes without their target against 55 %).
fn labelled<'a>(sets: &'a [(&str, Vec<Ranked>)]) -> Vec<(&'a Evidence, bool)> {
    let (present, absent) = (&sets[VALIDATION].1, &sets[VALIDATION_ABSENT].1);
    present.iter().map(|r| (&r.evidence, false)).chain(absent.iter().map(|r| (&r.evidence, true))).collect()
}

/// The calibration fitted on the validation sets: the probability, the best score's
/// threshold and the evidence model; with `--place-only`, the ranker's own with only the
/// place's threshold fitted.
fn fit(
    args: &CalibrationArgs,
    ranker: &Ranker,
    sets: &[(&str, Vec<Ranked>)],
    bests: &[f64],
) -> anyhow::Result<Confidence> {
    if args.place_only {
        let mut c = ranker.confidence().clone();
        let kept = c.absent.as_mut().context("--place-only: the ranker's calibration has no evidence model to keep")?;
        let present: Vec<&Evidence> = sets[VALIDATION].1.iter().map(|r| &r.evidence).collect();
        kept.fit_place(&present, args.false_no_fit);
        return Ok(c);
    }
    let mut c = Confidence::default();
    let examples: Vec<([f64; 3], bool)> = sets[VALIDATION].1.iter().map(|r| (c.features(&r.scores), r.exact)).collect();
    c.fit(&examples);
    c.no_fit_below = quantile(bests, args.false_no_fit);
    c.absent = Some(AbsentModel::fit(&labelled(sets), args.false_no_fit));
    Ok(c)
}

/// The share of `set` that `c` calls "no group fits", in percent.
fn share(c: &Confidence, set: &[Ranked]) -> f64 {
    100.0 * set.iter().filter(|r| !c.fits_evidence(&r.scores, &r.evidence)).count() as f64 / set.len().max(1) as f64
}

/// The thresholds' trade-off: for shares of the validation scenes, what the evidence
/// model refitted at that share and the best score's threshold call the test sets.
fn print_trade_off(c: &Confidence, sets: &[(&str, Vec<Ranked>)], bests: &[f64]) {
    println!(
        "\nThe thresholds' trade-off (validation scenes called no_group_fits -> test scenes called so; by the evidence model, and by the best score alone):\n"
    );
    let shifted = sets.len() > SHIFTED_ABSENT;
    let mut header =
        "| validation quantile | evidence: test | target removed | target and landmark removed |".to_owned();
    if shifted {
        header.push_str(" shifted | shifted, target removed |");
    }
    println!("{header} score threshold | score: test | score: target removed |");
    println!("{}", "|---".repeat(header.matches('|').count() + 2) + "|");
    let labelled = labelled(sets);
    let evidence_sets: &[usize] = if shifted {
        &[TEST, TEST_ABSENT, TEST_NO_PLACE, SHIFTED, SHIFTED_ABSENT]
    } else {
        &[TEST, TEST_ABSENT, TEST_NO_PLACE]
    };
    for q in [0.0025, 0.005, 0.01, 0.02, 0.05] {
        let by_score = Confidence { no_fit_below: quantile(bests, q), absent: None, ..c.clone() };
        let by_evidence = Confidence { absent: Some(AbsentModel::fit(&labelled, q)), ..c.clone() };
        let cells: String =
            evidence_sets.iter().map(|&i| format!(" {:.1} % |", share(&by_evidence, &sets[i].1))).collect();
        println!(
            "| {:.2} % |{cells} {:+.3} | {:.1} % | {:.1} % |",
            100.0 * q,
            by_score.no_fit_below,
            share(&by_score, &sets[TEST].1),
            share(&by_score, &sets[TEST_ABSENT].1)
        );
    }
}

/// Where "no group fits" is missed: of the test scenes whose target was removed, those
/// the calibration `c` answers with a group, by the instruction's cue and by what that
/// group is among the scene's true groups (another group of people standing at the
/// named place is not the same miss as bystanders there).
fn print_misses(c: &Confidence, sets: &[(&str, Vec<Ranked>)]) {
    let chosen: &[usize] = if sets.len() > SHIFTED_ABSENT { &[TEST_ABSENT, SHIFTED_ABSENT] } else { &[TEST_ABSENT] };
    println!("\nWhere \"no group fits\" is missed (scenes whose target was removed, answered with a group):\n");
    println!("| scenes | cue | removed | missed | {} |", MISS_KINDS.join(" | "));
    println!("{}|", "|---".repeat(4 + MISS_KINDS.len()));
    for &i in chosen {
        let (name, set) = (&sets[i].0, &sets[i].1);
        let mut cues: Vec<Cue> = set.iter().map(|r| r.cue).collect();
        cues.sort_by_key(|c| format!("{c:?}"));
        cues.dedup();
        for cue in cues {
            let of_cue: Vec<&Ranked> = set.iter().filter(|r| r.cue == cue).collect();
            let missed: Vec<&&Ranked> = of_cue.iter().filter(|r| c.fits_evidence(&r.scores, &r.evidence)).collect();
            let cells: Vec<String> = (0..MISS_KINDS.len())
                .map(|k| missed.iter().filter(|r| r.picked.kind() == k).count().to_string())
                .collect();
            println!("| {name} | {cue:?} | {} | {} | {} |", of_cue.len(), missed.len(), cells.join(" | "));
        }
    }
}

/// Every ranked scene's evidence, one JSON line each.
fn write_dump(file: &std::path::Path, sets: &[(&str, Vec<Ranked>)]) -> anyhow::Result<()> {
    let mut lines = String::new();
    for (name, set) in sets {
        for r in set {
            let row = serde_json::json!({"set": name, "cue": format!("{:?}", r.cue), "exact": r.exact, "features": r.evidence.features, "instruction": r.instruction, "best": r.best, "topology": r.topology, "picked": r.picked.to_string()});
            lines.push_str(&format!("{row}\n"));
        }
    }
    Ok(std::fs::write(file, lines)?)
}

pub(crate) fn calibrate(args: &CalibrationArgs) -> anyhow::Result<ExitCode> {
    let dir = weights_or(args.ranker.as_deref(), "ranker");
    let ranker = Ranker::from_dir(&dir)?;
    let encoder = TextEncoder::from_dir(weights_or(args.text.as_deref(), "text-encoder"))?;
    anyhow::ensure!(!args.generator.shifted, "calibration is never fitted on the shifted split: drop --shifted");
    let sets = ranked_sets(args, &ranker, &encoder)?;
    let mut bests: Vec<f64> = sets[VALIDATION].1.iter().map(best).collect();
    bests.sort_by(f64::total_cmp);
    let c = fit(args, &ranker, &sets, &bests)?;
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
    print_trade_off(&c, &sets, &bests);
    print_misses(&c, &sets);
    if let Some(file) = &args.dump {
        write_dump(file, &sets)?;
    }
    let out = args.out.clone().unwrap_or(dir);
    c.save(&out)?;
    println!("\nwrote {}", out.join(groupjoin::ranker::confidence::CALIBRATION_FILE).display());
    Ok(ExitCode::SUCCESS)
}
