//! Colour words: which colour an instruction names, looked up in the xkcd colour survey's
//! 949 names ("scarlet", "cobalt", "off white", "robin's egg blue"), so that the
//! appearance cue (issue 15; the paper's section "Hypothesis Ranking" grounds appearance
//! through the image tower) is not limited to the colour names its training language
//! used. A sentence encoder places a rare colour name by its word pieces, not by the
//! colour: all-MiniLM-L6-v2 puts "crimson" nearer "brown" than "red". A named colour's
//! RGB is what the appearance model compares with what it sees.
//!
//! The table is the survey's (CC0, `data/xkcd-colours.tsv`). Matching is on words after
//! lower-casing and turning hyphens, slashes and apostrophes into word breaks: the longest
//! name (in words) wins, the first in the text on ties. When no name matches exactly, a
//! word of five letters or more may match a one-word name one typing slip away (a swap,
//! a missing, doubled or wrong letter).
//!
//! ```
//! use groupjoin_text::colours::ColourLexicon;
//! let lexicon = ColourLexicon::xkcd();
//! let named = lexicon.find("Join the two people in royal blue.").unwrap();
//! assert_eq!((named.name.as_str(), named.rgb), ("royal blue", [5, 4, 170]));
//! assert_eq!(lexicon.find("Join the people in scralet.").unwrap().name, "scarlet");
//! assert!(lexicon.find("Join the queue on your left.").is_none());
//! ```
//!
//! ## Limitations
//! English names only, and one colour per instruction, found without regard to where
//! the word stands: in "the people in red at the ice cream stand", "red" wins over
//! "ice" and "cream" only by coming first. A landmark named by a colour word ("the
//! salmon stall") is found as a colour, and a common word one slip from a name ("beach",
//! "peach") may be; the appearance model's gate decides whether the instruction
//! describes people by appearance at all.

use std::collections::HashMap;
use std::sync::LazyLock;

const XKCD: &str = include_str!("../data/xkcd-colours.tsv");

/// Lightness words the survey lists as names of their own; alone they name no hue.
const NOT_COLOURS: [&str; 2] = ["dark", "pale"];

/// The most words a name in the table has.
const MAX_WORDS: usize = 4;

/// A colour an instruction names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NamedColour {
    /// The table's name, normalised (lower case, single spaces).
    pub name: String,
    /// Its sRGB value.
    pub rgb: [u8; 3],
    /// The word span `[start, end)` of the instruction (after normalisation) it was found at.
    pub words: (usize, usize),
}

/// A table of colour names.
#[derive(Debug, Clone)]
pub struct ColourLexicon {
    exact: HashMap<String, [u8; 3]>,
    /// One-word names, for the typing-slip match.
    single: Vec<(String, [u8; 3])>,
}

/// Lower case words, with hyphens, slashes, apostrophes and punctuation as breaks
/// ("robin's" becomes "robin s", in the table and in the text alike).
fn words(text: &str) -> Vec<String> {
    text.to_lowercase().split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(str::to_owned).collect()
}

fn parse_hex(hex: &str) -> Option<[u8; 3]> {
    let hex = hex.strip_prefix('#')?;
    if hex.len() != 6 {
        return None;
    }
    let byte = |i: usize| u8::from_str_radix(hex.get(i..i + 2)?, 16).ok();
    Some([byte(0)?, byte(2)?, byte(4)?])
}

impl ColourLexicon {
    /// The xkcd colour survey's names, shipped with the crate.
    pub fn xkcd() -> Self {
        // The table is part of the crate and checked by a test, so a line that does not
        // parse cannot occur in a release; it would be skipped rather than abort.
        Self::from_pairs(XKCD.lines().filter(|l| !l.starts_with('#')).filter_map(|l| {
            let (name, hex) = l.split_once('\t')?;
            Some((name, parse_hex(hex.trim())?))
        }))
    }

