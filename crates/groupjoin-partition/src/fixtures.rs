//! Conversations gathered at a fixture. People along both sides of a long table face
//! across it, so each member stands closer to its neighbours on the same side than to
//! the people facing it, and a ranker that learnt conversations as compact rings picks
//! one end of the table (the paper's section "Language-Guided Group Ranking" scores the
//! candidates; this completes its pick, as [`crate::continue_queue`] does for a queue).
//! The table itself says who belongs: everyone standing at its edge and facing it.

use groupjoin_geometry::math::{Point2, angle_between, heading_of, segment_closest};
use groupjoin_geometry::{Obstacle, Person, PersonId};

/// When a person stands at a fixture ([`fixture_closure`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtFixture {
    /// Farthest from the fixture's outline, metres.
    pub reach: f64,
    /// Largest angle, radians, between the person's facing and the direction to the
    /// nearest point of the outline.
    pub cone: f64,
}

/// A fixture's outline as [`fixture_closure`] reads it: the nearest point of its edge,
/// and whether a point lies inside it (a polygon of 3 or more vertices; fewer make a
/// point or a segment).
struct Outline<'a> {
    vertices: &'a [Point2],
    area: Option<Obstacle>,
}

impl<'a> Outline<'a> {
    fn new(vertices: &'a [Point2]) -> Self {
        let area = (vertices.len() >= 3).then(|| Obstacle::polygon(vertices.to_vec()).ok()).flatten();
        Self { vertices, area }
    }

    fn nearest(&self, p: &Point2) -> Option<Point2> {
        let n = self.vertices.len();
        // A polygon is closed; a segment has one edge and a point a zero-length one.
        let edges = if n >= 3 { n } else { n.min(1) };
        (0..edges)
            .map(|i| segment_closest(p, &self.vertices[i], &self.vertices[(i + 1) % n]))
            .min_by(|a, b| (a - p).norm_squared().total_cmp(&(b - p).norm_squared()))
    }

    /// Whether `person` stands outside the outline, within `at.reach` of it and facing
    /// it. Unknown facings never do.
    fn attended_by(&self, person: &Person, at: &AtFixture) -> bool {
        let Some(yaw) = person.yaw else { return false };
        if self.area.as_ref().is_some_and(|a| a.contains(&person.position)) {
            return false;
        }
        self.nearest(&person.position).is_some_and(|q| {
            (q - person.position).norm() <= at.reach
                && heading_of(&(q - person.position)).is_some_and(|to| angle_between(yaw, to) <= at.cone)
        })
    }
}

/// `members`, a conversation, with everyone else who stands at a fixture the group
/// gathers at. A fixture (an outline in `fixtures`, a table's, say) is the group's when
/// at least two members, and at least half of them, stand at it: within `at.reach` of
/// its outline and facing the outline's nearest point within `at.cone`. Everyone else
/// standing at such a fixture joins, up to `max_size` members in all. Ids sorted; the
/// cost is `people x fixture vertices`.
pub fn fixture_closure(
    people: &[Person],
    members: &[PersonId],
    fixtures: &[&[Point2]],
    at: &AtFixture,
    max_size: usize,
) -> Vec<PersonId> {
    let mut ids = members.to_vec();
    ids.sort_unstable();
    ids.dedup();
    let member: Vec<bool> = people.iter().map(|p| ids.binary_search(&p.id).is_ok()).collect();
    let mut out = ids.clone();
    for vertices in fixtures.iter().filter(|v| !v.is_empty()) {
        let outline = Outline::new(vertices);
        let at_it: Vec<bool> = people.iter().map(|p| outline.attended_by(p, at)).collect();
        let held = (0..people.len()).filter(|&k| member[k] && at_it[k]).count();
        if held < 2 || 2 * held < ids.len() {
            continue;
        }
        for (k, p) in people.iter().enumerate() {
            if out.len() >= max_size {
                break;
            }
            if !member[k] && at_it[k] && !out.contains(&p.id) {
                out.push(p.id);
            }
        }
    }
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn at(id: u32, x: f64, y: f64, yaw: Option<f64>) -> Person {
        Person::new(id, Point2::new(x, y), yaw)
    }

    /// A 3 x 0.8 m table along x at the origin.
    fn table() -> Vec<Point2> {
        vec![Point2::new(-1.5, -0.4), Point2::new(1.5, -0.4), Point2::new(1.5, 0.4), Point2::new(-1.5, 0.4)]
    }

    /// Four a side, 0.35 m from the table's long edges, facing across; one at the head.
    fn diners() -> Vec<Person> {
        let mut people: Vec<Person> = (0..4)
            .flat_map(|k| {
                let x = -1.05 + 0.7 * f64::from(k);
                [at(k, x, 0.75, Some(-PI / 2.0)), at(k + 4, x, -0.75, Some(PI / 2.0))]
            })
            .collect();
        people.push(at(8, 1.85, 0.0, Some(PI)));
        people
    }

    const AT: AtFixture = AtFixture { reach: 0.8, cone: 0.8 };

    #[test]
    fn one_end_of_a_table_takes_in_the_whole_table() {
        let mut people = diners();
        // Beside the table but looking away, behind a diner, and of unknown facing.
        people.push(at(9, -2.3, 0.0, Some(PI)));
        people.push(at(10, 0.0, 1.6, Some(-PI / 2.0)));
        people.push(at(11, -1.9, 0.3, None));
        let t = table();
        let all: Vec<PersonId> = (0..9).collect();
        assert_eq!(fixture_closure(&people, &[0, 4, 1], &[&t], &AT, 16), all);
        // Order does not matter, and the size cap holds.
        people.reverse();
        assert_eq!(fixture_closure(&people, &[1, 4, 0], &[&t], &AT, 16), all);
        assert_eq!(fixture_closure(&people, &[0, 4, 1], &[&t], &AT, 5).len(), 5);
    }

    #[test]
    fn a_group_that_does_not_gather_at_the_fixture_is_left_alone() {
        let people = diners();
        let t = table();
        // Only one member at the table.
        let mut far = people.clone();
        far.push(at(20, 5.0, 5.0, Some(0.0)));
        far.push(at(21, 6.0, 5.0, Some(PI)));
        assert_eq!(fixture_closure(&far, &[0, 20, 21], &[&t], &AT, 16), vec![0, 20, 21]);
        // A reach too short for the diners: nobody stands at it.
        let near = AtFixture { reach: 0.2, cone: 0.8 };
        assert_eq!(fixture_closure(&people, &[0, 4], &[&t], &near, 16), vec![0, 4]);
        // A point fixture and an empty outline.
        let post = [Point2::new(10.0, 10.0)];
        assert_eq!(fixture_closure(&people, &[0, 4], &[&post, &[]], &AT, 16), vec![0, 4]);
    }
}
