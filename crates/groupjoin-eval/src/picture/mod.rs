//! Pictures of scenes for people to check by eye, as PNG or SVG (chosen by the file's
//! extension), at least 800 px on the long side, with a title, a legend and a metre
//! scale bar:
//! - [`join_picture`]: one answer of the pipeline (paper Sec. III-C, III-D): the whole
//!   scene, the instruction, the grounded group and the other candidates with their
//!   scores, the energy map in viridis with its colour bar and heading field, the
//!   numbered modes, the samples and the robot;
//! - [`validity_map`]: the rules of `metrics.md` over every ground cell, with the
//!   rule's own heading and the true joiner;
//! - [`trial_picture`]: a closed-loop trial, traces and goal updates.
//!
//! Drawing goes through `plotters` with a shipped DejaVu Sans font, so no system font
//! library is needed.

mod figure;

use std::path::Path;

use groupjoin_geometry::math::{Point2, Vector2, facing};
use groupjoin_geometry::{Landmark, MapFrame, Obstacle, Person, Pose2};
use groupjoin_scene::{RankedHypothesis, Scene};

use self::figure::{Colour, ColourBar, Figure, Stroke, Swatch, rgb, viridis};
use crate::error::Result;
use crate::grounding::same_set;

/// Members of the grounded group (Okabe-Ito blue).
const MEMBER: Colour = rgb(0, 114, 178);
/// Everyone else.
const OTHER: Colour = rgb(175, 175, 175);
/// Obstacles.
const OBSTACLE: Colour = rgb(75, 75, 75);
/// Landmark outlines and labels.
const LANDMARK: Colour = rgb(150, 85, 20);
/// Modes (Okabe-Ito vermillion).
const MODE: Colour = rgb(213, 94, 0);
/// The robot.
const ROBOT: Colour = rgb(30, 30, 30);
/// Outlines of the other candidates, in rank order (Okabe-Ito, blue left out).
const CANDIDATE: [Colour; 5] =
    [rgb(230, 159, 0), rgb(0, 158, 115), rgb(204, 121, 167), rgb(86, 180, 233), rgb(240, 228, 66)];
/// How many candidates besides the grounded group are outlined.
pub const OUTLINED_CANDIDATES: usize = CANDIDATE.len();

/// What a picture shows of a scene, in world metres: people on the ground plane (an RGB-D
/// scene's people once placed), obstacles, landmarks and the robot.
#[derive(Debug, Clone)]
pub struct SceneView {
    /// The people.
    pub people: Vec<Person>,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Labelled landmarks.
    pub landmarks: Vec<Landmark>,
    /// The robot's pose.
    pub robot: Pose2,
    /// The robot's footprint radius, metres.
    pub robot_radius: f64,
}

impl SceneView {
    /// A scene file's contents; people without a ground position (boxes not yet placed)
    /// and degenerate obstacles are left out.
    pub fn from_scene(scene: &Scene) -> Self {
        Self {
            people: scene.people.iter().filter_map(|p| Some(Person::new(p.id, p.position()?, p.yaw))).collect(),
            obstacles: scene.obstacles.iter().filter_map(|o| o.to_obstacle().ok()).collect(),
            landmarks: scene.landmarks.iter().map(|l| l.to_landmark()).collect(),
            robot: Pose2::new(scene.robot.x, scene.robot.y, scene.robot.yaw),
            robot_radius: scene.robot.radius,
        }
    }

    /// Every point the picture must hold.
    fn extent(&self) -> Vec<Point2> {
        let mut pts: Vec<Point2> = self.people.iter().map(|p| p.position).collect();
        pts.push(self.robot.position());
        pts.extend(self.landmarks.iter().flat_map(|l| l.outline.iter().copied()));
        for o in &self.obstacles {
            let (lo, hi) = o.aabb();
            pts.extend([lo, hi]);
        }
        pts
    }
}

/// An energy map as [`join_picture`] draws it: one value per cell of `frame`, a heading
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