    /// The xkcd table, built once per process (about a thousand names).
    pub fn shared() -> &'static Self {
        static SHARED: LazyLock<ColourLexicon> = LazyLock::new(ColourLexicon::xkcd);
        &SHARED
    }

    /// A table of `(name, rgb)` pairs; later duplicates replace earlier ones.
    pub fn from_pairs<'a>(pairs: impl IntoIterator<Item = (&'a str, [u8; 3])>) -> Self {
        let mut exact = HashMap::new();
        for (name, rgb) in pairs {
            let key = words(name).join(" ");
            if !key.is_empty() && !NOT_COLOURS.contains(&key.as_str()) {
                exact.insert(key, rgb);
            }
        }
        let mut single: Vec<(String, [u8; 3])> =
            exact.iter().filter(|(k, _)| !k.contains(' ')).map(|(k, v)| (k.clone(), *v)).collect();
        single.sort();
        Self { exact, single }
    }

    /// How many names the table holds.
    pub fn len(&self) -> usize {
        self.exact.len()
    }

    /// Whether the table is empty.
    pub fn is_empty(&self) -> bool {
        self.exact.is_empty()
    }

    /// The colour `name` names exactly, if the table has it.
    pub fn get(&self, name: &str) -> Option<[u8; 3]> {
        self.exact.get(&words(name).join(" ")).copied()
    }

    /// The colour `text` names: the longest exact name, else a one-word name one typing
    /// slip from a word of five letters or more; `None` when it names none.
    pub fn find(&self, text: &str) -> Option<NamedColour> {
        let w = words(text);
        for len in (1..=MAX_WORDS.min(w.len())).rev() {
            for start in 0..=w.len() - len {
                let key = w[start..start + len].join(" ");
                if let Some(&rgb) = self.exact.get(&key) {
                    return Some(NamedColour { name: key, rgb, words: (start, start + len) });
                }
            }
        }
        w.iter().enumerate().filter(|(_, word)| word.chars().count() >= 5).find_map(|(i, word)| {
            let (name, rgb) = self.single.iter().find(|(name, _)| crate::slips::one_edit(word, name))?;
            Some(NamedColour { name: name.clone(), rgb: *rgb, words: (i, i + 1) })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_table_parses_whole() {
        let lines: Vec<&str> = XKCD.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(lines.len(), 949);
        for l in &lines {
            let (_, hex) = l.split_once('\t').expect("name TAB hex");
            assert!(parse_hex(hex).is_some(), "{l}");
        }
        // "blue/green" and "blue green" are one name after normalisation (11 such pairs),
        // and the two lightness words are left out.
        assert_eq!(ColourLexicon::xkcd().len(), 949 - 11 - NOT_COLOURS.len());
    }

    #[test]
    fn longer_names_win_and_hyphens_and_apostrophes_are_word_breaks() {
        let lex = ColourLexicon::xkcd();
        assert_eq!(lex.find("the people in off-white coats").unwrap().name, "off white");
        assert_eq!(lex.find("robin's egg blue jackets").unwrap().name, "robin s egg blue");
        assert_eq!(lex.find("in hot pink").unwrap().name, "hot pink");
        let first = lex.find("in red or blue").unwrap();
        assert_eq!((first.name.as_str(), first.words), ("red", (1, 2)));
    }

    #[test]
    fn one_typing_slip_is_forgiven_only_in_long_words() {
        let lex = ColourLexicon::xkcd();
        for typo in ["scarelt", "scarlett", "scrlet", "scarlat"] {
            assert_eq!(
                lex.find(&format!("the people in {typo}")).map(|n| n.name),
                Some("scarlet".to_owned()),
                "{typo}"
            );
        }
        assert!(lex.find("the queue over there").is_none());
        // Two slips, or a short word, find nothing.
        assert!(lex.find("the people in scrlt").is_none());
    }

    #[test]
    fn bad_hex_is_refused() {
        assert_eq!(parse_hex("#ff8000"), Some([255, 128, 0]));
        for bad in ["ff8000", "#ff80", "#gg0000", "#ff80001"] {
            assert_eq!(parse_hex(bad), None, "{bad}");
        }
    }
}
