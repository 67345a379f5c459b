//! Keywords read through one typing slip. The rules that read hard facts from an
//! instruction by its words (a count: "the eigt colleagues"; a topology: "the quueue")
//! would otherwise drop the fact whenever one of its words is mistyped, while the
//! sentence embedding shrugs the slip off. A slip is what a typist makes: two letters
//! swapped, one dropped, doubled or replaced (an optimal-string-alignment distance of
//! one). Real words one slip from a keyword ("your" from "four", "nice" from "nine",
//! "fine" from "five" and "line") are never corrected: they are what was meant.
//! (Our addition to the paper's section "Hypothesis Ranking".)

/// Shortest word, and keyword, that a slip is corrected in: three letters have too many
/// neighbours ("two" and "tow", "ten" and "then").
pub const MIN_LETTERS: usize = 4;

/// Real English words one slip from a keyword of the count, topology and side rules
/// (`groupjoin-ranker`'s `count`, `evidence` and `viewpoint`): every whole lower-case
/// word of four letters or more in the shipped text encoder's word-piece vocabulary
/// within one slip of one of their keywords, sorted, keywords among them ("eight" is one
/// slip from "right"). A word listed here is only ever read as itself.
const REAL_WORDS: [&str; 215] = [
    "adult",
    "aids",
    "audiences",
    "awaiting",
    "batch",
    "bench",
    "bids",
    "booking",
    "bright",
    "busch",
    "butch",
    "buys",
    "cans",
    "catch",
    "catching",
    "chad",
    "chan",
    "chant",
    "chanting",
    "chao",
    "chapter",
    "char",
    "chart",
    "charter",
    "charting",
    "cheat",
    "chet",
    "circled",
    "circles",
    "clusters",
    "coat",
    "colleague",
    "commuter",
    "computers",
    "conversations",
    "cooking",
    "crow",
    "crowds",
    "crowe",
    "crown",
    "crows",
    "custer",
    "customer",
    "dans",
    "dining",
    "discussions",
    "dive",
    "eight",
    "eighth",
    "eighty",
    "eine",
    "even",
    "fang",
    "fangs",
    "fide",
    "fife",
    "fight",
    "file",
    "fine",
    "fins",
    "fire",
    "fivb",
    "flour",
    "folds",
    "folk",
    "forks",
    "foul",
    "fours",
    "friend",
    "fright",
    "gatherings",
    "give",
    "glistening",
    "groups",
    "guns",
    "guts",
    "hans",
    "hatch",
    "hating",
    "heaving",
    "height",
    "hive",
    "hour",
    "huddled",
    "hurdle",
    "individual",
    "kidd",
    "kinds",
    "kiss",
    "kits",
    "lane",
    "latch",
    "lent",
    "lest",
    "lids",
    "life",
    "lift",
    "light",
    "like",
    "liking",
    "lime",
    "lina",
    "line",
    "lined",
    "linen",
    "liner",
    "lines",
    "ling",
    "link",
    "linking",
    "listener",
    "live",
    "living",
    "locking",
    "loft",
    "lone",
    "looming",
    "looting",
    "lunch",
    "mans",
    "marty",
    "match",
    "matching",
    "members",
    "might",
    "mine",
    "mining",
    "mothers",
    "nice",
    "night",
    "nike",
    "nile",
    "nina",
    "nine",
    "nino",
    "none",
    "other",
    "parry",
    "parsons",
    "part",
    "partly",
    "parts",
    "passenger",
    "patch",
    "patty",
    "paving",
    "pearson",
    "peoples",
    "person",
    "persona",
    "persons",
    "pine",
    "pour",
    "puddle",
    "punch",
    "right",
    "rights",
    "sans",
    "saving",
    "seen",
    "sevens",
    "severn",
    "shatter",
    "sight",
    "sour",
    "spectator",
    "stalk",
    "stalking",
    "standings",
    "steven",
    "string",
    "strung",
    "student",
    "sven",
    "tack",
    "taking",
    "tale",
    "talks",
    "tall",
    "taluk",
    "tank",
    "task",
    "that",
    "thee",
    "there",
    "threw",
    "tight",
    "tour",
    "tourist",
    "traveler",
    "travelers",
    "traveller",
    "travellers",
    "tree",
    "vans",
    "viewer",
    "vine",
    "visitor",
    "walk",
    "walking",
    "wanting",
    "wasting",
    "watches",
    "waving",
    "weight",
    "what",
    "wight",
    "wine",
    "witch",
    "woken",
    "woman",
    "woven",
    "wright",
    "writing",
    "your",
];

/// Whether `word` is `keyword` with one typing slip: both of at least [`MIN_LETTERS`]
/// letters, `word` not a real word near a keyword, and one swap, drop, double or
/// replacement apart. Not true of the keyword itself.
pub fn one_slip(word: &str, keyword: &str) -> bool {
    word.len() >= MIN_LETTERS
        && keyword.len() >= MIN_LETTERS
        && !is_real_word_near_keyword(word)
        && one_edit(word, keyword)
}

/// Whether `word` and `target` are exactly one typing slip apart, with no guard: the
/// comparison [`one_slip`] and the colour table's typo match share.
pub fn one_edit(word: &str, target: &str) -> bool {
    // One slip changes the length by at most one: most pairs need no comparison.
    word.len().abs_diff(target.len()) <= 1 && strsim::osa_distance(word, target) == 1
}

fn is_real_word_near_keyword(word: &str) -> bool {
    REAL_WORDS.binary_search(&word).is_ok()
}

/// `word` as the keyword of `keywords` it is, exactly or with one slip
/// ([`one_slip`]); `word` itself when it is none of them, or one slip from more than
/// one (a guess between two keywords is no reading).
pub fn correct<'a>(word: &'a str, keywords: &[&'a str]) -> &'a str {
    if keywords.contains(&word) {
        return word;
    }
    let mut near = keywords.iter().filter(|k| one_slip(word, k));
    match (near.next(), near.next()) {
        (Some(k), None) => k,
        _ => word,
    }
}

/// The words of `lower` (lower-cased text: runs of letters and digits), each read as
/// [`correct`] reads it against `keywords`.
pub fn corrected_words<'a>(lower: &'a str, keywords: &[&'a str]) -> Vec<&'a str> {
    lower.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(|w| correct(w, keywords)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_real_word_list_is_sorted_for_binary_search() {
        assert!(REAL_WORDS.windows(2).all(|w| w[0] < w[1]), "REAL_WORDS sorted");
    }

    #[test]
    fn slips_are_corrected_and_real_words_are_not() {
        let keywords = ["eight", "five", "four", "nine", "eleven", "seven", "people", "queue", "line"];
        for (typed, meant) in [
            ("eigt", "eight"),
            ("fvie", "five"),
            ("fove", "five"),
            ("niine", "nine"),
            ("elevne", "eleven"),
            ("sevrn", "seven"),
            ("peoale", "people"),
            ("qieue", "queue"),
            ("quueue", "queue"),
        ] {
            assert_eq!(correct(typed, &keywords), meant, "{typed}");
        }
        for real in ["your", "fine", "nice", "lone", "seen", "right", "even", "eighth"] {
            assert_eq!(correct(real, &keywords), real, "{real}");
        }
        // Too short to correct, and a slip from two keywords at once is no reading.
        assert_eq!(correct("tow", &["two"]), "tow");
        assert_eq!(correct("nune", &["nine", "tune"]), "nune");
        assert!(!one_slip("queue", "queue"));
        assert_eq!(corrected_words("join the qieue, 2 of you", &keywords), ["join", "the", "queue", "2", "of", "you"]);
    }
}
