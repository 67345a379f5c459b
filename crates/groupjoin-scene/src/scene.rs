//! The `groupjoin.scene/1` document: what the robot observes, the instruction, and
//! optionally the truth used for evaluation (`scene-format.md`).

use std::collections::HashMap;

use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Camera, Intrinsics, Mount, Obstacle, PersonId, Pose2};
use serde::{Deserialize, Serialize};

use crate::error::FieldError;
pub use groupjoin_social::Topology;

/// The schema string of a scene file.
pub const SCENE_SCHEMA: &str = "groupjoin.scene/1";

/// A scene: the observation, the instruction and optional truth. Unknown fields are
/// ignored when reading, as the format requires.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Always [`SCENE_SCHEMA`].
    pub schema: String,
    /// The scene's name; the loader fills in the file stem when it is absent.
    #[serde(default)]
    pub name: String,
    /// Free-form natural language naming the target group.
    pub instruction: String,
    /// The robot at observation time.
    pub robot: RobotSpec,
    /// The detected people.
    pub people: Vec<PersonSpec>,
    /// Static occupancy in the world frame.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleSpec>,
    /// Labelled regions the instruction may refer to.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub landmarks: Vec<LandmarkSpec>,
    /// The RGB-D camera, for RGB-D scenes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraSpec>,
    /// RGB image path, relative to the scene file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rgb: Option<String>,
    /// 16-bit depth PNG path, relative to the scene file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<String>,
    /// Metres per depth unit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_scale: Option<f64>,
    /// Ground truth for evaluation; never read by the pipeline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<Truth>,
    /// The truth at the end of a trial where the group changes while the robot
    /// approaches (someone joins the end of the queue); without it `truth` holds
    /// throughout.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth_final: Option<Truth>,
}

/// The robot's pose and footprint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotSpec {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians.
    pub yaw: f64,
    /// Radius of the disc the robot's footprint is modelled as (default: `0.3` m): a
    /// joining pose keeps it clear of obstacles, the closed-loop metrics count a
    /// collision when a person's centre comes within it plus 0.1 m.
    #[serde(default = "default_radius")]
    pub radius: f64,
}

fn default_radius() -> f64 {
    0.3
}

impl RobotSpec {
    /// The pose, yaw normalised.
    pub fn pose(&self) -> Pose2 {
        Pose2::new(self.x, self.y, self.yaw)
    }
}

/// A detected person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PersonSpec {
    /// Unique id within the scene.
    pub id: PersonId,
    /// Ground-plane x, when a tracker gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    /// Ground-plane y.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
    /// Body facing; `None` = unknown.
    #[serde(default)]
    pub yaw: Option<f64>,
    /// `[u0, v0, u1, v1]` in the RGB image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bbox: Option<[f64; 4]>,
    /// Timed waypoints the person follows ("Moving people" in `scene-format.md`):
    /// linearly interpolated, the last one held afterwards; before the first one the
    /// person stands at `x`, `y`, `yaw`. Readers that do not simulate time ignore it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub path: Vec<Waypoint>,
}

/// One timed waypoint of a moving person.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    /// Time since the start of the trial, s.
    pub t: f64,
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Facing, radians.
    pub yaw: f64,
}

impl PersonSpec {
    /// The tracked position, when both coordinates are given.
    pub fn position(&self) -> Option<Point2> {
        Some(Point2::new(self.x?, self.y?))
    }
}

/// A circle obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CircleSpec {
    /// Centre x.
    pub x: f64,
    /// Centre y.
    pub y: f64,
    /// Radius.
    pub r: f64,
}

/// An obstacle: `{"polygon": [[x, y], ...]}` or `{"circle": {"x", "y", "r"}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObstacleSpec {
    /// A simple polygon, counter-clockwise.
    Polygon(Vec<[f64; 2]>),
    /// A circle.
    Circle(CircleSpec),
}

impl ObstacleSpec {
    /// The geometry obstacle; fails on degenerate shapes.
    pub fn to_obstacle(&self) -> groupjoin_geometry::Result<Obstacle> {
        match self {
            Self::Polygon(v) => Obstacle::polygon(points(v)),
            Self::Circle(c) => Obstacle::circle(Point2::new(c.x, c.y), c.r),
        }
    }
}

/// A labelled region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LandmarkSpec {
    /// What people call it ("coffee stall").
    pub label: String,
    /// Its outline, counter-clockwise.
    pub polygon: Vec<[f64; 2]>,
}

impl LandmarkSpec {
    /// The landmark as the library reads it.
    pub fn to_landmark(&self) -> groupjoin_geometry::Landmark {
        groupjoin_geometry::Landmark::new(self.label.clone(), self.vertices())
    }

    /// The outline's vertices.
    pub fn vertices(&self) -> Vec<Point2> {
        points(&self.polygon)
    }

    /// The mean of the outline's vertices.
    pub fn center(&self) -> Point2 {
        let v = self.vertices();
        let n = v.len().max(1) as f64;
        Point2::new(v.iter().map(|p| p.x).sum::<f64>() / n, v.iter().map(|p| p.y).sum::<f64>() / n)
    }
}

