//! What the planner avoids: static obstacles (with a precomputed clearance field for
//! speed), people with their velocities for constant-velocity prediction, and
//! keep-out regions that a polite robot does not enter: a conversation's o-space and
//! the gaps between the members of a queue.

use groupjoin_geometry::math::{Point2, Vector2, segment_distance};
use groupjoin_geometry::{Grid, Obstacle};

use crate::error::{DwaError, Result};

/// A person as the planner sees them: where they are, how they move, which way they
/// face (`None` when unknown: the personal space is then the larger, frontal one all
/// round).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agent {
    /// Position now, m.
    pub position: Point2,
    /// Velocity, m/s; predicted constant over the horizon.
    pub velocity: Vector2,
    /// Body facing, rad.
    pub yaw: Option<f64>,
}

impl Agent {
    /// A person standing still.
    pub fn standing(position: Point2, yaw: Option<f64>) -> Self {
        Self { position, velocity: Vector2::zeros(), yaw }
    }

    /// Where the person is predicted to be after `t` seconds.
    pub fn at(&self, t: f64) -> Point2 {
        self.position + self.velocity * t
    }

    /// The facing the personal space is shaped by: the walking direction of someone
    /// walking, else the body facing.
    pub fn facing(&self) -> Option<Vector2> {
        let speed = self.velocity.norm();
        if speed > 0.2 {
            return Some(self.velocity / speed);
        }
        self.yaw.map(|y| Vector2::new(y.cos(), y.sin()))
    }
}

/// A region the robot's centre must not enter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Keepout {
    /// A disc: a conversation's o-space.
    Disc {
        /// Centre.
        center: Point2,
        /// Radius, m.
        radius: f64,
    },
    /// A segment the robot keeps `clearance` from: the gap between two people in line.
    Segment {
        /// One end.
        a: Point2,
        /// The other end.
        b: Point2,
        /// Distance the robot's centre keeps, m.
        clearance: f64,
    },
}

impl Keepout {
    /// How far inside the region `p` is (positive inside, negative outside), m.
    pub fn depth(&self, p: &Point2) -> f64 {
        match *self {
            Self::Disc { center, radius } => radius - (p - center).norm(),
            Self::Segment { a, b, clearance } => clearance - segment_distance(p, &a, &b),
        }
    }
}

/// Distances to the nearest obstacle sampled on a grid, so that a rollout's clearance
/// costs a lookup instead of a shape query. Values are lowered by half a cell diagonal:
/// a lookup never overstates the clearance.
#[derive(Debug, Clone)]
struct ClearanceField {
    grid: Grid,
    values: Vec<f32>,
}

/// The static and moving surroundings of one planning cycle.
#[derive(Debug, Clone, Default)]
pub struct LocalWorld {
    obstacles: Vec<Obstacle>,
    field: Option<ClearanceField>,
    /// The people, predicted at constant velocity.
    pub people: Vec<Agent>,
    /// Regions the robot's centre keeps out of (people-aware planning only).
    pub keepouts: Vec<Keepout>,
}

/// The most cells of a clearance field.
const FIELD_CELL_BUDGET: usize = 4_000_000;

impl LocalWorld {
    /// A world of static obstacles; clearance is computed exactly until
    /// [`LocalWorld::with_clearance_field`] adds a field.
    pub fn new(obstacles: Vec<Obstacle>) -> Self {
        Self { obstacles, field: None, people: Vec::new(), keepouts: Vec::new() }
    }

    /// Precomputes the obstacle clearance over the square window of side `size` around
    /// `center` at `resolution` (the bench's local grid: 10 m at 0.05 m). Outside it the
    /// clearance stays exact.
    ///
    /// # Errors
    /// [`DwaError::WorldTooLarge`] beyond 4 million cells; [`DwaError::Grid`] for a
    /// non-finite window.
    pub fn with_clearance_field(mut self, center: Point2, size: f64, resolution: f64) -> Result<Self> {
        let cells = (size / resolution).ceil();
        if !(cells.is_finite() && cells >= 1.0) || (cells * cells) as usize > FIELD_CELL_BUDGET {
            return Err(DwaError::WorldTooLarge { cells: (cells * cells) as usize, budget: FIELD_CELL_BUDGET });
        }
        let grid = Grid::centered(center, resolution, cells as usize).map_err(DwaError::Grid)?;
        let slack = resolution * std::f64::consts::FRAC_1_SQRT_2;
        let values = (0..grid.len())
            .map(|i| {
                let c = grid.cell_at(i).map(|c| grid.cell_center(c)).unwrap_or(center);
                (self.exact_clearance(&c) - slack).max(0.0) as f32
            })
            .collect();
        self.field = Some(ClearanceField { grid, values });
        Ok(self)
    }

    /// With these people.
    pub fn with_people(mut self, people: Vec<Agent>) -> Self {
        self.people = people;
        self
    }

    /// With these keep-outs.
    pub fn with_keepouts(mut self, keepouts: Vec<Keepout>) -> Self {
        self.keepouts = keepouts;
        self
    }

    /// The static obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Distance from `p` to the nearest obstacle (infinite with none), never overstated.
    pub fn clearance(&self, p: &Point2) -> f64 {
        if let Some(f) = &self.field
            && let Some(i) = f.grid.world_to_cell(p).and_then(|c| f.grid.index(c))
        {
            return f64::from(f.values[i]);
        }
        self.exact_clearance(p)
    }

    fn exact_clearance(&self, p: &Point2) -> f64 {
        self.obstacles.iter().map(|o| o.distance(p)).fold(f64::INFINITY, f64::min)
    }

    /// The deepest keep-out `p` is inside, 0 or less when outside all.
    pub fn keepout_depth(&self, p: &Point2) -> f64 {
        self.keepouts.iter().map(|k| k.depth(p)).fold(f64::NEG_INFINITY, f64::max)
    }
}

/// An asymmetric Gaussian personal space: `1` at the person's centre, falling off with
/// sigma `front` ahead of them and `side` beside and behind, as in Kirby's social
/// navigation cost. `t` seconds ahead, on their predicted position.
pub fn personal_space(agent: &Agent, p: &Point2, t: f64, front: f64, side: f64) -> f64 {
    let d = p - agent.at(t);
    let (ahead, across, sigma_ahead) = match agent.facing() {
        Some(f) => {
            let ahead = d.dot(&f);
            let across = d.x * f.y - d.y * f.x;
            (ahead, across, if ahead > 0.0 { front } else { side })
        }
        None => (d.norm(), 0.0, front),
    };
    let e = 0.5 * ((ahead / sigma_ahead).powi(2) + (across / side).powi(2));
    // Beyond 3 sigma the cost is under 1 %: skip the exponential.
    if e > 4.5 { 0.0 } else { (-e).exp() }
}
