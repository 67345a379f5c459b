//! Grounding figures and the two reference heuristics of the ranker issue (`metrics.md`,
//! "Grounding"; the paper's section "Hypothesis Ranking").
//!
//! - [`GroundingTally`]: mean precision / recall / F1 over scenes, how often the true
//!   group is missing from the candidates, and topology accuracy;
//! - [`nearest_matching`]: the nearest candidate whose shape ([`shape_of`]) matches the
//!   instruction's topology word ([`topology_word`]);
//! - [`largest`]: the candidate with the most people.

use groupjoin_geometry::math::{Point2, Vector2, facing};
use groupjoin_geometry::{Person, PersonId, Pose2};
use groupjoin_scene::Topology;

use crate::groups::grounding_prf;

/// The topology an instruction names, by keyword (`None` when it names none, or more
/// than one).
pub fn topology_word(text: &str) -> Option<Topology> {
    let t = text.to_lowercase();
    let any = |words: &[&str]| words.iter().any(|w| t.contains(w));
    let found = [
        (Topology::Queue, any(&["queue", "line", "waiting", "wait "])),
        (
            Topology::Conversation,
            any(&["conversation", "chat", "talk", "discuss", "gossip", "debat", "arguing", "catching up"]),
        ),
        (Topology::Audience, any(&["audience", "crowd", "watch", "spectator", "listen", "show", "performance"])),
    ];
    let hits: Vec<Topology> = found.iter().filter(|(_, hit)| *hit).map(|(t, _)| *t).collect();
    if hits.len() == 1 { Some(hits[0]) } else { None }
}

/// The topology a group's geometry looks like: a conversation when members face their
/// centroid, a queue when they face along the line they stand in, an audience otherwise.
/// Members without a known facing are ignored; with fewer than two known, `None`.
pub fn shape_of(members: &[Person]) -> Option<Topology> {
    let known: Vec<(Point2, Vector2)> = members.iter().filter_map(|p| Some((p.position, facing(p.yaw?)))).collect();
    if known.len() < 2 {
        return None;
    }
    let n = known.len() as f64;
    let c = Point2::from(known.iter().fold(Vector2::zeros(), |a, (p, _)| a + p.coords) / n);
    let inward = known
        .iter()
        .map(|(p, f)| {
            let to = c - p;
            let norm = to.norm();
            if norm < 1e-9 { 0.0 } else { f.dot(&to) / norm }
        })
        .sum::<f64>()
        / n;
    if inward > 0.4 {
        return Some(Topology::Conversation);
    }
    // Principal axis of the positions.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (p, _) in &known {
        let d = p - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let axis = Vector2::new(theta.cos(), theta.sin());
    let along = known.iter().map(|(_, f)| f.dot(&axis).abs()).sum::<f64>() / n;
    Some(if along > 0.7 { Topology::Queue } else { Topology::Audience })
}

fn centroid(people: &[Person], ids: &[PersonId]) -> Option<Point2> {
    let pts: Vec<Point2> = people.iter().filter(|p| ids.contains(&p.id)).map(|p| p.position).collect();
    (!pts.is_empty()).then(|| Point2::from(pts.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / pts.len() as f64))
}

/// The heuristic "nearest group whose shape matches the instruction's topology word":
/// among candidates of two or more whose [`shape_of`] is the named topology (all
/// candidates when the text names none or none match), the one whose centroid is nearest
/// the robot, the larger on ties. `None` for no candidates.
pub fn nearest_matching(robot: &Pose2, people: &[Person], hypotheses: &[Vec<PersonId>], text: &str) -> Option<usize> {
    let word = topology_word(text);
    let shape = |h: &Vec<PersonId>| {
        let members: Vec<Person> = people.iter().filter(|p| h.contains(&p.id)).copied().collect();
        shape_of(&members)
    };
    let eligible: Vec<usize> = (0..hypotheses.len()).filter(|&i| hypotheses[i].len() >= 2).collect();
    let matching: Vec<usize> =
        eligible.iter().copied().filter(|&i| word.is_none() || shape(&hypotheses[i]) == word).collect();
    let pool = if matching.is_empty() { eligible } else { matching };
    let dist = |i: usize| centroid(people, &hypotheses[i]).map_or(f64::INFINITY, |c| (c - robot.position()).norm());
    pool.into_iter()
        .min_by(|&a, &b| dist(a).total_cmp(&dist(b)).then_with(|| hypotheses[b].len().cmp(&hypotheses[a].len())))
}

/// The heuristic "largest hypothesis" (the first of the largest). `None` for no candidates.
pub fn largest(hypotheses: &[Vec<PersonId>]) -> Option<usize> {
    (0..hypotheses.len()).rev().max_by_key(|&i| hypotheses[i].len())
}

/// Grounding figures over scenes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GroundingTally {
    /// Scenes counted.
    pub scenes: usize,
    /// Sum of precision.
    pub precision: f64,
    /// Sum of recall.
    pub recall: f64,
    /// Sum of F1.
    pub f1: f64,
    /// Scenes whose true group was exactly the prediction.
    pub exact: usize,
    /// Scenes whose true group is not among the candidates.
    pub absent: usize,
    /// Scenes with a topology prediction.
    pub topology_scored: usize,
    /// Correct topology predictions.
    pub topology_correct: usize,
}

/// Whether two groups have the same members (ids are unique), in any order.
pub fn same_set(a: &[PersonId], b: &[PersonId]) -> bool {
    a.len() == b.len() && a.iter().all(|x| b.contains(x))
}

