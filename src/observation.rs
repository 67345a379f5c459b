//! What the robot observes (the paper's section "Problem Formulation": the robot pose,
//! the people on the ground plane or in an RGB-D frame, obstacles and named landmarks),
//! and the one place an observation is checked before any model sees it.

use std::path::Path;

pub use groupjoin_geometry::Landmark;
use groupjoin_geometry::appearance::{Look, PersonView};
use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{
    BBox, Camera, DepthImage, GeometryError, Obstacle, Person, PersonId, PlacementParams, Pose2, place_person,
    validate_people,
};
use groupjoin_scene::LoadedScene;

use crate::error::{JoinError, ObservationProblem, Result};

/// Two people farther apart than this, metres, cannot be in one group: the widest queue
/// spacing is 1.6 m and a conversation's diameter a few metres. An observation where
/// everyone is farther than this from everyone else is rejected, which is also how
/// positions in centimetres show up.
pub const MAX_NEIGHBOUR_SPACING: f64 = 10.0;

/// How far from the robot people are grounded among, metres: a group to join is within
/// a short walk, and a station concourse or a festival can put thousands of people in a
/// tracker's view. People farther away are left out of candidate generation, ranking and
/// the joining pose ([`Pipeline::join_group`](crate::Pipeline::join_group) keeps
/// everyone, since its members are named).
pub const GROUNDING_RANGE: f64 = 20.0;

/// The most people within [`GROUNDING_RANGE`] one query is answered for. Beyond
/// `groupjoin_ranker::local::LOCAL_CONTEXT` people the ranker scores each candidate
/// among the people around it, so time and memory grow linearly with the candidates;
/// a denser crowd than this is refused with [`ObservationProblem::TooManyPeople`] before
/// any model runs.
pub const MAX_PEOPLE: usize = 400;

/// A person as the robot's perception reports them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Detection {
    /// On the ground plane already (a tracker, a LiDAR).
    Tracked(Person),
    /// A box in the RGB-D frame of [`Observation::rgbd`], placed from depth.
    Boxed {
        /// Unique id.
        id: PersonId,
        /// The box, pixels.
        bbox: BBox,
        /// Body facing, when known.
        yaw: Option<f64>,
    },
}

impl Detection {
    /// The person's id.
    pub fn id(&self) -> PersonId {
        match self {
            Self::Tracked(p) => p.id,
            Self::Boxed { id, .. } => *id,
        }
    }
}

/// The camera and depth image that [`Detection::Boxed`] people are placed from.
#[derive(Debug, Clone)]
pub struct Rgbd {
    /// The calibrated camera.
    pub camera: Camera,
    /// The depth image.
    pub depth: DepthImage,
    /// How boxes are turned into positions.
    pub placement: PlacementParams,
    /// The colour image of the same view, row-major, the depth image's size: the
    /// people's clothing colours are read from it for instructions that name them
    /// ([`crate::Pipeline::join_goal`]'s appearance cue). `None`: geometry only.
    pub rgb: Option<Vec<[u8; 3]>>,
}

/// What the robot observes when it is told to join a group.
#[derive(Debug, Clone)]
pub struct Observation {
    /// The robot's pose in the world frame.
    pub robot: Pose2,
    /// The radius of the disc the robot's footprint is modelled as, metres (default
    /// `0.3`). Joining poses keep this disc clear of every obstacle, and the planner
    /// keeps it clear of people and obstacles; the 0.4 m clearance from people that a
    /// joining pose keeps is measured from the robot's centre, whatever the radius.
    pub robot_radius: f64,
    /// The people.
    pub people: Vec<Detection>,
    /// The RGB-D frame, when some people are boxes.
    pub rgbd: Option<Rgbd>,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Labelled landmarks.
    pub landmarks: Vec<Landmark>,
}

