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
            distances.push(((p.x - j.x).powi(2) + (p.y - j.y).powi(2)).sqrt());
        }
    }
    distances.sort_by(f64::total_cmp);
    let agreement = if distances.is_empty() {
        Agreement::default()
    } else {
        let n = distances.len();
        let median = if n % 2 == 1 { distances[n / 2] } else { 0.5 * (distances[n / 2 - 1] + distances[n / 2]) };
        let within = distances.iter().filter(|&&d| d <= 0.5).count() as f64 / n as f64;
        Agreement { scenes: n, median, within_half_metre: within }
    };
    let mut broken: Vec<(Rule, usize)> = broken.into_iter().collect();
    broken.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| format!("{:?}", a.0).cmp(&format!("{:?}", b.0))));
    Ok(PoseReport { rows: validity_rows(&outcomes, k), agreement, broken })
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
