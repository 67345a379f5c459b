//! Bystanders scattered around a point: the crowds that the crowd benchmark, the crowd
//! example and `groupjoin eval grounding --crowd` add to a scene (issue 12's "crowds built
//! by adding bystanders").

use std::f64::consts::{PI, TAU};

use groupjoin_geometry::math::{Point2, Vector2};
use rand::{Rng, RngExt};

/// Closest two people may stand, metres.
pub const SPACING_M: f64 = 0.6;

/// Up to `count` bystanders, each `(position, facing)` with the facing anywhere, uniform
/// over the disc of `radius` metres around `centre` and at least [`SPACING_M`] from
/// everyone in `placed` and from each other; `placed` gains them. A disc too full for all
/// of them gets as many as 100 tries per bystander find room for.
pub fn scatter<R: Rng + ?Sized>(
    rng: &mut R,
    (centre, radius): (Point2, f64),
    placed: &mut Vec<Point2>,
    count: usize,
) -> Vec<(Point2, f64)> {
    let mut out = Vec::with_capacity(count);
    for _ in 0..count * 100 {
        if out.len() == count {
            break;
        }
        let (r, a) = (radius * rng.random::<f64>().sqrt(), TAU * rng.random::<f64>());
        let p = centre + Vector2::new(r * a.cos(), r * a.sin());
        if placed.iter().all(|q| (q - p).norm() >= SPACING_M) {
            out.push((p, rng.random_range(-PI..PI)));
            placed.push(p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn bystanders_keep_their_distance_within_the_disc_and_a_full_disc_stops() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut placed = vec![Point2::new(0.0, 0.0)];
        let got = scatter(&mut rng, (Point2::new(1.0, 0.0), 5.0), &mut placed, 40);
        assert_eq!((got.len(), placed.len()), (40, 41));
        for (i, p) in placed.iter().enumerate() {
            assert!(i == 0 || (p - Point2::new(1.0, 0.0)).norm() <= 5.0);
            assert!(placed.iter().enumerate().all(|(j, q)| j == i || (p - q).norm() >= SPACING_M));
        }
        // A 0.5 m disc holds one person at 0.6 m spacing at most.
        let few = scatter(&mut rng, (Point2::new(50.0, 0.0), 0.25), &mut placed, 10);
        assert_eq!(few.len(), 1);
    }
}
