//! Queue candidates found as chains: each person facing the back of the one ahead. A
//! long, curved or L-shaped queue with irregular spacing is one chain even where no
//! spectral cut or single-linkage merge isolates it (it is split in two, or merged with
//! the people standing beside it). They complement the paper's spectral hypotheses
//! (section "Hypothesis Generation"); the ranker decides among all of them.

use groupjoin_geometry::math::{angle_between, heading_of};
use groupjoin_geometry::{Person, PersonId};

/// What makes one person the next in line of another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainParams {
    /// Closest the person ahead stands, metres (default `0.25`).
    pub min_gap: f64,
    /// Farthest the person ahead stands, metres (default `1.9`).
    pub max_gap: f64,
    /// Largest angle between someone's facing and the direction to the person ahead,
    /// radians (default `0.85`, about 49 degrees: people looking at their phones face up
    /// to 45 degrees off the person ahead).
    pub cone: f64,
    /// How far, radians, the person ahead may face away from both the follower's facing
    /// and the direction to them (default `2.1`, 120 degrees): the one ahead faces on
    /// along the line, or turns at most this far (the corner of an L-shaped queue, or
    /// each quarter turn of a snaking one, turns 90 degrees), and never back at the one
    /// behind (people facing each other are a conversation, not a queue). Either
    /// reference will do, so that a follower's glance at a phone where the line turns
    /// does not break it.
    pub turn: f64,
    /// Largest bend, radians, where a line goes on through someone whose own facing does
    /// not lead on (unknown, or a glance at a phone beyond `cone`): the person ahead of
    /// them must lie this close to the direction from their follower to them (default
    /// `0.6`, about 34 degrees).
    pub continuation: f64,
}

impl Default for ChainParams {
    fn default() -> Self {
        Self { min_gap: 0.25, max_gap: 1.9, cone: 0.85, turn: 2.1, continuation: 0.6 }
    }
}

/// Every queue chain of `people` (members sorted by id): for each chain from its tail
/// to its head, the whole chain and every part of it that still ends at the head (a
/// bystander behind the tail, facing the same way, would otherwise always be counted
/// in). Chains are at least two people long; people with an unknown facing are never
/// behind anyone, but may be the head. Chains follow two readings of who stands behind
/// whom: the one-to-one links of the line (nearest and straightest first, so one person
/// is behind at most one other), and each person's own first choice, where two people
/// may stand behind the same one (a bystander beside the line who faces a member's back
/// more squarely than the next in line does would otherwise cut the line there). At
/// most `2 * people.len()` chains are followed, so the count is below `people.len()`
/// squared and, for queues of bounded length, linear in the scene.
pub fn queue_chains(people: &[Person], params: &ChainParams) -> Vec<Vec<PersonId>> {
    let people = &crate::by_id(people);
    let links = candidate_links(people, params);
    let mut own_choice: Vec<Option<usize>> = vec![None; people.len()];
    for &(_, i, j) in &links {
        own_choice[i].get_or_insert(j);
    }
    let mut out: Vec<Vec<PersonId>> = Vec::new();
    for ahead in [matched(people, params, &links), own_choice] {
        let follower = followers(&ahead);
        for tail in (0..people.len()).filter(|&i| follower[i].is_none() && ahead[i].is_some()) {
            let mut chain = vec![tail];
            while let Some(j) = ahead[*chain.last().expect("non-empty")] {
                if chain.contains(&j) {
                    break;
                }
                chain.push(j);
            }
            // `chain` runs tail -> head; keep every part that still holds the head.
            for start in 0..chain.len().saturating_sub(1) {
                let mut ids: Vec<PersonId> = chain[start..].iter().map(|&k| people[k].id).collect();
                ids.sort_unstable();
                if !out.contains(&ids) {
                    out.push(ids);
                }
            }
        }
    }
    out
}