/// One answer to draw with [`join_picture`].
#[derive(Debug, Clone, Copy, Default)]
pub struct JoinDrawing<'a> {
    /// The instruction, the picture's title.
    pub instruction: &'a str,
    /// The grounded group.
    pub group: &'a [u32],
    /// Its topology's name, if known.
    pub topology: Option<&'a str>,
    /// Every candidate with its score, best first; the best
    /// [`OUTLINED_CANDIDATES`] other than `group` are outlined.
    pub candidates: &'a [RankedHypothesis],
    /// The energy map, if any.
    pub map: Option<EnergyLayer<'a>>,
    /// The modes, lowest energy first, with their energies; drawn numbered from 1.
    pub modes: &'a [(Pose2, f64)],
    /// Sampled poses.
    pub samples: &'a [Pose2],
}

/// Draws one answer of the pipeline over the whole scene (see the module docs) into
/// `path`: SVG when it ends in `.svg`, PNG otherwise.
pub fn join_picture(view: &SceneView, drawing: &JoinDrawing<'_>, path: &Path) -> Result<()> {
    let mut pts = view.extent();
    if let Some(map) = &drawing.map {
        pts.extend(map.frame.corners());
    }
    let mut fig = Figure::around(&pts, 1.0);
    fig.title(format!("\u{201c}{}\u{201d}", drawing.instruction), subtitle(drawing));
    if let Some(map) = &drawing.map {
        draw_energy(&mut fig, map);
    }
    draw_obstacles(&mut fig, view);
    draw_candidates(&mut fig, view, drawing);
    draw_people(&mut fig, view, drawing.group);
    draw_robot(&mut fig, view);
    for p in drawing.samples {
        fig.circle(p.position(), 0.05, 2.5, Some(rgb(0, 0, 0)), None);
        fig.path(vec![p.position(), p.position() + p.heading() * 0.18], Stroke(rgb(0, 0, 0), 1));
    }
    if !drawing.samples.is_empty() {
        fig.legend(Swatch::Disc(rgb(0, 0, 0), rgb(0, 0, 0)), format!("sampled pose ({})", drawing.samples.len()));
    }
    for (k, (pose, energy)) in drawing.modes.iter().enumerate() {
        draw_mode(&mut fig, pose, k + 1);
        fig.legend(Swatch::Disc(MODE, rgb(255, 255, 255)), format!("mode {}: energy {energy:+.3}", k + 1));
    }
    fig.save(path)
}

fn subtitle(drawing: &JoinDrawing<'_>) -> String {
    let score = drawing
        .candidates
        .iter()
        .find(|c| same_set(&c.members, drawing.group))
        .map(|c| format!(", score {:+.3}", c.score))
        .unwrap_or_default();
    let article = |t: &str| if t.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" };
    let topology = drawing.topology.map(|t| format!(", {} {t}", article(t))).unwrap_or_default();
    format!("grounded group {:?}{topology}{score}; {} candidates", drawing.group, drawing.candidates.len())
}

