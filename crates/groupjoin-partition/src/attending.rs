//! Candidates without the people who attend elsewhere. A passer-by standing right behind
//! an audience's back row, or someone on the phone beside a circle, is as close to the
//! group as its members, so distance alone (the spectral cuts and single-linkage merges
//! of the paper's section "Hypothesis Generation") keeps them in. Facing tells them
//! apart: a member faces into the group or the way the others face.

use groupjoin_geometry::math::{Point2, angle_between, heading_of};
use groupjoin_geometry::{Person, PersonId};

/// When a member is taken to attend with the others.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttendingParams {
    /// Largest angle, radians, between a member's facing and the direction to the other
    pub inward: f64,
    /// Largest angle, radians, between a member's facing and another's for the two to
    /// face the same way (default `0.87`, 50 degrees); a member facing the same way as
    /// most of its [`AttendingParams::neighbours`] nearest fellow members (of known
    /// facing) attends with them.
    pub along: f64,
    /// How many nearest fellow members `along` compares with (default `3`).
    pub neighbours: usize,
    /// Farthest a member stands from its nearest fellow member, metres (default `2.5`):
    /// beyond, it stands apart whatever it faces.
    pub reach: f64,
    /// Largest candidate pruned (default `16`: bigger ones are mostly halves of a crowd).
    pub max_size: usize,
    /// Largest candidate also tried one stray fewer, each stray alone (default `4`:
    /// small groups are where one stray makes a true member look like another).
    pub max_single: usize,
}

impl Default for AttendingParams {
    fn default() -> Self {
        Self { inward: 1.2, along: 0.87, neighbours: 3, reach: 2.5, max_size: 16, max_single: 4 }
    }
}

/// Whether the member at `i` of `members` attends with the others: it stands within reach
/// of one of them, and its facing is unknown, points into the group, or follows the
/// facing of most of its nearest fellow members (a row's or a line's neighbours; at a
/// table, those across face the other way, so the whole group is no guide).
fn attends(members: &[&Person], i: usize, params: &AttendingParams) -> bool {
    let others: Vec<&Person> = members.iter().enumerate().filter(|(k, _)| *k != i).map(|(_, p)| *p).collect();
    if others.iter().all(|p| (p.position - members[i].position).norm() > params.reach) {
        return false;
    }
    let Some(yaw) = members[i].yaw else { return true };
    let n = others.len() as f64;
    let c = Point2::new(
        others.iter().map(|p| p.position.x).sum::<f64>() / n,
        others.iter().map(|p| p.position.y).sum::<f64>() / n,
    );
    if heading_of(&(c - members[i].position)).is_some_and(|to| angle_between(yaw, to) <= params.inward) {
        return true;
    }
    let mut near: Vec<(f64, f64)> =
        others.iter().filter_map(|p| p.yaw.map(|a| ((p.position - members[i].position).norm(), a))).collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.truncate(params.neighbours);
    let same = near.iter().filter(|(_, a)| angle_between(yaw, *a) <= params.along).count();
    2 * same > near.len()
}

/// The members of `candidate` who do not attend with the others, as indices into
/// `members`.
fn strays(members: &[&Person], params: &AttendingParams) -> Vec<usize> {
    (0..members.len()).filter(|&i| !attends(members, i, params)).collect()
}

/// `candidate` (ids) without the members who attend elsewhere, when that leaves at
/// least two and removes anyone; members sorted. Removing someone changes what the rest
/// attend to, so the check is repeated until nobody more leaves.
pub fn attending_core(candidate: &[PersonId], people: &[Person], params: &AttendingParams) -> Option<Vec<PersonId>> {
    if candidate.len() < 3 || candidate.len() > params.max_size {
        return None;
    }
    let mut members: Vec<&Person> = people.iter().filter(|p| candidate.contains(&p.id)).collect();
    let size = members.len();
    while members.len() >= 3 {
        let out = strays(&members, params);
        if out.is_empty() || members.len() - out.len() < 2 {
            break;
        }
        members = members.iter().enumerate().filter(|(i, _)| !out.contains(i)).map(|(_, p)| *p).collect();
    }
    let mut core: Vec<PersonId> = members.iter().map(|p| p.id).collect();
    core.sort_unstable();
    (core.len() < size).then_some(core)
}

