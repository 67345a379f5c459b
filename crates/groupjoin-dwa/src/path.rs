//! The global path the local planner follows, as Nav2 pairs a planner with its
//! controller: a Dijkstra navigation function from the goal over a grid (the
//! `pathfinding` crate), with obstacles inflated by the robot's radius, people and
//! keep-outs blocked, and personal space as extra cost. The critics read both the path
//! (PathDist, PathAlign) and the navigation distance (GoalDist), so the robot is not
//! trapped behind an obstacle between it and the goal.

use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Cell, Grid};
use pathfinding::prelude::dijkstra_all;

use crate::config::DwaConfig;
use crate::error::{DwaError, Result};
use crate::world::{LocalWorld, personal_space};

/// Margin of the path's grid around the start and the goal, m.
const MARGIN: f64 = 3.0;
/// Fixed-point scale of the integer edge costs (pathfinding needs `Ord` costs).
const COST_SCALE: f64 = 1000.0;
/// Around the start and the goal the grid is never blocked by people or keep-outs: the
/// robot may start beside someone, and a joining pose lies close to the group.
const FREE_AROUND: f64 = 0.3;

/// A path to the goal and the navigation distance around it.
#[derive(Debug, Clone)]
pub struct GlobalPath {
    goal: Point2,
    grid: Option<Grid>,
    distance: Vec<f32>,
    points: Vec<Point2>,
}

impl GlobalPath {
    /// The straight segment from `start` to `goal`, with Euclidean navigation distance:
    /// what the planner follows before (or without) a grid search.
    pub fn straight(start: Point2, goal: Point2) -> Self {
        let n = ((goal - start).norm() / 0.1).ceil().max(1.0) as usize;
        let points = (0..=n).map(|i| start + (goal - start) * (i as f64 / n as f64)).collect();
        Self { goal, grid: None, distance: Vec::new(), points }
    }

    /// Plans from `start` to `goal` through `world`.
    ///
    /// # Errors
    /// [`DwaError::Input`] for a non-finite start or goal.
    pub fn plan(world: &LocalWorld, start: Point2, goal: Point2, config: &DwaConfig) -> Result<Self> {
        for (field, v) in [("start.x", start.x), ("start.y", start.y), ("goal.x", goal.x), ("goal.y", goal.y)] {
            if !v.is_finite() {
                return Err(DwaError::Input { field: field.to_owned(), value: v });
            }
        }
        let grid = path_grid(start, goal, config)?;
        let costs = cell_costs(&grid, world, start, goal, config);
        let Some(goal_cell) = grid.world_to_cell(&goal) else { return Ok(Self::straight(start, goal)) };
        let w = grid.width();
        let key = |c: Cell| c.iy * w + c.ix;
        let parents = dijkstra_all(&key(goal_cell), |&i| neighbours(&grid, &costs, i));
        let mut distance = vec![f32::INFINITY; grid.len()];
        distance[key(goal_cell)] = 0.0;
        for (&i, &(_, c)) in &parents {
            distance[i] = (c as f64 / COST_SCALE * grid.resolution()) as f32;
        }
        let mut points = Vec::new();
        if let Some(mut i) = grid.world_to_cell(&start).map(key).filter(|i| parents.contains_key(i)) {
            points.push(start);
            while let Some(&(parent, _)) = parents.get(&i) {
                points.push(grid.cell_center(Cell::new(parent % w, parent / w)));
                i = parent;
            }
            points.push(goal);
        } else {
            // The goal cannot be reached on the grid: aim straight and let the local
            // critics keep the robot safe.
            return Ok(Self::straight(start, goal));
        }
        Ok(Self { goal, grid: Some(grid), distance, points })
    }

    /// The waypoints from the start to the goal.
    pub fn points(&self) -> &[Point2] {
        &self.points
    }

    /// The goal.
    pub fn goal(&self) -> Point2 {
        self.goal
    }

    /// True when the grid search reached the start (not a straight fallback).
    pub fn is_searched(&self) -> bool {
        self.grid.is_some()
    }

    /// Navigation distance from `p` to the goal, m: through the grid where it was
    /// searched, Euclidean near the goal (where the grid is coarser than the tolerance)
    /// and off the grid.
    pub fn distance_to_goal(&self, p: &Point2) -> f64 {
        let direct = (p - self.goal).norm();
        let Some(grid) = &self.grid else { return direct };
        if direct < 0.5 {
            return direct;
        }
        match grid.world_to_cell(p).and_then(|c| grid.index(c).map(|i| (c, i))) {
            Some((c, i)) if self.distance[i].is_finite() => {
                f64::from(self.distance[i]) + (p - grid.cell_center(c)).norm()
            }
            // Unreachable cells (inside an obstacle or a keep-out) cost more than any
            // reachable one nearby.
            Some(_) => direct + 10.0,
            None => direct,
        }
    }

