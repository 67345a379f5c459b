//! The broad simulator's language (grounding issue 12, item 2; the paper's section
//! "Goal Prediction" used four templates per topology): over 400 templates with slot
//! fillers, by cue and topology, more landmark labels with their errands, counts,
//! relative places, indirect requests, polite and terse forms, and typos.
//!
//! A share of the templates, landmark labels and activities is **held out**: only the
//! shifted split ([`Split::Shifted`]) uses them, and nothing trains or selects on it.
//!
//! Slots: `{l}` the location phrase ("at the coffee stall"), `{lb}` the landmark ("the
//! coffee stall"), `{s}` a subject ("the commuters"), `{v}` an activity ("buying
//! tickets"), `{n}` a group noun ("queue"), `{k}` a count ("six"), `{e}` the
//! landmark's errand ("get a coffee"), `{side}` left or right.

use groupjoin_scene::Topology;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::language::{self, Cue, GroupView, LandmarkKind};

/// Which half of the generator's vocabulary and shapes a scene draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Training, validation and test scenes: the training templates, labels and
    /// formation families.
    InDistribution,
    /// The shifted split: held-out templates, labels, activities and formation families.
    Shifted,
}

macro_rules! kinds {
    ($($label:literal => $phrase:literal),* $(,)?) => { &[$(LandmarkKind { label: $label, phrase: $phrase }),*] };
}

const MORE_QUEUE: &[LandmarkKind] = kinds![
    "bubble tea shop" => "at the bubble tea shop", "taco stand" => "at the taco stand",
    "hot dog stand" => "at the hot dog stand", "juice bar" => "at the juice bar",
    "ticket office" => "at the ticket office", "post office counter" => "at the post office counter",
    "burger van" => "at the burger van", "ramen stall" => "at the ramen stall",
    "popcorn stand" => "at the popcorn stand", "boarding gate" => "at the boarding gate",
    "check-in desk" => "at the check-in desk", "toilets" => "outside the toilets",
    "help desk" => "at the help desk", "smoothie stand" => "at the smoothie stand",
    "pretzel stand" => "at the pretzel stand",
];

const HELD_OUT_QUEUE: &[LandmarkKind] = kinds![
    "crepe stand" => "at the crepe stand", "kebab shop" => "at the kebab shop",
    "lemonade stand" => "at the lemonade stand", "ferry terminal" => "at the ferry terminal",
    "bike rental" => "at the bike rental", "customs desk" => "at the customs desk",
    "pizza counter" => "at the pizza counter", "museum entrance" => "at the museum entrance",
    "ticket window" => "at the ticket window", "dumpling stall" => "at the dumpling stall",
];

const MORE_CONVERSATION: &[LandmarkKind] = kinds![
    "high table" => "at the high table", "water cooler" => "by the water cooler",
    "coffee machine" => "next to the coffee machine", "fireplace" => "by the fireplace",
    "railing" => "along the railing", "tree" => "under the tree",
    "picnic table" => "at the picnic table", "fire pit" => "around the fire pit",
    "display case" => "by the display case", "pool table" => "near the pool table",
    "balcony door" => "by the balcony door", "map board" => "next to the map board",
];

const HELD_OUT_CONVERSATION: &[LandmarkKind] = kinds![
    "standing desk" => "at the standing desk", "umbrella stand" => "by the umbrella stand",
    "ping pong table" => "near the ping pong table", "clock tower" => "under the clock tower",
    "mailbox" => "next to the mailbox", "flagpole" => "by the flagpole",
    "hedge" => "beside the hedge", "phone booth" => "near the phone booth",
    "sculpture garden" => "in the sculpture garden", "drinks cabinet" => "by the drinks cabinet",
];

const MORE_AUDIENCE: &[LandmarkKind] = kinds![
    "sculpture" => "around the sculpture", "mime" => "around the mime",
    "fire dancer" => "around the fire dancer", "bandstand" => "in front of the bandstand",
    "dancers" => "watching the dancers", "clown" => "around the clown",
    "puppet show" => "at the puppet show", "speaker" => "in front of the speaker",
    "singer" => "in front of the singer", "juggler" => "around the juggler",
    "runway" => "along the runway", "live band" => "in front of the live band",
    "tv screen" => "in front of the tv screen",
];