/// Camera intrinsics and mount as written in the file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraSpec {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Focal length x.
    pub fx: f64,
    /// Focal length y.
    pub fy: f64,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
    /// Placement on the robot base.
    pub mount: Mount,
}

impl CameraSpec {
    /// The intrinsics part.
    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics { width: self.width, height: self.height, fx: self.fx, fy: self.fy, cx: self.cx, cy: self.cy }
    }

    /// The validated camera.
    pub fn to_camera(&self) -> groupjoin_geometry::Result<Camera> {
        Camera::try_new(self.intrinsics(), self.mount)
    }
}

/// A point `{"x", "y"}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct XY {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
}

/// Ground truth of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// The target group's member ids; for a queue, in line order from the head.
    pub group: Vec<PersonId>,
    /// The group's topology.
    pub topology: Topology,
    /// The member served first (queues).
    #[serde(default)]
    pub queue_head: Option<PersonId>,
    /// The point an audience attends to.
    #[serde(default)]
    pub focal: Option<XY>,
    /// Where a person who joined this group actually stood (a groupjoin extension of the
    /// format, written by the simulator and the leave-one-out converter; readers that do
    /// not know it ignore it). Never a scoring rule: validity is judged by `metrics.md`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joiner: Option<PoseSpec>,
}

/// A pose `{"x", "y", "yaw"}` in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseSpec {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians.
    pub yaw: f64,
}

fn points(v: &[[f64; 2]]) -> Vec<Point2> {
    v.iter().map(|&[x, y]| Point2::new(x, y)).collect()
}

fn finite(field: impl Into<String>, value: f64) -> Result<(), FieldError> {
    if value.is_finite() { Ok(()) } else { Err(FieldError::new(field, format!("{value} is not a finite number"))) }
}

fn finite_points(field: &str, v: &[[f64; 2]]) -> Result<(), FieldError> {
    for (j, [x, y]) in v.iter().enumerate() {
        finite(format!("{field}[{j}][0]"), *x)?;
        finite(format!("{field}[{j}][1]"), *y)?;
    }
    Ok(())
}

impl Scene {
    /// A top-down scene with no obstacles, landmarks, camera or truth.
    pub fn new(
        name: impl Into<String>,
        instruction: impl Into<String>,
        robot: RobotSpec,
        people: Vec<PersonSpec>,
    ) -> Self {
        Self {
            schema: SCENE_SCHEMA.to_owned(),
            name: name.into(),
            instruction: instruction.into(),
            robot,
            people,
            obstacles: Vec::new(),
            landmarks: Vec::new(),
            camera: None,
            rgb: None,
            depth: None,
            depth_scale: None,
            truth: None,
            truth_final: None,
        }
    }

    /// True when the scene carries an RGB-D observation.
    pub fn is_rgbd(&self) -> bool {
        self.camera.is_some()
    }

    /// Checks every rule of the format that does not need the image files; the first
    /// broken rule is returned with its JSON path.
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.schema != SCENE_SCHEMA {
            return Err(FieldError::new("schema", format!("expected \"{SCENE_SCHEMA}\", found \"{}\"", self.schema)));
        }
        if self.instruction.trim().is_empty() {
            return Err(FieldError::new("instruction", "is empty"));
        }
        let r = &self.robot;
        finite("robot.x", r.x)?;
        finite("robot.y", r.y)?;
        finite("robot.yaw", r.yaw)?;
        if !(r.radius.is_finite() && r.radius > 0.0) {
            return Err(FieldError::new("robot.radius", format!("{} is not a positive finite number", r.radius)));
        }
        self.validate_rgbd_fields()?;
        let mut seen: HashMap<PersonId, usize> = HashMap::new();
        for (i, p) in self.people.iter().enumerate() {
            if let Some(j) = seen.insert(p.id, i) {
                return Err(FieldError::new(
                    format!("people[{i}].id"),
                    format!("duplicate id {} (also people[{j}])", p.id),
                ));
            }
            for (name, value) in [("x", p.x), ("y", p.y), ("yaw", p.yaw)] {
                if let Some(v) = value {
                    finite(format!("people[{i}].{name}"), v)?;
                }
            }
            match (p.x, p.y) {
                (Some(_), None) => {
                    return Err(FieldError::new(format!("people[{i}].y"), "x is given but y is missing"));
                }
                (None, Some(_)) => {
                    return Err(FieldError::new(format!("people[{i}].x"), "y is given but x is missing"));
                }
                _ => {}
            }
            if let Some(bbox) = p.bbox {
                let field = format!("people[{i}].bbox");
                for (j, c) in bbox.iter().enumerate() {
                    finite(format!("{field}[{j}]"), *c)?;
                }
                let Some(cam) = &self.camera else {
                    return Err(FieldError::new(field, "a bbox needs a camera"));
                };
                let b = groupjoin_geometry::BBox::from_array(bbox);
                if !b.fits(cam.width, cam.height) {
                    return Err(FieldError::new(
                        field,
                        format!("{bbox:?} is not a non-empty box inside the {}x{} image", cam.width, cam.height),
                    ));
                }
            }
            validate_path(i, &p.path)?;
            if p.position().is_none() && !(p.bbox.is_some() && self.depth.is_some()) {
                return Err(FieldError::new(
                    format!("people[{i}]"),
                    "has neither a position (x, y) nor a bbox with a camera and depth image",
                ));
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let field = match o {
                ObstacleSpec::Polygon(v) => {
                    finite_points(&format!("obstacles[{i}].polygon"), v)?;
                    format!("obstacles[{i}].polygon")
                }
                ObstacleSpec::Circle(c) => {
                    finite(format!("obstacles[{i}].circle.x"), c.x)?;
                    finite(format!("obstacles[{i}].circle.y"), c.y)?;
                    format!("obstacles[{i}].circle")
                }
            };
            o.to_obstacle().map_err(|e| FieldError::new(field, e.to_string()))?;
        }
        for (i, l) in self.landmarks.iter().enumerate() {
            if l.label.trim().is_empty() {
                return Err(FieldError::new(format!("landmarks[{i}].label"), "is empty"));
            }
            let field = format!("landmarks[{i}].polygon");
            finite_points(&field, &l.polygon)?;
            Obstacle::polygon(l.vertices()).map_err(|e| FieldError::new(field, e.to_string()))?;
        }
        if let Some(truth) = &self.truth {
            self.validate_truth("truth", truth)?;
        }
        if let Some(truth) = &self.truth_final {
            self.validate_truth("truth_final", truth)?;
        }
        Ok(())
    }

