//! Pictures of scenes for people to check by eye: the validity map of a scene (every
//! ground cell coloured by the rules of `metrics.md`, with the rule's own heading), its
//! people, obstacles, landmarks and optional poses.

use std::path::Path;

use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Grid, MapFrame, Obstacle, Pose2};
use groupjoin_scene::Scene;
use image::{Rgb, RgbImage};

use crate::error::{EvalError, Result};

/// Pixels per metre of the pictures.
const PX_PER_M: f64 = 40.0;

/// A top-down canvas over a metric window.
#[derive(Debug)]
pub struct Canvas {
    grid: Grid,
    image: RgbImage,
}

impl Canvas {
    /// A canvas covering `[lo, hi]` (world metres), white.
    pub fn new(lo: Point2, hi: Point2) -> Self {
        let w = (((hi.x - lo.x) * PX_PER_M).ceil() as usize).max(1);
        let h = (((hi.y - lo.y) * PX_PER_M).ceil() as usize).max(1);
        let grid = Grid::try_new(lo, 1.0 / PX_PER_M, w, h).expect("finite window");
        Self { grid, image: RgbImage::from_pixel(w as u32, h as u32, Rgb([255, 255, 255])) }
    }

    /// The window of a scene: its people, landmarks and robot, plus a margin.
    pub fn around_scene(scene: &Scene, margin: f64) -> Self {
        let mut pts: Vec<Point2> = scene.people.iter().filter_map(|p| p.position()).collect();
        pts.push(Point2::new(scene.robot.x, scene.robot.y));
        pts.extend(scene.landmarks.iter().flat_map(|l| l.vertices()));
        Self::around(&pts, margin)
    }

    /// The smallest window holding `points`, widened by `margin` on every side.
    fn around(points: &[Point2], margin: f64) -> Self {
        let lo = points
            .iter()
            .fold(Point2::new(f64::INFINITY, f64::INFINITY), |a, p| Point2::new(a.x.min(p.x), a.y.min(p.y)));
        let hi = points
            .iter()
            .fold(Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY), |a, p| Point2::new(a.x.max(p.x), a.y.max(p.y)));
        Self::new(Point2::new(lo.x - margin, lo.y - margin), Point2::new(hi.x + margin, hi.y + margin))
    }

    /// The metric grid behind the pixels (row 0 at the bottom of the world window).
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Sets the pixel over world point `p`, if inside.
    pub fn put(&mut self, p: &Point2, c: [u8; 3]) {
        if let Some(cell) = self.grid.world_to_cell(p) {
            // Image rows grow downwards, world y upwards.
            let row = self.grid.height() - 1 - cell.iy;
            self.image.put_pixel(cell.ix as u32, row as u32, Rgb(c));
        }
    }

    /// Fills every pixel whose centre satisfies `inside` with `c`.
    pub fn fill(&mut self, mut color_of: impl FnMut(&Point2) -> Option<[u8; 3]>) {
        for i in 0..self.grid.len() {
            let cell = self.grid.cell_at(i).expect("in range");
            let p = self.grid.cell_center(cell);
            if let Some(c) = color_of(&p) {
                self.put(&p, c);
            }
        }
    }

    /// A filled disk.
    pub fn disk(&mut self, c: &Point2, r: f64, color: [u8; 3]) {
        let n = (r * PX_PER_M).ceil() as i64;
        for dy in -n..=n {
            for dx in -n..=n {
                let p = Point2::new(c.x + dx as f64 / PX_PER_M, c.y + dy as f64 / PX_PER_M);
                if (p - c).norm() <= r {
                    self.put(&p, color);
                }
            }
        }
    }

    /// A line segment, `width` metres thick.
    pub fn line(&mut self, a: &Point2, b: &Point2, width: f64, color: [u8; 3]) {
        let steps = (((b - a).norm() * PX_PER_M * 2.0).ceil() as usize).max(1);
        for i in 0..=steps {
            let p = a + (b - a) * (i as f64 / steps as f64);
            self.disk(&p, width / 2.0, color);
        }
    }

    /// A pose: a disk with a heading tick.
    pub fn pose(&mut self, p: &Pose2, r: f64, color: [u8; 3]) {
        let c = p.position();
        self.disk(&c, r, color);
        self.line(&c, &(c + p.heading() * (r * 2.2)), 0.05, color);
    }

    /// The scene's obstacles, landmark outlines, people (members of `members` blue, others
    /// grey) and robot.
    pub fn scene(&mut self, scene: &Scene, members: &[u32]) {
        let obstacles: Vec<Obstacle> = scene.obstacles.iter().filter_map(|o| o.to_obstacle().ok()).collect();
        self.fill(|p| obstacles.iter().any(|o| o.contains(p)).then_some([90, 90, 90]));
        for l in &scene.landmarks {
            let v = l.vertices();
            for i in 0..v.len() {
                self.line(&v[i], &v[(i + 1) % v.len()], 0.04, [200, 120, 30]);
            }
        }
        for p in &scene.people {
            let Some(pos) = p.position() else { continue };
            let color = if members.contains(&p.id) { [30, 80, 220] } else { [140, 140, 140] };
            match p.yaw {
                Some(yaw) => self.pose(&Pose2::new(pos.x, pos.y, yaw), 0.18, color),
                None => self.disk(&pos, 0.18, color),
            }
        }
        let r = scene.robot;
        self.pose(&Pose2::new(r.x, r.y, r.yaw), r.radius, [20, 20, 20]);
    }

    /// Writes the PNG.
    pub fn save(&self, path: &Path) -> Result<()> {
        self.image.save(path).map_err(|source| EvalError::Picture { file: path.to_owned(), source: Box::new(source) })
    }
}

