//! Python bindings of groupjoin (`import groupjoin`): the facade's [`Pipeline`] as
//! `groupjoin.Pipeline`, answering scene files or dicts with `groupjoin.result/1`
//! records and numpy arrays of people with a `JoinGoal`. Models are loaded once; the
//! GIL is released while a query runs, so threads may share one `Pipeline`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use groupjoin::dwa::{DwaConfig, Mode, RobotState};
use groupjoin::geometry::math::Point2;
use groupjoin::geometry::{BBox, DepthImage, Obstacle, Person, PersonId, Pose2};
use groupjoin::scene::{CameraSpec, LoadedScene, parse_scene};
use groupjoin::{GoalSwitch, JoinError, JoinGoal, JoinOptions, JoinSession, Observation, Pipeline, SessionConfig};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

/// Input problems become `ValueError`, everything else `RuntimeError`; the message is the
/// library's, which names the file and field.
fn to_py(e: JoinError) -> PyErr {
    match e {
        JoinError::Observation { .. } | JoinError::Config { .. } | JoinError::Scene(_) => {
            PyValueError::new_err(e.to_string())
        }
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

fn value_error(field: &str, problem: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{field}: {problem}"))
}

/// The models, loaded once; share one across threads.
#[pyclass(name = "Pipeline", module = "groupjoin", frozen)]
struct PyPipeline {
    inner: Arc<Pipeline>,
}

/// The answer to one query.
#[pyclass(name = "JoinGoal", module = "groupjoin", frozen)]
struct PyJoinGoal {
    goal: JoinGoal,
    scene: String,
    /// What was asked, kept for `save_picture`.
    observation: Observation,
    instruction: String,
}

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The caller's `ids` for `n` rows of `what`, checked, or 0..n.
fn ids_for(ids: Option<Vec<u32>>, n: usize, what: &str) -> PyResult<Vec<u32>> {
    match ids {
        Some(ids) if ids.len() != n => Err(value_error("ids", format!("has {} entries for {n} {what}", ids.len()))),
        Some(ids) => Ok(ids),
        None => Ok((0..n as u32).collect()),
    }
}

/// People from an `(N, 3)` array of x, y, yaw (NaN = unknown facing) or an `(N, 2)` one.
fn people_from(array: &PyReadonlyArray2<'_, f64>, ids: Option<Vec<u32>>) -> PyResult<Vec<Person>> {
    let a = array.as_array();
    let (n, cols) = a.dim();
    if cols != 2 && cols != 3 {
        return Err(value_error("people", format!("has shape ({n}, {cols}); expected (N, 3) of x, y, yaw or (N, 2)")));
    }
    let ids = ids_for(ids, n, "people")?;
    Ok((0..n)
        .map(|i| {
            let yaw = (cols == 3).then(|| a[[i, 2]]).filter(|y| !y.is_nan());
            Person::new(ids[i], Point2::new(a[[i, 0]], a[[i, 1]]), yaw)
        })
        .collect())
}

/// An obstacle: `(x, y, r)` is a circle, a sequence of `(x, y)` vertices a polygon.
fn obstacle_from(i: usize, item: &Bound<'_, PyAny>) -> PyResult<Obstacle> {
    let field = format!("obstacles[{i}]");
    if let Ok((x, y, r)) = item.extract::<(f64, f64, f64)>() {
        return Obstacle::circle(Point2::new(x, y), r).map_err(|e| value_error(&field, e));
    }
    let rows: Vec<Vec<f64>> =
        item.extract().map_err(|_| value_error(&field, "is neither (x, y, r) nor a sequence of (x, y) vertices"))?;
    let vertices = vertices_from(&field, &rows)?;
    Obstacle::polygon(vertices).map_err(|e| value_error(&field, e))
}

fn vertices_from(field: &str, rows: &[Vec<f64>]) -> PyResult<Vec<Point2>> {
    rows.iter()
        .enumerate()
        .map(|(j, r)| match r.as_slice() {
            [x, y] => Ok(Point2::new(*x, *y)),
            _ => Err(value_error(&format!("{field}[{j}]"), format!("has {} numbers; expected x, y", r.len()))),
        })
        .collect()
}

/// A top-down observation from the Python arguments of `join_goal` and `Session.observe`.
fn observation_from(
    people: &PyReadonlyArray2<'_, f64>,
    ids: Option<Vec<u32>>,
    robot: (f64, f64, f64),
    obstacles: Option<Vec<Bound<'_, PyAny>>>,
    landmarks: Option<Vec<(String, Vec<Vec<f64>>)>>,
    robot_radius: f64,
) -> PyResult<Observation> {
    let people = people_from(people, ids)?;
    let observation =
        Observation::top_down(Pose2::new(robot.0, robot.1, robot.2), people).with_robot_radius(robot_radius);
    with_surroundings(observation, obstacles, landmarks)
}

/// `observation` with the Python arguments' obstacles and landmarks.
fn with_surroundings(
    mut observation: Observation,
    obstacles: Option<Vec<Bound<'_, PyAny>>>,
    landmarks: Option<Vec<(String, Vec<Vec<f64>>)>>,
) -> PyResult<Observation> {
    let obstacles = obstacles.unwrap_or_default();
    observation.obstacles = obstacles.iter().enumerate().map(|(i, o)| obstacle_from(i, o)).collect::<PyResult<_>>()?;
    for (i, (label, outline)) in landmarks.unwrap_or_default().into_iter().enumerate() {
        let vertices = vertices_from(&format!("landmarks[{i}]"), &outline)?;
        observation = observation.with_landmark(label, vertices);
    }
    Ok(observation)
}

/// The camera of `join_rgbd`: a dict in the scene file's layout (`fx`, `fy`, `cx`, `cy`,
/// `mount`), `width` and `height` taken from the depth image when left out.
fn camera_from(
    py: Python<'_>,
    camera: &Bound<'_, PyDict>,
    (width, height): (usize, usize),
) -> PyResult<groupjoin::geometry::Camera> {
    let spec = camera.copy()?;
    for (key, size) in [("width", width), ("height", height)] {
        if !spec.contains(key)? {
            spec.set_item(key, size)?;
        }
    }
    let text: String = py.import("json")?.call_method1("dumps", (spec,))?.extract()?;
    let spec: CameraSpec = serde_json::from_str(&text).map_err(|e| value_error("camera", e))?;
    if (spec.width as usize, spec.height as usize) != (width, height) {
        let found = format!("{} x {}", spec.width, spec.height);
        return Err(value_error("camera", format!("is {found} pixels; the depth image is {width} x {height}")));
    }
    spec.to_camera().map_err(|e| value_error("camera", e))
}

/// Boxes from an `(N, 4)` array of u0, v0, u1, v1 pixels or an `(N, 5)` one with the
/// facing (world frame, NaN = unknown).
fn boxes_from(
    array: &PyReadonlyArray2<'_, f64>,
    ids: Option<Vec<u32>>,
) -> PyResult<Vec<(PersonId, BBox, Option<f64>)>> {
    let a = array.as_array();
    let (n, cols) = a.dim();
    if cols != 4 && cols != 5 {
        let expected = "expected (N, 4) of u0, v0, u1, v1 or (N, 5) with the facing";
        return Err(value_error("boxes", format!("has shape ({n}, {cols}); {expected}")));
    }
    let ids = ids_for(ids, n, "boxes")?;
    Ok((0..n)
        .map(|i| {
            let bbox = BBox::from_array([a[[i, 0]], a[[i, 1]], a[[i, 2]], a[[i, 3]]]);
            (ids[i], bbox, (cols == 5).then(|| a[[i, 4]]).filter(|y| !y.is_nan()))
        })
        .collect())
}

/// An RGB-D observation from `join_rgbd`'s arguments.
struct Frame<'a, 'py> {
    depth: PyReadonlyArray2<'py, u16>,
    depth_scale: f64,
    camera: &'a Bound<'py, PyDict>,
    rgb: Option<PyReadonlyArray3<'py, u8>>,
}

impl Frame<'_, '_> {
    fn observation(
        &self,
        py: Python<'_>,
        robot: Pose2,
        boxes: Vec<(PersonId, BBox, Option<f64>)>,
    ) -> PyResult<Observation> {
        let d = self.depth.as_array();
        let (height, width) = d.dim();
        let camera = camera_from(py, self.camera, (width, height))?;
        let depth = DepthImage::try_new(width as u32, height as u32, d.iter().copied().collect(), self.depth_scale)
            .map_err(|e| value_error("depth", e))?;
        let mut observation = Observation::rgbd(robot, camera, depth, boxes);
        if let Some(rgb) = &self.rgb {
            let c = rgb.as_array();
            if c.dim() != (height, width, 3) {
                let (h, w, k) = c.dim();
                return Err(value_error("rgb", format!("has shape ({h}, {w}, {k}); expected ({height}, {width}, 3)")));
            }
            let pixels = c.as_standard_layout();
            let flat = pixels.as_slice().expect("standard layout");
            observation = observation.with_rgb(flat.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect());
        }
        Ok(observation)
    }
}

/// The paper's online rule around the local planner, over time-stamped frames.
#[pyclass(name = "Session", module = "groupjoin")]
struct PySession {
    inner: JoinSession<'static>,
}

fn switch_dict<'py>(py: Python<'py>, s: &GoalSwitch) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", s.t)?;
    d.set_item("x", s.goal.x)?;
    d.set_item("y", s.goal.y)?;
    d.set_item("yaw", s.goal.yaw)?;
    d.set_item("reason", s.reason.as_str())?;
    d.set_item("group", s.group.clone())?;
    Ok(d)
}

