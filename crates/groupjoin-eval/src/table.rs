//! Validity rates over scenes with K sampled poses each, in the layout of the paper's
//! Table II (`metrics.md`: the rate per sample index across scenes, then mean and
//! population standard deviation over the K indices; a missing pose is invalid).

use groupjoin_scene::Topology;

use groupjoin_social::Verdict;

/// The K verdicts of one scene (`None` where no pose was produced).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneOutcome {
    /// The scene's topology.
    pub topology: Topology,
    /// One entry per sample index.
    pub verdicts: Vec<Option<Verdict>>,
}

/// A rate as mean and standard deviation over sample indices, in percent.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rate {
    /// Mean over the K sample indices, percent.
    pub mean: f64,
    /// Population standard deviation over the K indices, percent.
    pub std: f64,
}

impl std::fmt::Display for Rate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.2} ± {:.2}", self.mean, self.std)
    }
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidityRow {
    /// The topology, `None` for all scenes.
    pub topology: Option<Topology>,
    /// Scenes in the row.
    pub scenes: usize,
    /// Position validity.
    pub position: Rate,
    /// Orientation validity.
    pub orientation: Rate,
    /// Pose validity.
    pub pose: Rate,
}

/// Rows per topology (those present) and overall, for `k` samples per scene.
pub fn validity_rows(outcomes: &[SceneOutcome], k: usize) -> Vec<ValidityRow> {
    let mut rows: Vec<ValidityRow> = Topology::ALL
        .iter()
        .filter_map(|&t| {
            let subset: Vec<&SceneOutcome> = outcomes.iter().filter(|o| o.topology == t).collect();
            (!subset.is_empty()).then(|| row(Some(t), &subset, k))
        })
        .collect();
    rows.push(row(None, &outcomes.iter().collect::<Vec<_>>(), k));
    rows
}

fn row(topology: Option<Topology>, outcomes: &[&SceneOutcome], k: usize) -> ValidityRow {
    let rate = |test: fn(&Verdict) -> bool| {
        let per_index: Vec<f64> = (0..k.max(1))
            .map(|i| {
                let ok =
                    outcomes.iter().filter(|o| o.verdicts.get(i).and_then(Option::as_ref).is_some_and(test)).count();
                100.0 * ok as f64 / outcomes.len().max(1) as f64
            })
            .collect();
        let mean = per_index.iter().sum::<f64>() / per_index.len() as f64;
        let var = per_index.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / per_index.len() as f64;
        Rate { mean, std: var.sqrt() }
    };
    ValidityRow {
        topology,
        scenes: outcomes.len(),
        position: rate(Verdict::position),
        orientation: rate(Verdict::orientation),
        pose: rate(Verdict::pose),
    }
}

/// Renders rows as a Markdown table, one line per row, labelled with `method`.
pub fn markdown(method: &str, rows: &[ValidityRow]) -> String {
    let mut s = String::new();
    for r in rows {
        let t = r.topology.map_or("overall", |t| t.as_str());
        s += &format!("| {method} | {t} | {} | {} | {} | {} |\n", r.scenes, r.position, r.orientation, r.pose);
    }
    s
}

/// The header of [`markdown`] tables.
pub const MARKDOWN_HEADER: &str =
    "| method | topology | scenes | position % | orientation % | pose % |\n|---|---|---|---|---|---|\n";

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_social::Rule;

    #[test]
    fn rates_are_per_sample_index_with_population_std() {
        let ok = Some(Verdict::default());
        let bad = Some(Verdict { broken: vec![Rule::Heading] });
        // Two scenes, two samples: index 0 -> 2/2 valid poses, index 1 -> 1/2.
        let outcomes = vec![
            SceneOutcome { topology: Topology::Queue, verdicts: vec![ok.clone(), ok.clone()] },
            SceneOutcome { topology: Topology::Audience, verdicts: vec![ok.clone(), bad] },
        ];
        let rows = validity_rows(&outcomes, 2);
        let overall = rows.last().unwrap();
        assert_eq!(overall.pose, Rate { mean: 75.0, std: 25.0 });
        assert_eq!(overall.position, Rate { mean: 100.0, std: 0.0 });
        assert_eq!(rows.len(), 3, "queue, audience, overall");
        // A scene with no result counts as invalid.
        let missing = vec![SceneOutcome { topology: Topology::Queue, verdicts: vec![None] }];
        assert_eq!(validity_rows(&missing, 1)[0].pose.mean, 0.0);
    }
}