const HELD_OUT_AUDIENCE: &[LandmarkKind] = kinds![
    "puppeteer" => "around the puppeteer", "comedian" => "in front of the comedian",
    "choir" => "in front of the choir", "break dancers" => "around the break dancers",
    "art installation" => "at the art installation", "caricature artist" => "around the caricature artist",
    "beatboxer" => "around the beatboxer", "violinist" => "around the violinist",
    "cooking show" => "at the cooking show", "drone display" => "watching the drone display",
];

/// The errand that a landmark serves, for indirect requests ("I'd like a coffee").
fn errand(label: &str) -> Option<&'static str> {
    Some(match label {
        "coffee stall" => "get a coffee",
        "ticket booth" | "ticket window" => "buy a ticket",
        "food truck" => "get some food",
        "ice cream cart" => "get an ice cream",
        "bus stop" => "catch the bus",
        "information desk" => "ask for directions",
        "checkout counter" => "pay for this",
        "ticket machine" => "buy a train ticket",
        "bakery counter" => "buy some bread",
        "security gate" => "get through security",
        "taxi stand" => "get a taxi",
        "cash machine" => "get some cash",
        "registration desk" => "register",
        "water fountain" => "get a drink of water",
        "pharmacy counter" => "pick up my prescription",
        "noodle stand" => "get some noodles",
        "entrance gate" => "get in",
        "elevator" => "take the lift",
        "photo booth" => "get my photo taken",
        "cloakroom" => "drop off my coat",
        "bubble tea shop" => "get a bubble tea",
        "taco stand" => "get some tacos",
        "hot dog stand" => "get a hot dog",
        "juice bar" => "get a juice",
        "ticket office" => "buy tickets",
        "post office counter" => "post a parcel",
        "burger van" => "get a burger",
        "ramen stall" => "get some ramen",
        "popcorn stand" => "get popcorn",
        "boarding gate" => "board the plane",
        "check-in desk" => "check in",
        "toilets" => "use the toilet",
        "help desk" => "get some help",
        "smoothie stand" => "get a smoothie",
        "pretzel stand" => "get a pretzel",
        "crepe stand" => "get a crepe",
        "kebab shop" => "get a kebab",
        "lemonade stand" => "get some lemonade",
        "ferry terminal" => "catch the ferry",
        "bike rental" => "rent a bike",
        "customs desk" => "go through customs",
        "pizza counter" => "get a slice of pizza",
        "museum entrance" => "get into the museum",
        "dumpling stall" => "get some dumplings",
        _ => return None,
    })
}

const HELD_OUT_VERBS: [&[&str]; 3] = [
    &["waiting for crepes", "lining up for the ferry", "waiting to rent bikes", "queuing for pizza"],
    &["chatting about the trip", "debating the menu", "talking about the exhibition", "sharing a joke"],
    &["watching the puppeteer", "listening to the choir", "enjoying the comedy", "watching the drones"],
];

const MORE_VERBS: [&[&str]; 3] = [
    &["waiting for ice cream", "waiting for bubble tea", "waiting for tacos", "queuing for the toilets"],
    &["having a drink together", "talking about work", "chatting by the table", "having a laugh"],
    &["enjoying the sculpture", "watching the mime", "listening to the speaker", "watching the fire show"],
];

const HELD_OUT_SUBJECTS: [&[&str]; 3] = [
    &["the day trippers", "the concert goers", "the cruise passengers"],
    &["the conference goers", "the flatmates", "the club members"],
    &["the festival goers", "the school group", "the theatre fans"],
];