#[pymethods]
impl PySession {
    /// A session joining the group `instruction` names, with the default online rule
    /// and planner.
    #[new]
    fn new(pipeline: &Bound<'_, PyPipeline>, instruction: &str) -> PyResult<Self> {
        let inner = JoinSession::shared(
            Arc::clone(&pipeline.get().inner),
            instruction,
            SessionConfig::default(),
            DwaConfig::default(),
        )
        .map_err(to_py)?;
        Ok(Self { inner })
    }

    /// Runs the pipeline on a frame taken at time `t` (s) (arguments as
    /// `Pipeline.join_goal`) and applies the online rule; returns the goal switch it
    /// caused as a dict (`t`, `x`, `y`, `yaw`, `reason`, `group`), or `None`.
    #[pyo3(signature = (t, people, robot=(0.0, 0.0, 0.0), obstacles=None, landmarks=None, ids=None, robot_radius=0.3))]
    #[expect(clippy::too_many_arguments, reason = "the Python signature, keyword arguments with defaults")]
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        people: PyReadonlyArray2<'py, f64>,
        robot: (f64, f64, f64),
        obstacles: Option<Vec<Bound<'py, PyAny>>>,
        landmarks: Option<Vec<(String, Vec<Vec<f64>>)>>,
        ids: Option<Vec<u32>>,
        robot_radius: f64,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let observation = observation_from(&people, ids, robot, obstacles, landmarks, robot_radius)?;
        let inner = &mut self.inner;
        let switch = py.detach(move || inner.observe(t, &observation)).map_err(to_py)?;
        switch.map(|s| switch_dict(py, &s)).transpose()
    }

    /// Updates the people tracks from a tracker's frame at time `t` (s).
    #[pyo3(signature = (t, people, ids=None))]
    fn track(&mut self, t: f64, people: PyReadonlyArray2<'_, f64>, ids: Option<Vec<u32>>) -> PyResult<()> {
        let people = people_from(&people, ids)?;
        self.inner.track(t, &people);
        Ok(())
    }

    /// The velocity command `(v, w, mode)` for the robot at `(x, y, yaw)` moving at
    /// `(v, w)`; `mode` is `"approach"`, `"rotate"`, `"arrived"` or `"blocked"`. `None`
    /// before the first goal.
    #[pyo3(signature = (x, y, yaw, v=0.0, w=0.0))]
    fn command(&mut self, x: f64, y: f64, yaw: f64, v: f64, w: f64) -> PyResult<Option<(f64, f64, &'static str)>> {
        let state = RobotState { pose: Pose2::new(x, y, yaw), v, w };
        let cmd = self.inner.command(&state).map_err(to_py)?;
        Ok(cmd.map(|c| {
            let mode = match c.mode {
                Mode::Approach => "approach",
                Mode::Rotate => "rotate",
                Mode::Arrived => "arrived",
                Mode::Blocked => "blocked",
            };
            (c.v, c.w, mode)
        }))
    }

    /// The current goal `(x, y, yaw)`, or `None`.
    #[getter]
    fn goal(&self) -> Option<(f64, f64, f64)> {
        self.inner.goal().map(|g| (g.x, g.y, g.yaw))
    }

    /// The adopted membership, sorted.
    #[getter]
    fn group(&self) -> Vec<u32> {
        self.inner.group().to_vec()
    }

    /// Every goal switch so far.
    #[getter]
    fn switch_count(&self) -> usize {
        self.inner.switch_count()
    }

    /// The logged goal switches, oldest first.
    #[getter]
    fn switches<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner.switches().map(|s| switch_dict(py, s)).collect()
    }
}