/// The energy over the free cells in viridis, occupied cells hatched grey, and the
/// heading field as white arrows every few cells.
fn draw_energy(fig: &mut Figure, map: &EnergyLayer<'_>) {
    let frame = map.frame;
    let n = frame.size;
    let free: Vec<bool> = (0..n * n).map(|i| (map.free)(i)).collect();
    let (lo, hi) = (0..n * n)
        .filter(|&i| free[i])
        .map(|i| f64::from(map.energy[i]))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), e| (a.min(e), b.max(e)));
    let (lo, hi) = if lo.is_finite() { (lo, hi.max(lo + 1e-6)) } else { (0.0, 1.0) };
    for iy in 0..n {
        for ix in 0..n {
            let i = iy * n + ix;
            let colour =
                if free[i] { viridis((f64::from(map.energy[i]) - lo) / (hi - lo)) } else { rgb(222, 222, 222) };
            let (x, y) = (ix as f64, iy as f64);
            let cell =
                [(x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)].map(|(a, b)| frame.continuous_to_world(a, b));
            fig.polygon(cell.to_vec(), Some(colour), None);
        }
    }
    let step = (n / 14).max(1);
    let len = frame.cell_metres() * step as f64 * 0.42;
    for iy in (step / 2..n).step_by(step) {
        for ix in (step / 2..n).step_by(step) {
            let i = iy * n + ix;
            if free[i] {
                let c = frame.cell_center(ix, iy);
                let d = facing((map.heading)(i)) * len;
                fig.arrow(c - d, c + d, Stroke(rgb(255, 255, 255), 1));
            }
        }
    }
    fig.polygon(frame.corners().to_vec(), None, Some(Stroke(rgb(90, 90, 90), 1)));
    fig.legend(Swatch::Square(viridis(0.1)), "energy map (dark = preferred)");
    fig.legend(Swatch::Square(rgb(222, 222, 222)), "not free (obstacle, people)");
    fig.legend(Swatch::Line(rgb(160, 160, 160)), "heading field (white arrows)");
    fig.colour_bar(ColourBar { lo, hi, label: "energy (low = preferred)".to_owned(), colour_of: viridis });
}

/// The best candidates other than the grounded group, each as a rounded hull around its
/// members (nested by rank so they stay apart), with its rank and score.
fn draw_candidates(fig: &mut Figure, view: &SceneView, drawing: &JoinDrawing<'_>) {
    let at = |id: &u32| view.people.iter().find(|p| p.id == *id).map(|p| p.position);
    if let Some(hull) = rounded_hull(&drawing.group.iter().filter_map(at).collect::<Vec<_>>(), 0.42) {
        fig.polygon(hull, Some(Colour { 3: 0.12, ..MEMBER }), Some(Stroke(MEMBER, 3)));
    }
    let others = drawing.candidates.iter().enumerate().filter(|(_, c)| !same_set(&c.members, drawing.group));
    for (k, (rank, c)) in others.take(OUTLINED_CANDIDATES).enumerate() {
        let pts: Vec<Point2> = c.members.iter().filter_map(at).collect();
        let Some(hull) = rounded_hull(&pts, 0.55 + 0.12 * k as f64) else { continue };
        let colour = CANDIDATE[k];
        let top = hull.iter().copied().fold(hull[0], |a, p| if p.y > a.y { p } else { a });
        fig.polygon(hull, None, Some(Stroke(colour, 2)));
        fig.label(top + Vector2::new(0.0, 0.1), format!("#{} {:+.2}", rank + 1, c.score), 12.0, darker(colour));
        fig.legend(
            Swatch::Ring(colour),
            format!("candidate #{} {} {:+.3}", rank + 1, short_members(&c.members), c.score),
        );
    }
}

fn short_members(m: &[u32]) -> String {
    if m.len() <= 6 { format!("{m:?}") } else { format!("[{}, {}, .. {} people]", m[0], m[1], m.len()) }
}

fn darker(c: Colour) -> Colour {
    let f = |v: u8| (f64::from(v) * 0.7) as u8;
    rgb(f(c.0), f(c.1), f(c.2))
}

/// The convex hull of discs of radius `r` around `points`, or `None` without points.
fn rounded_hull(points: &[Point2], r: f64) -> Option<Vec<Point2>> {
    if points.is_empty() {
        return None;
    }
    let ring: Vec<parry2d::math::Vector2> = points
        .iter()
        .flat_map(|p| {
            (0..24).map(move |k| {
                let a = k as f64 * std::f64::consts::TAU / 24.0;
                parry2d::math::Vector2::new((p.x + r * a.cos()) as f32, (p.y + r * a.sin()) as f32)
            })
        })
        .collect();
    let hull = parry2d::transformation::convex_hull(&ring);
    Some(hull.into_iter().map(|v| Point2::new(f64::from(v.x), f64::from(v.y))).collect())
}

