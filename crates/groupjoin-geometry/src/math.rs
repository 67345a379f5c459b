//! The one maths vocabulary of groupjoin: scalar and point types, and yaw arithmetic.
//!
//! Geometry runs in `f64` metres and radians. Yaw is counter-clockwise from +x and is
//! kept in (-pi, pi], the convention of `scene-format.md`. Every crate that compares
//! or averages headings goes through [`normalize_angle`] and [`angle_diff`] so that the
//! wrap-around is handled in exactly one place.

use std::f64::consts::{PI, TAU};

/// The scalar of all geometry.
pub type Real = f64;
/// A point on the ground plane (world or robot frame, as the function says).
pub type Point2 = nalgebra::Point2<Real>;
/// A vector on the ground plane.
pub type Vector2 = nalgebra::Vector2<Real>;
/// A point in 3-D (z up in world and base frames, OpenCV axes in the optical frame).
pub type Point3 = nalgebra::Point3<Real>;
/// A vector in 3-D.
pub type Vector3 = nalgebra::Vector3<Real>;
/// A rigid transform in 3-D.
pub type Isometry3 = nalgebra::Isometry3<Real>;

/// Tolerance under which lengths are treated as zero.
pub const DEFAULT_EPSILON: Real = 1e-9;

/// Wraps an angle into (-pi, pi].
///
/// Non-finite input is returned unchanged so that a NaN is never hidden behind a
/// plausible-looking angle.
///
/// ```
/// use groupjoin_geometry::math::normalize_angle;
/// use std::f64::consts::PI;
/// assert!((normalize_angle(3.0 * PI) - PI).abs() < 1e-12);
/// assert!((normalize_angle(-PI) - PI).abs() < 1e-12);
/// ```
pub fn normalize_angle(a: Real) -> Real {
    if !a.is_finite() {
        return a;
    }
    let r = a.rem_euclid(TAU); // [0, 2pi)
    if r > PI { r - TAU } else { r }
}

/// The signed difference `a - b`, wrapped into (-pi, pi].
///
/// ```
/// use groupjoin_geometry::math::angle_diff;
/// assert!((angle_diff(3.1, -3.1) + 0.0831853).abs() < 1e-6);
/// ```
pub fn angle_diff(a: Real, b: Real) -> Real {
    normalize_angle(a - b)
}

/// The unsigned angle between two headings, in [0, pi].
pub fn angle_between(a: Real, b: Real) -> Real {
    angle_diff(a, b).abs()
}

/// The heading of a vector, in (-pi, pi]; `None` for a (near-)zero vector.
pub fn heading_of(v: &Vector2) -> Option<Real> {
    (v.norm() > DEFAULT_EPSILON).then(|| normalize_angle(v.y.atan2(v.x)))
}

/// The point of the segment `a -> b` nearest to `p` (`a` when the segment is a point).
pub fn segment_closest(p: &Point2, a: &Point2, b: &Point2) -> Point2 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 { ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    a + ab * t
}

/// Distance from `p` to the segment `a -> b` (to `a` when the segment is a point).
pub fn segment_distance(p: &Point2, a: &Point2, b: &Point2) -> Real {
    (p - segment_closest(p, a, b)).norm()
}

/// The unit facing vector `(cos yaw, sin yaw)`.
pub fn facing(yaw: Real) -> Vector2 {
    Vector2::new(yaw.cos(), yaw.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_covers_the_half_open_interval() {
        for (a, want) in
            [(0.0, 0.0), (PI, PI), (-PI, PI), (TAU + 0.5, 0.5), (-TAU - 0.5, -0.5), (3.0 * PI / 2.0, -PI / 2.0)]
        {
            assert!((normalize_angle(a) - want).abs() < 1e-12, "{a} -> {}", normalize_angle(a));
        }
        assert!(normalize_angle(Real::NAN).is_nan());
    }

    #[test]
    fn differences_wrap() {
        assert!((angle_diff(PI - 0.1, -PI + 0.1) + 0.2).abs() < 1e-12);
        assert!((angle_between(0.1, -0.1) - 0.2).abs() < 1e-12);
        assert_eq!(heading_of(&Vector2::zeros()), None);
        assert!((heading_of(&Vector2::new(0.0, 1.0)).unwrap() - PI / 2.0).abs() < 1e-12);
    }
}
