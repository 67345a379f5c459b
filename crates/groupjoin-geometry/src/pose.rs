//! Robot poses and people on the ground plane (the paper's top-down representation,
//! section "Goal Prediction").

use crate::math::{Point2, Real, Vector2, facing, normalize_angle};

/// A pose of a robot base (or any body) on the ground plane: position and yaw.
///
/// `yaw` is radians counter-clockwise from +x; constructors keep it in (-pi, pi].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pose2 {
    /// x in metres.
    pub x: Real,
    /// y in metres.
    pub y: Real,
    /// Heading in radians, counter-clockwise from +x.
    pub yaw: Real,
}

impl Pose2 {
    /// A pose with its yaw normalised into (-pi, pi].
    pub fn new(x: Real, y: Real, yaw: Real) -> Self {
        Self { x, y, yaw: normalize_angle(yaw) }
    }

    /// The identity pose at the origin facing +x.
    pub fn identity() -> Self {
        Self::new(0.0, 0.0, 0.0)
    }

    /// The position as a point.
    pub fn position(&self) -> Point2 {
        Point2::new(self.x, self.y)
    }

    /// The unit heading vector.
    pub fn heading(&self) -> Vector2 {
        facing(self.yaw)
    }

    /// Maps a point given in this pose's local frame to the parent frame.
    pub fn transform_point(&self, local: &Point2) -> Point2 {
        let (s, c) = self.yaw.sin_cos();
        Point2::new(self.x + c * local.x - s * local.y, self.y + s * local.x + c * local.y)
    }

    /// Maps a point given in the parent frame into this pose's local frame.
    pub fn inverse_transform_point(&self, p: &Point2) -> Point2 {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (p.x - self.x, p.y - self.y);
        Point2::new(c * dx + s * dy, -s * dx + c * dy)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// Identifier of a person, unique within one observation.
pub type PersonId = u32;

/// A person on the ground plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Person {
    /// Unique id within the observation.
    pub id: PersonId,
    /// Ground-plane position in the world frame.
    pub position: Point2,
    /// Body facing in radians, `None` when the tracker does not know it.
    pub yaw: Option<Real>,
}

impl Person {
    /// A person. A known yaw within +-[`MAX_YAW`] is normalised into (-pi, pi]; a larger
    /// one (degrees, almost surely) is kept as given, so that [`validate_people`] can
    /// refuse it rather than it being wrapped into a wrong facing.
    pub fn new(id: PersonId, position: Point2, yaw: Option<Real>) -> Self {
        Self { id, position, yaw: yaw.map(|y| if y.abs() <= MAX_YAW { normalize_angle(y) } else { y }) }
    }

    /// The unit facing vector, when the facing is known.
    pub fn facing(&self) -> Option<Vector2> {
        self.yaw.map(facing)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn transforms_are_inverse() {
        let pose = Pose2::new(1.0, -2.0, 0.7);
        let p = Point2::new(0.3, 4.0);
        let back = pose.inverse_transform_point(&pose.transform_point(&p));
        assert!((back - p).norm() < 1e-12);
        let q = Pose2::new(0.0, 0.0, FRAC_PI_2).transform_point(&Point2::new(1.0, 0.0));
        assert!((q - Point2::new(0.0, 1.0)).norm() < 1e-12);
    }
}

/// The largest coordinate a person may have, metres. A robot's local frame spans a few
/// hundred metres at most; anything beyond 100 km is a unit or frame slip, and would only
/// reach the models as an overflow.
pub const MAX_COORDINATE: Real = 1.0e5;

/// The largest facing magnitude accepted, radians (two full turns). Unwrapped trackers
/// may exceed pi a little; degrees (90, 180, -90) exceed this by far.
pub const MAX_YAW: Real = 4.0 * std::f64::consts::PI;

/// Checks a list of people: finite positions within [`MAX_COORDINATE`], finite facings
/// within [`MAX_YAW`], unique ids. The one validator that every stage uses, so that a bad
/// person is reported the same way (with their index) wherever it is found.
///
/// # Errors
/// [`crate::GeometryError::Person`] for the first person at fault.
pub fn validate_people(people: &[Person]) -> crate::Result<()> {
    use crate::error::PersonProblem;
    let mut seen = std::collections::HashMap::with_capacity(people.len());
    for (index, p) in people.iter().enumerate() {
        let fail = |problem| Err(crate::GeometryError::Person { index, id: p.id, problem });
        if !(p.position.x.is_finite() && p.position.y.is_finite()) {
            return fail(PersonProblem::NotFinite { field: "position" });
        }
        if let Some(&value) = [p.position.x, p.position.y].iter().find(|v| v.abs() > MAX_COORDINATE) {
            return fail(PersonProblem::OutOfRange { value });
        }
        match p.yaw {
            Some(y) if !y.is_finite() => return fail(PersonProblem::NotFinite { field: "yaw" }),
            Some(value) if value.abs() > MAX_YAW => return fail(PersonProblem::YawOutOfRange { value }),
            _ => {}
        }
        if let Some(&first) = seen.get(&p.id) {
            return fail(PersonProblem::DuplicateId { first });
        }
        seen.insert(p.id, index);
    }
    Ok(())
}

#[cfg(test)]
mod validate_tests {
    use super::*;
    use crate::GeometryError;
    use crate::error::PersonProblem;

    fn problem(people: &[Person]) -> Option<(usize, PersonProblem)> {
        match validate_people(people) {
            Ok(()) => None,
            Err(GeometryError::Person { index, problem, .. }) => Some((index, problem)),
            Err(e) => panic!("unexpected {e}"),
        }
    }

    #[test]
    fn each_problem_is_named_with_its_index() {
        let ok = Person::new(0, Point2::new(1.0, 2.0), Some(3.0));
        assert_eq!(problem(&[ok]), None);
        let nan = Person::new(1, Point2::new(f64::NAN, 0.0), None);
        assert_eq!(problem(&[ok, nan]), Some((1, PersonProblem::NotFinite { field: "position" })));
        let far = Person::new(1, Point2::new(1e300, 0.0), None);
        assert_eq!(problem(&[ok, far]), Some((1, PersonProblem::OutOfRange { value: 1e300 })));
        let degrees = Person::new(1, Point2::new(0.0, 0.0), Some(-90.0));
        assert_eq!(problem(&[ok, degrees]), Some((1, PersonProblem::YawOutOfRange { value: -90.0 })));
        let twin = Person::new(0, Point2::new(0.0, 0.0), None);
        assert_eq!(problem(&[ok, twin]), Some((1, PersonProblem::DuplicateId { first: 0 })));
        let msg = validate_people(&[ok, degrees]).unwrap_err().to_string();
        assert!(msg.starts_with("people[1] (id 1): yaw -90"), "{msg}");
    }
}