/// Templates that name the landmark (`{l}` or `{lb}`), per topology.
const LANDMARK: [&[&str]; 3] = [
    &[
        "Join the queue {l}.",
        "Get in line {l}.",
        "Please line up behind {s} {v} {l}.",
        "Take your place at the end of the line of {s} {v} {l}.",
        "Get in line with {s} {v} {l}.",
        "Queue up {l}.",
        "Join the line {l}, please.",
        "Could you join the queue {l}?",
        "Stand at the back of the queue {l}.",
        "Go to the end of the line {l}.",
        "Wait in line {l}.",
        "Line up {l}.",
        "Join the people queuing {l}.",
        "I need you to queue {l}.",
        "Head to {lb} and join the line.",
        "Find the end of the queue {l}.",
        "There's a line {l}; join it.",
        "Get behind the last person in the queue {l}.",
        "Take a spot in the line {l}.",
        "Queue behind {s} {v} {l}.",
        "Join {s} waiting {l}.",
        "Please wait your turn {l}.",
        "{lb} queue, please.",
        "Queue {l}.",
        "Go and stand in line {l}.",
        "Can you get in the queue {l}?",
        "Get us a place in the line {l}.",
        "Join the back of the line {l}.",
        "Hop in line {l}.",
        "We need to queue {l}; join the line.",
        "Join the end of the queue of {s} {v} {l}.",
        "Move to the back of the line {l}.",
        "Be next in line {l}.",
        "Line up with the others {l}.",
        "Join the waiting line {l}.",
        "Head over to {lb} and queue up.",
        "Please queue up behind the last person {l}.",
        "Join {s} who are {v} {l}.",
        "Take your turn in the queue {l}.",
        "Get to the back of the line {l}.",
        "{lb} line.",
        "Line at {lb}.",
        "Queue for {lb}.",
        "Back of the queue {l}.",
        "End of the line {l}, please.",
        "Robot, join the queue {l}.",
        "Would you queue {l} for me?",
        "Just get in line {l}.",
        "Kindly join the queue {l}.",
    ],
    &[
        "Join the conversation {l}.",
        "Go and join {s} {v} {l}.",
        "Please join {s} who are {v} {l}.",
        "Walk over to {s} {v} {l} and join in.",
        "Join the chat {l}.",
        "Join the group talking {l}.",
        "Go over to the people chatting {l}.",
        "Could you join the conversation {l}?",
        "Join in with {s} {l}.",
        "Say hello to {s} {l} and join them.",
        "Join the little group {l}.",
        "Join the circle {l}.",
        "Find a place in the circle {l}.",
        "Go and talk with {s} {l}.",
        "Head over to {lb} and join the conversation.",
        "Join in with {s} {v} {l}.",
        "Please go and join the discussion {l}.",
        "Step into the conversation {l}.",
        "Join those chatting {l}.",
        "Can you join the group {l}?",
        "Join the people standing and talking {l}.",
        "Go and be part of the conversation {l}.",
        "Join the huddle {l}.",
        "Take part in the conversation {l}.",
        "Slot into the group {l}.",
        "Approach {s} {l} and join in.",
        "Join the talk {l}.",
        "Join the group of {s} {l}.",
        "Join the ones talking {l}.",
        "Go join the chat {l}.",
        "Join {s} chatting {l}.",
        "Join the discussion {l}.",
        "Walk up to the group {l} and join them.",
        "Go to {lb} and join the people talking there.",
        "Join the gathering {l}.",
        "Hang out with {s} {l}.",
        "I'd like to meet {s} {l}.",
        "I want to talk to the people {l}.",
        "Let's say hello to {s} {l}.",
        "Take me to the conversation {l}.",
        "Let's catch up with {s} {l}.",
        "Join the chat {l}, please.",
        "Chat {l}.",
        "Group {l}, join in.",
        "Conversation {l}.",
        "Robot, join the group {l}.",
        "Would you join the chat {l}?",
        "Just join the people {l}.",
        "Kindly join the conversation {l}.",
        "The talkers {l}: join them.",
    ],
    &[
        "Join the audience {l}.",
        "Watch with {s} {v} {l}.",
        "Find a spot among {s} {v} {l}.",
        "Stand with {s} {v} {l}.",
        "Join the crowd {l}.",
        "Watch with the audience {l}.",
        "Find a place to watch {l}.",
        "Join the spectators {l}.",
        "Stand with the onlookers {l}.",
        "Join the people watching {l}.",
        "Could you join the audience {l}?",
        "Go and watch {l} with the others.",
        "Join the crowd gathered {l}.",
        "Find somewhere to stand and watch {l}.",
        "Stand at the back of the crowd {l}.",
        "Join the viewers {l}.",
        "Take a spot in the audience {l}.",
        "Go to {lb} and join the audience.",
        "Join those watching {l}.",
        "Stand among {s} {l}.",
        "Watch along with {s} {l}.",
        "Please join the audience {l}.",
        "Find a gap in the crowd {l}.",
        "Join the onlookers {l}.",
        "Get a view {l} with the crowd.",
        "Stand behind the people watching {l}.",
        "Join the group watching {l}.",
        "Join {s} gathered {l}.",
        "Join the audience gathered {l}.",
        "Be part of the audience {l}.",
        "Stand with the crowd {l}.",
        "Stand with {s} who are {v} {l}.",
        "Head to {lb} and watch with the others.",
        "Take your place among the spectators {l}.",
        "Join the ring of people {l}.",
        "Join everyone watching {l}.",
        "Enjoy {lb} with the crowd.",
        "Join the spectators gathered {l}.",
        "Watch {lb} with the others.",
        "I'd like to see {lb}; join the crowd.",
        "Audience {l}.",
        "Crowd {l}, please.",
        "Watch {lb}.",
        "Robot, join the audience {l}.",
        "Would you join the crowd {l}?",
        "Just stand with the crowd {l}.",
        "Kindly join the spectators {l}.",
        "I want to watch {lb} too.",
        "Let's see {lb} with the others.",
        "Take me to watch {lb}.",
    ],
];

