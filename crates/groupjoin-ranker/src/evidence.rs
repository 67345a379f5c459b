//! What a ranking says about whether the asked-for group is in view at all, beyond its
//! scores: how clearly the instruction names one of the scene's landmarks and whether
//! the best candidate stands at it, and whether the instruction names a topology whose
//! shape the best candidate does not have. The "no group fits" verdict of
//! [`crate::confidence`] is a logistic model on these, because a best score alone cannot
//! tell "the right group under an odd phrasing" from "a group of the wrong kind at the
//! wrong place" (our addition to the paper's section "Hypothesis Ranking").

use groupjoin_geometry::math::{Point2, Vector2};
use groupjoin_social::Topology;
use groupjoin_social::group::{centroid, nearest_fellows};

use crate::features::LandmarkInput;

/// Number of evidence features ([`Evidence::features`]).
pub const EVIDENCE_FEATURES: usize = 12;
/// Distances to landmarks are clipped here, metres.
const LANDMARK_REACH: f64 = 10.0;

/// Words that name a topology, as a first reading of the instruction.
const TOPOLOGY_WORDS: [(Topology, &[&str]); 3] = [
    (Topology::Queue, &["queue", "queueing", "queuing", "line", "lineup", "waiting"]),
    (Topology::Conversation, &["conversation", "chat", "chatting", "talking", "discussion", "chatter", "talk"]),
    (Topology::Audience, &["audience", "watching", "spectators", "viewers", "crowd", "onlookers", "watch"]),
];

/// The topology `instruction` names by one of its words, if exactly one is named.
pub fn named_topology(instruction: &str) -> Option<Topology> {
    let lower = instruction.to_lowercase();
    let words: Vec<&str> = lower.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).collect();
    let named: Vec<Topology> =
        TOPOLOGY_WORDS.iter().filter(|(_, list)| words.iter().any(|w| list.contains(w))).map(|(t, _)| *t).collect();
    match named.as_slice() {
        [only] => Some(*only),
        _ => None,
    }
}

/// How much a group's shape, read from positions and facings alone, looks like a queue
/// (members face along the line to their nearest fellow, all the same way), a
/// conversation (they face the centroid, not one way) and an audience (they face the
/// same way, their nearest fellows beside them), each in `[0, 1]`. Members of unknown
/// facing add nothing.
pub fn shape_scores(members: &[(Point2, Option<Vector2>)]) -> [f64; Topology::COUNT] {
    let n = members.len();
    if n < 2 {
        return [0.0; Topology::COUNT];
    }
    let positions: Vec<Point2> = members.iter().map(|(p, _)| *p).collect();
    let c = centroid(&positions);
    let aligned = members.iter().filter_map(|(_, f)| *f).sum::<Vector2>().norm() / n as f64;
    let (mut inward, mut along) = (0.0, 0.0);
    for ((p, f), fellow) in members.iter().zip(nearest_fellows(&positions)) {
        let Some(f) = f else { continue };
        inward += (c - p).try_normalize(1e-9).map_or(0.0, |d| f.dot(&d).max(0.0));
        along += fellow.and_then(|d| d.try_normalize(1e-9)).map_or(0.0, |d| f.dot(&d).abs());
    }
    let (inward, along) = (inward / n as f64, along / n as f64);
    [aligned * along, inward * (1.0 - aligned), aligned * (1.0 - along)]
}

/// The evidence of one ranking.
#[derive(Debug, Clone, PartialEq)]
pub struct Evidence {
    /// 0. the best score; 1. its margin over the runner-up;
    /// 2. the instruction's best cosine with a landmark label (the named landmark);
    /// 3. the best candidate's distance to that landmark / 10 m (clipped to 1);
    /// 4. 2 x 3; 5. how much farther the named landmark is than the candidate's nearest
    ///    landmark, / 10 m (0 when it stands at the named one);
    /// 6. the named landmark's cosine margin over the next label;
    /// 7. 1 when the instruction names a topology by a word;
    /// 8. the topology head's probability of that topology (it reads the text too);
    /// 9. to 11. the candidate's [`shape_scores`] for the named topology, in the slot
    ///    of that topology (the others 0).
    pub features: [f64; EVIDENCE_FEATURES],
}

