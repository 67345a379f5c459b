//! `groupjoin eval grounding`: the ranker on held-out simulated grounding scenes, next to
//! the two heuristics, per cue, and with hand-written free-form instructions.

use std::collections::HashMap;
use std::path::Path;
use std::process::ExitCode;

use groupjoin::eval::grounding::{
    FreeForm, GroundingTally, freeform_instructions, largest, nearest_matching, shape_of,
};
use groupjoin::geometry::Person;
use groupjoin::ranker::{Ranker, TextFeatures};
use groupjoin::sim::Simulated;
use groupjoin::sim::language::Cue;
use groupjoin::sim::phrasing::NUMBER_WORDS;
use groupjoin::social::Topology;
use groupjoin::text::TextEncoder;
use groupjoin_data::negatives::f1;
use groupjoin_data::ranker::{Labels, Prepared, encode_all, grounding_scenes_with};

fn row(name: &str, t: &GroundingTally) -> String {
    let (p, r, f) = t.prf();
    let topo = t.topology_accuracy().map_or("-".to_owned(), |a| format!("{:.1} %", 100.0 * a));
    format!("| {name} | {} | {p:.3} | {r:.3} | {f:.3} | {:.1} % | {topo} |", t.scenes, 100.0 * t.exact_rate())
}

/// Every tally of the evaluation.
#[derive(Default)]
struct Tallies {
    model: GroundingTally,
    no_prior: GroundingTally,
    near: GroundingTally,
    big: GroundingTally,
    spectral_only: GroundingTally,
    templated: GroundingTally,
    free: GroundingTally,
    by_cue: HashMap<&'static str, GroundingTally>,
    by_family: HashMap<&'static str, GroundingTally>,
    free_by_cue: HashMap<&'static str, GroundingTally>,
    ceiling: f64,
    spectral_ceiling: f64,
    absent_without_chains: usize,
    candidates: usize,
    people: usize,
    rank_ms: f64,
}

/// One free-form instruction per scene, among those whose cue holds for its target.
fn free_form_texts(sims: &[Simulated]) -> Vec<(&'static str, String)> {
    let freeform: Vec<FreeForm> = freeform_instructions();
    sims.iter()
        .enumerate()
        .map(|(i, s)| {
            let topo = s.groups[0].topology;
            let fits: Vec<_> = freeform
                .iter()
                .filter(|f| s.cues.iter().any(|c| c.as_str() == f.cue) && f.topology.is_none_or(|t| t == topo))
                .collect();
            let f = fits[(i * 7919) % fits.len()];
            (f.cue, f.text.replace("{landmark}", s.groups[0].kind.label))
        })
        .collect()
}