/// Templates that name the kind of group or its activity, when no other group has it.
const TOPOLOGY: [&[&str]; 3] = [
    &[
        "Join the queue.",
        "Get in line.",
        "Join {s} {v}.",
        "Line up behind {s} {v}.",
        "Join the line.",
        "Queue up.",
        "Get in the queue, please.",
        "Go to the end of the line.",
        "Stand in line.",
        "Take a place in the queue.",
        "Join the people waiting in line.",
        "Line up.",
        "Please join the queue.",
        "Could you get in line?",
        "Queue.",
        "Join the end of the queue.",
        "Find the back of the line.",
        "Wait in line with the others.",
        "Join the people queuing.",
        "Get at the back of the queue.",
        "Join {s} waiting in line.",
        "Be next in line.",
        "Hop in the queue.",
        "Join the waiting line.",
        "Get behind the last person in line.",
        "Line up with {s} {v}.",
        "Wait your turn in line.",
        "Join {s} who are {v}.",
    ],
    &[
        "Join the conversation.",
        "Join the chat.",
        "Join in with {s} {v}.",
        "Go and join {s} who are {v}.",
        "Join the people talking.",
        "Join the group chatting.",
        "Join in the conversation.",
        "Go and chat with {s}.",
        "Join the discussion.",
        "Join the circle of people talking.",
        "Could you join the conversation?",
        "Please join the chat.",
        "Join the huddle.",
        "Join those talking.",
        "Say hi and join the conversation.",
        "Join the people having a chat.",
        "Join {s} having a conversation.",
        "Take part in the conversation.",
        "Join the talking group.",
        "Join the group that's chatting.",
        "Go and talk with {s}.",
        "Step into the conversation.",
        "Be part of the conversation.",
        "Join the group in conversation.",
        "Chat with the group.",
        "Conversation, please.",
        "Join {s} {v}, please.",
        "I'd like to chat with {s}.",
    ],
    &[
        "Join the audience.",
        "Join the crowd.",
        "Watch with {s} {v}.",
        "Stand with {s} {v}.",
        "Join the spectators.",
        "Join the onlookers.",
        "Join the people watching.",
        "Watch with the crowd.",
        "Find a spot in the audience.",
        "Join those watching.",
        "Join the viewers.",
        "Stand with the audience.",
        "Could you join the audience?",
        "Please join the crowd watching.",
        "Join the people looking on.",
        "Go and watch with everyone.",
        "Join the crowd of {s}.",
        "Be part of the audience.",
        "Stand with {s} who are {v}.",
        "Find a place to watch with the others.",
        "Join the gathered crowd.",
        "Stand among the spectators.",
        "Join the group watching.",
        "Take a spot among the onlookers.",
        "Watch along with {s}.",
        "Join everyone watching.",
        "Join the audience, please.",
        "I want to watch too; join the crowd.",
    ],
];

