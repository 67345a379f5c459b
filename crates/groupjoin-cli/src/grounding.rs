//! `groupjoin train ranker` and `groupjoin eval grounding`: ranker training data from
//! simulated multi-group scenes, and the grounding figures next to the two heuristics.

use std::collections::HashMap;
use std::path::Path;

use groupjoin::eval::grounding::{GroundingTally, freeform_instructions, largest, nearest_matching};
use groupjoin::geometry::{Person, Pose2};
use groupjoin::partition::hypotheses;
use groupjoin::ranker::features::scene_features;
use groupjoin::ranker::negatives::{f1, negatives};
use groupjoin::ranker::train::{Sample, TrainOptions};
use groupjoin::ranker::{Config, LandmarkInput, Ranker, SceneFeatures, SceneInput, TextFeatures};
use groupjoin::scene::{Scene, Topology};
use groupjoin::sim::language::Cue;
use groupjoin::sim::{SimParams, Simulated, detailed_at};
use groupjoin::text::TextEncoder;
use rand::SeedableRng;
use rand::seq::IndexedRandom;
use rand_chacha::ChaCha8Rng;

/// The people of a scene with positions (top-down scenes).
pub(crate) fn people_of(scene: &Scene) -> anyhow::Result<Vec<Person>> {
    scene
        .people
        .iter()
        .map(|p| {
            let pos = p.position().ok_or_else(|| anyhow::anyhow!("{}: people id {}: no position", scene.name, p.id))?;
            Ok(Person::new(p.id, pos, p.yaw))
        })
        .collect()
}

/// Label embeddings, computed once per label.
pub(crate) struct Labels<'a> {
    encoder: &'a TextEncoder,
    cache: HashMap<String, Vec<f32>>,
}

impl<'a> Labels<'a> {
    pub(crate) fn new(encoder: &'a TextEncoder) -> Self {
        Self { encoder, cache: HashMap::new() }
    }

    pub(crate) fn landmarks(&mut self, scene: &Scene) -> anyhow::Result<Vec<LandmarkInput>> {
        scene
            .landmarks
            .iter()
            .map(|l| {
                if !self.cache.contains_key(&l.label) {
                    self.cache.insert(l.label.clone(), self.encoder.embed(&l.label)?);
                }
                Ok(LandmarkInput {
                    label_embedding: self.cache[&l.label].clone(),
                    outline: l.polygon.iter().map(|p| groupjoin::geometry::math::Point2::new(p[0], p[1])).collect(),
                })
            })
            .collect()
    }
}

fn robot_of(scene: &Scene) -> Pose2 {
    Pose2::new(scene.robot.x, scene.robot.y, scene.robot.yaw)
}

/// The spectral candidates (the generator only yields groups of two or more).
pub(crate) fn candidates(people: &[Person]) -> anyhow::Result<Vec<Vec<u32>>> {
    Ok(hypotheses(people)?.as_slice().to_vec())
}

fn encode_all(encoder: &TextEncoder, texts: &[String]) -> anyhow::Result<Vec<TextFeatures>> {
    let mut out = Vec::with_capacity(texts.len());
    for chunk in texts.chunks(64) {
        let refs: Vec<&str> = chunk.iter().map(String::as_str).collect();
        for e in encoder.encode_batch(&refs)? {
            out.push(TextFeatures::from_encoding(&e)?);
        }
    }
    Ok(out)
}

/// The simulated grounding scenes `0..count` of a seed.
pub(crate) fn grounding_scenes(seed: u64, count: usize, prefix: &str) -> anyhow::Result<Vec<Simulated>> {
    let params = SimParams::grounding();
    (0..count).map(|i| Ok(detailed_at(seed, i, prefix, &params)?)).collect()
}

fn topology_index(t: Topology) -> u32 {
    Topology::ALL.iter().position(|x| *x == t).unwrap_or(0) as u32
}

