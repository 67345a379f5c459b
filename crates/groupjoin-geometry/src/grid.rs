//! Metric grids, obstacles and occupancy: the raster that the goal decoder's energy map
//! and the scene occupancy share (the paper's section "Goal Prediction": "a scene
//! occupancy map constraining predictions to free space").
//!
//! A [`Grid`] is `width` x `height` square cells of side `resolution` metres; cell
//! `(ix, iy)` covers `[origin.x + ix r, origin.x + (ix + 1) r) x [origin.y + iy r, ...)`,
//! so `origin` is the world position of the grid's lower-left corner and `iy` grows
//! with world y. Flat buffers are row-major with `iy` as the row: `index = iy * width + ix`.
//!
//! A cell is occupied when its **centre** lies inside an obstacle; in the inflated
//! grid, when its centre is closer than the inflation radius to an obstacle (a disk
//! robot centred there would touch it). Distances are exact (parry2d), not
//! grid-quantised.

use parry2d::math::Vector2 as PVec2;
use parry2d::query::PointQuery;
use parry2d::shape::Polyline;
use parry2d::utils::point_in_poly2d;

use crate::error::{GeometryError, Result};
use crate::math::{Point2, Real};

/// A cell index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Cell {
    /// Column (grows with world x).
    pub ix: usize,
    /// Row (grows with world y).
    pub iy: usize,
}

impl Cell {
    /// A cell from its column and row.
    pub fn new(ix: usize, iy: usize) -> Self {
        Self { ix, iy }
    }
}

/// A metric raster: origin (lower-left corner), cell size and extent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    origin: Point2,
    resolution: Real,
    width: usize,
    height: usize,
}

impl Grid {
    /// A grid; fails on a non-finite origin, a non-positive resolution or zero size.
    pub fn try_new(origin: Point2, resolution: Real, width: usize, height: usize) -> Result<Self> {
        if !(origin.x.is_finite() && origin.y.is_finite()) {
            return Err(GeometryError::InvalidGrid { reason: "origin is not finite" });
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(GeometryError::InvalidGrid { reason: "resolution must be > 0" });
        }
        if width == 0 || height == 0 {
            return Err(GeometryError::InvalidGrid { reason: "width and height must be > 0" });
        }
        Ok(Self { origin, resolution, width, height })
    }

    /// A square grid of `cells` x `cells` centred on `center`.
    pub fn centered(center: Point2, resolution: Real, cells: usize) -> Result<Self> {
        let half = resolution * cells as Real / 2.0;
        Self::try_new(Point2::new(center.x - half, center.y - half), resolution, cells, cells)
    }

    /// World position of the lower-left corner.
    pub fn origin(&self) -> Point2 {
        self.origin
    }

    /// Cell side in metres.
    pub fn resolution(&self) -> Real {
        self.resolution
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The cell containing a world point, `None` outside the grid or for NaN.
    pub fn world_to_cell(&self, p: &Point2) -> Option<Cell> {
        let fx = ((p.x - self.origin.x) / self.resolution).floor();
        let fy = ((p.y - self.origin.y) / self.resolution).floor();
        let inside = fx >= 0.0 && fy >= 0.0 && fx < self.width as Real && fy < self.height as Real;
        inside.then(|| Cell::new(fx as usize, fy as usize))
    }

    /// Continuous cell coordinates of a world point (cell centres at `i + 0.5`).
    pub fn world_to_continuous(&self, p: &Point2) -> (Real, Real) {
        ((p.x - self.origin.x) / self.resolution, (p.y - self.origin.y) / self.resolution)
    }

    /// The world point at continuous cell coordinates.
    pub fn continuous_to_world(&self, cx: Real, cy: Real) -> Point2 {
        Point2::new(self.origin.x + cx * self.resolution, self.origin.y + cy * self.resolution)
    }

    /// The world position of a cell's centre.
    pub fn cell_center(&self, cell: Cell) -> Point2 {
        self.continuous_to_world(cell.ix as Real + 0.5, cell.iy as Real + 0.5)
    }

    /// The flat row-major index of a cell, `None` outside the grid.
    pub fn index(&self, cell: Cell) -> Option<usize> {
        (cell.ix < self.width && cell.iy < self.height).then(|| cell.iy * self.width + cell.ix)
    }

    /// The cell at a flat index, `None` outside the grid.
    pub fn cell_at(&self, index: usize) -> Option<Cell> {
        (index < self.len()).then(|| Cell::new(index % self.width, index / self.width))
    }

    /// Every cell whose centre lies in the axis-aligned box `[lo, hi]`, clipped to the
    /// grid, as column and row ranges.
    fn cells_in_box(&self, lo: Point2, hi: Point2) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let r = self.resolution;
        let range = |lo: Real, hi: Real, o: Real, n: usize| {
            let a = ((lo - o) / r - 0.5).ceil().max(0.0);
            let b = ((hi - o) / r - 0.5).floor() + 1.0;
            let b = b.clamp(0.0, n as Real);
            (a.min(b) as usize)..(b as usize)
        };
        (range(lo.x, hi.x, self.origin.x, self.width), range(lo.y, hi.y, self.origin.y, self.height))
    }
}

