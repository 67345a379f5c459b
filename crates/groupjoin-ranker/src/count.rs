//! Counts in the instruction ("the two people chatting", "the line of six", "the
//! ten-person queue"): the size of a group is a hard fact the sentence embedding barely
//! carries, and one member too many or too few moves a queue's tail and with it the
//! joining pose. [`stated_count`] reads a count that refers to people, and [`count_prior`]
//! turns it into a per-hypothesis score offset that [`crate::rank_features_with_prior`]
//! adds to the GeoEncoder's scores (the paper's section "Hypothesis Ranking" has no count
//! term; it is our addition).

/// Score taken off per member a hypothesis has too many or too few, by default (scores
/// live in `[-1, 1]`; a neighbour of the true group typically scores 0.1 to 0.5 lower).
/// A model's own value is its config's `count_penalty`.
pub const COUNT_PENALTY: f32 = 0.35;

const NUMBERS: [(&str, usize); 20] = [
    ("one", 1),
    ("two", 2),
    ("three", 3),
    ("four", 4),
    ("five", 5),
    ("six", 6),
    ("seven", 7),
    ("eight", 8),
    ("nine", 9),
    ("ten", 10),
    ("eleven", 11),
    ("twelve", 12),
    ("thirteen", 13),
    ("fourteen", 14),
    ("fifteen", 15),
    ("sixteen", 16),
    ("seventeen", 17),
    ("eighteen", 18),
    ("nineteen", 19),
    ("twenty", 20),
];

/// Words a count of people is followed by ("two people", "three friends", "the six
/// waiting", "the three who are talking").
const PEOPLE: [&str; 42] = [
    "people",
    "persons",
    "person",
    "folks",
    "guys",
    "friends",
    "men",
    "women",
    "kids",
    "children",
    "students",
    "colleagues",
    "tourists",
    "others",
    "of",
    "individuals",
    "visitors",
    "fans",
    "travellers",
    "travelers",
    "customers",
    "adults",
    "spectators",
    "onlookers",
    "viewers",
    "watchers",
    "listeners",
    "commuters",
    "shoppers",
    "passengers",
    "who",
    "waiting",
    "chatting",
    "talking",
    "watching",
    "standing",
    "queuing",
    "queueing",
    "lining",
    "listening",
    "having",
    "looking",
];

/// Group nouns a count follows with "of" ("a line of six", "the group of four").
const GROUPS: [&str; 14] = [
    "line",
    "queue",
    "group",
    "circle",
    "crowd",
    "party",
    "bunch",
    "row",
    "huddle",
    "cluster",
    "audience",
    "conversation",
    "chat",
    "gathering",
];

/// Nouns that, after a number, make it a count of people in a group ("the ten-person
/// line", "the four-person group", "the six-strong queue").
const COUNTED_GROUPS: [&str; 8] = ["line", "queue", "group", "circle", "crowd", "audience", "conversation", "chat"];

fn number(word: &str) -> Option<usize> {
    if let Ok(n) = word.parse::<usize>() {
        return (1..=200).contains(&n).then_some(n);
    }
    NUMBERS.iter().find(|(w, _)| *w == word).map(|&(_, n)| n)
}

/// Every word the count rules look for.
fn keywords() -> Vec<&'static str> {
    NUMBERS.iter().map(|(w, _)| *w).chain(PEOPLE).chain(GROUPS).chain(["strong", "member"]).collect()
}