impl GroundingTally {
    /// Adds a scene: the predicted group (empty when nothing was picked), the true group,
    /// the candidates, and the predicted and true topology when there is a prediction.
    pub fn add(
        &mut self,
        predicted: &[PersonId],
        truth: &[PersonId],
        candidates: &[Vec<PersonId>],
        topology: Option<(Topology, Topology)>,
    ) {
        let (p, r, f) = grounding_prf(predicted, truth);
        self.scenes += 1;
        self.precision += p;
        self.recall += r;
        self.f1 += f;
        self.exact += usize::from(same_set(predicted, truth));
        self.absent += usize::from(!candidates.iter().any(|h| same_set(h, truth)));
        if let Some((got, want)) = topology {
            self.topology_scored += 1;
            self.topology_correct += usize::from(got == want);
        }
    }

    fn mean(&self, sum: f64) -> f64 {
        if self.scenes == 0 { 0.0 } else { sum / self.scenes as f64 }
    }

    /// Mean precision, recall and F1.
    pub fn prf(&self) -> (f64, f64, f64) {
        (self.mean(self.precision), self.mean(self.recall), self.mean(self.f1))
    }

    /// Share of scenes whose true group is missing from the candidates.
    pub fn absent_rate(&self) -> f64 {
        self.mean(self.absent as f64)
    }

    /// Share of scenes grounded exactly.
    pub fn exact_rate(&self) -> f64 {
        self.mean(self.exact as f64)
    }

    /// Topology accuracy (`None` without predictions).
    pub fn topology_accuracy(&self) -> Option<f64> {
        (self.topology_scored > 0).then(|| self.topology_correct as f64 / self.topology_scored as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn person(id: u32, x: f64, y: f64, yaw: f64) -> Person {
        Person::new(id, Point2::new(x, y), Some(yaw))
    }

    #[test]
    fn shapes_and_words() {
        use std::f64::consts::PI;
        let queue: Vec<Person> = (0..4).map(|i| person(i, -0.8 * i as f64, 0.0, 0.0)).collect();
        let circle: Vec<Person> = (0..4)
            .map(|i| {
                let a = i as f64 * PI / 2.0;
                person(i, a.cos(), a.sin(), a + PI)
            })
            .collect();
        let rows: Vec<Person> = (0..4).map(|i| person(i, 0.0, 0.8 * i as f64, 0.0)).collect();
        assert_eq!(shape_of(&queue), Some(Topology::Queue));
        assert_eq!(shape_of(&circle), Some(Topology::Conversation));
        assert_eq!(shape_of(&rows), Some(Topology::Audience));
        assert_eq!(topology_word("Get in line behind the tourists."), Some(Topology::Queue));
        assert_eq!(topology_word("Join the people chatting by the window."), Some(Topology::Conversation));
        assert_eq!(topology_word("Join the crowd."), Some(Topology::Audience));
        assert_eq!(topology_word("Join the group on your left."), None);
    }

    #[test]
    fn heuristics_and_tally() {
        let mut people: Vec<Person> = (0..4).map(|i| person(i, 3.0 - 0.8 * i as f64, 0.0, 0.0)).collect();
        people.extend((4..7).map(|i| person(i, 8.0, i as f64, 3.0)));
        let hyps = vec![vec![0, 1, 2, 3, 4, 5, 6], vec![0, 1, 2, 3], vec![4, 5, 6], vec![0, 1]];
        let robot = Pose2::new(6.0, 0.0, 0.0);
        assert_eq!(largest(&hyps), Some(0));
        assert_eq!(nearest_matching(&robot, &people, &hyps, "Join the queue."), Some(3));
        let mut t = GroundingTally::default();
        t.add(&hyps[1], &[0, 1, 2, 3], &hyps, Some((Topology::Queue, Topology::Queue)));
        t.add(&[0, 1], &[0, 1, 2, 3], &hyps[..1], Some((Topology::Audience, Topology::Queue)));
        assert_eq!(t.exact_rate(), 0.5);
        assert_eq!(t.absent_rate(), 0.5);
        assert!((t.prf().2 - (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-12);
        assert_eq!(t.topology_accuracy(), Some(0.5));
    }

    #[test]
    fn fifty_freeform_instructions() {
        let all = freeform_instructions();
        assert_eq!(all.len(), 50);
        let cues = ["landmark", "topology", "left", "right", "nearest", "farthest", "largest", "smallest"];
        for f in &all {
            assert!(cues.contains(&f.cue), "{f:?}");
            assert!(f.text.len() > 10 && (f.cue == "landmark") == f.text.contains("{landmark}"), "{f:?}");
            assert!(f.cue != "topology" || f.topology.is_some(), "{f:?}");
        }
    }
}

/// One of the hand-written instructions of the free-form grounding test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FreeForm {
    /// The cue that must single the target out (`groupjoin-sim`'s snake-case cue name).
    pub cue: &'static str,
    /// The topology the text assumes (`None`: any).
    pub topology: Option<Topology>,
    /// The text; `{landmark}` stands for the target's landmark label.
    pub text: &'static str,
}

/// The 50 hand-written instructions (`data/freeform_instructions.tsv`), kept out of
/// training.
pub fn freeform_instructions() -> Vec<FreeForm> {
    include_str!("../data/freeform_instructions.tsv")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut cols = l.splitn(3, '\t');
            let (cue, topo, text) = (cols.next().unwrap_or(""), cols.next().unwrap_or("*"), cols.next().unwrap_or(""));
            let topology = Topology::ALL.into_iter().find(|t| t.as_str() == topo);
            FreeForm { cue, topology, text }
        })
        .collect()
}