#[derive(Debug, Clone)]
enum Shape {
    Polygon { vertices: Vec<Point2>, parry: Vec<PVec2>, boundary: Box<Polyline> },
    Circle { center: Point2, radius: Real },
}

/// A static obstacle on the ground plane: a simple polygon or a circle.
#[derive(Debug, Clone)]
pub struct Obstacle {
    shape: Shape,
}

impl Obstacle {
    /// A simple polygon (either winding; `scene-format.md` writes them
    /// counter-clockwise). Fails with fewer than 3 vertices, non-finite coordinates or
    /// zero area.
    pub fn polygon(vertices: Vec<Point2>) -> Result<Self> {
        if vertices.len() < 3 {
            return Err(GeometryError::InvalidObstacle { reason: "a polygon needs at least 3 vertices" });
        }
        if vertices.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(GeometryError::InvalidObstacle { reason: "a vertex is not finite" });
        }
        let n = vertices.len();
        let area2: Real = (0..n)
            .map(|i| {
                let (a, b) = (vertices[i], vertices[(i + 1) % n]);
                a.x * b.y - b.x * a.y
            })
            .sum();
        if area2.abs() < 1e-12 {
            return Err(GeometryError::InvalidObstacle { reason: "the polygon has zero area" });
        }
        // parry works in f32 around the origin; centimetre-scale scenes lose nothing.
        let parry: Vec<PVec2> = vertices.iter().map(|p| PVec2::new(p.x as f32, p.y as f32)).collect();
        let indices = (0..n as u32).map(|i| [i, (i + 1) % n as u32]).collect();
        let boundary = Box::new(Polyline::new(parry.clone(), Some(indices)));
        Ok(Self { shape: Shape::Polygon { vertices, parry, boundary } })
    }

    /// A circle; fails on a non-finite centre or a non-positive radius.
    pub fn circle(center: Point2, radius: Real) -> Result<Self> {
        if !(center.x.is_finite() && center.y.is_finite()) {
            return Err(GeometryError::InvalidObstacle { reason: "the centre is not finite" });
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(GeometryError::InvalidObstacle { reason: "the radius must be > 0" });
        }
        Ok(Self { shape: Shape::Circle { center, radius } })
    }

    /// The polygon's vertices, `None` for a circle.
    pub fn vertices(&self) -> Option<&[Point2]> {
        match &self.shape {
            Shape::Polygon { vertices, .. } => Some(vertices),
            Shape::Circle { .. } => None,
        }
    }

    /// The circle's centre and radius, `None` for a polygon.
    pub fn as_circle(&self) -> Option<(Point2, Real)> {
        match self.shape {
            Shape::Circle { center, radius } => Some((center, radius)),
            Shape::Polygon { .. } => None,
        }
    }

    /// True when the point is inside (or on) the obstacle.
    pub fn contains(&self, p: &Point2) -> bool {
        match &self.shape {
            Shape::Polygon { parry, .. } => point_in_poly2d(PVec2::new(p.x as f32, p.y as f32), parry),
            Shape::Circle { center, radius } => (p - center).norm() <= *radius,
        }
    }

    /// Distance from the point to the obstacle: 0 inside, else to its boundary.
    pub fn distance(&self, p: &Point2) -> Real {
        match &self.shape {
            Shape::Polygon { .. } if self.contains(p) => 0.0,
            Shape::Polygon { boundary, .. } => {
                Real::from(boundary.distance_to_local_point(PVec2::new(p.x as f32, p.y as f32), false))
            }
            Shape::Circle { center, radius } => ((p - center).norm() - radius).max(0.0),
        }
    }

    /// The axis-aligned bounding box `(min, max)`.
    pub fn aabb(&self) -> (Point2, Point2) {
        match &self.shape {
            Shape::Polygon { vertices, .. } => {
                let mut lo = Point2::new(Real::INFINITY, Real::INFINITY);
                let mut hi = Point2::new(Real::NEG_INFINITY, Real::NEG_INFINITY);
                for v in vertices {
                    lo = Point2::new(lo.x.min(v.x), lo.y.min(v.y));
                    hi = Point2::new(hi.x.max(v.x), hi.y.max(v.y));
                }
                (lo, hi)
            }
            Shape::Circle { center, radius } => {
                (Point2::new(center.x - radius, center.y - radius), Point2::new(center.x + radius, center.y + radius))
            }
        }
    }
}