impl Tallies {
    /// Adds one scene: the ranker on the spectral set alone and on the pipeline's
    /// candidates (spectral + single-linkage), the heuristics, and the free-form text.
    fn add(
        &mut self,
        ranker: &Ranker,
        s: &Simulated,
        spectral: &Prepared,
        text: &TextFeatures,
        free: (&'static str, &str, &TextFeatures),
    ) -> anyhow::Result<()> {
        let truth = s.scene.truth.as_ref().expect("simulated scenes have truth");
        let prep = spectral.linked()?;
        let sr = spectral.rank(ranker.model(), text)?;
        let sc = &spectral.candidates;
        self.spectral_only.add(&sc[sr.best], &truth.group, sc, Some((sr.topology, truth.topology)));
        let best_f1 = |c: &[Vec<u32>]| c.iter().map(|h| f64::from(f1(h, &truth.group))).fold(0.0, f64::max);
        self.ceiling += best_f1(&prep.candidates);
        let linkage = groupjoin::partition::with_single_linkage(sc.clone(), &prep.people);
        self.absent_without_chains += usize::from(best_f1(&linkage) < 1.0);
        self.spectral_ceiling += best_f1(sc);
        let t0 = std::time::Instant::now();
        let ranking = prep.rank_instruction(ranker.model(), &s.scene.instruction, text)?;
        self.rank_ms += t0.elapsed().as_secs_f64() * 1e3;
        let plain = prep.rank(ranker.model(), text)?;
        self.no_prior.add(
            &prep.candidates[plain.best],
            &truth.group,
            &prep.candidates,
            Some((plain.topology, truth.topology)),
        );
        let (c, picked) = (&prep.candidates, &prep.candidates[ranking.best]);
        self.candidates += c.len();
        self.people += prep.people.len();
        let topo = Some((ranking.topology, truth.topology));
        self.model.add(picked, &truth.group, c, topo);
        self.templated.add(picked, &truth.group, c, topo);
        self.by_cue.entry(s.cue.as_str()).or_default().add(picked, &truth.group, c, topo);
        self.by_family.entry(s.family.as_str()).or_default().add(picked, &truth.group, c, topo);
        let topo_of = |k: usize| {
            let m: Vec<Person> = prep.people.iter().filter(|p| c[k].contains(&p.id)).copied().collect();
            shape_of(&m).map(|t| (t, truth.topology))
        };
        let pick = |k: Option<usize>| k.map_or(Vec::new(), |k| c[k].clone());
        let n = nearest_matching(&s.scene.robot.pose(), &prep.people, c, &s.scene.instruction);
        self.near.add(&pick(n), &truth.group, c, n.and_then(topo_of));
        let b = largest(c);
        self.big.add(&pick(b), &truth.group, c, b.and_then(topo_of));
        let fr = prep.rank_instruction(ranker.model(), free.1, free.2)?;
        let ftopo = Some((fr.topology, truth.topology));
        self.free.add(&c[fr.best], &truth.group, c, ftopo);
        self.free_by_cue.entry(free.0).or_default().add(&c[fr.best], &truth.group, c, ftopo);
        Ok(())
    }

    fn print(&self, count: usize, seed: u64) {
        let header = "| method | scenes | precision | recall | F1 | exact | topology |\n|---|---|---|---|---|---|---|";
        let n = count.max(1) as f64;
        println!(
            "Grounding on {count} held-out simulated scenes (seed {seed}), the pipeline's candidates (spectral + single-linkage + attending cores + queue chains):\n"
        );
        println!("{header}");
        println!("{}", row("GeoEncoder ranker", &self.model));
        println!("{}", row("GeoEncoder ranker without the count prior", &self.no_prior));
        println!("{}", row("nearest group matching the topology word", &self.near));
        println!("{}", row("largest hypothesis", &self.big));
        println!("| paper (SigLIP2 + GeoEncoder, real images) | - | - | - | 0.8125 | - | - |");
        println!("{}", row("GeoEncoder ranker, the paper's spectral candidates only", &self.spectral_only));
        println!(
            "\ntrue group absent from the candidates: {:.1} % of scenes ({} of {}); from the spectral candidates alone: {:.1} %",
            100.0 * self.model.absent_rate(),
            self.model.absent,
            self.model.scenes,
            100.0 * self.spectral_only.absent_rate(),
        );
        println!(
            "without the queue chains (spectral + single-linkage): {:.1} %; candidates per scene {:.1} (people {:.1})",
            100.0 * self.absent_without_chains as f64 / n,
            self.candidates as f64 / n,
            self.people as f64 / n,
        );
        println!(
            "best candidate F1 (a perfect ranker): {:.3}, spectral alone {:.3}; ranking {:.2} ms per scene mean",
            self.ceiling / n,
            self.spectral_ceiling / n,
            self.rank_ms / n
        );
        println!("\nBy the cue the templated instruction uses:\n\n{header}");
        print_by_cue(&self.by_cue, "");
        println!("\nBy the target's formation family (true group absent from the candidates in brackets):\n\n{header}");
        let mut families: Vec<_> = self.by_family.iter().collect();
        families.sort_by_key(|(f, _)| **f);
        for (f, t) in families {
            println!("{}", row(&format!("{f} ({:.1} % absent)", 100.0 * t.absent_rate()), t));
        }
        println!(
            "\nFree-form (50 hand-written instructions, one per scene by cue) against templated, same scenes:\n\n{header}"
        );
        println!("{}", row("templated", &self.templated));
        println!("{}", row("free-form", &self.free));
        print_by_cue(&self.free_by_cue, "free-form, ");
        println!("\nF1 gap templated - free-form: {:.3}", self.templated.prf().2 - self.free.prf().2);
    }
}

fn print_by_cue(by_cue: &HashMap<&'static str, GroundingTally>, prefix: &str) {
    let mut cues: Vec<_> = by_cue.iter().collect();
    cues.sort_by_key(|(c, _)| **c);
    for (c, t) in cues {
        println!("{}", row(&format!("{prefix}{c}"), t));
    }
}

/// The turn `--robot-turn` names: radians from facing the target, or `None` to keep the
/// simulated view.
pub(crate) fn robot_turn(name: &str) -> anyhow::Result<Option<f64>> {
    Ok(match name {
        "none" => None,
        "front" => Some(0.0),
        "side" => Some(std::f64::consts::FRAC_PI_2),
        "behind" => Some(std::f64::consts::PI),
        other => anyhow::bail!("unknown --robot-turn {other:?}: expected none, front, side or behind"),
    })
}

/// Keeps the scenes whose target is the only group of its size and gives each an
/// instruction that names the target by its size alone ("Join the line of six.").
fn count_instructions(sims: Vec<Simulated>) -> Vec<Simulated> {
    let mut out: Vec<Simulated> = sims
        .into_iter()
        .filter(|s| {
            let n = s.groups[0].members.len();
            n < NUMBER_WORDS.len() && s.groups[1..].iter().all(|g| g.members.len() != n)
        })
        .collect();
    for (i, s) in out.iter_mut().enumerate() {
        let n = NUMBER_WORDS[s.groups[0].members.len()];
        let options: [String; 3] = match s.groups[0].topology {
            Topology::Queue => [
                format!("Join the line of {n}."),
                format!("Join the {n} people in line."),
                format!("Stand at the end of the {n}-person queue."),
            ],
            Topology::Conversation => [
                format!("Join the {n} people chatting."),
                format!("Join the group of {n} talking."),
                format!("Go and join the {n} friends."),
            ],
            Topology::Audience => [
                format!("Join the {n} people watching."),
                format!("Stand with the crowd of {n}."),
                format!("Join the {n} spectators."),
            ],
        };
        // The by-cue rows keep the simulated cue: which other cues would also have held.
        s.scene.instruction = options[i % 3].clone();
    }
    out
}

/// Turns the robot of every scene whose cue is not relative to its heading so that the
/// target's centroid lies at `turn` from its heading (0: ahead, pi: behind).
pub(crate) fn turn_robots(sims: &mut [Simulated], turn: f64) {
    for s in sims.iter_mut().filter(|s| !matches!(s.cue, Cue::Left | Cue::Right)) {
        let members = &s.groups[0].members;
        let pts: Vec<_> =
            s.scene.people.iter().filter(|p| members.contains(&p.id)).filter_map(|p| p.position()).collect();
        let c = groupjoin::social::group::centroid(&pts);
        let r = &mut s.scene.robot;
        let bearing = (c.y - r.y).atan2(c.x - r.x);
        r.yaw = groupjoin::geometry::math::normalize_angle(bearing - turn);
    }
}

/// Adds `count` bystanders to every scene ([`add_bystanders`]; seeded).
pub(crate) fn add_crowd(sims: &mut [Simulated], (count, radius): (usize, f64), seed: u64) {
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ 0xC20D);
    for s in sims.iter_mut() {
        add_bystanders(s, (count, radius), &mut rng);
    }
}

