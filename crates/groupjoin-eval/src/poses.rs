//! Scoring joining poses over a set of scenes: validity rates in the Table II layout
//! and, where the truth records where a person really joined (`truth.joiner`), human
//! agreement (`metrics.md`: distance from the predicted pose to the real joiner, median
//! and share within 0.5 m).

use std::collections::HashMap;

use groupjoin_geometry::Pose2;
use groupjoin_scene::{JoinResult, Scene};

use crate::baselines::{OracleInput, Regression, handcrafted};
use crate::error::Result;
use crate::table::{SceneOutcome, ValidityRow, validity_rows};
use crate::validity::{Judge, Rule};

/// Distances from predicted poses to where real people joined.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Agreement {
    /// Scenes with a joiner and a prediction.
    pub scenes: usize,
    /// Median distance, metres.
    pub median: f64,
    /// Share of scenes within 0.5 m.
    pub within_half_metre: f64,
    /// Median of the smallest distance over the first three poses (the top 3 modes).
    pub median_best_of_3: f64,
}

/// A scored method.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseReport {
    /// Validity rows per topology and overall.
    pub rows: Vec<ValidityRow>,
    /// Agreement with the recorded joiners (first pose of each scene).
    pub agreement: Agreement,
    /// How often each rule was broken by the first pose of a scene, most often first.
    pub broken: Vec<(Rule, usize)>,
}

/// Scores `k` poses per scene given by `poses_of` (fewer than `k` count as invalid).
pub fn score<F>(scenes: &[Scene], k: usize, mut poses_of: F) -> Result<PoseReport>
where
    F: FnMut(&Scene) -> Vec<Pose2>,
{
    let mut outcomes = Vec::with_capacity(scenes.len());
    let mut distances = Vec::new();
    let mut best3 = Vec::new();
    let mut broken: HashMap<Rule, usize> = HashMap::new();
    for scene in scenes {
        let judge = Judge::from_scene(scene)?;
        let poses = poses_of(scene);
        let verdicts: Vec<_> = (0..k).map(|i| poses.get(i).map(|p| judge.judge(p))).collect();
        if let Some(Some(v)) = verdicts.first() {
            for r in &v.broken {
                *broken.entry(*r).or_default() += 1;
            }
        }
        outcomes.push(SceneOutcome { topology: judge.topology(), verdicts });
        if let (Some(j), Some(p)) = (scene.truth.as_ref().and_then(|t| t.joiner), poses.first()) {
            let d = |p: &Pose2| ((p.x - j.x).powi(2) + (p.y - j.y).powi(2)).sqrt();
            distances.push(d(p));
            best3.push(poses.iter().take(3).map(d).fold(f64::INFINITY, f64::min));
        }
    }
    let agreement = if distances.is_empty() {
        Agreement::default()
    } else {
        let n = distances.len();
        let within = distances.iter().filter(|&&d| d <= 0.5).count() as f64 / n as f64;
        Agreement {
            scenes: n,
            median: median(&mut distances),
            within_half_metre: within,
            median_best_of_3: median(&mut best3),
        }
    };
    let mut broken: Vec<(Rule, usize)> = broken.into_iter().collect();
    broken.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| format!("{:?}", a.0).cmp(&format!("{:?}", b.0))));
    Ok(PoseReport { rows: validity_rows(&outcomes, k), agreement, broken })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

/// The oracle-group baselines by name.
#[derive(Debug, Clone)]
pub enum Baseline {
    /// The handcrafted F-formation rule.
    Handcrafted,
    /// The per-size regression.
    Regression(Regression),
    /// Where the held-out real person stood (`truth.joiner`): how strict the rules are.
    RealJoiner,
}

impl Baseline {
    /// The baseline's pose for a scene with truth; `None` when it has none to offer.
    pub fn predict(&self, scene: &Scene) -> Option<Pose2> {
        match self {
            Self::RealJoiner => scene.truth.as_ref()?.joiner.map(|j| Pose2::new(j.x, j.y, j.yaw)),
            Self::Handcrafted => handcrafted(&OracleInput::from_scene(scene).ok()?),
            Self::Regression(r) => r.predict(&OracleInput::from_scene(scene).ok()?),
        }
    }
}

/// Scores a baseline (deterministic: its `k` samples are one pose repeated).
pub fn score_baseline(scenes: &[Scene], k: usize, baseline: &Baseline) -> Result<PoseReport> {
    score(scenes, k, |s| baseline.predict(s).map(|p| vec![p; k]).unwrap_or_default())
}

/// Scores results read from JSON Lines, matched to scenes by name; a scene without a
/// result, or with fewer than `k` poses, counts as invalid where poses are missing.
pub fn score_results(scenes: &[Scene], k: usize, results: &[JoinResult]) -> Result<PoseReport> {
    let by_name: HashMap<&str, &JoinResult> = results.iter().map(|r| (r.scene.as_str(), r)).collect();
    score(scenes, k, |s| {
        by_name
            .get(s.name.as_str())
            .map_or_else(Vec::new, |r| r.poses.iter().map(|p| Pose2::new(p.x, p.y, p.yaw)).collect())
    })
}

/// The trained goal decoder as an oracle-group predictor: the scene's truth group, the
/// instruction embedded by the text encoder, `k` poses sampled from the energy map (or
/// its `k` lowest modes).
#[derive(Debug)]
pub struct GoalPredictor {
    /// The goal decoder.
    pub model: groupjoin_goal::GoalModel,
    /// The text encoder.
    pub text: groupjoin_text::TextEncoder,
}

impl GoalPredictor {
    /// The energy map of a scene's truth group.
    pub fn map(&self, scene: &Scene) -> Result<groupjoin_goal::EnergyMap> {
        let (members, others, obstacles) = crate::goal_targets::scene_parts(scene)?;
        let text = self.text.embed(&scene.instruction).map_err(|e| invalid(scene, "instruction", &e.to_string()))?;
        let input = groupjoin_goal::GoalInput {
            members: &members,
            others: &others,
            obstacles: &obstacles,
            robot_radius: scene.robot.radius,
            text: &text,
        };
        self.model.predict(&input).map_err(|e| invalid(scene, "truth.group", &e.to_string()))
    }

    /// `k` sampled poses (seeded per scene from `seed` and the scene's name), or the `k`
    /// lowest modes when `samples` is false.
    pub fn poses(&self, scene: &Scene, k: usize, samples: bool, seed: u64) -> Result<Vec<Pose2>> {
        let map = self.map(scene)?;
        let poses = if samples {
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ name_hash(&scene.name));
            map.sample(k, &mut rng)
        } else {
            map.modes(k)
        };
        Ok(poses.into_iter().map(|p| p.pose).collect())
    }
}

fn invalid(scene: &Scene, field: &str, reason: &str) -> crate::EvalError {
    crate::EvalError::Invalid { file: scene.name.clone().into(), field: field.to_owned(), reason: reason.to_owned() }
}

/// FNV-1a of a name: a stable per-scene seed offset.
pub fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}