#[pymethods]
impl PyPipeline {
    /// Loads the models from `weights` (a folder holding `text-encoder/`, `ranker/` and
    /// `goal/`); `None` finds the default weights as the library does
    /// (`GROUPJOIN_WEIGHTS`, else the checkout's `weights/`).
    #[new]
    #[pyo3(signature = (weights=None))]
    fn new(py: Python<'_>, weights: Option<PathBuf>) -> PyResult<Self> {
        let dir = weights.unwrap_or_else(groupjoin::default_weights_dir);
        let inner = py.detach(|| Pipeline::from_dir(&dir)).map_err(to_py)?;
        Ok(Self { inner: Arc::new(inner) })
    }

    /// Answers one scene (a `groupjoin.scene/1` file path or the same document as a
    /// dict) with its `groupjoin.result/1` record as a dict, as `groupjoin join` prints
    /// it.
    #[pyo3(signature = (scene, samples=0, seed=0))]
    fn join_scene<'py>(
        &self,
        py: Python<'py>,
        scene: &Bound<'py, PyAny>,
        samples: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let loaded = if scene.is_instance_of::<PyDict>() {
            let text: String = py.import("json")?.call_method1("dumps", (scene,))?.extract()?;
            let parsed = parse_scene(Path::new("<dict>"), &text).map_err(|e| PyValueError::new_err(e.to_string()))?;
            LoadedScene::from_scene("<dict>", parsed).map_err(|e| PyValueError::new_err(e.to_string()))?
        } else {
            let path: PathBuf =
                if scene.is_instance_of::<PyString>() { scene.extract::<String>()?.into() } else { scene.extract()? };
            LoadedScene::load(&path).map_err(|e| PyValueError::new_err(e.to_string()))?
        };
        let observation = Observation::from_scene(&loaded);
        let opts = JoinOptions { modes: 5, samples, seed, ..JoinOptions::default() };
        let inner = Arc::clone(&self.inner);
        let text = loaded.scene.instruction.clone();
        let goal = py.detach(move || inner.join_goal_with(&observation, &text, &opts)).map_err(to_py)?;
        json_to_py(py, &goal.to_result(&loaded.scene.name).to_json_line())
    }

    /// Grounds the group `instruction` names among `people` and predicts where to join
    /// it. `people` is a numpy array of shape (N, 3) of x, y, yaw (NaN for an unknown
    /// facing) or (N, 2); `ids` names them (default 0..N). `obstacles` are `(x, y, r)`
    /// circles or sequences of `(x, y)` vertices; `landmarks` maps labels to outlines.
    #[pyo3(signature = (people, instruction, robot=(0.0, 0.0, 0.0), obstacles=None, landmarks=None, samples=0, seed=0, ids=None, robot_radius=0.3))]
    #[expect(clippy::too_many_arguments, reason = "the Python signature, keyword arguments with defaults")]
    fn join_goal(
        &self,
        py: Python<'_>,
        people: PyReadonlyArray2<'_, f64>,
        instruction: &str,
        robot: (f64, f64, f64),
        obstacles: Option<Vec<Bound<'_, PyAny>>>,
        landmarks: Option<Vec<(String, Vec<Vec<f64>>)>>,
        samples: usize,
        seed: u64,
        ids: Option<Vec<u32>>,
        robot_radius: f64,
    ) -> PyResult<PyJoinGoal> {
        let observation = observation_from(&people, ids, robot, obstacles, landmarks, robot_radius)?;
        let opts = JoinOptions { modes: 5, samples, seed, ..JoinOptions::default() };
        let inner = Arc::clone(&self.inner);
        let goal = py.detach(|| inner.join_goal_with(&observation, instruction, &opts)).map_err(to_py)?;
        Ok(PyJoinGoal { goal, scene: String::new(), observation, instruction: instruction.to_owned() })
    }

    /// As `join_goal`, with the people seen by an RGB-D camera: `depth` a uint16 numpy
    /// array (H, W), metres = value x `depth_scale`, 0 = no reading; `boxes` an (N, 4)
    /// array of u0, v0, u1, v1 pixels, or (N, 5) with each facing (world frame, NaN =
    /// unknown); `camera` a dict as a scene file writes it (`fx`, `fy`, `cx`, `cy`,
    /// `mount` with `x`, `y`, `z`, `roll`, `pitch`, `yaw`; `width` and `height` default to
    /// the depth image's); `rgb` the colour image, uint8 (H, W, 3), for instructions that
    /// name people by their clothing or a thing one of them carries.
    #[pyo3(signature = (depth, boxes, instruction, camera, robot=(0.0, 0.0, 0.0), rgb=None, depth_scale=0.001, ids=None, obstacles=None, landmarks=None, samples=0, seed=0, robot_radius=0.3))]
    #[expect(clippy::too_many_arguments, reason = "the Python signature, keyword arguments with defaults")]
    fn join_rgbd<'py>(
        &self,
        py: Python<'py>,
        depth: PyReadonlyArray2<'py, u16>,
        boxes: PyReadonlyArray2<'py, f64>,
        instruction: &str,
        camera: &Bound<'py, PyDict>,
        robot: (f64, f64, f64),
        rgb: Option<PyReadonlyArray3<'py, u8>>,
        depth_scale: f64,
        ids: Option<Vec<u32>>,
        obstacles: Option<Vec<Bound<'py, PyAny>>>,
        landmarks: Option<Vec<(String, Vec<Vec<f64>>)>>,
        samples: usize,
        seed: u64,
        robot_radius: f64,
    ) -> PyResult<PyJoinGoal> {
        let frame = Frame { depth, depth_scale, camera, rgb };
        let robot = Pose2::new(robot.0, robot.1, robot.2);
        let observation = frame.observation(py, robot, boxes_from(&boxes, ids)?)?.with_robot_radius(robot_radius);
        let observation = with_surroundings(observation, obstacles, landmarks)?;
        let opts = JoinOptions { modes: 5, samples, seed, ..JoinOptions::default() };
        let inner = Arc::clone(&self.inner);
        let goal = py.detach(|| inner.join_goal_with(&observation, instruction, &opts)).map_err(to_py)?;
        Ok(PyJoinGoal { goal, scene: String::new(), observation, instruction: instruction.to_owned() })
    }
}

