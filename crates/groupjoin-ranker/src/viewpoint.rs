//! Where the ranker looks from: grounding must not depend on where the robot happens to
//! face unless the instruction itself is relative to the robot ("on your left", "behind
//! you"). The GeoEncoder reads people in the robot's frame (the paper's section
//! "Hypothesis Ranking"), and its training scenes have the robot looking at the middle of
//! all groups; a robot with a 360° tracker sees groups anywhere, including behind it. So
//! for every other instruction the ranker is shown the robot where it stands, turned to
//! face the middle of everyone: the view it was trained on, and one that the robot's own
//! heading does not change.

use groupjoin_geometry::math::{Point2, heading_of};
use groupjoin_geometry::{Person, Pose2};

/// Words that make an instruction relative to the robot's heading wherever they stand
/// ("the queue on the left"), matched as whole lower-cased words.
const SIDE_WORDS: [&str; 6] = ["left", "right", "lefthand", "righthand", "leftmost", "rightmost"];

/// Phrases that do, matched on the lower-cased words joined by single spaces: "behind"
/// or "in front of" alone usually place a group by a landmark ("in front of the stage",
/// "line up behind the couple"), not by the robot.
const RELATIVE_PHRASES: [&str; 18] = [
    "behind you",
    "behind me",
    "behind us",
    "front of you",
    "front of me",
    "front of us",
    "ahead of you",
    "ahead of me",
    "straight ahead",
    "your back",
    "my back",
    "your side",
    "beside you",
    "beside me",
    "in front",
    "at your",
    "turn around",
    "turn round",
];

/// Whether `instruction` refers to places relative to the robot's heading ("the queue on
/// your left", "the people behind you", "the group in front"). A false match only keeps
/// the robot's real heading, as before this check existed. The side words are read
/// through one typing slip ([`groupjoin_text::slips`]).
pub fn is_egocentric(instruction: &str) -> bool {
    let lower = instruction.to_lowercase();
    // Read through typing slips: "on your lfet" is still relative.
    let words = groupjoin_text::slips::corrected_words(&lower, &SIDE_WORDS);
    if words.iter().any(|w| SIDE_WORDS.contains(w)) {
        return true;
    }
    let joined = format!(" {} ", words.join(" "));
    RELATIVE_PHRASES.iter().any(|p| {
        // "in front" counts only when nothing follows it ("the group in front"), not
        // "in front of the stage".
        if *p == "in front" {
            joined.contains(" in front ") && !joined.contains(" in front of ")
        } else {
            joined.contains(&format!(" {p} "))
        }
    })
}

/// The robot pose the ranker should see: `robot` itself for an egocentric instruction (or
/// when the robot stands within 0.5 m of the people's centroid, where no direction is
/// defined), otherwise `robot` turned to face the centroid of `people`.
pub fn ranking_viewpoint(robot: Pose2, people: &[Person], instruction: &str) -> Pose2 {
    if people.is_empty() || is_egocentric(instruction) {
        return robot;
    }
    let points: Vec<Point2> = people.iter().map(|p| p.position).collect();
    let centre = groupjoin_social::group::centroid(&points);
    let to_centre = centre - robot.position();
    match heading_of(&to_centre) {
        Some(yaw) if to_centre.norm() >= 0.5 => Pose2::new(robot.x, robot.y, yaw),
        _ => robot,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_words_are_found_as_words() {
        assert!(is_egocentric("Join the queue on your left."));
        assert!(is_egocentric("join the people BEHIND you"));
        assert!(is_egocentric("the group in front"));
        assert!(!is_egocentric("Join the queue at the coffee stall."));
        assert!(!is_egocentric("Join the brightest group of leftovers")); // no whole word
        assert!(!is_egocentric("Join the nearest conversation."));
        assert!(is_egocentric("Pick the chat on the lfet and join it."), "a slip");
        assert!(!is_egocentric("Join the eight people chatting."), "a real word is no slip");
        assert!(!is_egocentric("Stand with the crowd in front of the stage."));
        assert!(!is_egocentric("Please line up behind the couple waiting at the kiosk."));
        assert!(is_egocentric("Join the people in front of you."));
        assert!(is_egocentric("Join the queue straight ahead."));
        assert!(is_egocentric("Turn around and join the crowd."));
    }

    #[test]
    fn the_viewpoint_ignores_the_robot_heading_unless_the_instruction_is_relative() {
        let people = vec![Person::new(0, Point2::new(4.0, 0.0), None), Person::new(1, Point2::new(4.0, 2.0), None)];
        let a = ranking_viewpoint(Pose2::new(0.0, 1.0, 2.5), &people, "Join the queue.");
        let b = ranking_viewpoint(Pose2::new(0.0, 1.0, -1.0), &people, "Join the queue.");
        assert_eq!(a, b);
        assert!((a.yaw - 0.0).abs() < 1e-12 && a.x == 0.0 && a.y == 1.0);
        let relative = Pose2::new(0.0, 1.0, 2.5);
        assert_eq!(ranking_viewpoint(relative, &people, "Join the queue on your left."), relative);
        let on_top = Pose2::new(4.0, 1.0, 0.3);
        assert_eq!(ranking_viewpoint(on_top, &people, "Join the queue."), on_top);
    }
}