/// `members`, a queue, continued past its tail (ids sorted): while the person standing in
/// line behind the last member (the link [`queue_chains`] follows) is not a member and
/// stands at most `max_stretch` times the longest gap of the line so far behind them,
/// they join (so where the ranker cut the line does not decide where it ends). A ranker
/// that picked a chain's head-anchored part, cut where a snaking line doubles back, gets
/// the whole line; a stranger who happens to face the tail from farther off than the
/// line's own spacing does not join. `members` comes back as it is
/// unless exactly one member has a follower outside the group and that member stands in
/// line behind another member (the group's own tail): a group nobody queues behind, or
/// one with two loose ends, is not a queue this can read.
pub fn continue_queue(
    people: &[Person],
    members: &[PersonId],
    params: &ChainParams,
    max_stretch: f64,
) -> Vec<PersonId> {
    let mut out = members.to_vec();
    out.sort_unstable();
    let people = &crate::by_id(people);
    let ahead = next_in_line(people, params);
    let follower = followers(&ahead);
    let member = |k: usize| out.binary_search(&people[k].id).is_ok();
    let tails: Vec<usize> =
        (0..people.len()).filter(|&k| member(k) && follower[k].is_some_and(|f| !member(f))).collect();
    let [tail] = tails[..] else { return out };
    if !ahead[tail].is_some_and(member) {
        return out;
    }
    let gap = |a: usize, b: usize| (people[a].position - people[b].position).norm();
    // The longest gap along the members' own line, from the tail to the head; it grows
    // with the line.
    let (mut longest, mut at) = (0.0f64, tail);
    for _ in 0..people.len() {
        match ahead[at] {
            Some(next) if member(next) => {
                longest = longest.max(gap(at, next));
                at = next;
            }
            _ => break,
        }
    }
    let (mut added, mut last) = (Vec::new(), tail);
    while let Some(f) = follower[last] {
        if member(f) || added.contains(&people[f].id) || gap(f, last) > max_stretch * longest {
            break;
        }
        longest = longest.max(gap(f, last));
        added.push(people[f].id);
        last = f;
    }
    out.extend(added);
    out.sort_unstable();
    out
}

/// A queue's `members` in line order, head first, read from who stands behind whom (the
/// links [`queue_chains`] follows, among the members alone): `None` unless those links
/// make one line through everyone. Unlike ordering by the mean facing, this reads a
/// line that doubles back, whose rows face opposite ways and cancel out.
pub fn chain_order(members: &[Person], params: &ChainParams) -> Option<Vec<PersonId>> {
    let people = &crate::by_id(members);
    let ahead = next_in_line(people, params);
    let follower = followers(&ahead);
    let heads: Vec<usize> = (0..people.len()).filter(|&k| ahead[k].is_none()).collect();
    let [head] = heads[..] else { return None };
    let mut order = vec![people[head].id];
    let mut at = head;
    while let Some(f) = follower[at] {
        if order.len() == people.len() {
            return None;
        }
        order.push(people[f].id);
        at = f;
    }
    (order.len() == people.len()).then_some(order)
}

/// Every possible link (cost, follower, ahead), cheapest first.
fn candidate_links(people: &[Person], params: &ChainParams) -> Vec<(f64, usize, usize)> {
    let mut links: Vec<(f64, usize, usize)> = Vec::new();
    for (i, p) in people.iter().enumerate() {
        let Some(yaw) = p.yaw else { continue };
        for (j, q) in people.iter().enumerate() {
            let d = q.position - p.position;
            let dist = d.norm();
            if j == i || dist < params.min_gap || dist > params.max_gap {
                continue;
            }
            let Some(dir) = heading_of(&d) else { continue };
            let off = angle_between(yaw, dir);
            // The one ahead faces back only when they turn too far from both the
            // follower's facing and the direction to them.
            let faces_back = |qy: f64| angle_between(qy, yaw) > params.turn && angle_between(qy, dir) > params.turn;
            if off > params.cone || q.yaw.is_some_and(faces_back) {
                continue;
            }
            // Straight ahead counts for more than a nearer person at the cone's edge.
            links.push((dist * (1.0 + off), i, j));
        }
    }
    links.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    links
}