    fn validate_rgbd_fields(&self) -> Result<(), FieldError> {
        let present = [
            ("camera", self.camera.is_some()),
            ("rgb", self.rgb.is_some()),
            ("depth", self.depth.is_some()),
            ("depth_scale", self.depth_scale.is_some()),
        ];
        if present.iter().any(|(_, p)| *p)
            && let Some((missing, _)) = present.iter().find(|(_, p)| !*p)
        {
            return Err(FieldError::new(
                *missing,
                "is missing: camera, rgb, depth and depth_scale come together or not at all",
            ));
        }
        if let Some(cam) = &self.camera {
            cam.to_camera().map_err(|e| match e {
                groupjoin_geometry::GeometryError::InvalidCamera { field, value } => {
                    FieldError::new(format!("camera.{field}"), format!("{value} is not valid"))
                }
                other => FieldError::new("camera", other.to_string()),
            })?;
        }
        if let Some(s) = self.depth_scale
            && !(s.is_finite() && s > 0.0)
        {
            return Err(FieldError::new("depth_scale", format!("{s} is not a positive finite number")));
        }
        Ok(())
    }

    fn validate_truth(&self, name: &str, truth: &Truth) -> Result<(), FieldError> {
        if truth.group.is_empty() {
            return Err(FieldError::new(format!("{name}.group"), "is empty"));
        }
        let ids: HashMap<PersonId, ()> = self.people.iter().map(|p| (p.id, ())).collect();
        let mut seen = HashMap::new();
        for (i, id) in truth.group.iter().enumerate() {
            if !ids.contains_key(id) {
                return Err(FieldError::new(format!("{name}.group[{i}]"), format!("no person has id {id}")));
            }
            if seen.insert(*id, ()).is_some() {
                return Err(FieldError::new(format!("{name}.group[{i}]"), format!("id {id} is listed twice")));
            }
        }
        if let Some(head) = truth.queue_head
            && truth.group.first() != Some(&head)
        {
            return Err(FieldError::new(
                format!("{name}.queue_head"),
                format!("must be the first member of {name}.group"),
            ));
        }
        if let Some(f) = truth.focal {
            finite(format!("{name}.focal.x"), f.x)?;
            finite(format!("{name}.focal.y"), f.y)?;
        }
        if let Some(j) = truth.joiner {
            finite(format!("{name}.joiner.x"), j.x)?;
            finite(format!("{name}.joiner.y"), j.y)?;
            finite(format!("{name}.joiner.yaw"), j.yaw)?;
        }
        if truth.topology == Topology::Audience && truth.focal.is_none() {
            return Err(FieldError::new(format!("{name}.focal"), "an audience needs a focal point"));
        }
        Ok(())
    }
}

fn validate_path(i: usize, path: &[Waypoint]) -> Result<(), FieldError> {
    let mut last = f64::NEG_INFINITY;
    for (j, w) in path.iter().enumerate() {
        let field = format!("people[{i}].path[{j}]");
        for (name, v) in [("t", w.t), ("x", w.x), ("y", w.y), ("yaw", w.yaw)] {
            finite(format!("{field}.{name}"), v)?;
        }
        if w.t < 0.0 || w.t < last {
            return Err(FieldError::new(
                format!("{field}.t"),
                format!("{} is before the previous waypoint or negative", w.t),
            ));
        }
        last = w.t;
    }
    Ok(())
}