const SIDE: &[&str] = &[
    "Join the {n} on your {side}.",
    "Go to the {n} to your {side}.",
    "Join the {n} on the {side}.",
    "The {n} on your {side}: join them.",
    "Join the {n} over to your {side}.",
    "Head to the {n} on the {side}.",
    "Join the {n} on the {side}-hand side.",
    "Go and join the {n} to the {side}.",
    "Please join the {n} on your {side}.",
    "Could you join the {n} on the {side}?",
    "Join the {n} to the {side} of you.",
    "Turn {side} and join the {n}.",
    "Join the {side} {n}.",
    "The {side} {n}, please.",
    "Join the {n} that's on your {side}.",
    "Go {side} and join the {n}.",
    "Join the {n} you see on your {side}.",
    "Join the {n} off to the {side}.",
    "Join the {n} at your {side}.",
    "Join the {n} on the {side} side.",
    "Over on your {side}, join the {n}.",
    "Join the one on the {side}.",
    "Go to the {side} and join the {n} there.",
    "Pick the {n} on the {side} and join it.",
    "Join the {n} furthest to your {side}.",
];

const BEHIND: &[&str] = &[
    "Join the {n} behind you.",
    "Turn around and join the {n}.",
    "Join the {n} at your back.",
    "The {n} behind you: join them.",
    "Go to the {n} behind you.",
    "Join the {n} behind us.",
    "Turn round and join the {n} there.",
    "Please join the {n} behind you.",
    "Join the {n} that's behind you.",
    "Head back to the {n} behind you.",
    "Join the {n} back there, behind you.",
    "Behind you is a {n}; join it.",
];

const NEAREST: &[&str] = &[
    "Join the nearest {n}.",
    "Join the {n} closest to you.",
    "Go to the closest {n}.",
    "Join the {n} nearest to you.",
    "Join the nearby {n}.",
    "Join the closest {n}, please.",
    "Go to the nearest {n}.",
    "Join whichever {n} is nearest.",
    "Join the {n} that is closest.",
    "Join the {n} nearest us.",
    "Could you join the nearest {n}?",
    "The closest {n}, please.",
    "Join the {n} that's nearest.",
    "Go over to the nearest {n}.",
    "Head to the closest {n}.",
    "Join the {n} close by.",
];

const FARTHEST: &[&str] = &[
    "Join the {n} furthest away.",
    "Join the farthest {n}.",
    "Go to the {n} furthest from you.",
    "Join the {n} that's farthest away.",
    "Join the distant {n}.",
    "Join the far {n}, over there.",
    "Join the {n} at the far end.",
    "Go to the farthest {n}.",
    "Join the most distant {n}.",
    "Join the far {n}.",
    "Head to the {n} furthest from us.",
    "Could you join the farthest {n}?",
    "Join the {n} farthest from here.",
    "The far {n}, please.",
    "Join the {n} that's furthest off.",
];

const LARGEST: &[&str] = &[
    "Join the biggest {n}.",
    "Join the largest {n}.",
    "Join the {n} with the most people.",
    "Join the big {n}.",
    "Join the busiest {n}.",
    "Go to the largest {n}.",
    "Join the bigger {n}.",
    "Join the most crowded {n}.",
    "Join the large {n}.",
    "The biggest {n}, please.",
    "Join the {n} that has the most people.",
    "Join the {n} with the most members.",
];

const SMALLEST: &[&str] = &[
    "Join the smallest {n}.",
    "Join the {n} with the fewest people.",
    "Join the little {n}.",
    "Join the small {n}.",
    "Join the smaller {n}.",
    "Go to the smallest {n}.",
    "Join the {n} with the fewest members.",
    "Join the tiny {n}.",
    "Join the least crowded {n}.",
    "The smallest {n}, please.",
    "Join the {n} that has the fewest people.",
    "Join the shortest {n}.",
];

