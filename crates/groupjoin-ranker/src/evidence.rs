//! What a ranking says about whether the asked-for group is in view at all, beyond its
//! scores: how clearly the instruction names one of the scene's landmarks and whether
//! the best candidate stands at it, and whether the instruction names a topology whose
//! shape the best candidate does not have. The "no group fits" verdict of
//! [`crate::confidence`] is a logistic model on these, because a best score alone cannot
//! tell "the right group under an odd phrasing" from "a group of the wrong kind at the
//! wrong place" (our addition to the paper's section "Hypothesis Ranking").
//!
//! A place the instruction names that no landmark in view is called ("the queue at the
//! taco stand" with no taco stand) is read from the phrase after a place word
//! ([`named_place`]), embedded on its own (the whole instruction's embedding is too
//! much about groups to tell which label it names) and spelt out against each label
//! (typing slips move an embedding more than a spelling).

use groupjoin_geometry::math::{Point2, Vector2};
use groupjoin_social::Topology;
use groupjoin_social::group::{centroid, nearest_fellow_indices};

use crate::features::LandmarkInput;

/// Number of evidence features ([`Evidence::features`]).
pub const EVIDENCE_FEATURES: usize = 14;
/// How many of them (the first) the logistic part of the "no group fits" model weighs.
/// The named place's two have a threshold of their own
/// ([`crate::confidence::AbsentModel`]): that an instruction names a place is no
/// evidence of absence, though a logistic fit on scenes whose target was removed (most
/// of them named by place) would learn that it is.
pub const LOGISTIC_FEATURES: usize = 12;

/// Words after which "the ..." names a place (longest first where one extends another).
/// Not "watching the ...": that is as often an activity ("the show") as a landmark.
const PLACE_WORDS: [&[&str]; 13] = [
    &["in", "front", "of"],
    &["next", "to"],
    &["close", "to"],
    &["at"],
    &["by"],
    &["near"],
    &["beside"],
    &["under"],
    &["below"],
    &["along"],
    &["around"],
    &["outside"],
    &["opposite"],
];
/// Words that end a place phrase.
const PHRASE_ENDS: [&str; 15] =
    ["and", "so", "please", "then", "to", "with", "who", "that", "where", "while", "because", "too", "for", "in", "on"];
/// First words of phrases that name a part of a group, a direction or people, not a
/// place ("next to the people wearing orange"); a phrase starting with a number names
/// people too ("beside the two of them").
const NOT_PLACES: [&str; 33] = [
    "end", "back", "front", "left", "right", "middle", "side", "edge", "rear", "tail", "head", "far", "other", "robot",
    "line", "queue", "people", "person", "persons", "group", "groups", "ones", "one", "others", "folks", "crowd",
    "audience", "pair", "couple", "men", "women", "guys", "rest",
];
/// Number words, as a phrase's first word (digits are numbers too).
const NUMBER_WORDS: [&str; 12] =
    ["two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve", "both"];
/// Distances to landmarks are clipped here, metres.
const LANDMARK_REACH: f64 = 10.0;

/// Words that name a topology, as a first reading of the instruction.
const TOPOLOGY_WORDS: [(Topology, &[&str]); 3] = [
    (Topology::Queue, &["queue", "queueing", "queuing", "line", "lineup", "waiting"]),
    (Topology::Conversation, &["conversation", "chat", "chatting", "talking", "discussion", "chatter", "talk"]),
    (Topology::Audience, &["audience", "watching", "spectators", "viewers", "crowd", "onlookers", "watch"]),
];

/// The topology `instruction` names by one of its words, if exactly one is named; words
/// of four letters or more are read through one typing slip ([`groupjoin_text::slips`]:
/// "the quueue").
pub fn named_topology(instruction: &str) -> Option<Topology> {
    named_topology_read(instruction, true)
}