fn draw_obstacles(fig: &mut Figure, view: &SceneView) {
    for o in &view.obstacles {
        if let Some(v) = o.vertices() {
            fig.polygon(v.to_vec(), Some(OBSTACLE), None);
        } else if let Some((c, r)) = o.as_circle() {
            fig.circle(c, r, 1.0, Some(OBSTACLE), None);
        }
    }
    if !view.obstacles.is_empty() {
        fig.legend(Swatch::Square(OBSTACLE), "obstacle");
    }
    for l in &view.landmarks {
        let centre = groupjoin_social::group::centroid(&l.outline);
        if l.outline.len() >= 3 {
            fig.polygon(l.outline.clone(), Some(Colour { 3: 0.15, ..LANDMARK }), Some(Stroke(LANDMARK, 2)));
        } else {
            fig.circle(centre, 0.1, 4.0, Some(LANDMARK), None);
        }
        fig.label(centre, l.label.clone(), 13.0, darker(LANDMARK));
    }
    if !view.landmarks.is_empty() {
        fig.legend(Swatch::Ring(LANDMARK), "landmark");
    }
}

/// People as discs with a heading tick and their id; members blue, others grey.
fn draw_people(fig: &mut Figure, view: &SceneView, members: &[u32]) {
    for p in &view.people {
        let member = members.contains(&p.id);
        let (fill, edge) = if member { (MEMBER, rgb(0, 50, 90)) } else { (OTHER, rgb(90, 90, 90)) };
        fig.circle(p.position, 0.2, 4.0, Some(fill), Some(Stroke(edge, 2)));
        if let Some(yaw) = p.yaw {
            fig.path(vec![p.position, p.position + facing(yaw) * 0.42], Stroke(edge, 3));
        }
        if fig.px_per_m() > 25.0 {
            fig.text(p.position + Vector2::new(0.2, -0.2), p.id.to_string(), 11.0, rgb(40, 40, 40), false);
        }
    }
    if !members.is_empty() {
        fig.legend(Swatch::Disc(MEMBER, rgb(0, 50, 90)), format!("grounded group ({} people)", members.len()));
    }
    fig.legend(Swatch::Disc(OTHER, rgb(90, 90, 90)), "person (tick: facing, number: id)");
}

fn draw_robot(fig: &mut Figure, view: &SceneView) {
    let r = view.robot;
    fig.circle(r.position(), view.robot_radius, 5.0, Some(Colour { 3: 0.25, ..ROBOT }), Some(Stroke(ROBOT, 2)));
    fig.arrow(r.position(), r.position() + r.heading() * (view.robot_radius + 0.35), Stroke(ROBOT, 3));
    fig.text(r.position() + Vector2::new(view.robot_radius, -view.robot_radius), "robot", 13.0, ROBOT, false);
    fig.legend(Swatch::Disc(Colour { 3: 0.25, ..ROBOT }, ROBOT), "robot (footprint, heading)");
}

/// A numbered mode: a disc with its number and a heading arrow.
fn draw_mode(fig: &mut Figure, pose: &Pose2, number: usize) {
    let c = pose.position();
    fig.arrow(c, c + pose.heading() * 0.55, Stroke(MODE, 3));
    fig.circle(c, 0.14, 9.0, Some(MODE), Some(Stroke(rgb(255, 255, 255), 2)));
    fig.text(c, number.to_string(), 13.0, rgb(255, 255, 255), true);
}