/// A boolean raster of occupied cells over a [`Grid`].
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    grid: Grid,
    occupied: Vec<bool>,
}

impl OccupancyGrid {
    /// An all-free grid.
    pub fn empty(grid: Grid) -> Self {
        Self { occupied: vec![false; grid.len()], grid }
    }

    /// Cells whose centre lies inside any obstacle.
    pub fn rasterize(grid: Grid, obstacles: &[Obstacle]) -> Self {
        Self::inflated(grid, obstacles, 0.0)
    }

    /// Cells whose centre is closer than `radius` to any obstacle (or inside one): the
    /// cells where a disk robot of that radius cannot stand. With `radius = 0` this is
    /// [`OccupancyGrid::rasterize`]. A negative or NaN radius counts as 0.
    pub fn inflated(grid: Grid, obstacles: &[Obstacle], radius: Real) -> Self {
        let radius = if radius > 0.0 { radius } else { 0.0 };
        let mut occ = Self::empty(grid);
        for obstacle in obstacles {
            let (lo, hi) = obstacle.aabb();
            let lo = Point2::new(lo.x - radius, lo.y - radius);
            let hi = Point2::new(hi.x + radius, hi.y + radius);
            let (cols, rows) = grid.cells_in_box(lo, hi);
            for iy in rows {
                for ix in cols.clone() {
                    let i = iy * grid.width + ix;
                    if occ.occupied[i] {
                        continue;
                    }
                    let c = grid.cell_center(Cell::new(ix, iy));
                    let hit = if radius == 0.0 { obstacle.contains(&c) } else { obstacle.distance(&c) < radius };
                    occ.occupied[i] = hit;
                }
            }
        }
        occ
    }

    /// The underlying grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Row-major occupancy flags.
    pub fn cells(&self) -> &[bool] {
        &self.occupied
    }

    /// True when the cell is occupied; cells outside the grid count as occupied.
    pub fn is_occupied(&self, cell: Cell) -> bool {
        self.grid.index(cell).is_none_or(|i| self.occupied[i])
    }

    /// True when the world point falls in a free cell of the grid.
    pub fn is_free_at(&self, p: &Point2) -> bool {
        self.grid.world_to_cell(p).is_some_and(|c| !self.is_occupied(c))
    }

    /// Number of occupied cells.
    pub fn occupied_count(&self) -> usize {
        self.occupied.iter().filter(|&&o| o).count()
    }