/// For each person, the one they stand behind: in their facing cone, within the gaps,
/// not facing them. Links are taken cheapest first over the whole scene (straight ahead
/// and near is cheapest), each person with at most one follower and one ahead, never
/// closing a loop: a person who loses their first choice to a nearer follower still
/// gets their next one, so a bystander beside a queue does not cut it where it turns.
fn next_in_line(people: &[Person], params: &ChainParams) -> Vec<Option<usize>> {
    matched(people, params, &candidate_links(people, params))
}

/// [`next_in_line`] from its candidate `links`, cheapest first.
fn matched(people: &[Person], params: &ChainParams, links: &[(f64, usize, usize)]) -> Vec<Option<usize>> {
    let mut linked: Vec<Option<usize>> = vec![None; people.len()];
    let mut taken = vec![false; people.len()];
    for &(_, i, j) in links {
        if linked[i].is_none() && !taken[j] && !reaches(&linked, j, i) {
            linked[i] = Some(j);
            taken[j] = true;
        }
    }
    // A line goes on through people whose facing does not say where it goes; each pass
    // extends every chain by at most one person.
    for _ in 0..3 {
        if !continue_lines(people, params, &mut linked) {
            break;
        }
    }
    linked
}

/// Links each person who has a follower but nobody ahead to the person standing where
/// the line, from the follower through them, goes on. True when any link was added.
fn continue_lines(people: &[Person], params: &ChainParams, linked: &mut [Option<usize>]) -> bool {
    let mut follower = followers(linked);
    let mut added = false;
    for i in 0..people.len() {
        let Some(f) = follower[i] else { continue };
        if linked[i].is_some() {
            continue;
        }
        let Some(line) = heading_of(&(people[i].position - people[f].position)) else { continue };
        let mut best: Option<(usize, f64)> = None;
        for (j, q) in people.iter().enumerate() {
            let d = q.position - people[i].position;
            let dist = d.norm();
            if j == i || follower[j].is_some() || dist < params.min_gap || dist > params.max_gap {
                continue;
            }
            let Some(dir) = heading_of(&d) else { continue };
            let bend = angle_between(line, dir);
            if bend > params.continuation || q.yaw.is_some_and(|qy| angle_between(qy, dir) > params.turn) {
                continue;
            }
            let cost = dist * (1.0 + bend);
            if best.is_none_or(|(_, c)| cost < c) {
                best = Some((j, cost));
            }
        }
        if let Some((j, _)) = best
            && !reaches(linked, j, i)
        {
            linked[i] = Some(j);
            follower[j] = Some(i);
            added = true;
        }
    }
    added
}

/// Who stands behind each person, by the links `ahead` (each person has at most one
/// follower where [`next_in_line`] links people one to one; where several stand behind
/// someone, as in [`queue_chains`]' own-choice reading, one of them).
fn followers(ahead: &[Option<usize>]) -> Vec<Option<usize>> {
    let mut follower = vec![None; ahead.len()];
    for (i, a) in ahead.iter().enumerate() {
        if let Some(j) = a {
            follower[*j] = Some(i);
        }
    }
    follower
}