/// Draws the validity map of a scene with truth: green where a pose with the rule's
/// heading is valid, light red elsewhere; then the scene, the joiner (magenta) if the
/// truth has one, and `poses` (black) if any.
pub fn validity_map(scene: &Scene, poses: &[Pose2], path: &Path) -> Result<()> {
    let judge = scene.judge()?;
    let truth = scene.truth.as_ref().expect("the judge checked the truth");
    let mut canvas = Canvas::around_scene(scene, 1.5);
    canvas.fill(|p| {
        let ok = judge.judge(&Pose2::new(p.x, p.y, judge.target_heading(p))).pose();
        Some(if ok { [120, 210, 120] } else { [250, 228, 228] })
    });
    canvas.scene(scene, &truth.group);
    if let Some(f) = truth.focal {
        canvas.disk(&Point2::new(f.x, f.y), 0.12, [220, 30, 30]);
    }
    if let Some(j) = truth.joiner {
        canvas.pose(&Pose2::new(j.x, j.y, j.yaw), 0.15, [200, 0, 200]);
    }
    for p in poses {
        canvas.pose(p, 0.12, [0, 0, 0]);
    }
    canvas.save(path)
}

/// An energy map as [`energy_map`] draws it: one value per cell of `frame`, a heading
/// per cell and which cells are free. The goal decoder's `EnergyMap` gives all three;
/// this crate does not depend on it.
#[derive(Clone, Copy)]
pub struct EnergyLayer<'a> {
    /// Where the cells lie.
    pub frame: MapFrame,
    /// Energy per cell, row-major.
    pub energy: &'a [f32],
    /// The heading of cell `i`, radians.
    pub heading: &'a dyn Fn(usize) -> f64,
    /// Whether cell `i` is free.
    pub free: &'a dyn Fn(usize) -> bool,
}

impl std::fmt::Debug for EnergyLayer<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnergyLayer").field("frame", &self.frame).field("cells", &self.energy.len()).finish()
    }
}