/// Every candidate one stray fewer than `candidate`: each member who does not attend
/// with the others left out alone (a stray can make a true member look like one, so the
/// core alone may remove too many). Members sorted.
pub fn without_one_stray(candidate: &[PersonId], people: &[Person], params: &AttendingParams) -> Vec<Vec<PersonId>> {
    if candidate.len() < 3 || candidate.len() > params.max_single {
        return Vec::new();
    }
    let members: Vec<&Person> = people.iter().filter(|p| candidate.contains(&p.id)).collect();
    strays(&members, params)
        .into_iter()
        .map(|i| {
            let mut rest: Vec<PersonId> =
                members.iter().enumerate().filter(|(k, _)| *k != i).map(|(_, p)| p.id).collect();
            rest.sort_unstable();
            rest
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn at(id: u32, x: f64, y: f64, yaw: Option<f64>) -> Person {
        Person::new(id, Point2::new(x, y), yaw)
    }

    #[test]
    fn at_a_table_facing_like_those_across_is_not_enough() {
        // Two facing pairs across a table along x, and a person behind the +y side
        // facing away from the table (+y), the way the -y side faces.
        let mut people: Vec<Person> = Vec::new();
        for (k, x) in [-0.4, 0.4].into_iter().enumerate() {
            people.push(at(k as u32, x, 0.7, Some(-PI / 2.0)));
            people.push(at(k as u32 + 2, x, -0.7, Some(PI / 2.0)));
        }
        people.push(at(9, 0.4, 1.5, Some(PI / 2.0)));
        let p = AttendingParams::default();
        assert_eq!(attending_core(&[0, 1, 2, 3, 9], &people, &p), Some(vec![0, 1, 2, 3]));
        // Five members are beyond the default single-stray size; a wider bound tries it.
        assert!(without_one_stray(&[0, 1, 2, 3, 9], &people, &p).is_empty());
        let wide = AttendingParams { max_single: 5, ..p };
        assert!(without_one_stray(&[0, 1, 2, 3, 9], &people, &wide).contains(&vec![0, 1, 2, 3]));
    }

    #[test]
    fn a_passer_by_behind_an_audience_row_is_pruned() {
        // A row at x = 2 facing the focal point at the origin (-x), and a person right
        // behind it facing away.
        let mut people: Vec<Person> = (0..4).map(|i| at(i, 2.0, f64::from(i) * 0.7, Some(PI))).collect();
        people.push(at(9, 2.7, 0.7, Some(0.3)));
        let all: Vec<u32> = people.iter().map(|p| p.id).collect();
        let p = AttendingParams::default();
        assert_eq!(attending_core(&all, &people, &p), Some(vec![0, 1, 2, 3]));
        // The row alone, and a circle facing its centre, lose nobody.
        assert_eq!(attending_core(&[0, 1, 2, 3], &people, &p), None);
        let circle: Vec<Person> = (0..5)
            .map(|i| {
                let a = f64::from(i) * 2.0 * PI / 5.0;
                at(i, a.cos(), a.sin(), Some(a + PI))
            })
            .collect();
        assert_eq!(attending_core(&[0, 1, 2, 3, 4], &circle, &p), None);
        let unknown = [at(0, 0.0, 0.0, None), at(1, 1.0, 0.0, None), at(2, 0.5, 1.0, None)];
        assert_eq!(attending_core(&[0, 1, 2], &unknown, &p), None);
        // Someone far from every member stands apart, whatever they face.
        let far = [at(0, 0.0, 0.0, None), at(1, 1.0, 0.0, None), at(2, 0.5, 1.0, None), at(3, 6.0, 0.0, Some(PI))];
        assert_eq!(attending_core(&[0, 1, 2, 3], &far, &p), Some(vec![0, 1, 2]));
    }
}
