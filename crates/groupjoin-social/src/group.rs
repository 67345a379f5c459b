//! The geometry of formations that the rules, the handcrafted joiner, the goal decoder's
//! map frame and the regression baseline share: one definition of each.

use groupjoin_geometry::math::{Point2, Vector2, facing, heading_of};
use groupjoin_geometry::{Person, Pose2};

/// The mean of points (the origin for none).
pub fn centroid(points: &[Point2]) -> Point2 {
    let n = points.len().max(1) as f64;
    Point2::from(points.iter().map(|p| p.coords).sum::<Vector2>() / n)
}

/// The mean distance of points from their centroid: a conversation's radius `R`, whose
/// o-space the rules keep free (`|p - c| >= 0.8 R`).
pub fn mean_radius(points: &[Point2]) -> f64 {
    mean_distance(points, &centroid(points))
}

/// The mean distance of points from `c` (0 for none).
pub fn mean_distance(points: &[Point2], c: &Point2) -> f64 {
    points.iter().map(|m| (m - c).norm()).sum::<f64>() / points.len().max(1) as f64
}

/// The index of each point's nearest other point (`None` for a lone point; the first of
/// equally near ones).
pub fn nearest_fellow_indices(points: &[Point2]) -> Vec<Option<usize>> {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            (0..points.len())
                .filter(|&j| j != i)
                .min_by(|&a, &b| (points[a] - p).norm_squared().total_cmp(&(points[b] - p).norm_squared()))
        })
        .collect()
}

/// Each point's offset to the nearest other point (`None` for a lone point): for a
/// queue's tail, the way the line runs; the goal decoder's local raster channels and the
/// ranker's shape scores read it.
pub fn nearest_fellows(points: &[Point2]) -> Vec<Option<Vector2>> {
    points.iter().zip(nearest_fellow_indices(points)).map(|(p, j)| j.map(|j| points[j] - p)).collect()
}

/// Distance from `p` to the segment `a -> b` (the geometry crate's, which the planner
/// shares).
pub use groupjoin_geometry::math::segment_distance;

/// The direction a queue faces at its tail, unit length: from the last member towards
/// the one ahead, or a lone member's facing. `None` when it is undefined (one member of
/// unknown facing, or the last two at the same place).
pub fn queue_direction(members: &[Person]) -> Option<Vector2> {
    match members {
        [] => None,
        [only] => only.yaw.map(facing),
        [.., ahead, tail] => (ahead.position - tail.position).try_normalize(1e-12),
    }
}

/// The canonical frame of a group: origin at the centroid, x along the mean facing (or
/// towards the first member when the facings cancel out, as in a closed circle). The goal
/// decoder's map and the regression baseline are laid out in it.
pub fn group_pose(members: &[Person]) -> Pose2 {
    let n = members.len().max(1) as f64;
    let c = Point2::from(members.iter().map(|m| m.position.coords).sum::<Vector2>() / n);
    let mean: Vector2 = members.iter().filter_map(|m| m.yaw.map(facing)).sum::<Vector2>() / n;
    let yaw =
        if mean.norm() > 0.3 { heading_of(&mean) } else { members.first().and_then(|m| heading_of(&(m.position - c))) }
            .unwrap_or(0.0);
    Pose2::new(c.x, c.y, yaw)
}

/// A queue's members in line order, head first, when only their positions and facings
/// are known (a candidate group comes in id order): the head is the member farthest
/// along the members' mean facing, then each next member is the nearest of those left,
/// which follows curved, L-shaped and zig-zag lines. `None` without a mean facing (none
/// known, or they cancel out): then nothing says which end is the head.
pub fn line_order(members: &[Person]) -> Option<Vec<Person>> {
    let mean: Vector2 = members.iter().filter_map(|m| m.yaw.map(facing)).sum();
    if members.len() < 2 {
        return Some(members.to_vec()).filter(|_| mean.norm() > 0.0);
    }
    if mean.norm() < 0.3 * members.len() as f64 {
        return None;
    }
    let mut left: Vec<Person> = members.to_vec();
    let head = (0..left.len())
        .max_by(|&a, &b| mean.dot(&left[a].position.coords).total_cmp(&mean.dot(&left[b].position.coords)))
        .expect("at least two members");
    let mut out = vec![left.swap_remove(head)];
    while !left.is_empty() {
        let last = out.last().expect("the head").position;
        let next = (0..left.len())
            .min_by(|&a, &b| (left[a].position - last).norm().total_cmp(&(left[b].position - last).norm()))
            .expect("someone left");
        out.push(left.swap_remove(next));
    }
    Some(out)
}

