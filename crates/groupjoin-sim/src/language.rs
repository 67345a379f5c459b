//! Instructions for simulated scenes (the paper's section "Goal Prediction": four
//! templates per topology, filled from pools of 60 location phrases, 30 subject-group
//! descriptions and 30 verbs per topology).
//!
//! Location phrases are tied to landmarks: each names one landmark label with its
//! preposition, and a scene only uses the phrase of a landmark it actually contains, so
//! the instruction is always consistent with the scene. The 60 phrases are 20 landmarks
//! per topology (a queue forms at a service point, an audience watches a focal object, a
//! conversation stands by a fixture).

use groupjoin_scene::Topology;
use rand::{Rng, RngExt};

/// A landmark kind: its label in the scene and the location phrase that names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LandmarkKind {
    /// The scene label ("coffee stall").
    pub label: &'static str,
    /// The location phrase ("at the coffee stall").
    pub phrase: &'static str,
}

macro_rules! kinds {
    ($($label:literal => $phrase:literal),* $(,)?) => { &[$(LandmarkKind { label: $label, phrase: $phrase }),*] };
}

/// Service points where queues form.
pub const QUEUE_LANDMARKS: &[LandmarkKind] = kinds![
    "coffee stall" => "at the coffee stall", "ticket booth" => "at the ticket booth",
    "food truck" => "at the food truck", "ice cream cart" => "at the ice cream cart",
    "bus stop" => "at the bus stop", "information desk" => "at the information desk",
    "checkout counter" => "at the checkout counter", "ticket machine" => "by the ticket machine",
    "bakery counter" => "at the bakery counter", "security gate" => "at the security gate",
    "taxi stand" => "at the taxi stand", "cash machine" => "at the cash machine",
    "registration desk" => "at the registration desk", "water fountain" => "at the water fountain",
    "pharmacy counter" => "at the pharmacy counter", "noodle stand" => "at the noodle stand",
    "entrance gate" => "at the entrance gate", "elevator" => "in front of the elevator",
    "photo booth" => "at the photo booth", "cloakroom" => "at the cloakroom",
];

/// Fixtures that conversations stand by.
pub const CONVERSATION_LANDMARKS: &[LandmarkKind] = kinds![
    "fountain" => "by the fountain", "window" => "near the window",
    "bar table" => "at the bar table", "pillar" => "next to the pillar",
    "bench" => "by the bench", "plant" => "next to the big plant",
    "notice board" => "near the notice board", "vending machine" => "by the vending machine",
    "staircase" => "at the foot of the staircase", "poster wall" => "near the poster wall",
    "coat rack" => "by the coat rack", "lamp post" => "under the lamp post",
    "statue" => "beside the statue", "bookshelf" => "near the bookshelf",
    "reception sign" => "by the reception sign", "flower bed" => "next to the flower bed",
    "buffet" => "near the buffet", "sofa" => "by the sofa",
    "doorway" => "near the doorway", "bicycle rack" => "by the bicycle rack",
];

/// Focal objects that audiences watch.
pub const AUDIENCE_LANDMARKS: &[LandmarkKind] = kinds![
    "stage" => "in front of the stage", "screen" => "in front of the big screen",
    "street performer" => "around the street performer", "exhibit" => "at the exhibit",
    "demo table" => "at the demo table", "podium" => "in front of the podium",
    "whiteboard" => "at the whiteboard", "robot display" => "at the robot display",
    "painting" => "in front of the painting", "magician" => "around the magician",
    "cooking station" => "at the cooking station", "scoreboard" => "below the scoreboard",
    "aquarium" => "in front of the aquarium", "dance floor" => "by the dance floor",
    "chess board" => "around the chess board", "car display" => "at the car display",
    "lecture desk" => "in front of the lecture desk", "piano" => "around the piano",
    "model train" => "around the model train", "projector screen" => "facing the projector screen",
];