const COUNT: [&[&str]; 3] = [
    &[
        "Join the line of {k}.",
        "Join the {k} people in line.",
        "Stand at the end of the {k}-person queue.",
        "Join the queue of {k}.",
        "Join the {k} people queuing.",
        "Get behind the {k} people waiting.",
        "Join the line with {k} people.",
        "Line up behind the {k} people.",
        "Join the {k}-person line.",
        "Join the {k} waiting in line.",
        "Get in the line of {k} people.",
        "Join the queue with {k} people in it.",
        "Queue behind the {k} of them.",
        "Take your place behind the {k} people in the queue.",
        "Join the {k} people standing in line.",
        "The line of {k}, please.",
        "Queue of {k}.",
        "Get behind the {k} in the queue.",
        "Join the {k}-strong line.",
        "Line up after the {k} people.",
    ],
    &[
        "Join the {k} people chatting.",
        "Join the group of {k} talking.",
        "Go and join the {k} friends.",
        "Join the {k} people talking.",
        "Join the {k} of them chatting.",
        "Join the conversation of {k}.",
        "Join the {k}-person conversation.",
        "Join the group of {k}.",
        "Join the {k} people having a chat.",
        "Join the circle of {k}.",
        "Go and talk with the {k} people.",
        "Join the {k} who are talking.",
        "Join the chat between the {k} people.",
        "Join the {k} colleagues chatting.",
        "Join the {k} people standing together.",
        "The {k} chatting, please.",
        "Group of {k}.",
        "Join the {k} having a conversation.",
        "Join the {k}-strong group.",
        "Chat with the {k} of them.",
    ],
    &[
        "Join the {k} people watching.",
        "Stand with the crowd of {k}.",
        "Join the {k} spectators.",
        "Join the audience of {k}.",
        "Join the {k} onlookers.",
        "Join the {k} people looking on.",
        "Join the group of {k} watching.",
        "Stand with the {k} people watching.",
        "Join the {k} viewers.",
        "Watch with the {k} people.",
        "Join the {k}-person audience.",
        "Join the {k} who are watching.",
        "Join the small crowd of {k}.",
        "Find a spot with the {k} spectators.",
        "Join the {k} people in the audience.",
        "The {k} watching, please.",
        "Crowd of {k}.",
        "Join the {k} watching the show.",
        "Join the {k}-strong audience.",
        "Watch with the {k} of them.",
    ],
];

const ERRAND: &[&str] = &[
    "I'd like to {e}; join the line.",
    "I want to {e}. Get in the queue.",
    "We need to {e}; please queue.",
    "Let's {e}. Join the queue.",
    "I'd like to {e}.",
    "Help me {e}: join the line.",
    "Time to {e}; get in line.",
    "I need to {e}. Line up, please.",
    "Could we {e}? Join the queue.",
    "I'm hoping to {e}, so please queue.",
    "Queue so that I can {e}.",
    "Get in line; I want to {e}.",
    "Let's go and {e}.",
    "I'd love to {e}; join the queue.",
    "We should {e}. Join the line there.",
    "Find the line to {e}.",
    "Join the line to {e}.",
    "Get in the queue to {e}.",
    "Queue up to {e}, please.",
    "I want to {e}.",
    "Need to {e}.",
    "Could you queue so I can {e}?",
    "Let's line up to {e}.",
    "I've got to {e}; find the line.",
    "Please get in line, I'd like to {e}.",
];

const NOUNS: [&[&str]; 3] = [
    &["queue", "line", "people waiting in line", "line of people", "people queuing"],
    &["conversation", "people talking", "group chatting", "chat", "circle of people"],
    &["audience", "crowd", "spectators", "onlookers", "people watching"],
];

/// Every template, by list: (the cue, the topology it is for or `None` for any, texts).
fn lists() -> Vec<(Cue, Option<Topology>, &'static [&'static str])> {
    let mut out = Vec::new();
    for (i, t) in Topology::ALL.into_iter().enumerate() {
        out.push((Cue::Landmark, Some(t), LANDMARK[i]));
        out.push((Cue::Topology, Some(t), TOPOLOGY[i]));
        out.push((Cue::Count, Some(t), COUNT[i]));
    }
    out.push((Cue::Errand, Some(Topology::Queue), ERRAND));
    for (cue, list) in [
        (Cue::Left, SIDE),
        (Cue::Behind, BEHIND),
        (Cue::Nearest, NEAREST),
        (Cue::Farthest, FARTHEST),
        (Cue::Largest, LARGEST),
        (Cue::Smallest, SMALLEST),
    ] {
        out.push((cue, None, list));
    }
    out
}

/// Whether the `index`-th template of its list is held out: one in five.
fn held_out(index: usize) -> bool {
    index % 5 == 3
}

