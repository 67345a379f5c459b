//! Reading scene files: JSON with path-precise errors, validation, and the RGB-D images
//! resolved relative to the scene file.

use std::path::{Path, PathBuf};

use groupjoin_geometry::{
    Camera, DepthImage, Obstacle, Person, PersonId, Placement, PlacementParams, Pose2, place_person,
};
use image::{DynamicImage, RgbImage};
use serde::de::DeserializeOwned;

use crate::error::{Result, SceneError};
use crate::scene::{SCENE_SCHEMA, Scene};

/// Parses JSON text into `T`, reporting the JSON path of any failure. `schema` is
/// checked first, so a document of another version is reported as such rather than as
/// a missing field.
pub(crate) fn parse_versioned<T: DeserializeOwned>(file: &Path, text: &str, schema: &'static str) -> Result<T> {
    let json_err = |field: String, source| SceneError::Json { file: file.to_owned(), field, source };
    let mut de = serde_json::Deserializer::from_str(text);
    let value: serde_json::Value =
        serde_path_to_error::deserialize(&mut de).map_err(|e| json_err(e.path().to_string(), e.into_inner()))?;
    de.end().map_err(|e| json_err(".".to_owned(), e))?;
    match value.get("schema") {
        Some(serde_json::Value::String(s)) if s == schema => {}
        found => {
            return Err(SceneError::Schema {
                file: file.to_owned(),
                expected: schema,
                found: found.map_or_else(|| "missing".to_owned(), |v| v.to_string()),
            });
        }
    }
    serde_path_to_error::deserialize(value).map_err(|e| json_err(e.path().to_string(), e.into_inner()))
}

/// Reads a JSON file of any shape into `T`, with the errors of this crate: the file on an
/// I/O error, the JSON path where parsing stopped otherwise. Other readers of JSON data
/// (the F-formation recordings) report their files the same way.
///
/// # Errors
/// [`SceneError::Io`] or [`SceneError::Json`].
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io { file: path.to_owned(), source })?;
    let mut de = serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| SceneError::Json {
        file: path.to_owned(),
        field: e.path().to_string(),
        source: e.into_inner(),
    })
}

/// Parses and validates a scene from JSON text; `file` is used in errors and to name a
/// scene that has no `name`.
pub fn parse_scene(file: &Path, text: &str) -> Result<Scene> {
    let mut scene: Scene = parse_versioned(file, text, SCENE_SCHEMA)?;
    if scene.name.is_empty() {
        scene.name = scene_stem(file);
    }
    scene.validate().map_err(|e| e.in_file(file))?;
    Ok(scene)
}

fn scene_stem(file: &Path) -> String {
    let stem = file.file_name().and_then(|s| s.to_str()).unwrap_or("scene");
    stem.strip_suffix(".json").unwrap_or(stem).to_owned()
}

/// How a person's position was obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlacementSource {
    /// Given in the file (a tracker, LiDAR).
    Given,
    /// Estimated from the bounding box and depth image.
    Depth(Placement),
}

/// A person on the ground plane, with where their position came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedPerson {
    /// The person.
    pub person: Person,
    /// Where the position came from.
    pub source: PlacementSource,
}

/// A validated scene with its images decoded.
#[derive(Debug, Clone)]
pub struct LoadedScene {
    /// Where it was read from.
    pub path: PathBuf,
    /// The document.
    pub scene: Scene,
    /// The decoded RGB image (RGB-D scenes).
    pub rgb: Option<RgbImage>,
    /// The decoded depth image (RGB-D scenes).
    pub depth: Option<DepthImage>,
    camera: Option<Camera>,
}