const QUEUE_SUBJECTS: &[&str] = &[
    "the people",
    "the customers",
    "the commuters",
    "the students",
    "the tourists",
    "the travellers",
    "the shoppers",
    "the visitors",
    "the fans",
    "the parents",
    "the office workers",
    "the teenagers",
    "the passengers",
    "the patients",
    "the guests",
    "the families",
    "the hikers",
    "the kids",
    "the locals",
    "the couple",
    "the volunteers",
    "the runners",
    "the musicians",
    "the nurses",
    "the delegates",
    "the cyclists",
    "the pensioners",
    "the backpackers",
    "the workers",
    "the crowd",
];

const QUEUE_VERBS: &[&str] = &[
    "buying tickets",
    "ordering lunch",
    "waiting for coffee",
    "waiting for the bus",
    "paying",
    "checking in",
    "asking for directions",
    "getting ice cream",
    "waiting their turn",
    "picking up food",
    "buying snacks",
    "waiting for a taxi",
    "getting a refill",
    "registering",
    "collecting badges",
    "withdrawing cash",
    "buying bread",
    "going through security",
    "waiting to board",
    "getting noodles",
    "picking up prescriptions",
    "waiting for the lift",
    "getting their photo taken",
    "dropping off coats",
    "buying drinks",
    "queuing for entry",
    "waiting to pay",
    "getting water",
    "ordering breakfast",
    "buying souvenirs",
];

const CONVERSATION_SUBJECTS: &[&str] = &[
    "the friends",
    "the colleagues",
    "the group",
    "the students",
    "the neighbours",
    "the classmates",
    "the researchers",
    "the tourists",
    "the engineers",
    "the parents",
    "the teammates",
    "the guests",
    "the old friends",
    "the coworkers",
    "the artists",
    "the doctors",
    "the locals",
    "the fans",
    "the volunteers",
    "the organisers",
    "the couple",
    "the family",
    "the teachers",
    "the designers",
    "the players",
    "the visitors",
    "the musicians",
    "the interns",
    "the managers",
    "the people",
];

const CONVERSATION_VERBS: &[&str] = &[
    "chatting",
    "debating",
    "joking",
    "talking about the game",
    "discussing the project",
    "laughing",
    "catching up",
    "arguing about politics",
    "sharing stories",
    "planning the weekend",
    "gossiping",
    "talking shop",
    "comparing notes",
    "making plans",
    "telling jokes",
    "discussing the talk",
    "exchanging ideas",
    "brainstorming",
    "having a chat",
    "talking about the weather",
    "swapping recipes",
    "reminiscing",
    "negotiating",
    "chatting over drinks",
    "talking about music",
    "discussing the match",
    "sharing news",
    "having a meeting",
    "chatting about travel",
    "arguing about football",
];

const AUDIENCE_SUBJECTS: &[&str] = &[
    "the audience",
    "the crowd",
    "the spectators",
    "the onlookers",
    "the viewers",
    "the fans",
    "the visitors",
    "the students",
    "the listeners",
    "the tourists",
    "the children",
    "the guests",
    "the attendees",
    "the passers-by",
    "the families",
    "the people",
    "the delegates",
    "the parents",
    "the enthusiasts",
    "the shoppers",
    "the locals",
    "the supporters",
    "the group",
    "the art lovers",
    "the engineers",
    "the bystanders",
    "the class",
    "the young people",
    "the commuters",
    "the observers",
];

const AUDIENCE_VERBS: &[&str] = &[
    "watching the show",
    "watching a demo",
    "listening to the talk",
    "watching the singer",
    "watching the performance",
    "enjoying the concert",
    "watching the magic trick",
    "following the lecture",
    "watching the match",
    "looking at the exhibit",
    "watching the presentation",
    "listening to the band",
    "watching the dancers",
    "watching the cooking demo",
    "admiring the painting",
    "watching the robot",
    "watching the speech",
    "listening to the pianist",
    "watching the juggler",
    "watching the fish",
    "watching the game",
    "watching the film",
    "following the tour guide",
    "watching the chess game",
    "watching the model train",
    "listening to the poet",
    "watching the auction",
    "watching the acrobats",
    "watching the announcement",
    "watching the fireworks",
];