    /// The index of the waypoint nearest to `p`, and its distance.
    pub fn nearest(&self, p: &Point2) -> (usize, f64) {
        self.points
            .iter()
            .enumerate()
            .map(|(i, q)| (i, (p - q).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, (p - self.goal).norm()))
    }

    /// The waypoint `ahead` metres along the path from waypoint `from` (the goal when
    /// the path is shorter).
    pub fn ahead(&self, from: usize, ahead: f64) -> Point2 {
        let mut left = ahead;
        for pair in self.points.get(from..).unwrap_or(&[]).windows(2) {
            let step = (pair[1] - pair[0]).norm();
            if step >= left {
                return pair[0] + (pair[1] - pair[0]) * (left / step.max(1e-12));
            }
            left -= step;
        }
        self.goal
    }
}

/// A grid over the start and the goal plus a margin, coarsened to the cell budget.
fn path_grid(start: Point2, goal: Point2, config: &DwaConfig) -> Result<Grid> {
    let lo = Point2::new(start.x.min(goal.x) - MARGIN, start.y.min(goal.y) - MARGIN);
    let hi = Point2::new(start.x.max(goal.x) + MARGIN, start.y.max(goal.y) + MARGIN);
    let area = (hi.x - lo.x) * (hi.y - lo.y);
    let budget = config.path_cell_budget as f64;
    let resolution = config.path_resolution.max((area / budget).sqrt());
    let w = ((hi.x - lo.x) / resolution).ceil() as usize;
    let h = ((hi.y - lo.y) / resolution).ceil() as usize;
    if w.saturating_mul(h) > 4 * config.path_cell_budget {
        return Err(DwaError::WorldTooLarge { cells: w.saturating_mul(h), budget: config.path_cell_budget });
    }
    Grid::try_new(lo, resolution, w, h).map_err(DwaError::Grid)
}

/// Per cell: `None` when blocked, else the cost multiplier of stepping into it.
fn cell_costs(grid: &Grid, world: &LocalWorld, start: Point2, goal: Point2, config: &DwaConfig) -> Vec<Option<f64>> {
    let r = config.robot_radius;
    let (front, side) = (config.personal_front, config.personal_side);
    let social = |p: &Point2| world.people.iter().map(|a| personal_space(a, p, 0.0, front, side)).sum::<f64>();
    let goal_social = if config.people_aware { social(&goal) } else { 0.0 };
    (0..grid.len())
        .map(|i| {
            let p = grid.cell_at(i).map(|c| grid.cell_center(c))?;
            let clearance = world.clearance(&p);
            if clearance < r {
                return None;
            }
            let near_ends = (p - start).norm() < FREE_AROUND || (p - goal).norm() < FREE_AROUND;
            if !near_ends {
                let blocked_by_person = world.people.iter().any(|a| (p - a.position).norm() < r + config.person_margin);
                let blocked_by_keepout = config.people_aware && world.keepout_depth(&p) > 0.0;
                if blocked_by_person || blocked_by_keepout {
                    return None;
                }
            }
            let clearance_cost = (1.0 - (clearance - r) / config.inflation).clamp(0.0, 1.0);
            let social_cost = if config.people_aware { (social(&p) - goal_social).max(0.0) } else { 0.0 };
            Some(1.0 + clearance_cost + 3.0 * social_cost)
        })
        .collect()
}

fn neighbours(grid: &Grid, costs: &[Option<f64>], i: usize) -> Vec<(usize, u64)> {
    let (w, h) = (grid.width() as isize, grid.height() as isize);
    let (x, y) = ((i % grid.width()) as isize, (i / grid.width()) as isize);
    let mut out = Vec::with_capacity(8);
    for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
        let (nx, ny) = (x + dx, y + dy);
        if nx < 0 || ny < 0 || nx >= w || ny >= h {
            continue;
        }
        let j = (ny * w + nx) as usize;
        if let Some(c) = costs[j] {
            let len = if dx != 0 && dy != 0 { std::f64::consts::SQRT_2 } else { 1.0 };
            out.push((j, (len * c * COST_SCALE).round() as u64));
        }
    }
    out
}