impl LoadedScene {
    /// Reads, validates and decodes a scene file and its images.
    ///
    /// # Errors
    /// Every failure names the file and the field: I/O, JSON syntax or type errors (with
    /// their JSON path), an unknown `schema`, a broken rule of the format, a missing or
    /// undecodable image, a depth PNG that is not 16-bit, or an image whose size differs
    /// from the camera's.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io { file: path.to_owned(), source })?;
        let scene = parse_scene(path, &text)?;
        Self::from_scene(path, scene)
    }

    /// Decodes the images of an already parsed scene; relative image paths resolve
    /// against the directory of `path`.
    pub fn from_scene(path: impl AsRef<Path>, scene: Scene) -> Result<Self> {
        let path = path.as_ref().to_owned();
        scene.validate().map_err(|e| e.in_file(&path))?;
        let camera = scene.camera.as_ref().map(|c| c.to_camera().expect("validated"));
        let (mut rgb, mut depth) = (None, None);
        if let (Some(cam), Some(rgb_name), Some(depth_name), Some(scale)) =
            (&scene.camera, &scene.rgb, &scene.depth, scene.depth_scale)
        {
            let size = (cam.width, cam.height);
            let img = decode(&path, "rgb", rgb_name)?;
            check_size(&path, "rgb", (img.width(), img.height()), size)?;
            rgb = Some(img.to_rgb8());
            let img = decode(&path, "depth", depth_name)?;
            let DynamicImage::ImageLuma16(d) = img else {
                return Err(SceneError::Invalid {
                    file: path,
                    field: "depth".to_owned(),
                    reason: format!("{depth_name} is {:?}, a depth PNG must be 16-bit grey", img.color()),
                });
            };
            check_size(&path, "depth", d.dimensions(), size)?;
            let (w, h) = d.dimensions();
            depth = Some(DepthImage::try_new(w, h, d.into_raw(), scale).expect("validated size and scale"));
        }
        Ok(Self { path, scene, rgb, depth, camera })
    }

    /// The validated camera of an RGB-D scene.
    pub fn camera(&self) -> Option<&Camera> {
        self.camera.as_ref()
    }

    /// The robot's pose.
    pub fn robot_pose(&self) -> Pose2 {
        self.scene.robot.pose()
    }

    /// The obstacles (validated at load).
    pub fn obstacles(&self) -> Vec<Obstacle> {
        self.scene.obstacles.iter().map(|o| o.to_obstacle().expect("validated")).collect()
    }

    /// Every person on the ground plane: given positions are used as they are, the
    /// others are placed from their box and the depth image.
    ///
    /// # Errors
    /// [`SceneError::Placement`] naming the person's field when their box holds no
    /// usable depth.
    pub fn place_people(&self, params: &PlacementParams) -> Result<Vec<PlacedPerson>> {
        let robot = self.robot_pose();
        self.scene
            .people
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if let Some(position) = p.position() {
                    return Ok(PlacedPerson {
                        person: Person::new(p.id, position, p.yaw),
                        source: PlacementSource::Given,
                    });
                }
                let (Some(cam), Some(depth), Some(bbox)) = (&self.camera, &self.depth, p.bbox) else {
                    unreachable!("validate() requires a position or bbox + camera + depth")
                };
                let bbox = groupjoin_geometry::BBox::from_array(bbox);
                let placement = place_person(p.id, &bbox, depth, cam, &robot, params).map_err(|source| {
                    SceneError::Placement { file: self.path.clone(), field: format!("people[{i}].bbox"), source }
                })?;
                Ok(PlacedPerson {
                    person: Person::new(p.id, placement.position, p.yaw),
                    source: PlacementSource::Depth(placement),
                })
            })
            .collect()
    }

    /// The person ids in file order.
    pub fn person_ids(&self) -> Vec<PersonId> {
        self.scene.people.iter().map(|p| p.id).collect()
    }
}

fn decode(file: &Path, field: &'static str, name: &str) -> Result<DynamicImage> {
    let path = file.parent().unwrap_or(Path::new(".")).join(name);
    if !path.is_file() {
        return Err(SceneError::MissingImage { file: file.to_owned(), field, path });
    }
    image::ImageReader::open(&path)
        .map_err(|source| SceneError::Io { file: path.clone(), source })?
        .with_guessed_format()
        .map_err(|source| SceneError::Io { file: path.clone(), source })?
        .decode()
        .map_err(|source| SceneError::Image { file: file.to_owned(), field, path, source: Box::new(source) })
}

fn check_size(file: &Path, field: &'static str, found: (u32, u32), camera: (u32, u32)) -> Result<()> {
    if found == camera {
        return Ok(());
    }
    Err(SceneError::Invalid {
        file: file.to_owned(),
        field: field.to_owned(),
        reason: format!("image is {}x{} but the camera is {}x{}", found.0, found.1, camera.0, camera.1),
    })
}