/// The landmark kinds of a topology.
pub fn landmarks(topology: Topology) -> &'static [LandmarkKind] {
    match topology {
        Topology::Queue => QUEUE_LANDMARKS,
        Topology::Conversation => CONVERSATION_LANDMARKS,
        Topology::Audience => AUDIENCE_LANDMARKS,
    }
}

/// The subject descriptions of a topology.
pub fn subjects(topology: Topology) -> &'static [&'static str] {
    match topology {
        Topology::Queue => QUEUE_SUBJECTS,
        Topology::Conversation => CONVERSATION_SUBJECTS,
        Topology::Audience => AUDIENCE_SUBJECTS,
    }
}

/// The activities of a topology, as gerund phrases.
pub fn verbs(topology: Topology) -> &'static [&'static str] {
    match topology {
        Topology::Queue => QUEUE_VERBS,
        Topology::Conversation => CONVERSATION_VERBS,
        Topology::Audience => AUDIENCE_VERBS,
    }
}

/// The four templates of a topology; `{s}` subject, `{v}` verb, `{l}` location phrase.
pub fn templates(topology: Topology) -> [&'static str; 4] {
    match topology {
        Topology::Queue => [
            "Join the queue {l}.",
            "Get in line with {s} {v} {l}.",
            "Please line up behind {s} {v} {l}.",
            "Take your place at the end of the line of {s} {v} {l}.",
        ],
        Topology::Conversation => [
            "Join the conversation {l}.",
            "Go and join {s} {v} {l}.",
            "Please join {s} who are {v} {l}.",
            "Walk over to {s} {v} {l} and join in.",
        ],
        Topology::Audience => {
            ["Join the audience {l}.", "Join {s} {v} {l}.", "Find a spot among {s} {v} {l}.", "Stand with {s} {v} {l}."]
        }
    }
}

/// Picks an element uniformly.
pub(crate) fn pick<'a, T, R: Rng + ?Sized>(rng: &mut R, items: &'a [T]) -> &'a T {
    &items[rng.random_range(0..items.len())]
}

/// An instruction for a group of `topology` at the landmark `kind`.
pub fn instruction<R: Rng + ?Sized>(rng: &mut R, topology: Topology, kind: &LandmarkKind) -> String {
    let template = *pick(rng, &templates(topology));
    let subject = *pick::<&str, R>(rng, subjects(topology));
    let verb = *pick::<&str, R>(rng, verbs(topology));
    template.replace("{s}", subject).replace("{v}", verb).replace("{l}", kind.phrase)
}

/// Where the robot is told to look for the target, when more than one group is in view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cue {
    /// The target's landmark ("at the coffee stall").
    Landmark,
    /// The target's topology or activity, when no other group has it ("join the queue").
    Topology,
    /// The leftmost group as the robot sees it.
    Left,
    /// The rightmost group.
    Right,
    /// The nearest group.
    Nearest,
    /// The farthest group.
    Farthest,
    /// The group with clearly the most people.
    Largest,
    /// The group with clearly the fewest people.
    Smallest,
    /// The only group of its size, named by its count ("the line of six"); broad
    /// language only ([`crate::phrasing`]).
    Count,
    /// The only group behind the robot ("the queue behind you"); broad language only.
    Behind,
    /// A queue named by what its landmark serves ("I'd like a coffee"); broad language
    /// only.
    Errand,
}

impl Cue {
    /// Every cue.
    pub const ALL: [Cue; 11] = [
        Cue::Landmark,
        Cue::Topology,
        Cue::Left,
        Cue::Right,
        Cue::Nearest,
        Cue::Farthest,
        Cue::Largest,
        Cue::Smallest,
        Cue::Count,
        Cue::Behind,
        Cue::Errand,
    ];