/// Refuses a `--crowd-radius` that is not a positive number of metres.
pub(crate) fn check_crowd_radius(radius: f64) -> anyhow::Result<()> {
    anyhow::ensure!(radius.is_finite() && radius > 0.0, "--crowd-radius {radius}: a positive number of metres");
    Ok(())
}

/// Adds `count` bystanders facing anywhere to a scene, within `radius` metres of its robot
/// ([`groupjoin::sim::crowd::scatter`]), with new ids; they belong to no group.
pub(crate) fn add_bystanders<R: rand::Rng + ?Sized>(s: &mut Simulated, (count, radius): (usize, f64), rng: &mut R) {
    let robot = groupjoin::geometry::math::Point2::new(s.scene.robot.x, s.scene.robot.y);
    let mut placed: Vec<_> = s.scene.people.iter().filter_map(|p| p.position()).collect();
    let first = s.scene.people.iter().map(|p| p.id).max().map_or(0, |m| m + 1);
    let crowd = groupjoin::sim::crowd::scatter(rng, (robot, radius), &mut placed, count);
    for (id, (p, yaw)) in (first..).zip(crowd) {
        let (x, y, yaw) = (Some(p.x), Some(p.y), Some(yaw));
        s.scene.people.push(groupjoin::scene::PersonSpec { id, x, y, yaw, bbox: None, path: Vec::new() });
    }
}