/// The least-squares meeting point of the members' lines of sight: an audience's focal
/// point when nobody says where the stage is. `None` when the sight lines are (nearly)
/// parallel, fewer than two facings are known, or the point lies behind most viewers.
pub fn estimate_focal(members: &[Person]) -> Option<Point2> {
    let mut a = nalgebra::Matrix2::<f64>::zeros();
    let mut b = nalgebra::Vector2::<f64>::zeros();
    let mut n = 0;
    for m in members {
        let Some(yaw) = m.yaw else { continue };
        let d = facing(yaw);
        let proj = nalgebra::Matrix2::identity() - d * d.transpose();
        a += proj;
        b += proj * m.position.coords;
        n += 1;
    }
    if n < 2 || a.determinant().abs() < 1e-3 * n as f64 {
        return None;
    }
    let f = Point2::from(a.try_inverse()? * b);
    let ahead =
        members.iter().filter_map(|m| m.yaw.map(|y| facing(y).dot(&(f - m.position)))).filter(|&d| d > 0.0).count();
    (ahead * 2 > n).then_some(f)
}

/// An audience's focal point from its members alone: where their sight lines meet
/// ([`estimate_focal`]), or, when they are parallel, a point 3 m ahead of the centroid
/// along the mean facing. `None` without any known facing.
pub fn focal_or_ahead(members: &[Person]) -> Option<Point2> {
    estimate_focal(members).or_else(|| {
        let c = centroid(&members.iter().map(|m| m.position).collect::<Vec<_>>());
        let mean: Vector2 = members.iter().filter_map(|m| m.yaw.map(facing)).sum();
        mean.try_normalize(1e-9).map(|d| c + d * 3.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queue_direction_points_from_the_tail_to_the_one_ahead() {
        let q: Vec<Person> = (0..3).map(|i| Person::new(i, Point2::new(-(i as f64), 0.0), None)).collect();
        let d = queue_direction(&q).expect("defined");
        assert!((d.x - 1.0).abs() < 1e-12 && d.y.abs() < 1e-12);
        assert!(queue_direction(&q[..1]).is_none(), "a lone member of unknown facing");
        assert!(queue_direction(&[]).is_none());
    }

    #[test]
    fn an_l_shaped_queue_in_id_order_is_put_in_line_order() {
        // Head at (3, 0) facing +x; the line runs back to the origin, then turns down.
        let spots = [(0.0, -1.6), (1.5, 0.0), (0.0, 0.0), (3.0, 0.0), (0.0, -0.8), (2.25, 0.0), (0.75, 0.0)];
        let q: Vec<Person> =
            spots.iter().enumerate().map(|(i, &(x, y))| Person::new(i as u32, Point2::new(x, y), Some(0.0))).collect();
        let ids: Vec<u32> = line_order(&q).expect("facings known").iter().map(|p| p.id).collect();
        assert_eq!(ids, vec![3, 5, 1, 6, 2, 4, 0]);
        let unknown: Vec<Person> = q.iter().map(|p| Person::new(p.id, p.position, None)).collect();
        assert_eq!(line_order(&unknown), None, "no facing: no head");
    }

    #[test]
    fn focal_of_a_fan_is_where_the_sight_lines_meet() {
        let f = Point2::new(3.0, 1.0);
        let viewers: Vec<Person> = [(0.0, 0.0), (0.0, 2.0), (-1.0, 1.0)]
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| {
                let p = Point2::new(x, y);
                Person::new(i as u32, p, heading_of(&(f - p)))
            })
            .collect();
        let est = estimate_focal(&viewers).expect("they converge");
        assert!((est - f).norm() < 1e-9, "{est}");
        assert!(
            (segment_distance(&Point2::new(0.5, 1.0), &Point2::origin(), &Point2::new(1.0, 0.0)) - 1.0).abs() < 1e-12
        );
    }
}