/// [`named_topology`], its words read through slips or only as typed. The evidence
/// reads them as typed: the shipped "no group fits" model was fitted on that reading,
/// and its weight on "a topology is named" (a trait of the scenes it was fitted on,
/// whose absent targets were all named by landmark, topology or errand) would call more
/// present groups absent if slips added to what it counts.
fn named_topology_read(instruction: &str, slips: bool) -> Option<Topology> {
    let lower = instruction.to_lowercase();
    let keys: Vec<&str> =
        if slips { TOPOLOGY_WORDS.iter().flat_map(|(_, list)| list.iter().copied()).collect() } else { Vec::new() };
    let words = groupjoin_text::slips::corrected_words(&lower, &keys);
    let named: Vec<Topology> =
        TOPOLOGY_WORDS.iter().filter(|(_, list)| words.iter().any(|w| list.contains(w))).map(|(t, _)| *t).collect();
    match named.as_slice() {
        [only] => Some(*only),
        _ => None,
    }
}

/// The place `instruction` names, if any: the words after the last place word followed
/// by "the" ("Join the queue at the coffee stall." -> "coffee stall"), up to the end of
/// the clause, the last "of the ..." of it ("at the foot of the staircase" ->
/// "staircase"); not a part of a group or a direction ("at the end of the line", "on
/// the left").
pub fn named_place(instruction: &str) -> Option<String> {
    let lower = instruction.to_lowercase();
    let clause = |c: char| matches!(c, '.' | ',' | ';' | ':' | '?' | '!');
    let mut words: Vec<&str> = Vec::new();
    let mut breaks: Vec<usize> = Vec::new();
    for piece in lower.split_inclusive(clause) {
        words.extend(piece.split(|c: char| !(c.is_alphanumeric() || c == '\'' || c == '-')).filter(|w| !w.is_empty()));
        breaks.push(words.len());
    }
    let mut start = None;
    for i in 0..words.len() {
        for place in PLACE_WORDS {
            let after = i + place.len();
            if words.get(i..after) == Some(place) && words.get(after) == Some(&"the") {
                start = Some(after + 1);
            }
        }
    }
    let start = start?;
    let end = breaks.iter().copied().find(|&b| b > start).unwrap_or(words.len());
    let mut phrase: Vec<&str> = words[start..end].iter().copied().take_while(|w| !PHRASE_ENDS.contains(w)).collect();
    let names_people =
        |w: &str| NOT_PLACES.contains(&w) || NUMBER_WORDS.contains(&w) || w.starts_with(|c: char| c.is_ascii_digit());
    if phrase.first().is_none_or(|first| names_people(first)) {
        return None;
    }
    // "the foot of the staircase": the place is the staircase.
    if let Some(of) = phrase.windows(2).rposition(|w| w == ["of", "the"]) {
        phrase.drain(..of + 2);
    }
    (!phrase.is_empty()).then(|| phrase.join(" "))
}

/// How much a group's shape, read from positions and facings alone, looks like a queue
/// (members face along the line to their nearest fellow, the way that fellow faces), a
/// conversation (they face the centroid, not one way) and an audience (they face the
/// same way, their nearest fellows beside them), each in `[0, 1]`. Members of unknown
/// facing add nothing. A queue's alignment is the larger of the whole group's and its
/// neighbours': the rows of a line that snakes back face opposite ways and cancel out
/// over the group, and such a line is no less a queue.
pub fn shape_scores(members: &[(Point2, Option<Vector2>)]) -> [f64; Topology::COUNT] {
    let n = members.len();
    if n < 2 {
        return [0.0; Topology::COUNT];
    }
    let positions: Vec<Point2> = members.iter().map(|(p, _)| *p).collect();
    let c = centroid(&positions);
    let aligned = members.iter().filter_map(|(_, f)| *f).sum::<Vector2>().norm() / n as f64;
    let (mut inward, mut along, mut agree) = (0.0, 0.0, 0.0);
    for ((p, f), fellow) in members.iter().zip(nearest_fellow_indices(&positions)) {
        let Some(f) = f else { continue };
        inward += (c - p).try_normalize(1e-9).map_or(0.0, |d| f.dot(&d).max(0.0));
        let Some(j) = fellow else { continue };
        along += (members[j].0 - p).try_normalize(1e-9).map_or(0.0, |d| f.dot(&d).abs());
        // How far each faces the way their nearest fellow faces: a snaking line's rows
        // cancel out in the mean facing, but each member still faces like the next.
        agree += members[j].1.map_or(0.0, |g| f.dot(&g).max(0.0));
    }
    let (inward, along, agree) = (inward / n as f64, along / n as f64, agree / n as f64);
    [aligned.max(agree) * along, inward * (1.0 - aligned), aligned * (1.0 - along)]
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
    /// 7. 1 when the instruction names a topology by a word (as typed: no slips);
    /// 8. the topology head's probability of that topology (it reads the text too);
    /// 9. to 11. the candidate's [`shape_scores`] for the named topology, in the slot
    ///    of that topology (the others 0);
    /// 12. 1 when the instruction names a place ([`named_place`]); 13. then how little
    ///     any label in view is that place: 1 minus the best match of a label, the
    ///     larger of the cosine of their embeddings and how alike they are as written
    ///     (one's words all in the other, or their normalised Levenshtein similarity;
    ///     1 with no landmarks; 0 until [`Evidence::with_place`]).
    pub features: [f64; EVIDENCE_FEATURES],
}