/// What `eval grounding` changes about its scenes.
pub(crate) struct Variant<'a> {
    /// Count instructions only.
    pub(crate) counts: bool,
    /// Typing slips at this per-word rate.
    pub(crate) typos: Option<f64>,
    /// Bystanders added to every scene, and the radius they stand within.
    pub(crate) crowd: Option<(usize, f64)>,
    /// The generator.
    pub(crate) generator: &'a crate::generator::GeneratorArgs,
}

pub(crate) fn eval_grounding(
    seed: u64,
    count: usize,
    turn: Option<f64>,
    Variant { counts, typos, crowd, generator }: Variant<'_>,
    ranker_dir: &Path,
    text: &Path,
) -> anyhow::Result<ExitCode> {
    let (encoder, ranker) = models(ranker_dir, text)?;
    let cfg = ranker.model().config().clone();
    let labels = Labels::new(&encoder);
    let params = generator.grounding();
    println!("Scenes: {}.\n", generator.describe());
    let mut sims = grounding_scenes_with(&params, seed, count, "ground_test_")?;
    if counts {
        sims = count_instructions(sims);
        println!(
            "Instructions replaced by count instructions (\"Join the line of six.\"), scenes whose target is the only group of its size.\n"
        );
    }
    if let Some(rate) = typos {
        anyhow::ensure!((0.0..=1.0).contains(&rate), "--typos {rate}: a per-word probability in [0, 1]");
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        for s in &mut sims {
            s.scene.instruction = groupjoin::sim::phrasing::with_typos(&mut rng, &s.scene.instruction, rate);
        }
        let example = sims.first().map_or("", |s| s.scene.instruction.as_str());
        println!("Every instruction given typing slips (per-word rate {rate}), e.g. {example:?}.\n");
    }
    if let Some(turn) = turn {
        turn_robots(&mut sims, turn);
    }
    if let Some(crowd) = crowd {
        check_crowd_radius(crowd.1)?;
        add_crowd(&mut sims, crowd, seed);
        let mean = sims.iter().map(|s| s.scene.people.len()).sum::<usize>() as f64 / sims.len().max(1) as f64;
        println!(
            "{} bystanders added within {} m of the robot (facing anywhere): {mean:.1} people per scene.\n",
            crowd.0, crowd.1
        );
    }
    let texts = encode_all(&encoder, &sims.iter().map(|s| s.scene.instruction.clone()).collect::<Vec<_>>())?;
    let free_texts = free_form_texts(&sims);
    let free_encoded = encode_all(&encoder, &free_texts.iter().map(|(_, t)| t.clone()).collect::<Vec<_>>())?;
    let mut tallies = Tallies::default();
    let bar = groupjoin_nn::train::progress_bar(sims.len() as u64, "scenes");
    for (i, s) in sims.iter().enumerate() {
        let spectral = Prepared::new(s, &labels, &cfg)?;
        tallies.add(&ranker, s, &spectral, &texts[i], (free_texts[i].0, &free_texts[i].1, &free_encoded[i]))?;
        bar.inc(1);
        bar.set_message(format!(
            "| F1 {:.3}, exact {:.1} %",
            tallies.model.prf().2,
            100.0 * tallies.model.exact_rate()
        ));
    }
    bar.finish_and_clear();
    tallies.print(sims.len(), seed);
    Ok(ExitCode::SUCCESS)
}