/// Draws the validity map of a scene with truth: green where a pose with the rule's
/// heading is valid, light red elsewhere; then the scene, the focal point (red), the
/// true joiner (magenta) if the truth has one, and `poses` (numbered) if any.
pub fn validity_map(scene: &Scene, poses: &[Pose2], path: &Path) -> Result<()> {
    let judge = scene.judge()?;
    let truth = scene.truth.as_ref().expect("the judge checked the truth");
    let view = SceneView::from_scene(scene);
    let mut fig = Figure::around(&view.extent(), 1.5);
    fig.title(
        format!("{}: \u{201c}{}\u{201d}", scene.name, scene.instruction),
        format!(
            "validity map of a {} of {} (metrics.md rules, rule heading per cell)",
            truth.topology.as_str(),
            truth.group.len()
        ),
    );
    let step = 0.1;
    let (lo, hi) = fig.window();
    let (nx, ny) = (((hi.x - lo.x) / step).ceil() as usize, ((hi.y - lo.y) / step).ceil() as usize);
    for iy in 0..ny {
        for ix in 0..nx {
            let (x, y) = (lo.x + ix as f64 * step, lo.y + iy as f64 * step);
            let p = Point2::new(x + step / 2.0, y + step / 2.0);
            let ok = judge.judge(&Pose2::new(p.x, p.y, judge.target_heading(&p))).pose();
            let colour = if ok { rgb(120, 205, 120) } else { rgb(250, 232, 232) };
            fig.polygon(
                vec![
                    Point2::new(x, y),
                    Point2::new(x + step, y),
                    Point2::new(x + step, y + step),
                    Point2::new(x, y + step),
                ],
                Some(colour),
                None,
            );
        }
    }
    fig.legend(Swatch::Square(rgb(120, 205, 120)), "valid joining position");
    fig.legend(Swatch::Square(rgb(250, 232, 232)), "invalid by the rules");
    draw_obstacles(&mut fig, &view);
    draw_people(&mut fig, &view, &truth.group);
    draw_robot(&mut fig, &view);
    if let Some(f) = truth.focal {
        fig.circle(Point2::new(f.x, f.y), 0.12, 4.0, Some(rgb(220, 30, 30)), None);
        fig.legend(Swatch::Disc(rgb(220, 30, 30), rgb(220, 30, 30)), "focal point");
    }
    if let Some(j) = truth.joiner {
        let pose = Pose2::new(j.x, j.y, j.yaw);
        fig.arrow(pose.position(), pose.position() + pose.heading() * 0.5, Stroke(rgb(200, 0, 200), 3));
        fig.circle(pose.position(), 0.15, 6.0, Some(rgb(200, 0, 200)), None);
        fig.legend(Swatch::Disc(rgb(200, 0, 200), rgb(200, 0, 200)), "true joiner");
    }
    for (k, p) in poses.iter().enumerate() {
        draw_mode(&mut fig, p, k + 1);
    }
    if !poses.is_empty() {
        fig.legend(Swatch::Disc(MODE, rgb(255, 255, 255)), "predicted pose (numbered)");
    }
    fig.save(path)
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
    let mut view = SceneView::from_scene(&end);
    view.robot = Pose2::new(trajectory.final_pose.x, trajectory.final_pose.y, trajectory.final_pose.yaw);
    let mut pts = view.extent();
    pts.extend(trajectory.states.iter().map(|s| Point2::new(s.x, s.y)));
    pts.extend(people.iter().flatten().copied());
    let mut fig = Figure::around(&pts, 1.0);
    let outcome = if trajectory.stopped { "stopped at its goal" } else { "did not stop at a goal" };
    fig.title(
        format!("{}: \u{201c}{}\u{201d}", scene.name, scene.instruction),
        format!(
            "closed-loop trial: {outcome} after {:.1} s, {} goal updates",
            trajectory.time_s,
            trajectory.goal_updates.len()
        ),
    );
    let members = end.truth.as_ref().map(|t| t.group.clone()).unwrap_or_default();
    let traces = people.first().map_or(0, Vec::len);
    for i in 0..traces {
        let trace: Vec<Point2> = people.iter().filter_map(|v| v.get(i).copied()).collect();
        fig.path(trace, Stroke(rgb(150, 190, 240), 2));
    }
    fig.legend(Swatch::Line(rgb(150, 190, 240)), "people's traces");
    draw_obstacles(&mut fig, &view);
    draw_people(&mut fig, &view, &members);
    let r = scene.robot.radius + crate::navigation::PERSONAL_MARGIN;
    fig.legend(Swatch::Line(rgb(0, 0, 0)), "robot's path");
    for (k, pair) in trajectory.states.windows(2).enumerate() {
        let (a, b) = (Point2::new(pair[0].x, pair[0].y), Point2::new(pair[1].x, pair[1].y));
        let close = people.get(k).is_some_and(|v| v.iter().any(|q| (q - a).norm() < r));
        fig.path(vec![a, b], Stroke(if close { rgb(220, 30, 30) } else { rgb(0, 0, 0) }, 3));
        if close {
            fig.legend(Swatch::Line(rgb(220, 30, 30)), "someone inside the personal margin");
        }
    }
    let n = trajectory.goal_updates.len();
    for (i, g) in trajectory.goal_updates.iter().enumerate() {
        let colour = if i + 1 == n { rgb(30, 170, 60) } else { rgb(240, 150, 20) };
        let pose = Pose2::new(g.x, g.y, g.yaw);
        fig.arrow(pose.position(), pose.position() + pose.heading() * 0.4, Stroke(colour, 2));
        fig.circle(pose.position(), 0.1, 5.0, Some(colour), None);
    }
    if n > 1 {
        fig.legend(Swatch::Disc(rgb(240, 150, 20), rgb(240, 150, 20)), "goal, later replaced");
    }
    if n > 0 {
        fig.legend(Swatch::Disc(rgb(30, 170, 60), rgb(30, 170, 60)), "final goal");
    }
    draw_robot(&mut fig, &view);
    fig.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use groupjoin_geometry::Landmark;

    fn view() -> SceneView {
        let people = (0..4).map(|i| Person::new(i, Point2::new(4.0 - 0.8 * f64::from(i), 0.0), Some(0.0))).collect();
        SceneView {
            people,
            obstacles: vec![Obstacle::circle(Point2::new(1.0, 2.0), 0.3).unwrap()],
            landmarks: vec![Landmark::new(
                "coffee stall",
                vec![Point2::new(4.8, -0.4), Point2::new(5.4, -0.4), Point2::new(5.4, 0.4)],
            )],
            robot: Pose2::new(0.0, -3.0, 0.5),
            robot_radius: 0.3,
        }
    }

    fn drawing<'a>(candidates: &'a [RankedHypothesis], modes: &'a [(Pose2, f64)]) -> JoinDrawing<'a> {
        JoinDrawing {
            instruction: "Join the queue at the coffee stall.",
            group: &[0, 1, 2, 3],
            topology: Some("queue"),
            candidates,
            map: None,
            modes,
            samples: &[],
        }
    }

    #[test]
    fn a_join_picture_is_large_and_says_what_it_shows() {
        let dir = tempfile::tempdir().unwrap();
        let candidates = vec![
            RankedHypothesis { members: vec![0, 1, 2, 3], score: 0.5 },
            RankedHypothesis { members: vec![0, 1], score: -0.25 },
        ];
        let modes = [(Pose2::new(1.0, 0.0, 0.0), -1.0), (Pose2::new(1.0, 1.0, 0.0), -0.5)];
        let png = dir.path().join("a.png");
        join_picture(&view(), &drawing(&candidates, &modes), &png).unwrap();
        let image = image::open(&png).unwrap();
        assert!(image.width().max(image.height()) >= 800, "{} x {}", image.width(), image.height());
        let svg = dir.path().join("a.svg");
        join_picture(&view(), &drawing(&candidates, &modes), &svg).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        for needle in [
            "Join the queue at the coffee stall.",
            "a queue",
            "candidate #2 [0, 1] -0.250",
            "mode 2: energy -0.500",
            "coffee stall",
            "1 m",
        ] {
            assert!(text.contains(needle), "the SVG lacks {needle:?}");
        }
    }

    #[test]
    fn a_picture_that_cannot_be_written_names_the_file() {
        let file = Path::new("/nonexistent-dir/a.png");
        let err = join_picture(&view(), &drawing(&[], &[]), file).unwrap_err();
        assert!(err.to_string().contains("/nonexistent-dir/a.png"), "{err}");
    }
}
