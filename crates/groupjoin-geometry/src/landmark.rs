//! Labelled landmarks: the places an instruction names ("the coffee stall"), the one
//! landmark type that the scene format, the facade and the ranker share.

use crate::math::{Point2, Real};

/// A labelled region of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Landmark {
    /// The label, as a person would name it.
    pub label: String,
    /// Its outline in the world frame (a polygon, or a single point).
    pub outline: Vec<Point2>,
}

impl Landmark {
    /// A landmark with this label and outline.
    pub fn new(label: impl Into<String>, outline: Vec<Point2>) -> Self {
        Self { label: label.into(), outline }
    }

    /// The mean of the outline's vertices (`None` for an empty outline).
    pub fn center(&self) -> Option<Point2> {
        if self.outline.is_empty() {
            return None;
        }
        let n = self.outline.len() as Real;
        Some(Point2::from(self.outline.iter().fold(Point2::origin().coords, |a, p| a + p.coords) / n))
    }

    /// The largest distance from the centre to a vertex.
    pub fn extent(&self) -> Real {
        self.center().map_or(0.0, |c| self.outline.iter().map(|p| (p - c).norm()).fold(0.0, Real::max))
    }

    /// Whether the label is non-blank and every vertex finite (and there is one).
    pub fn is_valid(&self) -> bool {
        !self.label.trim().is_empty()
            && !self.outline.is_empty()
            && self.outline.iter().all(|p| p.x.is_finite() && p.y.is_finite())
    }
}