impl Evidence {
    /// The evidence of a ranking: its `scores`, the best candidate's members (position
    /// and facing) and topology probabilities, the instruction, its sentence embedding
    /// and the scene's landmarks. Features 12 and 13 are left 0: see
    /// [`Evidence::with_place`].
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
        let topology = named_topology_read(instruction, false);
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

    /// With the place the instruction names ([`named_place`]; `None` when it names
    /// none), against the scene's `landmarks` and their `labels` (in the same order).
    pub fn with_place(mut self, place: Option<NamedPlace<'_>>, landmarks: &[LandmarkInput], labels: &[&str]) -> Self {
        if let Some(place) = place {
            let best = landmarks
                .iter()
                .zip(labels)
                .map(|(l, label)| {
                    let meaning = f64::from(groupjoin_text::cosine(place.embedding, &l.label_embedding));
                    meaning.max(spelling(place.phrase, &label.to_lowercase()))
                })
                .fold(0.0, f64::max);
            self.features[12] = 1.0;
            self.features[13] = 1.0 - best.min(1.0);
        }
        self
    }
}

/// How alike a place phrase and a label are as written: 1 when every word of the shorter
/// is a word of the longer ("the big screen" is the "screen"), else their normalised
/// Levenshtein similarity (a typing slip or two).
fn spelling(phrase: &str, label: &str) -> f64 {
    let words =
        |s: &str| s.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(str::to_owned).collect();
    let (a, b): (Vec<String>, Vec<String>) = (words(phrase), words(label));
    let (short, long) = if a.len() <= b.len() { (&a, &b) } else { (&b, &a) };
    if !short.is_empty() && short.iter().all(|w| long.contains(w)) {
        return 1.0;
    }
    strsim::normalized_levenshtein(phrase, label)
}

/// A place an instruction names: its phrase ([`named_place`]) and the phrase's sentence
/// embedding.
#[derive(Debug, Clone, Copy)]
pub struct NamedPlace<'a> {
    /// The phrase, lower-case.
    pub phrase: &'a str,
    /// Its sentence embedding (from `groupjoin-text`).
    pub embedding: &'a [f32],
}