/// Which real F-formation recordings to ground in.
#[derive(clap::Args, Debug)]
pub(crate) struct RecordedArgs {
    /// Directory holding the four F-formation JSON files (coffeebreak.json,
    /// cocktailparty.json, gdet.json, synth.json).
    #[arg(long)]
    pub(crate) recorded: Option<std::path::PathBuf>,
    /// Only these datasets, by name (CoffeeBreak, CocktailParty, GDet, Synth; comma
    /// separated) [default: all four].
    #[arg(long, value_delimiter = ',')]
    pub(crate) datasets: Vec<String>,
}

impl RecordedArgs {
    /// The chosen datasets, in the files' order.
    pub(crate) fn load(&self) -> anyhow::Result<Vec<groupjoin::eval::fformation::Dataset>> {
        let dir = self.recorded.as_ref().ok_or_else(|| anyhow::anyhow!("--recorded DIR is needed"))?;
        let all = groupjoin::eval::fformation::Dataset::load_dir(dir)?;
        for name in &self.datasets {
            anyhow::ensure!(
                all.iter().any(|d| d.name.eq_ignore_ascii_case(name)),
                "--datasets {name:?}: not one of {:?}",
                all.iter().map(|d| d.name.as_str()).collect::<Vec<_>>()
            );
        }
        let keep = |d: &groupjoin::eval::fformation::Dataset| {
            self.datasets.is_empty() || self.datasets.iter().any(|n| d.name.eq_ignore_ascii_case(n))
        };
        Ok(all.into_iter().filter(keep).collect())
    }
}

/// The text encoder and the ranker of the evaluation.
fn models(ranker_dir: &Path, text: &Path) -> anyhow::Result<(TextEncoder, Ranker)> {
    Ok((TextEncoder::from_dir(text)?, Ranker::from_dir(ranker_dir)?))
}

/// The tallies of `eval recorded-grounding`.
#[derive(Default)]
struct RecordedTallies {
    all: GroundingTally,
    near: GroundingTally,
    by_cue: HashMap<&'static str, GroundingTally>,
    by_size: std::collections::BTreeMap<usize, GroundingTally>,
}

impl RecordedTallies {
    /// Ranks one dataset's scenes; returns its own tallies (the ranker's and the
    /// nearest-group heuristic's) and adds them to the totals.
    fn dataset(
        &mut self,
        scenes: &[Simulated],
        (encoder, ranker): (&TextEncoder, &Ranker),
    ) -> anyhow::Result<(GroundingTally, GroundingTally)> {
        let cfg = ranker.model().config().clone();
        let labels = Labels::new(encoder);
        let texts = encode_all(encoder, &scenes.iter().map(|s| s.scene.instruction.clone()).collect::<Vec<_>>())?;
        let (mut tally, mut near) = (GroundingTally::default(), GroundingTally::default());
        for (s, text) in scenes.iter().zip(&texts) {
            let truth = s.scene.truth.as_ref().expect("recorded scenes have truth");
            let prep = Prepared::from_scene(&s.scene, &labels, &cfg)?.linked()?;
            let c = &prep.candidates;
            let ranking = prep.rank_instruction(ranker.model(), &s.scene.instruction, text)?;
            let topo = Some((ranking.topology, truth.topology));
            for t in [
                &mut tally,
                &mut self.all,
                self.by_cue.entry(s.cue.as_str()).or_default(),
                self.by_size.entry(truth.group.len()).or_default(),
            ] {
                t.add(&c[ranking.best], &truth.group, c, topo);
            }
            let n = nearest_matching(&s.scene.robot.pose(), &prep.people, c, &s.scene.instruction);
            let picked = n.map_or(Vec::new(), |k| c[k].clone());
            near.add(&picked, &truth.group, c, None);
            self.near.add(&picked, &truth.group, c, None);
        }
        Ok((tally, near))
    }
}