/// Whether following `linked` from `from` reaches `to` (a link to `to`'s own chain
/// would close a loop).
fn reaches(linked: &[Option<usize>], from: usize, to: usize) -> bool {
    let mut at = from;
    for _ in 0..linked.len() {
        if at == to {
            return true;
        }
        match linked[at] {
            Some(next) => at = next,
            None => return false,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_geometry::math::Point2;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn at(id: u32, x: f64, y: f64, yaw: f64) -> Person {
        Person::new(id, Point2::new(x, y), Some(yaw))
    }

    #[test]
    fn an_l_shaped_queue_with_uneven_gaps_is_one_chain() {
        // Head at (0, 0) facing +x; the line runs back along -x, then turns down -y.
        let people = vec![
            at(4, 0.0, 0.0, 0.0),
            at(2, -0.6, 0.0, 0.0),
            at(7, -1.9, 0.0, 0.0),
            at(1, -2.5, 0.0, 0.0),
            at(3, -2.5, -0.9, FRAC_PI_2),
            at(9, -2.5, -2.4, FRAC_PI_2),
            // A bystander beside the line, facing it: not in the line's chain (their own
            // first choice, member 2, gives a short chain of their own).
            at(5, -1.2, 1.0, -FRAC_PI_2 + 0.2),
        ];
        let chains = queue_chains(&people, &ChainParams::default());
        assert!(chains.contains(&vec![1, 2, 3, 4, 7, 9]), "{chains:?}");
        assert!(chains.contains(&vec![1, 2, 3, 4, 7]), "the head-anchored parts too");
        assert!(chains.iter().filter(|c| c.contains(&7)).all(|c| !c.contains(&5)), "{chains:?}");
        assert!(chains.contains(&vec![2, 4, 5]), "{chains:?}");
    }

    #[test]
    fn a_bystander_facing_a_members_back_does_not_cut_the_line() {
        // A line along -x facing +x; bystander 9 stands aside and nearer member 1's back
        // than 2 does, facing it squarely: 1 keeps one follower in line order, but the
        // line through 2 is still read.
        let people = vec![
            at(0, 0.0, 0.0, 0.0),
            at(1, -1.0, 0.0, 0.0),
            at(2, -2.0, 0.0, 0.0),
            at(3, -3.0, 0.0, 0.0),
            at(9, -1.5, 0.6, (-0.6f64).atan2(0.5)),
        ];
        let chains = queue_chains(&people, &ChainParams::default());
        assert!(chains.contains(&vec![0, 1, 2, 3]), "{chains:?}");
        assert!(chains.contains(&vec![0, 1, 9]), "the bystander's own reading too: {chains:?}");
        // Where nobody else stands behind 1, 2 is matched to it one-to-one.
        let order = chain_order(&people[..4], &ChainParams::default());
        assert_eq!(order, Some(vec![0, 1, 2, 3]));
    }

    #[test]
    fn a_line_goes_on_through_unknown_facings_and_phones() {
        // Head 0 at the origin facing +x; 2 has no facing and 3 looks at a phone, 70
        // degrees off: the line still runs through them.
        let mut people = vec![
            at(0, 0.0, 0.0, 0.0),
            at(1, -0.8, 0.0, 0.0),
            Person::new(2, Point2::new(-1.7, 0.05), None),
            at(3, -2.5, 0.0, 1.2),
            at(4, -3.4, 0.1, 0.0),
        ];
        let chains = queue_chains(&people, &ChainParams::default());
        assert!(chains.contains(&vec![0, 1, 2, 3, 4]), "{chains:?}");
        // Someone standing aside of the line's direction is not its continuation.
        people[2] = Person::new(2, Point2::new(-1.7, -1.0), None);
        let chains = queue_chains(&people, &ChainParams::default());
        assert!(chains.iter().all(|c| !c.contains(&2)), "{chains:?}");
    }

    #[test]
    fn a_snaking_queue_cut_where_it_turns_is_continued_to_its_tail() {
        // Head 0 facing +x; the line runs back along -x, turns round a stanchion and comes
        // back along +x one metre to the side, everyone facing the one ahead.
        let mut people = vec![at(0, 0.0, 0.0, 0.0), at(1, -0.8, 0.0, 0.0), at(2, -1.6, 0.0, 0.0)];
        people.push(at(3, -2.0, -0.8, 1.1));
        people.push(at(4, -1.2, -1.0, PI));
        people.push(at(5, -0.4, -1.0, PI));
        // A bystander beside the head, facing away: never added.
        people.push(at(6, 0.8, -1.0, -FRAC_PI_2));
        let p = ChainParams::default();
        assert!(queue_chains(&people, &p).contains(&vec![0, 1, 2, 3, 4, 5]), "{:?}", queue_chains(&people, &p));
        assert_eq!(continue_queue(&people, &[2, 1, 0], &p, 1.5), vec![0, 1, 2, 3, 4, 5]);
        assert_eq!(continue_queue(&people, &[0, 1, 2, 3, 4, 5], &p, 1.5), vec![0, 1, 2, 3, 4, 5]);
        // Not a queue's head-anchored part: the head alone has nobody ahead of it.
        assert_eq!(continue_queue(&people, &[0], &p, 1.5), vec![0]);
        // Two loose ends (the head's part and someone in the middle): left alone.
        assert_eq!(continue_queue(&people, &[0, 1, 4], &p, 1.5), vec![0, 1, 4]);
        // Someone facing the tail from much farther than the line's spacing: not added.
        assert_eq!(continue_queue(&people, &[0, 1, 2], &p, 1.0), vec![0, 1, 2]);
        // The order people come in does not matter.
        people.reverse();
        assert_eq!(continue_queue(&people, &[0, 1, 2], &p, 1.5), vec![0, 1, 2, 3, 4, 5]);
        // Its rows face opposite ways, yet the links give its line order.
        let line: Vec<Person> = people.iter().filter(|q| q.id != 6).copied().collect();
        assert_eq!(chain_order(&line, &p), Some(vec![0, 1, 2, 3, 4, 5]));
        assert_eq!(chain_order(&people, &p), None, "the bystander is in no line");
    }

    #[test]
    fn a_glance_at_a_phone_where_a_snaking_line_turns_does_not_break_it() {
        // The U of a stanchion lane: 2 is last of the first row (facing +x), 3 steps
        // aside (facing +y, to 2), 4 comes back (facing -x, to 3). 3 glances 40 degrees
        // at a phone away from the line, 2 glances 20 degrees the other way: their
        // facings are 150 degrees apart, though 2 faces on, 110 degrees from the
        // direction 3 looks in.
        let people = vec![
            at(0, 0.0, 0.0, 0.0),
            at(1, -0.8, 0.0, 0.0),
            at(2, -1.6, 0.0, -0.35),
            at(3, -1.6, -0.9, FRAC_PI_2 + 0.7),
            at(4, -0.8, -0.9, PI),
            at(5, 0.0, -0.9, PI),
        ];
        let p = ChainParams::default();
        assert!(queue_chains(&people, &p).contains(&vec![0, 1, 2, 3, 4, 5]), "{:?}", queue_chains(&people, &p));
        // A pair facing each other is still no line, whatever the glances.
        let pair = vec![at(0, 0.0, 0.0, PI - 0.5), at(1, -0.9, 0.0, 0.4)];
        assert!(queue_chains(&pair, &p).is_empty(), "{:?}", queue_chains(&pair, &p));
    }

    #[test]
    fn a_conversation_is_no_chain_and_order_does_not_matter() {
        let circle: Vec<Person> = (0..5)
            .map(|i| {
                let a = i as f64 * 2.0 * PI / 5.0;
                at(i, 0.8 * a.cos(), 0.8 * a.sin(), a + PI)
            })
            .collect();
        assert!(queue_chains(&circle, &ChainParams::default()).is_empty());
        let queue: Vec<Person> = (0..4).map(|i| at(i, -0.8 * f64::from(i), 0.0, 0.0)).collect();
        let mut reversed = queue.clone();
        reversed.reverse();
        let p = ChainParams::default();
        assert_eq!(queue_chains(&queue, &p), queue_chains(&reversed, &p));
        assert_eq!(queue_chains(&queue, &p)[0], vec![0, 1, 2, 3]);
    }
}