impl<'a> From<&'a (String, Vec<f32>)> for NamedPlace<'a> {
    /// A phrase and its embedding, as a caller keeps them.
    fn from((phrase, embedding): &'a (String, Vec<f32>)) -> Self {
        Self { phrase, embedding }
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
    fn a_line_that_snakes_back_is_still_queue_shaped() {
        // Five facing +x, then five a metre aside facing -x: the facings cancel out over
        // the group, not between neighbours.
        let row = |y: f64, yaw: f64| (0..5).map(move |i| (Point2::new(0.6 * i as f64, y), Some(facing(yaw))));
        let snake: Vec<(Point2, Option<Vector2>)> = row(0.0, 0.0).chain(row(-1.0, std::f64::consts::PI)).collect();
        let s = shape_scores(&snake);
        assert!(s[Topology::Queue.index()] > 0.9, "{s:?}");
        assert!(s[Topology::Audience.index()] < 0.1, "{s:?}");
        // People who each face a different way are no queue, however they stand.
        let scattered: Vec<(Point2, Option<Vector2>)> =
            (0..6).map(|i| (Point2::new(0.6 * i as f64, 0.0), Some(facing(f64::from(i) * 2.1)))).collect();
        assert!(shape_scores(&scattered)[Topology::Queue.index()] < 0.5, "{:?}", shape_scores(&scattered));
    }

    #[test]
    fn the_place_is_the_phrase_after_a_place_word() {
        let place = |s: &str| named_place(s);
        assert_eq!(place("Join the queue at the coffee stall.").as_deref(), Some("coffee stall"));
        assert_eq!(place("Can you join the group next to the coffee machine?").as_deref(), Some("coffee machine"));
        assert_eq!(place("Join the audience in front of the stage, please.").as_deref(), Some("stage"));
        assert_eq!(place("Join the five watching the show."), None, "an activity as often as a place");
        assert_eq!(place("Go join the chat near the podter wsll.").as_deref(), Some("podter wsll"));
        assert_eq!(place("Wait by the door so that I can get in.").as_deref(), Some("door"));
        assert_eq!(place("Join the people at the foot of the staircase.").as_deref(), Some("staircase"));
        assert_eq!(place("Stand at the end of the ten-person line."), None, "a part of a group");
        assert_eq!(place("Join the group on the left."), None);
        assert_eq!(place("Stand next to the people wearing orange."), None, "people, not a place");
        assert_eq!(place("Wait beside the 3 of them."), None);
        assert_eq!(place("Chat with the two of them."), None);
        assert_eq!(place("I'd like a coffee."), None);
    }

    #[test]
    fn a_place_no_label_names_shows_in_the_evidence() {
        let landmarks = [LandmarkInput { label_embedding: vec![1.0, 0.0], outline: vec![Point2::origin()] }];
        let labels = ["Taco stand"];
        let plain = Evidence::new(&[0.5], &[], &[0.3; 3], "Join the queue.", &[1.0, 0.0], &landmarks);
        let with = |phrase: &str, embedding: &[f32], landmarks: &[LandmarkInput], labels: &[&str]| {
            plain.clone().with_place(Some(NamedPlace { phrase, embedding }), landmarks, labels).features
        };
        assert_eq!(plain.clone().with_place(None, &landmarks, &labels).features[12..], [0.0, 0.0]);
        assert_eq!(with("coffee stall", &[1.0, 0.0], &landmarks, &labels)[12..], [1.0, 0.0], "the label means it");
        let elsewhere = with("fountain", &[0.0, 1.0], &landmarks, &labels);
        assert!(elsewhere[12] == 1.0 && elsewhere[13] >= 0.7, "no label is: {elsewhere:?}");
        assert_eq!(with("big taco stand", &[0.0, 1.0], &landmarks, &labels)[13], 0.0, "the label's words");
        let slipped = with("tsco stsnd", &[0.0, 1.0], &landmarks, &labels);
        assert!((slipped[13] - 0.2).abs() < 1e-9, "two letters off: {slipped:?}");
        assert_eq!(with("coffee stall", &[0.0, 1.0], &[], &[])[12..], [1.0, 1.0], "no landmarks");
    }

    #[test]
    fn one_topology_word_names_it() {
        assert_eq!(named_topology("Join the queue at the coffee stall."), Some(Topology::Queue));
        assert_eq!(named_topology("Join the people chatting by the window"), Some(Topology::Conversation));
        assert_eq!(named_topology("Join the group by the stage."), None);
        assert_eq!(named_topology("Join the line watching the show"), None, "two named: neither");
        assert_eq!(named_topology("Take yur place behind the 7 people in the quueue."), Some(Topology::Queue));
        assert_eq!(named_topology("Join the onlokers."), Some(Topology::Audience));
        assert_eq!(named_topology("Join the people by the lone tree."), None, "a real word is no slip");
        // The evidence reads the words as typed, as its model was fitted.
        let evidence = |text: &str| Evidence::new(&[0.5], &[], &[0.3; 3], text, &[1.0, 0.0], &[]).features[7];
        assert_eq!((evidence("Join the queue."), evidence("Join the quueue.")), (1.0, 0.0));
    }
}