    /// Marks a cell; ignored outside the grid.
    pub fn set(&mut self, cell: Cell, occupied: bool) {
        if let Some(i) = self.grid.index(cell) {
            self.occupied[i] = occupied;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid::try_new(Point2::new(-1.0, -1.0), 0.5, 8, 6).unwrap()
    }

    #[test]
    fn world_cell_mapping_matches_hand_computation() {
        let g = grid();
        assert_eq!(g.world_to_cell(&Point2::new(-1.0, -1.0)), Some(Cell::new(0, 0)));
        assert_eq!(g.world_to_cell(&Point2::new(-0.51, -0.49)), Some(Cell::new(0, 1)));
        assert_eq!(g.world_to_cell(&Point2::new(2.99, 1.99)), Some(Cell::new(7, 5)));
        assert_eq!(g.world_to_cell(&Point2::new(3.0, 0.0)), None);
        assert_eq!(g.world_to_cell(&Point2::new(0.0, -1.01)), None);
        assert_eq!(g.world_to_cell(&Point2::new(Real::NAN, 0.0)), None);
        assert_eq!(g.cell_center(Cell::new(2, 3)), Point2::new(0.25, 0.75));
        assert_eq!(g.index(Cell::new(2, 3)), Some(3 * 8 + 2));
        assert_eq!(g.cell_at(26), Some(Cell::new(2, 3)));
        assert_eq!(g.index(Cell::new(8, 0)), None);
        for i in 0..g.len() {
            let c = g.cell_at(i).unwrap();
            assert_eq!(g.world_to_cell(&g.cell_center(c)), Some(c));
        }
        let centered = Grid::centered(Point2::new(2.0, 3.0), 0.1, 10).unwrap();
        assert!((centered.origin() - Point2::new(1.5, 2.5)).norm() < 1e-12);
    }

    #[test]
    fn invalid_grids_are_rejected() {
        assert!(Grid::try_new(Point2::origin(), 0.0, 4, 4).is_err());
        assert!(Grid::try_new(Point2::origin(), 0.1, 0, 4).is_err());
        assert!(Grid::try_new(Point2::new(Real::INFINITY, 0.0), 0.1, 4, 4).is_err());
    }

    #[test]
    fn polygon_and_circle_rasterise_to_the_hand_computed_cells() {
        let g = grid();
        // Square [0, 1] x [0, 1]: centres at 0.25 and 0.75 in x and y -> cells ix 2..=3, iy 2..=3.
        let square = Obstacle::polygon(vec![
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 1.0),
        ])
        .unwrap();
        let occ = OccupancyGrid::rasterize(g, std::slice::from_ref(&square));
        let mut want: Vec<Cell> = vec![Cell::new(2, 2), Cell::new(3, 2), Cell::new(2, 3), Cell::new(3, 3)];
        want.sort();
        let mut got: Vec<Cell> = (0..g.len()).filter(|&i| occ.cells()[i]).map(|i| g.cell_at(i).unwrap()).collect();
        got.sort();
        assert_eq!(got, want);
        // Circle at (2.25, -0.75) r 0.3 covers only the centre of cell (6, 0).
        let circle = Obstacle::circle(Point2::new(2.25, -0.75), 0.3).unwrap();
        let occ = OccupancyGrid::rasterize(g, std::slice::from_ref(&circle));
        assert_eq!(occ.occupied_count(), 1);
        assert!(occ.is_occupied(Cell::new(6, 0)));
        assert!(occ.is_occupied(Cell::new(100, 0)), "outside counts as occupied");
    }

    #[test]
    fn inflation_uses_exact_distances() {
        let g = grid();
        let circle = Obstacle::circle(Point2::new(2.25, -0.75), 0.3).unwrap();
        // Neighbour centres are 0.5 away (distance to boundary 0.2), diagonals 0.707 (0.407).
        let occ = OccupancyGrid::inflated(g, std::slice::from_ref(&circle), 0.3);
        assert_eq!(occ.occupied_count(), 1 + 3, "centre + left, right, up (down is off-grid)");
        let occ = OccupancyGrid::inflated(g, std::slice::from_ref(&circle), 0.45);
        assert_eq!(occ.occupied_count(), 1 + 3 + 2, "plus the two upper diagonals");
        assert!(occ.is_occupied(Cell::new(5, 1)) && occ.is_occupied(Cell::new(7, 1)));
        assert!(!occ.is_free_at(&Point2::new(2.25, -0.75)));
        assert!(occ.is_free_at(&Point2::new(-0.9, 1.9)));
    }

    #[test]
    fn concave_polygons_are_handled() {
        // An L shape: the notch must stay free.
        let l = Obstacle::polygon(vec![
            Point2::new(0.0, 0.0),
            Point2::new(2.0, 0.0),
            Point2::new(2.0, 1.0),
            Point2::new(1.0, 1.0),
            Point2::new(1.0, 2.0),
            Point2::new(0.0, 2.0),
        ])
        .unwrap();
        assert!(l.contains(&Point2::new(0.5, 1.5)));
        assert!(!l.contains(&Point2::new(1.5, 1.5)));
        assert!((l.distance(&Point2::new(1.5, 1.5)) - 0.5).abs() < 1e-6);
        assert!((l.distance(&Point2::new(3.0, 0.5)) - 1.0).abs() < 1e-6);
        assert_eq!(l.distance(&Point2::new(0.5, 0.5)), 0.0);
    }

    #[test]
    fn degenerate_obstacles_are_rejected() {
        assert!(Obstacle::polygon(vec![Point2::new(0.0, 0.0), Point2::new(1.0, 0.0)]).is_err());
        assert!(Obstacle::polygon(vec![Point2::new(0.0, 0.0), Point2::new(1.0, 0.0), Point2::new(2.0, 0.0)]).is_err());
        assert!(Obstacle::circle(Point2::origin(), -1.0).is_err());
        assert!(Obstacle::circle(Point2::new(Real::NAN, 0.0), 1.0).is_err());
    }
}