#[pymethods]
impl PyJoinGoal {
    /// The grounded group's member ids.
    #[getter]
    fn group(&self) -> Vec<u32> {
        self.goal.group.clone()
    }

    /// Its topology: `"queue"`, `"conversation"` or `"audience"`.
    #[getter]
    fn topology(&self) -> Option<&'static str> {
        self.goal.topology.map(|t| t.as_str())
    }

    /// How sure the grounding is: `(probability, status)`, the calibrated probability
    /// that `group` is exactly the group asked for and `"ok"` or `"no_group_fits"` (then
    /// `group` and `poses` are empty).
    #[getter]
    fn grounding(&self) -> Option<(f64, &'static str)> {
        self.goal.grounding.map(|g| (g.probability, g.status.as_str()))
    }

    /// Every ranked candidate as `(members, score)`, best first.
    #[getter]
    fn hypotheses(&self) -> Vec<(Vec<u32>, f64)> {
        self.goal.hypotheses.iter().map(|h| (h.members.clone(), h.score)).collect()
    }

    /// The joining poses, one row of x, y, yaw, energy each, lowest energy first: the
    /// samples when some were asked for, else the distinct modes.
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let poses = if self.goal.samples.is_empty() { &self.goal.modes } else { &self.goal.samples };
        let rows: Vec<Vec<f64>> =
            poses.iter().map(|p| vec![p.pose.x, p.pose.y, p.pose.yaw, f64::from(p.energy)]).collect();
        if rows.is_empty() {
            return Ok(PyArray2::zeros(py, [0, 4], false));
        }
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// Each pose's check against its topology's rules, in the order of `poses`:
    /// `"valid"`, the name of the rule it breaks (`"heading"`, `"occluded"`, ...), or
    /// `"unchecked"` when the topology is unknown.
    #[getter]
    fn checks(&self) -> Vec<&'static str> {
        let poses = if self.goal.samples.is_empty() { &self.goal.modes } else { &self.goal.samples };
        poses.iter().map(|p| p.check.as_str()).collect()
    }

    /// The energy map as a 2-D array: element `[iy, ix]` is cell `(ix, iy)` of the map's
    /// group-aligned frame (see `extent`); lower is better, NaN outside free space.
    #[getter]
    fn energy_map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let c = self.goal.map.channels();
        let rows: Vec<Vec<f32>> = (0..c.energy.nrows())
            .map(|iy| {
                (0..c.energy.ncols()).map(|ix| if c.free[(iy, ix)] { c.energy[(iy, ix)] } else { f32::NAN }).collect()
            })
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// The map's world corners, shape (4, 2): cells `(0, 0)`, `(size, 0)`, `(size, size)`,
    /// `(0, size)` (the map is rotated with its group's frame).
    #[getter]
    fn extent<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.goal.map.frame().corners().iter().map(|p| vec![p.x, p.y]).collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// Wall time per stage, milliseconds.
    #[getter]
    fn timings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.goal.timing;
        let d = PyDict::new(py);
        for (k, v) in [
            ("project", t.project),
            ("hypotheses", t.hypotheses),
            ("text", t.text),
            ("ranking", t.ranking),
            ("goal", t.goal),
            ("total", t.total),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The topology head's probabilities of queue, conversation, audience.
    #[getter]
    fn topology_probs<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f32>>> {
        self.goal.topology_probs.map(|p| PyArray1::from_slice(py, &p))
    }

    /// Draws this answer over the whole scene into `path` (SVG when it ends in `.svg`,
    /// PNG otherwise): the instruction, the grounded group and the best other candidates
    /// with their scores, the energy map with a colour bar, the numbered modes, the
    /// samples, the robot, a legend and a metre scale bar. Raises `OSError` when the
    /// file cannot be written.
    fn save_picture(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.goal.save_picture(&self.observation, &self.instruction, &path))
            .map_err(|e| PyOSError::new_err(e.to_string()))
    }

    /// The `groupjoin.result/1` record as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.goal.to_result(&self.scene).to_json_line())
    }

    fn __repr__(&self) -> String {
        let topology = self.topology().map_or("None".to_owned(), |t| format!("'{t}'"));
        format!("JoinGoal(group={:?}, topology={topology}, poses={})", self.goal.group, self.goal.modes.len())
    }
}

/// The compiled module, imported by the `groupjoin` package.
#[pymodule]
fn _groupjoin(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPipeline>()?;
    m.add_class::<PyJoinGoal>()?;
    m.add_class::<PySession>()?;
    Ok(())
}