/// Training samples: the true group first, then up to 8 spectral candidates and 6
/// perturbed negatives; the mismatched text describes a distractor group.
fn samples(
    sims: &[Simulated],
    encoder: &TextEncoder,
    labels: &mut Labels<'_>,
    cfg: &Config,
    seed: u64,
) -> anyhow::Result<Vec<Sample>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut texts = Vec::with_capacity(2 * sims.len());
    for s in sims {
        texts.push(s.scene.instruction.clone());
        let target = &s.groups[0];
        let mismatched = match s.groups[1..].choose(&mut rng) {
            Some(other) => groupjoin::sim::language::instruction(&mut rng, other.topology, other.kind),
            // No other group: another kind of group at another landmark.
            None => {
                let others: Vec<Topology> = Topology::ALL.into_iter().filter(|t| *t != target.topology).collect();
                let t = *others.choose(&mut rng).expect("three topologies");
                let kind = groupjoin::sim::language::landmarks(t).choose(&mut rng).expect("landmarks");
                groupjoin::sim::language::instruction(&mut rng, t, kind)
            }
        };
        texts.push(mismatched);
    }
    let encoded = encode_all(encoder, &texts)?;
    let mut out = Vec::with_capacity(sims.len());
    for (k, s) in sims.iter().enumerate() {
        let truth = &s.scene.truth.as_ref().expect("simulated scenes have truth").group;
        let people = people_of(&s.scene)?;
        let landmarks = labels.landmarks(&s.scene)?;
        let input = SceneInput { robot: robot_of(&s.scene), people: &people, landmarks: &landmarks };
        let features = scene_features(&input, cfg.scale, cfg.text_dim)?;
        let mut hyps: Vec<Vec<u32>> = vec![truth.clone()];
        let mut spectral = candidates(&people)?;
        spectral.retain(|h| f1(h, truth) < 1.0);
        let mut spectral: Vec<Vec<u32>> = spectral.sample(&mut rng, 8).cloned().collect();
        hyps.append(&mut spectral);
        let pos: HashMap<u32, _> = people.iter().map(|p| (p.id, p.position)).collect();
        let ids: Vec<u32> = people.iter().map(|p| p.id).collect();
        for n in negatives(&mut rng, truth, &ids, |a, b| (pos[&a] - pos[&b]).norm(), 6, 0.05) {
            let mut sorted = n.clone();
            sorted.sort_unstable();
            if !hyps.iter().any(|h| {
                let mut x = h.clone();
                x.sort_unstable();
                x == sorted
            }) {
                hyps.push(n);
            }
        }
        let f1s: Vec<f32> = hyps.iter().map(|h| f1(h, truth)).collect();
        let members = hyps.iter().map(|h| features.member_indices(h)).collect::<Result<Vec<_>, _>>()?;
        out.push(Sample {
            scene: features,
            text: encoded[2 * k].clone(),
            mismatched: encoded[2 * k + 1].clone(),
            hypotheses: members,
            f1: f1s,
            topology: topology_index(s.groups[0].topology),
        });
    }
    Ok(out)
}

/// A scene ready for ranking: features, candidates as ids and as token indices.
struct Prepared {
    features: SceneFeatures,
    people: Vec<Person>,
    candidates: Vec<Vec<u32>>,
    members: Vec<Vec<usize>>,
}

fn prepare(sim: &Simulated, labels: &mut Labels<'_>, cfg: &Config) -> anyhow::Result<Prepared> {
    let people = people_of(&sim.scene)?;
    let landmarks = labels.landmarks(&sim.scene)?;
    let input = SceneInput { robot: robot_of(&sim.scene), people: &people, landmarks: &landmarks };
    let features = scene_features(&input, cfg.scale, cfg.text_dim)?;
    let candidates = candidates(&people)?;
    Prepared::new(features, people, candidates)
}

impl Prepared {
    fn new(features: SceneFeatures, people: Vec<Person>, candidates: Vec<Vec<u32>>) -> anyhow::Result<Self> {
        let members = candidates.iter().map(|h| features.member_indices(h)).collect::<Result<Vec<_>, _>>()?;
        Ok(Self { features, people, candidates, members })
    }

    /// The same scene with the single-linkage merges added to the candidates, as the
    /// pipeline ranks them.
    fn linked(&self) -> anyhow::Result<Self> {
        let candidates = groupjoin::partition::with_single_linkage(self.candidates.clone(), &self.people);
        Self::new(self.features.clone(), self.people.clone(), candidates)
    }
}

