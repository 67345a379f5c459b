//! Candidates without the people who attend elsewhere. A passer-by standing right behind
//! an audience's back row, or someone on the phone beside a circle, is as close to the
//! group as its members, so distance alone (the spectral cuts and single-linkage merges
//! of the paper's section "Hypothesis Generation") keeps them in. Facing tells them
//! apart: a member faces into the group or the way the others face ([`attending_core`]).
//! In a crowd a bystander facing anywhere passes that test about half the time;
//! [`facing_core`] asks more: that a member face where the others' facings converge.

use groupjoin_geometry::math::{Point2, Vector2, angle_between, heading_of};
use groupjoin_geometry::{Person, PersonId};
use nalgebra::Matrix2;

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
    /// Largest angle, radians, between a member's facing and the direction to where the
    /// others' facings converge, for [`facing_core`] (default `0.8`, 46 degrees).
    pub facing_turn: f64,
    /// Largest candidate [`facing_core`] prunes (default `24`, the largest a crowd's
    /// candidate the ranker scores).
    pub facing_max_size: usize,
}

impl Default for AttendingParams {
    fn default() -> Self {
        Self {
            inward: 1.2,
            along: 0.87,
            neighbours: 3,
            reach: 2.5,
            max_size: 16,
            max_single: 4,
            facing_turn: 0.8,
            facing_max_size: 24,
        }
    }
}

/// The people of `candidate`, in `people`'s order (a sorted copy of the ids keeps a
/// crowd's thousand candidates from scanning the candidate once per person).
fn members_of<'a>(candidate: &[PersonId], people: &'a [Person]) -> Vec<&'a Person> {
    let mut ids = candidate.to_vec();
    ids.sort_unstable();
    people.iter().filter(|p| ids.binary_search(&p.id).is_ok()).collect()
}

/// Whether the member at `i` of `members` stands beyond `reach` metres of every other.
fn stands_apart(members: &[&Person], i: usize, reach: f64) -> bool {
    let me = members[i].position;
    members.iter().enumerate().all(|(k, p)| k == i || (p.position - me).norm() > reach)
}

/// Whether the member at `i` of `members` attends with the others: it stands within reach
/// of one of them, and its facing is unknown, points into the group, or follows the
/// facing of most of its nearest fellow members (a row's or a line's neighbours; at a
/// table, those across face the other way, so the whole group is no guide).
fn attends(members: &[&Person], i: usize, params: &AttendingParams) -> bool {
    if stands_apart(members, i, params.reach) {
        return false;
    }
    let others: Vec<&Person> = members.iter().enumerate().filter(|(k, _)| *k != i).map(|(_, p)| *p).collect();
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
    prune(members_of(candidate, people), |members| strays(members, params))
}