/// Draws a predicted energy map: energy as grey levels (dark = low) over the map's free
/// cells, the heading field as ticks every few cells, then the scene (members blue,
/// bystanders grey, obstacles dark, landmarks orange) and `poses` (red, the first one
/// larger).
pub fn energy_map(scene: &Scene, members: &[u32], map: &EnergyLayer<'_>, poses: &[Pose2], path: &Path) -> Result<()> {
    let frame = map.frame;
    let corners =
        [(0.0, 0.0), (frame.size as f64, 0.0), (0.0, frame.size as f64), (frame.size as f64, frame.size as f64)]
            .map(|(x, y)| frame.continuous_to_world(x, y));
    let mut canvas = Canvas::around(&corners, 0.0);
    let energies = map.energy;
    let (emin, emax) = (0..energies.len())
        .filter(|&i| (map.free)(i))
        .map(|i| energies[i])
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), e| (a.min(e), b.max(e)));
    let span = (emax - emin).max(1e-6);
    canvas.fill(|p| {
        let (ix, iy) = frame.world_to_cell(p)?;
        let i = iy * frame.size + ix;
        if !(map.free)(i) {
            return Some([235, 205, 205]);
        }
        let t = ((energies[i] - emin) / span).clamp(0.0, 1.0);
        let g = (40.0 + 215.0 * t) as u8;
        Some([g, g, (f32::from(g) * 0.9 + 25.0) as u8])
    });
    let step = (frame.size / 16).max(1);
    for iy in (step / 2..frame.size).step_by(step) {
        for ix in (step / 2..frame.size).step_by(step) {
            let i = iy * frame.size + ix;
            if (map.free)(i) {
                let c = frame.cell_center(ix, iy);
                let tip =
                    c + groupjoin_geometry::math::facing((map.heading)(i)) * (frame.cell_metres() * step as f64 * 0.45);
                canvas.line(&c, &tip, 0.02, [0, 150, 140]);
            }
        }
    }
    canvas.scene(scene, members);
    for (k, p) in poses.iter().enumerate() {
        canvas.pose(p, if k == 0 { 0.16 } else { 0.09 }, [220, 30, 30]);
    }
    canvas.save(path)
}

/// Draws a closed-loop trial: the scene as it ends (members of the final truth blue),
/// everyone's trace (moving people as light-blue lines), the robot's path (black, red
/// where someone was inside its personal margin), every adopted goal (orange, the last
/// one green) and the robot at its final pose. `people[k]` are everyone's positions at
/// state `k`, as [`crate::navigation::score_trial`] reads them.
pub fn trial_picture(
    scene: &Scene,
    trajectory: &groupjoin_scene::Trajectory,
    people: &[Vec<Point2>],
    path: &Path,
) -> Result<()> {
    let end = scene.at_time(trajectory.time_s, true);
    let mut pts: Vec<Point2> = trajectory.states.iter().map(|s| Point2::new(s.x, s.y)).collect();
    pts.extend(people.iter().flatten().copied());
    pts.extend(end.people.iter().filter_map(|p| p.position()));
    pts.extend(scene.landmarks.iter().flat_map(|l| l.vertices()));
    let mut canvas = Canvas::around(&pts, 1.0);
    let members = end.truth.as_ref().map(|t| t.group.clone()).unwrap_or_default();
    let mut robot_at_end = end.clone();
    robot_at_end.robot.x = trajectory.final_pose.x;
    robot_at_end.robot.y = trajectory.final_pose.y;
    robot_at_end.robot.yaw = trajectory.final_pose.yaw;
    for pair in people.windows(2) {
        for (a, b) in pair[0].iter().zip(&pair[1]) {
            canvas.line(a, b, 0.03, [150, 190, 240]);
        }
    }
    canvas.scene(&robot_at_end, &members);
    let r = scene.robot.radius + crate::navigation::PERSONAL_MARGIN;
    for (k, pair) in trajectory.states.windows(2).enumerate() {
        let (a, b) = (Point2::new(pair[0].x, pair[0].y), Point2::new(pair[1].x, pair[1].y));
        let close = people.get(k).is_some_and(|v| v.iter().any(|q| (q - a).norm() < r));
        canvas.line(&a, &b, 0.04, if close { [220, 30, 30] } else { [0, 0, 0] });
    }
    let n = trajectory.goal_updates.len();
    for (i, g) in trajectory.goal_updates.iter().enumerate() {
        let color = if i + 1 == n { [30, 170, 60] } else { [240, 150, 20] };
        canvas.pose(&Pose2::new(g.x, g.y, g.yaw), 0.12, color);
    }
    canvas.save(path)
}