impl Evidence {
    /// The evidence of a ranking: its `scores`, the best candidate's members (position
    /// and facing) and topology probabilities, the instruction, its sentence embedding
    /// and the scene's landmarks.
    pub fn new(
        scores: &[f32],
        best_members: &[(Point2, Option<Vector2>)],
        topology_probs: &[f32; Topology::COUNT],
        instruction: &str,
        embedding: &[f32],
        landmarks: &[LandmarkInput],
    ) -> Self {
        let mut sorted: Vec<f64> = scores.iter().map(|&s| f64::from(s)).collect();
        sorted.sort_by(|a, b| b.total_cmp(a));
        let best = sorted.first().copied().unwrap_or(0.0);
        let margin = sorted.get(1).map_or(0.0, |s| best - s);
        let mut sims: Vec<(f64, &LandmarkInput)> =
            landmarks.iter().map(|l| (f64::from(groupjoin_text::cosine(embedding, &l.label_embedding)), l)).collect();
        sims.sort_by(|a, b| b.0.total_cmp(&a.0));
        let distance = |l: &LandmarkInput| {
            best_members
                .iter()
                .flat_map(|(m, _)| l.outline.iter().map(move |v| (v - m).norm()))
                .fold(LANDMARK_REACH, f64::min)
                / LANDMARK_REACH
        };
        let nearest = landmarks.iter().map(distance).fold(1.0, f64::min);
        let (similarity, to_named, sim_margin) = sims.first().map_or((0.0, 0.0, 0.0), |&(s, l)| {
            (s.max(0.0), distance(l), sims.get(1).map_or(s.max(0.0), |(t, _)| s - t))
        });
        let topology = named_topology(instruction);
        let agreement = topology.map_or(0.0, |t| f64::from(topology_probs[t.index()]));
        let mut features = [0.0; EVIDENCE_FEATURES];
        features[..9].copy_from_slice(&[
            best,
            margin,
            similarity,
            to_named,
            similarity * to_named,
            to_named - nearest,
            sim_margin,
            if topology.is_some() { 1.0 } else { 0.0 },
            agreement,
        ]);
        if let Some(t) = topology {
            features[9 + t.index()] = shape_scores(best_members)[t.index()];
        }
        Self { features }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_geometry::math::facing;

    #[test]
    fn shapes_read_as_their_topologies() {
        let queue: Vec<(Point2, Option<Vector2>)> =
            (0..4).map(|i| (Point2::new(-0.8 * i as f64, 0.0), Some(facing(0.0)))).collect();
        let circle: Vec<(Point2, Option<Vector2>)> = (0..4)
            .map(|i| {
                let a = i as f64 * std::f64::consts::FRAC_PI_2;
                (Point2::new(a.cos(), a.sin()), Some(facing(a + std::f64::consts::PI)))
            })
            .collect();
        let row: Vec<(Point2, Option<Vector2>)> =
            (0..4).map(|i| (Point2::new(0.0, 0.7 * i as f64), Some(facing(0.0)))).collect();
        for (shape, t) in [(queue, Topology::Queue), (circle, Topology::Conversation), (row, Topology::Audience)] {
            let s = shape_scores(&shape);
            let best = (0..3).max_by(|&a, &b| s[a].total_cmp(&s[b])).expect("three");
            assert_eq!(best, t.index(), "{t}: {s:?}");
            assert!(s[t.index()] > 0.9, "{t}: {s:?}");
        }
    }

    #[test]
    fn one_topology_word_names_it() {
        assert_eq!(named_topology("Join the queue at the coffee stall."), Some(Topology::Queue));
        assert_eq!(named_topology("Join the people chatting by the window"), Some(Topology::Conversation));
        assert_eq!(named_topology("Join the group by the stage."), None);
        assert_eq!(named_topology("Join the line watching the show"), None, "two named: neither");
    }
}