#[allow(clippy::too_many_arguments, reason = "one flag each, straight from the command line")]
pub(crate) fn train_ranker(
    count: usize,
    seed: u64,
    goal_scenes: usize,
    val_seed: u64,
    val_count: usize,
    epochs: usize,
    batch: usize,
    lr: f64,
    train_seed: u64,
    run: &Path,
    out: &Path,
    text: &Path,
) -> anyhow::Result<std::process::ExitCode> {
    let t0 = std::time::Instant::now();
    let encoder = TextEncoder::from_dir(text)?;
    let cfg = Config::default();
    let mut labels = Labels::new(&encoder);
    let mut sims = grounding_scenes(seed, count, "ground_")?;
    // Also the goal decoder's training scenes (robot facing the target, landmark
    // instructions, often no other group), so that the ranker knows that setting too.
    let params = SimParams::default();
    for i in 0..goal_scenes {
        sims.push(detailed_at(1, i, "sim_", &params)?);
    }
    let train = samples(&sims, &encoder, &mut labels, &cfg, train_seed)?;
    let rows: usize = train.iter().map(|s| s.hypotheses.len()).sum();
    eprintln!("built {} samples ({rows} hypotheses) in {:.1} s", train.len(), t0.elapsed().as_secs_f64());
    let val = grounding_scenes(val_seed, val_count, "ground_val_")?;
    let val_texts = encode_all(&encoder, &val.iter().map(|s| s.scene.instruction.clone()).collect::<Vec<_>>())?;
    let val_prep = val.iter().map(|s| prepare(s, &mut labels, &cfg)).collect::<anyhow::Result<Vec<_>>>()?;
    let mut varmap = groupjoin::ranker::candle_nn::VarMap::new();
    let opts = TrainOptions { epochs, batch_size: batch, learning_rate: lr, seed: train_seed, run_dir: run.to_owned() };
    let history = groupjoin::ranker::train::train(&cfg, &mut varmap, &train, &opts, |model, _| {
        let mut tally = GroundingTally::default();
        for ((sim, prep), text) in val.iter().zip(&val_prep).zip(&val_texts) {
            let ranking = rank_with(model, prep, text)?;
            let truth = &sim.scene.truth.as_ref().expect("truth").group;
            tally.add(&prep.candidates[ranking.best], truth, &prep.candidates, None);
        }
        Ok(tally.prf().2)
    })?;
    std::fs::create_dir_all(out)?;
    varmap.save(out.join("model.safetensors"))?;
    std::fs::write(out.join("config.json"), serde_json::to_string_pretty(&cfg)? + "\n")?;
    Ranker::from_dir(out)?;
    eprintln!(
        "trained {} epochs in {:.1} min; last loss {:.4}, validation F1 {:.4}; wrote {}",
        history.len(),
        t0.elapsed().as_secs_f64() / 60.0,
        history.last().map_or(f64::NAN, |h| h.0),
        history.last().map_or(f64::NAN, |h| h.1),
        out.display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}

fn rank_with(
    model: &groupjoin::ranker::GeoEncoder,
    prep: &Prepared,
    text: &TextFeatures,
) -> groupjoin::ranker::Result<groupjoin::ranker::Ranking> {
    // The training loop lends its model; rank through the same code path as the shipped one.
    groupjoin::ranker::rank_features_with(model, &prep.features, text, &prep.members)
}

fn cue_name(cue: Cue) -> &'static str {
    match cue {
        Cue::Landmark => "landmark",
        Cue::Topology => "topology",
        Cue::Left => "left",
        Cue::Right => "right",
        Cue::Nearest => "nearest",
        Cue::Farthest => "farthest",
        Cue::Largest => "largest",
        Cue::Smallest => "smallest",
    }
}

fn row(name: &str, t: &GroundingTally) -> String {
    let (p, r, f) = t.prf();
    let topo = t.topology_accuracy().map_or("-".to_owned(), |a| format!("{:.1} %", 100.0 * a));
    format!("| {name} | {} | {p:.3} | {r:.3} | {f:.3} | {:.1} % | {topo} |", t.scenes, 100.0 * t.exact_rate())
}