/// The number of people `instruction` says the group has, if it says so: a number
/// before a word for people ("two people", "3 friends", "the two of them"), a
/// "-person" compound ("the ten-person line"), a number after a group noun and "of"
/// ("the line of six"), or "pair" / "duo" / "trio". Other numbers ("gate 2",
/// "platform nine") are not counts. Words of four letters or more are read through one
/// typing slip ([`groupjoin_text::slips`]: "the eigt colleagues" states eight).
pub fn stated_count(instruction: &str) -> Option<usize> {
    let lower = instruction.to_lowercase();
    let words = groupjoin_text::slips::corrected_words(&lower, &keywords());
    for (i, w) in words.iter().enumerate() {
        let next = words.get(i + 1).copied().unwrap_or("");
        let after = words.get(i + 2).copied().unwrap_or("");
        if let Some(n) = number(w) {
            let person_compound =
                matches!(next, "person" | "people" | "strong" | "man" | "member") && COUNTED_GROUPS.contains(&after);
            // "the six in the queue", "the two in line".
            let in_line = next == "in"
                && (matches!(after, "line" | "queue")
                    || (after == "the" && matches!(words.get(i + 3).copied(), Some("line" | "queue"))));
            let before_people = PEOPLE.contains(&next) && (next != "of" || after == "them" || after == "you");
            let after_group = i >= 2 && words[i - 1] == "of" && GROUPS.contains(&words[i - 2]);
            if person_compound || before_people || after_group || in_line {
                return Some(n);
            }
        }
        match *w {
            // Not "couple": "a couple of people" is vague, and "the couple" names any
            // pair-like group in casual speech.
            "pair" | "duo" => return Some(2),
            "trio" => return Some(3),
            _ => {}
        }
    }
    None
}

/// The per-hypothesis offsets for the sizes `sizes`: zero when the instruction states no
/// count, else minus `penalty` (a model's `count_penalty`, [`COUNT_PENALTY`] by default)
/// per member off the stated count.
pub fn count_prior(instruction: &str, sizes: impl IntoIterator<Item = usize>, penalty: f32) -> Option<Vec<f32>> {
    let n = stated_count(instruction)?;
    Some(sizes.into_iter().map(|s| -penalty * s.abs_diff(n) as f32).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_of_people_are_read() {
        let cases = [
            ("Join the two people chatting to your right.", Some(2)),
            ("I'd like to get a coffee; join the two people in line.", Some(2)),
            ("Stand at the end of the ten-person line.", Some(10)),
            ("Join the line of six.", Some(6)),
            ("join the group of 4 by the door", Some(4)),
            ("Join the 3 friends at the fountain", Some(3)),
            ("Join the two of them.", Some(2)),
            ("Join the pair by the window.", Some(2)),
            ("Join the trio near the stage.", Some(3)),
            ("Join the 7 spectators.", Some(7)),
            ("Get behind the six in the queue.", Some(6)),
            ("Join the eight-strong line.", Some(8)),
            ("Join the audience of nine.", Some(9)),
            ("Join the three who are talking.", Some(3)),
            ("The four chatting, please.", Some(4)),
            // Typing slips in the number or the word after it, and real words that
            // are not slips.
            ("Join the eigt colleagues chatting.", Some(8)),
            ("Join the fvie colleages chatting.", Some(5)),
            ("Join the qieue of 14.", Some(14)),
            ("Takke your place behind the elevne peoale in the queue.", Some(11)),
            ("Join your friends chatting.", None),
            ("Join the nice people chatting.", None),
        ];
        for (text, want) in cases {
            assert_eq!(stated_count(text), want, "{text}");
        }
    }

    #[test]
    fn other_numbers_are_not_counts() {
        for text in [
            "Join the queue at gate 2.",
            "Join the line for platform nine.",
            "Join the queue.",
            "Join the one at the kiosk.",
            "Join the queue at gate 2 in the hall.",
        ] {
            assert_eq!(stated_count(text), None, "{text}");
        }
    }

    #[test]
    fn the_prior_charges_per_member_off_the_count() {
        assert_eq!(count_prior("Join the queue.", [2, 3], COUNT_PENALTY), None);
        let p = count_prior("Join the three people waiting.", [2, 3, 5], COUNT_PENALTY).unwrap();
        assert_eq!(p, vec![-COUNT_PENALTY, 0.0, -2.0 * COUNT_PENALTY]);
    }
}
