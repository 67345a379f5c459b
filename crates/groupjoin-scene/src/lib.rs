//! The two documents that cross groupjoin's boundary, as `scene-format.md` fixes them:
//! [`Scene`] (`groupjoin.scene/1`: what the robot observes, the instruction, optional
//! truth) and [`JoinResult`] (`groupjoin.result/1`: the grounded group and the joining
//! poses). Outside tools read and write these exact shapes.
//!
//! In the workspace it sits on `groupjoin-geometry` and `groupjoin-social` (whose
//! [`Topology`] it writes, and whose rules [`Scene::judge`] builds from a scene's truth).
//!
//! [`LoadedScene::load`] reads a scene, checks every rule of the format and decodes its
//! RGB-D images (paths relative to the scene file, 16-bit depth);
//! [`LoadedScene::place_people`] puts every person on the ground plane, from the given
//! position or from their box and the depth image. Every error names the file and the
//! field (`people[2].bbox`), never panics, and never lets a NaN through.
//!
//! ```
//! use groupjoin_scene::{parse_scene, SceneError};
//! use std::path::Path;
//!
//! let text = r#"{"schema": "groupjoin.scene/1", "instruction": "join the queue",
//!   "robot": {"x": 0, "y": 0, "yaw": 0},
//!   "people": [{"id": 0, "x": 2.0, "y": 0.5}, {"id": 0, "x": 3.0, "y": 0.5}]}"#;
//! let err = parse_scene(Path::new("queue.json"), text).unwrap_err();
//! assert_eq!(err.to_string(), "queue.json: people[1].id: duplicate id 0 (also people[0])");
//! ```
//!
//! Readers reject an unknown `schema` and ignore unknown fields.

mod error;
mod load;
mod result;
mod scene;
mod trajectory;
mod truth;

pub use error::{FieldError, Result, SceneError};
pub use load::{LoadedScene, PlacedPerson, PlacementSource, parse_scene, read_json};
pub use result::{Grounding, GroundingStatus, JoinResult, RESULT_SCHEMA, RankedHypothesis, ResultPose, Timing};
pub use scene::{
    CameraSpec, CircleSpec, LandmarkSpec, ObstacleSpec, PersonSpec, PoseSpec, RobotSpec, SCENE_SCHEMA, Scene, Topology,
    Truth, Waypoint, XY,
};
pub use trajectory::{GoalUpdate, NavTiming, StateRecord, TRAJECTORY_SCHEMA, Trajectory};

/// The types most users need.
pub mod prelude {
    #[doc(no_inline)]
    pub use crate::{JoinResult, LoadedScene, Scene, SceneError, Topology};
}
