//! Scoring joining poses over a set of scenes: validity rates in the Table II layout
//! and, where the truth records where a person really joined (`truth.joiner`), human
//! agreement (`metrics.md`: distance from the predicted pose to the real joiner, median
//! and share within 0.5 m).

use std::collections::HashMap;

use groupjoin_geometry::Pose2;
use groupjoin_scene::{JoinResult, Scene};

use groupjoin_social::Rule;

use crate::error::Result;
use crate::table::{SceneOutcome, ValidityRow, validity_rows};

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

/// Scores `k` poses per scene given by `poses_of` (fewer than `k` count as invalid): the
/// one scoring loop behind every method, baselines, models and result files alike.
pub fn score<F>(scenes: &[Scene], k: usize, mut poses_of: F) -> Result<PoseReport>
where
    F: FnMut(&Scene) -> Vec<Pose2>,
{
    let mut outcomes = Vec::with_capacity(scenes.len());
    let mut distances = Vec::new();
    let mut best3 = Vec::new();
    let mut broken: HashMap<Rule, usize> = HashMap::new();
    for scene in scenes {
        let judge = scene.judge()?;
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

/// The median of `v` (sorting it), NaN when empty.
pub(crate) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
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