/// `eval recorded-grounding`: the ranker on grounding scenes built from the real
/// F-formation recordings ([`groupjoin::eval::fformation::grounding_scenes`]), per
/// dataset, per cue and per target size, next to the nearest-group heuristic.
pub(crate) fn eval_recorded(
    recorded: &RecordedArgs,
    seed: u64,
    ranker_dir: &Path,
    text: &Path,
) -> anyhow::Result<ExitCode> {
    let (encoder, ranker) = models(ranker_dir, text)?;
    let header = "| scenes | count | precision | recall | F1 | exact | topology |\n|---|---|---|---|---|---|---|";
    let mut tallies = RecordedTallies::default();
    println!("Grounding on recorded F-formation frames (robot placement and phrasing seeded by {seed}):\n\n{header}");
    for dataset in recorded.load()? {
        let scenes = groupjoin::eval::fformation::grounding_scenes(&dataset, seed);
        let (tally, near) = tallies.dataset(&scenes, (&encoder, &ranker))?;
        println!("{}", row(&format!("{}, GeoEncoder ranker", dataset.name), &tally));
        println!("{}", row(&format!("{}, nearest group matching the topology word", dataset.name), &near));
        println!("true group absent from the candidates: {:.1} %", 100.0 * tally.absent_rate());
    }
    println!("{}", row("all, GeoEncoder ranker", &tallies.all));
    println!("{}", row("all, nearest group matching the topology word", &tallies.near));
    println!(
        "\ntrue group absent from the candidates: {:.1} % of {} scenes\n\nBy cue:\n\n{header}",
        100.0 * tallies.all.absent_rate(),
        tallies.all.scenes
    );
    print_by_cue(&tallies.by_cue, "");
    println!("\nBy the target's size:\n\n{header}");
    for (size, t) in &tallies.by_size {
        println!("{}", row(&format!("{size} people"), t));
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crowd_adds_spaced_bystanders_with_new_ids_around_the_robot() {
        let params = groupjoin::sim::SimParams::grounding();
        let mut sims = grounding_scenes_with(&params, 3, 4, "crowd_test_").unwrap();
        let before: Vec<usize> = sims.iter().map(|s| s.scene.people.len()).collect();
        add_crowd(&mut sims, (30, 12.0), 3);
        for (s, n) in sims.iter().zip(before) {
            assert_eq!(s.scene.people.len(), n + 30);
            let mut ids: Vec<_> = s.scene.people.iter().map(|p| p.id).collect();
            ids.sort_unstable();
            ids.dedup();
            assert_eq!(ids.len(), n + 30, "ids stay unique");
            let robot = groupjoin::geometry::math::Point2::new(s.scene.robot.x, s.scene.robot.y);
            let all: Vec<_> = s.scene.people.iter().filter_map(|p| p.position()).collect();
            for (i, p) in all.iter().enumerate().skip(n) {
                assert!((p - robot).norm() <= 12.0);
                assert!(all.iter().enumerate().all(|(j, q)| j == i || (p - q).norm() >= 0.6), "spaced");
            }
        }
    }
}