/// `members` less the strays `out` finds, again and again until it finds none or would
/// leave fewer than two; the rest's ids sorted, when anyone left.
fn prune(mut members: Vec<&Person>, out: impl Fn(&[&Person]) -> Vec<usize>) -> Option<Vec<PersonId>> {
    let size = members.len();
    while members.len() >= 3 {
        let out = out(&members);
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
    let members = members_of(candidate, people);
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

/// `members`, a conversation, with everyone who stands face to face with a member: a
/// non-member joins when a member stands within `reach` metres and the two face each
/// other, each within `cone` radians of the direction to the other. Repeated through the
/// people who joined, so a long table's far end is reached through those beside it, up
/// to `max_size` members. A ranker that learnt conversations as compact rings picks one
/// end of a long table, and the people it leaves out look straight at its members.
/// People of unknown facing never join. Ids sorted; each pass over a new member scans
/// everyone once, so the cost is `people x members`.
pub fn face_to_face_closure(
    people: &[Person],
    members: &[PersonId],
    reach: f64,
    cone: f64,
    max_size: usize,
) -> Vec<PersonId> {
    let mut ids = members.to_vec();
    ids.sort_unstable();
    let mut inside: Vec<bool> = people.iter().map(|p| ids.binary_search(&p.id).is_ok()).collect();
    let faces = |a: &Person, b: &Person| {
        a.yaw.zip(heading_of(&(b.position - a.position))).is_some_and(|(yaw, to)| angle_between(yaw, to) <= cone)
    };
    let mut frontier: Vec<usize> = (0..people.len()).filter(|&k| inside[k]).collect();
    let mut size = frontier.len();
    while let Some(m) = frontier.pop() {
        for k in 0..people.len() {
            if size >= max_size {
                break;
            }
            let (a, b) = (&people[m], &people[k]);
            if !inside[k] && (a.position - b.position).norm() <= reach && faces(a, b) && faces(b, a) {
                inside[k] = true;
                size += 1;
                frontier.push(k);
            }
        }
    }
    let mut out: Vec<PersonId> = people.iter().zip(&inside).filter(|(_, i)| **i).map(|(p, _)| p.id).collect();
    out.sort_unstable();
    out
}

/// How far apart facing rays must point for [`facing_strays`] to place where they meet:
/// the smaller eigenvalue of the summed ray projectors, per ray (for two rays `t` apart,
/// `(1 - cos t) / 2`: 0.15 is 46 degrees; a row facing a stage a few metres off stays
/// below). Below it the least-squares point runs off along the rays, and the mean facing
/// is the better guide.
const MIN_CONVERGENCE: f64 = 0.15;

/// A member's facing ray: where it stands, its unit facing and the projector
/// `I - d d^T` onto the ray's normal.
struct Ray {
    at: Point2,
    d: Vector2,
    m: Matrix2<f64>,
}

/// The smaller eigenvalue of a symmetric 2 x 2 matrix.
fn min_eigenvalue(a: &Matrix2<f64>) -> f64 {
    let (mean, half) = ((a[(0, 0)] + a[(1, 1)]) / 2.0, (a[(0, 0)] - a[(1, 1)]) / 2.0);
    mean - (half * half + a[(0, 1)] * a[(0, 1)]).sqrt()
}

/// The members of `members` who do not face where the others do: towards the point the
/// others' facings converge on (a conversation's o-space, an audience's stage: the point
/// nearest their facing rays in least squares, when it lies ahead of most of them)
/// within `turn` radians, or, where they do not converge (near-parallel rays: a row, a
/// line), the way the others face on average; and those beyond `reach` metres of every
/// other member. People of unknown facing within reach stay. Each member's "others" are
/// the sums over everyone less its own ray, so a pass costs members^2 dot products.
fn facing_strays(members: &[&Person], turn: f64, reach: f64) -> Vec<usize> {
    let rays: Vec<Option<Ray>> = members
        .iter()
        .map(|p| {
            p.yaw.map(|yaw| {
                let d = groupjoin_geometry::math::facing(yaw);
                Ray { at: p.position, d, m: Matrix2::identity() - d * d.transpose() }
            })
        })
        .collect();
    let known = rays.iter().flatten();
    let a_all: Matrix2<f64> = known.clone().map(|r| r.m).sum();
    let b_all: Vector2 = known.clone().map(|r| r.m * r.at.coords).sum();
    let d_all: Vector2 = known.map(|r| r.d).sum();
    let n_all = rays.iter().flatten().count();
    let faces = |i: usize| {
        if stands_apart(members, i, reach) {
            return false;
        }
        let (Some(ray), Some(yaw)) = (&rays[i], members[i].yaw) else { return true };
        let me = members[i].position;
        let (a, n) = (a_all - ray.m, n_all - 1);
        let focal = (n >= 2 && min_eigenvalue(&a) >= MIN_CONVERGENCE * n as f64)
            .then(|| a.try_inverse().map(|inv| Point2::from(inv * (b_all - ray.m * ray.at.coords))))
            .flatten()
            .filter(|f| {
                let others = rays.iter().enumerate().filter(|(k, _)| *k != i).filter_map(|(_, r)| r.as_ref());
                2 * others.filter(|r| (f - r.at).dot(&r.d) > 0.0).count() > n
            });
        match focal {
            Some(f) => heading_of(&(f - me)).is_some_and(|to| angle_between(yaw, to) <= turn),
            None => heading_of(&(d_all - ray.d)).is_none_or(|mean| angle_between(yaw, mean) <= turn),
        }
    };
    (0..members.len()).filter(|&i| !faces(i)).collect()
}

/// `candidate` without the members who do not face where the others face (within
/// [`AttendingParams::facing_turn`] of the point the others' facings converge on, or of
/// their mean facing where they do not converge), or who stand beyond
/// [`AttendingParams::reach`] of every other; repeated until nobody more leaves, when
/// that leaves at least two and removes anyone; members sorted.
///
/// Stricter than [`attending_core`], whose tests a bystander facing anywhere passes about
/// half the time in a crowd (facing the middle of an audience's rows passes its inward
/// test, facing roughly like one neighbour its along test): an audience's members face
/// its stage, a conversation's its o-space, a line's the way the line faces.
pub fn facing_core(candidate: &[PersonId], people: &[Person], params: &AttendingParams) -> Option<Vec<PersonId>> {
    if candidate.len() < 3 || candidate.len() > params.facing_max_size {
        return None;
    }
    prune(members_of(candidate, people), |members| facing_strays(members, params.facing_turn, params.reach))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn at(id: u32, x: f64, y: f64, yaw: Option<f64>) -> Person {
        Person::new(id, Point2::new(x, y), yaw)
    }

    #[test]
    fn a_long_table_is_reached_end_to_end_face_to_face() {
        // Four a side of a table along x, 1.2 m across, 0.7 m apart, facing across; a
        // bystander beside the far end faces the table from its head, and someone
        // across from the near end looks away.
        let mut people: Vec<Person> = (0..4)
            .flat_map(|k| {
                let x = 0.7 * f64::from(k);
                [at(k, x, 0.6, Some(-PI / 2.0)), at(k + 4, x, -0.6, Some(PI / 2.0))]
            })
            .collect();
        people.push(at(8, 3.3, 0.0, Some(PI)));
        people.push(at(9, -0.9, 0.0, Some(PI)));
        people.push(at(10, 1.0, 2.0, None));
        let all = vec![0, 1, 2, 3, 4, 5, 6, 7];
        assert_eq!(face_to_face_closure(&people, &[0, 4], 1.6, 0.8, 16), all);
        // Order does not matter, and the size cap holds.
        people.reverse();
        assert_eq!(face_to_face_closure(&people, &[4, 0], 1.6, 0.8, 16), all);
        assert_eq!(face_to_face_closure(&people, &[0, 4], 1.6, 0.8, 3).len(), 3);
        // Too far across for the reach: the pair stays a pair.
        assert_eq!(face_to_face_closure(&people, &[0, 4], 1.1, 0.8, 16), vec![0, 4]);
    }

    #[test]
    fn a_bystander_facing_the_rows_middle_is_not_facing_their_stage() {
        // Two rows of three facing a stage at (0, 5); a bystander behind them faces the
        // rows' middle, from the side, so the inward test keeps it.
        let stage = Point2::new(0.0, 5.0);
        let mut people: Vec<Person> = Vec::new();
        for (k, (x, y)) in
            [(-1.0, 0.0), (0.0, 0.0), (1.0, 0.0), (-1.0, -1.0), (0.0, -1.0), (1.0, -1.0)].iter().enumerate()
        {
            let p = Point2::new(*x, *y);
            people.push(at(k as u32, *x, *y, heading_of(&(stage - p))));
        }
        let stray = Point2::new(2.0, -1.6);
        people.push(at(9, stray.x, stray.y, heading_of(&(Point2::new(0.0, -0.5) - stray))));
        let p = AttendingParams::default();
        let all = [0, 1, 2, 3, 4, 5, 9];
        assert_eq!(attending_core(&all, &people, &p), None);
        assert_eq!(facing_core(&all, &people, &p), Some(vec![0, 1, 2, 3, 4, 5]));
        // The rows alone lose nobody; nor does a circle facing its middle.
        assert_eq!(facing_core(&all[..6], &people, &p), None);
        let circle: Vec<Person> = (0..5)
            .map(|k| {
                let a = k as f64 * 1.3;
                at(k, a.cos(), a.sin(), Some(a + PI))
            })
            .collect();
        assert_eq!(facing_core(&[0, 1, 2, 3, 4], &circle, &p), None);
        // A line facing +x (rays parallel: no focal point) loses the one facing back.
        let mut line: Vec<Person> = (0..4).map(|k| at(k, -0.8 * k as f64, 0.0, Some(0.0))).collect();
        line.push(at(7, -3.2, 0.0, Some(PI)));
        assert_eq!(facing_core(&[0, 1, 2, 3, 7], &line, &p), Some(vec![0, 1, 2, 3]));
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
