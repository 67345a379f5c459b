//! A square raster in a rotated, scaled frame: the layout of the goal decoder's energy map
//! (the paper's section "Goal Prediction"), and of anything drawn over it.
//!
//! The map covers `[-half, half]^2` map units around [`MapFrame::pose`], a map unit being
//! [`MapFrame::scale`] metres, with `size x size` cells; cell `(ix, iy)` is row `iy`
//! (growing with the frame's y) of a row-major raster.

use crate::Pose2;
use crate::math::Point2;

/// Where a map lies in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MapFrame {
    /// The canonical frame in the world.
    pub pose: Pose2,
    /// The global scale, metres per map unit.
    pub scale: f64,
    /// Half the map's side, in map units.
    pub half: f64,
    /// Cells per side.
    pub size: usize,
}

impl MapFrame {
    /// The map's world outline: the corners of cells `(0, 0)`, `(size, 0)`, `(size, size)`
    /// and `(0, size)`, counter-clockwise (the map is rotated with its group frame).
    pub fn corners(&self) -> [Point2; 4] {
        let n = self.size as f64;
        [(0.0, 0.0), (n, 0.0), (n, n), (0.0, n)].map(|(x, y)| self.continuous_to_world(x, y))
    }

    /// Side of a cell in metres.
    pub fn cell_metres(&self) -> f64 {
        2.0 * self.half * self.scale / self.size as f64
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.size * self.size
    }

    /// Always false.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The world point at continuous cell coordinates (cell centres at `i + 0.5`).
    pub fn continuous_to_world(&self, cx: f64, cy: f64) -> Point2 {
        let unit = 2.0 * self.half / self.size as f64;
        let local = Point2::new((cx * unit - self.half) * self.scale, (cy * unit - self.half) * self.scale);
        self.pose.transform_point(&local)
    }

    /// The world position of cell `(ix, iy)`'s centre.
    pub fn cell_center(&self, ix: usize, iy: usize) -> Point2 {
        self.continuous_to_world(ix as f64 + 0.5, iy as f64 + 0.5)
    }

    /// Continuous cell coordinates of a world point.
    pub fn world_to_continuous(&self, p: &Point2) -> (f64, f64) {
        let local = self.pose.inverse_transform_point(p);
        let unit = 2.0 * self.half / self.size as f64;
        ((local.x / self.scale + self.half) / unit, (local.y / self.scale + self.half) / unit)
    }

    /// The cell holding a world point, `None` outside the map.
    pub fn world_to_cell(&self, p: &Point2) -> Option<(usize, usize)> {
        let (cx, cy) = self.world_to_continuous(p);
        let inside = cx >= 0.0 && cy >= 0.0 && cx < self.size as f64 && cy < self.size as f64;
        inside.then_some((cx as usize, cy as usize))
    }

    /// A world point in map units of the canonical frame.
    pub fn to_local(&self, p: &Point2) -> Point2 {
        let l = self.pose.inverse_transform_point(p);
        Point2::new(l.x / self.scale, l.y / self.scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_round_trip() {
        let f = MapFrame { pose: Pose2::new(2.0, 0.5, 1.57), scale: 0.8, half: 3.0, size: 64 };
        assert!((f.cell_metres() - 6.0 * 0.8 / 64.0).abs() < 1e-12);
        for (ix, iy) in [(0, 0), (10, 40), (63, 63)] {
            assert_eq!(f.world_to_cell(&f.cell_center(ix, iy)), Some((ix, iy)));
        }
        let centre = f.continuous_to_world(32.0, 32.0);
        assert!((centre - Point2::new(2.0, 0.5)).norm() < 1e-9);
        assert_eq!(f.world_to_cell(&Point2::new(100.0, 0.0)), None);
    }
}