    /// The snake-case name, as serialised.
    pub fn as_str(self) -> &'static str {
        match self {
            Cue::Landmark => "landmark",
            Cue::Topology => "topology",
            Cue::Left => "left",
            Cue::Right => "right",
            Cue::Nearest => "nearest",
            Cue::Farthest => "farthest",
            Cue::Largest => "largest",
            Cue::Smallest => "smallest",
            Cue::Count => "count",
            Cue::Behind => "behind",
            Cue::Errand => "errand",
        }
    }
}

/// What a referring instruction can use of one group, in the robot's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupView {
    /// The group's topology.
    pub topology: Topology,
    /// Its landmark.
    pub kind: &'static LandmarkKind,
    /// Number of members.
    pub size: usize,
    /// Bearing of its centroid from the robot's heading, radians, positive to the left.
    pub bearing: f64,
    /// Distance of its centroid from the robot, metres.
    pub distance: f64,
}

/// Smallest bearing gap (radians) for "on your left / right" to be unambiguous.
pub const SIDE_GAP: f64 = 0.35;
/// Smallest distance gap (metres) for "nearest / farthest".
pub const DISTANCE_GAP: f64 = 1.5;
/// Smallest size gap (people) for "largest / smallest".
pub const SIZE_GAP: usize = 2;

/// The cues that single out `groups[0]` among `groups` (always at least
/// [`Cue::Landmark`], since landmarks are distinct).
pub fn cues(groups: &[GroupView]) -> Vec<Cue> {
    let (t, others) = (&groups[0], &groups[1..]);
    let mut out = vec![Cue::Landmark];
    if others.is_empty() {
        return out;
    }
    if others.iter().all(|o| o.topology != t.topology) {
        out.push(Cue::Topology);
    }
    let by = |f: &dyn Fn(&GroupView) -> bool| others.iter().all(f);
    if by(&|o| t.bearing - o.bearing >= SIDE_GAP) {
        out.push(Cue::Left);
    }
    if by(&|o| o.bearing - t.bearing >= SIDE_GAP) {
        out.push(Cue::Right);
    }
    if by(&|o| o.distance - t.distance >= DISTANCE_GAP) {
        out.push(Cue::Nearest);
    }
    if by(&|o| t.distance - o.distance >= DISTANCE_GAP) {
        out.push(Cue::Farthest);
    }
    if by(&|o| t.size >= o.size + SIZE_GAP) {
        out.push(Cue::Largest);
    }
    if by(&|o| o.size >= t.size + SIZE_GAP) {
        out.push(Cue::Smallest);
    }
    out
}

/// Names for a group of a topology, used with spatial and size cues.
pub fn nouns(topology: Topology) -> &'static [&'static str] {
    match topology {
        Topology::Queue => &["queue", "line", "people waiting in line"],
        Topology::Conversation => &["conversation", "people talking", "group chatting"],
        Topology::Audience => &["audience", "crowd", "spectators"],
    }
}