pub(crate) fn eval_grounding(
    seed: u64,
    count: usize,
    ranker_dir: &Path,
    text: &Path,
) -> anyhow::Result<std::process::ExitCode> {
    let encoder = TextEncoder::from_dir(text)?;
    let ranker = Ranker::from_dir(ranker_dir)?;
    let cfg = ranker.model().config().clone();
    let mut labels = Labels::new(&encoder);
    let sims = grounding_scenes(seed, count, "ground_test_")?;
    let texts = encode_all(&encoder, &sims.iter().map(|s| s.scene.instruction.clone()).collect::<Vec<_>>())?;
    // One free-form instruction per scene, among those whose cue holds for its target.
    let freeform = freeform_instructions();
    let mut free_texts = Vec::new();
    for (i, s) in sims.iter().enumerate() {
        let topo = s.groups[0].topology;
        let fits: Vec<_> = freeform
            .iter()
            .filter(|f| s.cues.iter().any(|c| cue_name(*c) == f.cue) && f.topology.is_none_or(|t| t == topo))
            .collect();
        let f = fits[(i * 7919) % fits.len()];
        free_texts.push((f.cue, f.text.replace("{landmark}", s.groups[0].kind.label)));
    }
    let free_encoded = encode_all(&encoder, &free_texts.iter().map(|(_, t)| t.clone()).collect::<Vec<_>>())?;
    let (mut model, mut near, mut big) =
        (GroundingTally::default(), GroundingTally::default(), GroundingTally::default());
    let (mut templ_same, mut free) = (GroundingTally::default(), GroundingTally::default());
    let mut by_cue: HashMap<&'static str, GroundingTally> = HashMap::new();
    let mut free_by_cue: HashMap<&'static str, GroundingTally> = HashMap::new();
    let mut total_ms = 0.0;
    // The main figures use the pipeline's candidates (spectral + single-linkage); the
    // paper's spectral set alone is reported beside them.
    let mut spectral_only = GroundingTally::default();
    let (mut ceiling, mut spectral_ceiling) = (0.0, 0.0);
    for (i, s) in sims.iter().enumerate() {
        let truth = s.scene.truth.as_ref().expect("truth");
        let spectral = prepare(s, &mut labels, &cfg)?;
        let prep = spectral.linked()?;
        let sr = ranker.rank_features(&spectral.features, &texts[i], &spectral.members)?;
        spectral_only.add(
            &spectral.candidates[sr.best],
            &truth.group,
            &spectral.candidates,
            Some((sr.topology, truth.topology)),
        );
        ceiling += prep.candidates.iter().map(|h| f64::from(f1(h, &truth.group))).fold(0.0, f64::max);
        spectral_ceiling += spectral.candidates.iter().map(|h| f64::from(f1(h, &truth.group))).fold(0.0, f64::max);
        let t0 = std::time::Instant::now();
        let ranking = ranker.rank_features(&prep.features, &texts[i], &prep.members)?;
        total_ms += t0.elapsed().as_secs_f64() * 1e3;
        let picked = &prep.candidates[ranking.best];
        let topo = Some((ranking.topology, truth.topology));
        model.add(picked, &truth.group, &prep.candidates, topo);
        by_cue.entry(cue_name(s.cue)).or_default().add(picked, &truth.group, &prep.candidates, topo);
        let robot = robot_of(&s.scene);
        let n = nearest_matching(&robot, &prep.people, &prep.candidates, &s.scene.instruction);
        let topo_of = |h: &Vec<u32>| {
            let m: Vec<Person> = prep.people.iter().filter(|p| h.contains(&p.id)).copied().collect();
            groupjoin::eval::grounding::shape_of(&m).map(|t| (t, truth.topology))
        };
        let pick = |k: Option<usize>| k.map_or(Vec::new(), |k| prep.candidates[k].clone());
        near.add(&pick(n), &truth.group, &prep.candidates, n.and_then(|k| topo_of(&prep.candidates[k])));
        let b = largest(&prep.candidates);
        big.add(&pick(b), &truth.group, &prep.candidates, b.and_then(|k| topo_of(&prep.candidates[k])));
        // Free-form: the same scene and candidates, the hand-written text.
        let (cue, _) = free_texts[i];
        let fr = ranker.rank_features(&prep.features, &free_encoded[i], &prep.members)?;
        let ftopo = Some((fr.topology, truth.topology));
        free.add(&prep.candidates[fr.best], &truth.group, &prep.candidates, ftopo);
        free_by_cue.entry(cue).or_default().add(&prep.candidates[fr.best], &truth.group, &prep.candidates, ftopo);
        templ_same.add(picked, &truth.group, &prep.candidates, topo);
    }
    let header = "| method | scenes | precision | recall | F1 | exact | topology |\n|---|---|---|---|---|---|---|";
    println!(
        "Grounding on {count} held-out simulated scenes (seed {seed}), the pipeline's candidates (spectral + single-linkage):\n"
    );
    println!("{header}");
    println!("{}", row("GeoEncoder ranker", &model));
    println!("{}", row("nearest group matching the topology word", &near));
    println!("{}", row("largest hypothesis", &big));
    println!("| paper (SigLIP2 + GeoEncoder, real images) | - | - | - | 0.8125 | - | - |");
    println!("{}", row("GeoEncoder ranker, the paper's spectral candidates only", &spectral_only));
    println!(
        "\ntrue group absent from the candidates: {:.1} % of scenes ({} of {}); from the spectral candidates alone: {:.1} %",
        100.0 * model.absent_rate(),
        model.absent,
        model.scenes,
        100.0 * spectral_only.absent_rate(),
    );
    println!(
        "best candidate F1 (a perfect ranker): {:.3}, spectral alone {:.3}; ranking {:.2} ms per scene mean",
        ceiling / count.max(1) as f64,
        spectral_ceiling / count.max(1) as f64,
        total_ms / count.max(1) as f64
    );
    println!("\nBy the cue the templated instruction uses:\n\n{header}");
    let mut cues: Vec<_> = by_cue.into_iter().collect();
    cues.sort_by_key(|(c, _)| *c);
    for (c, t) in &cues {
        println!("{}", row(c, t));
    }
    println!(
        "\nFree-form (50 hand-written instructions, one per scene by cue) against templated, same scenes:\n\n{header}"
    );
    println!("{}", row("templated", &templ_same));
    println!("{}", row("free-form", &free));
    let mut cues: Vec<_> = free_by_cue.into_iter().collect();
    cues.sort_by_key(|(c, _)| *c);
    for (c, t) in &cues {
        println!("{}", row(&format!("free-form, {c}"), t));
    }
    println!("\nF1 gap templated - free-form: {:.3}", templ_same.prf().2 - free.prf().2);
    Ok(std::process::ExitCode::SUCCESS)
}