/// The distinct templates of a split, each once (the side templates serve left and
/// right).
pub fn all_templates(split: Split) -> Vec<&'static str> {
    let mut out: Vec<&str> = lists()
        .into_iter()
        .flat_map(|(_, _, l)| l.iter().enumerate().filter(|(i, _)| held_out(*i) == (split == Split::Shifted)))
        .map(|(_, t)| *t)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The templates of `split` for `cue` and `topology`.
fn templates(split: Split, cue: Cue, topology: Topology) -> Vec<&'static str> {
    let cue = if cue == Cue::Right { Cue::Left } else { cue };
    lists()
        .into_iter()
        .filter(|(c, t, _)| *c == cue && t.is_none_or(|t| t == topology))
        .flat_map(|(_, _, l)| l.iter().enumerate())
        .filter(|(i, _)| held_out(*i) == (split == Split::Shifted))
        .map(|(_, t)| *t)
        .collect()
}

/// The landmark kinds of a topology in a split.
pub fn landmarks(split: Split, topology: Topology) -> Vec<&'static LandmarkKind> {
    let (more, held): (&[LandmarkKind], &[LandmarkKind]) = match topology {
        Topology::Queue => (MORE_QUEUE, HELD_OUT_QUEUE),
        Topology::Conversation => (MORE_CONVERSATION, HELD_OUT_CONVERSATION),
        Topology::Audience => (MORE_AUDIENCE, HELD_OUT_AUDIENCE),
    };
    match split {
        Split::InDistribution => language::landmarks(topology).iter().chain(more).collect(),
        Split::Shifted => held.iter().collect(),
    }
}

/// Whether `label` belongs to another topology's pool than `topology`'s (in either split):
/// a label that [`crate::Variation::mixed_labels`] drew from elsewhere.
pub fn label_is_mixed(topology: Topology, label: &str) -> bool {
    let holds = |t: Topology| {
        [Split::InDistribution, Split::Shifted].into_iter().any(|s| landmarks(s, t).iter().any(|k| k.label == label))
    };
    !holds(topology) && Topology::ALL.into_iter().any(holds)
}

fn topology_index(t: Topology) -> usize {
    Topology::ALL.iter().position(|x| *x == t).expect("a topology")
}

/// Number words, indexed by their value (zero to twenty).
pub const NUMBER_WORDS: [&str; 21] = [
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
    "twenty",
];

/// The number word for `n` (or the digits, a third of the time, and beyond twenty).
fn count_word<R: Rng + ?Sized>(rng: &mut R, n: usize) -> String {
    if n < NUMBER_WORDS.len() && !rng.random_bool(1.0 / 3.0) { NUMBER_WORDS[n].to_owned() } else { n.to_string() }
}

/// The cues of the broad language that single out `groups[0]`: [`language::cues`] plus
/// its size alone ([`Cue::Count`]), "behind you" ([`Cue::Behind`]) and, for a queue
/// whose landmark has one, its errand ([`Cue::Errand`]).
pub fn cues(groups: &[GroupView]) -> Vec<Cue> {
    let mut out = language::cues(groups);
    let (t, others) = (&groups[0], &groups[1..]);
    if others.iter().all(|o| o.size != t.size) {
        out.push(Cue::Count);
    }
    if t.bearing.abs() >= 2.0 && others.iter().all(|o| o.bearing.abs() <= 1.4) {
        out.push(Cue::Behind);
    }
    if t.topology == Topology::Queue && errand(t.kind.label).is_some() {
        out.push(Cue::Errand);
    }
    out
}

/// An instruction of `split` that singles out `groups[0]` by `cue` (one of [`cues`]).
pub fn instruction<R: Rng + ?Sized>(rng: &mut R, split: Split, groups: &[GroupView], cue: Cue) -> String {
    let t = &groups[0];
    let ti = topology_index(t.topology);
    let options = templates(split, cue, t.topology);
    let template = *language::pick(rng, &options);
    let noun =
        if rng.random_bool(0.6) { *language::pick(rng, NOUNS[ti]) } else { *language::pick(rng, &["group", "people"]) };
    let subjects: Vec<&str> = match split {
        Split::InDistribution => language::subjects(t.topology).to_vec(),
        Split::Shifted => HELD_OUT_SUBJECTS[ti].to_vec(),
    };
    let verbs: Vec<&str> = match split {
        Split::InDistribution => language::verbs(t.topology).iter().chain(MORE_VERBS[ti]).copied().collect(),
        Split::Shifted => HELD_OUT_VERBS[ti].to_vec(),
    };
    let side = if cue == Cue::Right { "right" } else { "left" };
    let text = template
        .replace("{lb}", &format!("the {}", t.kind.label))
        .replace("{l}", t.kind.phrase)
        .replace("{s}", language::pick::<&str, R>(rng, &subjects))
        .replace("{v}", language::pick::<&str, R>(rng, &verbs))
        .replace("{n}", noun)
        .replace("{k}", &count_word(rng, t.size))
        .replace("{e}", errand(t.kind.label).unwrap_or("get served"))
        .replace("{side}", side);
    capitalise(&text)
}