/// An instruction that singles out `groups[0]` by `cue`, which must be one of
/// [`cues`]`(groups)`.
pub fn referring<R: Rng + ?Sized>(rng: &mut R, groups: &[GroupView], cue: Cue) -> String {
    let t = &groups[0];
    // Half the spatial and size instructions say what kind of group it is, half only "group".
    let noun = if rng.random_bool(0.5) { *pick(rng, nouns(t.topology)) } else { *pick(rng, &["group", "people"]) };
    let subject = *pick::<&str, R>(rng, subjects(t.topology));
    let verb = *pick::<&str, R>(rng, verbs(t.topology));
    let template: &str = match cue {
        Cue::Landmark => return instruction(rng, t.topology, t.kind),
        Cue::Topology => {
            let options: [&str; 4] = match t.topology {
                Topology::Queue => ["Join the queue.", "Get in line.", "Join {s} {v}.", "Line up behind {s} {v}."],
                Topology::Conversation => {
                    ["Join the conversation.", "Join the chat.", "Join {s} {v}.", "Go and join {s} who are {v}."]
                }
                Topology::Audience => ["Join the audience.", "Join the crowd.", "Join {s} {v}.", "Stand with {s} {v}."],
            };
            return pick(rng, &options).replace("{s}", subject).replace("{v}", verb);
        }
        Cue::Left => pick::<&str, R>(
            rng,
            &["Join the {n} on your left.", "Go to the {n} to your left.", "Join the {n} on the left."],
        ),
        Cue::Right => pick::<&str, R>(
            rng,
            &["Join the {n} on your right.", "Go to the {n} to your right.", "Join the {n} on the right."],
        ),
        Cue::Nearest => {
            pick::<&str, R>(rng, &["Join the nearest {n}.", "Join the {n} closest to you.", "Go to the closest {n}."])
        }
        Cue::Farthest => pick::<&str, R>(
            rng,
            &["Join the {n} furthest away.", "Join the farthest {n}.", "Go to the {n} furthest from you."],
        ),
        Cue::Largest => pick::<&str, R>(
            rng,
            &["Join the biggest {n}.", "Join the largest {n}.", "Join the {n} with the most people."],
        ),
        Cue::Smallest => pick::<&str, R>(
            rng,
            &["Join the smallest {n}.", "Join the {n} with the fewest people.", "Join the little {n}."],
        ),
        Cue::Count | Cue::Behind | Cue::Errand => {
            return crate::phrasing::instruction(rng, crate::phrasing::Split::InDistribution, groups, cue);
        }
    };
    template.replace("{n}", noun).replace("{s}", subject).replace("{v}", verb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use std::collections::HashSet;

    #[test]
    fn pools_have_the_papers_sizes_and_no_repeats() {
        let mut phrases = HashSet::new();
        for t in Topology::ALL {
            assert_eq!(landmarks(t).len(), 20, "{t}");
            assert_eq!(subjects(t).len(), 30, "{t}");
            assert_eq!(verbs(t).len(), 30, "{t}");
            assert_eq!(subjects(t).iter().collect::<HashSet<_>>().len(), 30, "{t} subjects repeat");
            assert_eq!(verbs(t).iter().collect::<HashSet<_>>().len(), 30, "{t} verbs repeat");
            for k in landmarks(t) {
                assert!(k.phrase.ends_with(k.label), "{k:?}");
                phrases.insert(k.phrase);
            }
        }
        assert_eq!(phrases.len(), 60, "60 distinct location phrases");
    }

    fn view(topology: Topology, size: usize, bearing: f64, distance: f64) -> GroupView {
        GroupView { topology, kind: &QUEUE_LANDMARKS[0], size, bearing, distance }
    }

    #[test]
    fn cues_only_when_they_single_out_the_target() {
        let target = view(Topology::Queue, 6, 0.8, 3.0);
        let groups = [target, view(Topology::Conversation, 3, 0.0, 6.0), view(Topology::Queue, 2, -0.5, 7.0)];
        let got = cues(&groups);
        assert_eq!(got, vec![Cue::Landmark, Cue::Left, Cue::Nearest, Cue::Largest]);
        assert_eq!(cues(&groups[..2]), vec![Cue::Landmark, Cue::Topology, Cue::Left, Cue::Nearest, Cue::Largest]);
        // Too close in bearing for "left", too close in size for "largest".
        let groups = [target, view(Topology::Audience, 5, 0.6, 4.0)];
        assert_eq!(cues(&groups), vec![Cue::Landmark, Cue::Topology]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for cue in cues(&[target, view(Topology::Conversation, 3, 0.0, 6.0)]) {
            let text = referring(&mut rng, &[target, view(Topology::Conversation, 3, 0.0, 6.0)], cue);
            assert!(!text.contains('{') && text.ends_with('.'), "{cue:?}: {text}");
        }
    }
}