impl Observation {
    /// A top-down observation: people already on the ground plane, a 0.3 m robot.
    pub fn top_down(robot: Pose2, people: Vec<Person>) -> Self {
        Self {
            robot,
            robot_radius: 0.3,
            people: people.into_iter().map(Detection::Tracked).collect(),
            rgbd: None,
            obstacles: Vec::new(),
            landmarks: Vec::new(),
        }
    }

    /// An RGB-D observation: people as boxes with optional facing, placed from `depth`.
    pub fn rgbd(robot: Pose2, camera: Camera, depth: DepthImage, boxes: Vec<(PersonId, BBox, Option<f64>)>) -> Self {
        Self {
            robot,
            robot_radius: 0.3,
            people: boxes.into_iter().map(|(id, bbox, yaw)| Detection::Boxed { id, bbox, yaw }).collect(),
            rgbd: Some(Rgbd { camera, depth, placement: PlacementParams::default(), rgb: None }),
            obstacles: Vec::new(),
            landmarks: Vec::new(),
        }
    }

    /// With the colour image of the RGB-D frame (row-major, the depth image's size), so
    /// that instructions naming people by their clothing can be grounded. No effect on an
    /// observation without a frame. An image of another size is refused when the
    /// observation is used ([`Observation::place`], [`crate::Pipeline::join_goal`]).
    pub fn with_rgb(mut self, rgb: Vec<[u8; 3]>) -> Self {
        if let Some(frame) = self.rgbd.as_mut() {
            frame.rgb = Some(rgb);
        }
        self
    }

    /// Each person's clothing colour (channels in `[0, 1]`), read from the RGB-D frame's
    /// colour image ([`groupjoin_geometry::appearance::person_colour`]) for `people`
    /// (placed, any order): in a boxed person's own box, and for a tracked person in the
    /// box their body projects to ([`groupjoin_geometry::appearance::body_box`]), in both
    /// cases at the depth of their position. `None` without a colour image, for a person
    /// out of view, or where too little of them is seen (someone nearer hides them).
    pub fn colours(&self, people: &[Person]) -> Vec<Option<[f32; 3]>> {
        let params = groupjoin_geometry::appearance::ColourParams::default();
        self.read_people(people, |view, bbox| groupjoin_geometry::appearance::person_clothing(view, bbox, &params))
    }

    /// What the RGB-D frame shows of each of `people`: the clothing colour as
    /// [`Observation::colours`] reads it, and what they carry overhead or beside them
    /// ([`groupjoin_geometry::appearance::person_look`]). `None` where the clothing is
    /// not read.
    pub fn looks(&self, people: &[Person]) -> Vec<Option<Look>> {
        use groupjoin_geometry::appearance::{CarriedParams, ColourParams, person_look};
        let (colour, carried) = (ColourParams::default(), CarriedParams::default());
        self.read_people(people, |view, bbox| person_look(view, bbox, &colour, &carried))
    }