fn capitalise(text: &str) -> String {
    let mut c = text.chars();
    c.next().map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
}

/// `text` with typing slips: each word of four letters or more is, with probability
/// `rate`, given one slip (two letters swapped, one dropped, one doubled or one
/// replaced by a keyboard neighbour).
pub fn with_typos<R: Rng + ?Sized>(rng: &mut R, text: &str, rate: f64) -> String {
    const NEIGHBOURS: &str = "qwertyuiopasdfghjklzxcvbnm";
    let words: Vec<String> = text
        .split(' ')
        .map(|w| {
            let chars: Vec<char> = w.chars().collect();
            let letters = chars.iter().filter(|c| c.is_ascii_alphabetic()).count();
            if letters < 4 || !rng.random_bool(rate) {
                return w.to_owned();
            }
            let mut c = chars.clone();
            let i = rng.random_range(1..letters.min(c.len()) - 1);
            match rng.random_range(0..4) {
                0 => c.swap(i, i + 1),
                1 => {
                    c.remove(i);
                }
                2 => c.insert(i, c[i]),
                _ => {
                    let k = NEIGHBOURS.find(c[i]).unwrap_or(0);
                    c[i] = NEIGHBOURS.as_bytes()[(k + 1) % NEIGHBOURS.len()] as char;
                }
            }
            c.into_iter().collect()
        })
        .collect();
    words.join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn over_400_templates_and_a_held_out_share() {
        let train = all_templates(Split::InDistribution);
        let held = all_templates(Split::Shifted);
        assert!(train.len() + held.len() >= 400, "{} + {} templates", train.len(), held.len());
        assert!(held.len() * 6 >= train.len(), "{} held out of {}", held.len(), train.len());
        assert!(train.iter().all(|t| !held.contains(t)), "a template in both splits");
    }

    #[test]
    fn every_cue_has_templates_in_both_splits() {
        for split in [Split::InDistribution, Split::Shifted] {
            for t in Topology::ALL {
                for cue in Cue::ALL {
                    if cue == Cue::Errand && t != Topology::Queue {
                        continue;
                    }
                    assert!(!templates(split, cue, t).is_empty(), "{split:?} {cue:?} {t}");
                }
            }
        }
    }

    #[test]
    fn labels_differ_between_splits_and_instructions_fill_every_slot() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for t in Topology::ALL {
            let (a, b) = (landmarks(Split::InDistribution, t), landmarks(Split::Shifted, t));
            assert!(a.iter().all(|k| !b.iter().any(|h| h.label == k.label)), "{t}");
            for split in [Split::InDistribution, Split::Shifted] {
                for kind in landmarks(split, t) {
                    assert!(kind.phrase.ends_with(kind.label), "{kind:?}");
                    let view = GroupView { topology: t, kind, size: 4, bearing: 2.5, distance: 3.0 };
                    for cue in cues(&[view]) {
                        let text = instruction(&mut rng, split, &[view], cue);
                        assert!(!text.contains('{') && text.chars().next().is_some_and(char::is_uppercase), "{text}");
                    }
                }
            }
        }
    }

    #[test]
    fn typos_change_long_words_only() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let text = "Join the queue at the ticket booth.";
        assert_eq!(with_typos(&mut rng, text, 0.0), text);
        let slipped = with_typos(&mut rng, text, 1.0);
        assert_ne!(slipped, text);
        assert!(slipped.starts_with("Join the") || slipped.starts_with('J'), "{slipped}");
        assert_eq!(slipped.split(' ').count(), text.split(' ').count());
    }
}