    /// `read` of each of `people` in the frame's colour image, with a boxed person's own
    /// box (a tracked one's is where their body projects); all `None` without an image.
    fn read_people<T>(
        &self,
        people: &[Person],
        read: impl Fn(&PersonView<'_>, Option<BBox>) -> Option<T>,
    ) -> Vec<Option<T>> {
        let Some(Rgbd { camera, depth, rgb: Some(rgb), .. }) = self.rgbd.as_ref() else {
            return people.iter().map(|_| None).collect();
        };
        let boxes: std::collections::HashMap<PersonId, &BBox> = self
            .people
            .iter()
            .filter_map(|d| match d {
                Detection::Boxed { id, bbox, .. } => Some((*id, bbox)),
                Detection::Tracked(_) => None,
            })
            .collect();
        people
            .iter()
            .map(|p| {
                let view = PersonView { rgb, depth, camera, robot: &self.robot, position: p.position };
                read(&view, boxes.get(&p.id).map(|b| **b))
            })
            .collect()
    }

    /// With these obstacles.
    pub fn with_obstacles(mut self, obstacles: Vec<Obstacle>) -> Self {
        self.obstacles = obstacles;
        self
    }

    /// With one more landmark.
    pub fn with_landmark(mut self, label: impl Into<String>, outline: Vec<Point2>) -> Self {
        self.landmarks.push(Landmark::new(label, outline));
        self
    }

    /// With this robot radius.
    pub fn with_robot_radius(mut self, radius: f64) -> Self {
        self.robot_radius = radius;
        self
    }

    /// The observation of a loaded scene (its truth is not read). People with a position
    /// are tracked; the others are boxes placed from the scene's depth image.
    pub fn from_scene(loaded: &LoadedScene) -> Self {
        let scene = &loaded.scene;
        let people = scene
            .people
            .iter()
            .map(|p| match (p.position(), p.bbox) {
                (Some(position), _) => Detection::Tracked(Person::new(p.id, position, p.yaw)),
                (None, Some(bbox)) => Detection::Boxed { id: p.id, bbox: BBox::from_array(bbox), yaw: p.yaw },
                // A validated scene has a position or a box; an unusable entry is reported
                // by `place` instead of panicking here.
                (None, None) => Detection::Tracked(Person::new(p.id, Point2::new(f64::NAN, f64::NAN), p.yaw)),
            })
            .collect();
        let rgbd = match (loaded.camera(), loaded.depth.as_ref()) {
            (Some(camera), Some(depth)) => Some(Rgbd {
                camera: *camera,
                depth: depth.clone(),
                placement: PlacementParams::default(),
                rgb: loaded.rgb.as_ref().map(|img| img.pixels().map(|p| p.0).collect()),
            }),
            _ => None,
        };
        Self {
            robot: loaded.robot_pose(),
            robot_radius: scene.robot.radius,
            people,
            rgbd,
            obstacles: loaded.obstacles(),
            landmarks: scene.landmarks.iter().map(groupjoin_scene::LandmarkSpec::to_landmark).collect(),
        }
    }

    /// Loads a `groupjoin.scene/1` file (and its images) as an observation, with its
    /// instruction.
    ///
    /// # Errors
    /// [`JoinError::Scene`] naming the file and field.
    pub fn load(path: impl AsRef<Path>) -> Result<(Self, String)> {
        let loaded = LoadedScene::load(path)?;
        Ok((Self::from_scene(&loaded), loaded.scene.instruction.clone()))
    }

    /// Everyone on the ground plane, checked: the robot pose and radius, every person
    /// ([`groupjoin_geometry::validate_people`]: finite, within range, yaw in radians,
    /// unique ids), and every landmark.
    ///
    /// # Errors
    /// [`JoinError::Observation`] naming the field: `robot`, `robot_radius`, `rgbd.rgb`
    /// (a colour image not of the depth image's size), `people[i]` (also for a box that
    /// holds no usable depth), `landmarks[i].label`, `landmarks[i].outline`.
    pub fn place(&self) -> Result<Vec<Person>> {
        use ObservationProblem as P;
        if !self.robot.is_finite() {
            return Err(JoinError::observation("robot", P::NotFinite));
        }
        if !(self.robot_radius.is_finite() && self.robot_radius > 0.0) {
            return Err(JoinError::observation("robot_radius", P::NotPositive { value: self.robot_radius }));
        }
        // A mis-sized colour image would leave every person's colour unread, silently.
        if let Some(Rgbd { depth, rgb: Some(rgb), .. }) = &self.rgbd {
            let expected = depth.width() as usize * depth.height() as usize;
            if rgb.len() != expected {
                return Err(JoinError::observation("rgbd.rgb", P::ImageSize { expected, found: rgb.len() }));
            }
        }
        let mut out: Vec<Person> = Vec::with_capacity(self.people.len());
        for (i, d) in self.people.iter().enumerate() {
            out.push(match d {
                Detection::Tracked(p) => *p,
                Detection::Boxed { id, bbox, yaw } => {
                    let field = || format!("people[{i}]");
                    let rgbd = self.rgbd.as_ref().ok_or_else(|| JoinError::observation(field(), P::NoRgbd))?;
                    let placed = place_person(*id, bbox, &rgbd.depth, &rgbd.camera, &self.robot, &rgbd.placement)
                        .map_err(|e| JoinError::observation(field(), P::Placement(Box::new(e))))?;
                    Person::new(*id, placed.position, *yaw)
                }
            });
        }
        validate_people(&out).map_err(|e| match e {
            GeometryError::Person { index, problem, .. } => {
                JoinError::observation(format!("people[{index}]"), P::Person(problem))
            }
            other => JoinError::observation("people", P::Placement(Box::new(other))),
        })?;
        self.check_landmarks()?;
        Ok(out)
    }

    fn check_landmarks(&self) -> Result<()> {
        for (i, l) in self.landmarks.iter().enumerate() {
            if l.label.trim().is_empty() {
                return Err(JoinError::observation(format!("landmarks[{i}].label"), ObservationProblem::Blank));
            }
            if !l.is_valid() {
                return Err(JoinError::observation(format!("landmarks[{i}].outline"), ObservationProblem::Outline));
            }
        }
        Ok(())
    }
}

/// Checks that a group can be formed at all and answered: two people or more, at most
/// [`MAX_PEOPLE`] (call it on the people in range), and some pair within
/// [`MAX_NEIGHBOUR_SPACING`] of each other (positions in centimetres fail here).
///
/// # Errors
/// [`ObservationProblem::TooFewPeople`] or [`ObservationProblem::Spacing`] on `people`.
/// The people within [`GROUNDING_RANGE`] of the robot, in the same order.
pub(crate) fn in_range(people: Vec<Person>, robot: &groupjoin_geometry::Pose2) -> Vec<Person> {
    let at = robot.position();
    people.into_iter().filter(|p| (p.position - at).norm() <= GROUNDING_RANGE).collect()
}

pub(crate) fn check_groupable(people: &[Person]) -> Result<()> {
    if people.len() < 2 {
        return Err(JoinError::observation("people", ObservationProblem::TooFewPeople { count: people.len() }));
    }
    if people.len() > MAX_PEOPLE {
        let problem = ObservationProblem::TooManyPeople { count: people.len(), max: MAX_PEOPLE };
        return Err(JoinError::observation("people", problem));
    }
    check_spacing(people)
}

/// Checks that some pair stands within [`MAX_NEIGHBOUR_SPACING`] of each other, so that
/// positions in centimetres are named as such (call it on everyone, before the range cut
/// hides the slip).
///
/// # Errors
/// [`ObservationProblem::Spacing`] on `people`.
pub(crate) fn check_spacing(people: &[Person]) -> Result<()> {
    if people.len() < 2 {
        return Ok(());
    }
    // A grid of cells as wide as the limit: a pair within it shares or neighbours a cell,
    // so the check is linear in the number of people.
    let cell = |p: &Person| {
        ((p.position.x / MAX_NEIGHBOUR_SPACING).floor() as i64, (p.position.y / MAX_NEIGHBOUR_SPACING).floor() as i64)
    };
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = std::collections::HashMap::new();
    for (i, p) in people.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i);
    }
    let mut nearest = f64::INFINITY;
    for (i, p) in people.iter().enumerate() {
        let (cx, cy) = cell(p);
        for (dx, dy) in (-1..=1).flat_map(|dx| (-1..=1).map(move |dy| (dx, dy))) {
            for &j in grid.get(&(cx + dx, cy + dy)).map_or(&[][..], Vec::as_slice) {
                if j != i {
                    nearest = nearest.min((people[j].position - p.position).norm());
                }
            }
        }
        if nearest <= MAX_NEIGHBOUR_SPACING {
            return Ok(());
        }
    }
    Err(JoinError::observation("people", ObservationProblem::Spacing { nearest }))
}
