//! A scene's truth as the social rules read it: the one conversion from a scene file to
//! people, a [`JoinContext`] and a [`Judge`], which evaluation, goal training, the
//! simulator and the command line share.

use std::path::PathBuf;

use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Obstacle, Person};
use groupjoin_social::{Group, JoinContext, Judge};

use crate::{Result, Scene, SceneError};

impl Scene {
    fn invalid(&self, field: String, reason: &str) -> SceneError {
        SceneError::Invalid { file: PathBuf::from(&self.name), field, reason: reason.to_owned() }
    }

    /// Everyone as a [`Person`], in file order. Every person needs a position: place an
    /// RGB-D scene's people first ([`crate::LoadedScene::place_people`]).
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming `people[i]` for a person without a position.
    pub fn persons(&self) -> Result<Vec<Person>> {
        self.people
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let pos = p.position().ok_or_else(|| self.invalid(format!("people[{i}]"), "has no position"))?;
                Ok(Person::new(p.id, pos, p.yaw))
            })
            .collect()
    }

    /// The obstacles as geometry.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming `obstacles[i]` for a degenerate one.
    pub fn obstacle_shapes(&self) -> Result<Vec<Obstacle>> {
        self.obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| o.to_obstacle().map_err(|e| self.invalid(format!("obstacles[{i}]"), &e.to_string())))
            .collect()
    }

    /// The truth group in its surroundings: members in truth order (a queue's line
    /// order), everyone else, the obstacles, the robot's radius and an audience's focal
    /// point.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the field when the scene has no truth, a member is
    /// not among the people, or someone has no position.
    pub fn join_context(&self) -> Result<JoinContext> {
        let truth = self.truth.as_ref().ok_or_else(|| self.invalid("truth".into(), "is missing"))?;
        let people = self.persons()?;
        let mut members = Vec::with_capacity(truth.group.len());
        for (i, id) in truth.group.iter().enumerate() {
            let p = people
                .iter()
                .find(|p| p.id == *id)
                .ok_or_else(|| self.invalid(format!("truth.group[{i}]"), "is not among the people"))?;
            members.push(*p);
        }
        let others = people.into_iter().filter(|p| !truth.group.contains(&p.id)).collect();
        let mut group = Group::new(truth.topology, members);
        group.focal = truth.focal.map(|f| Point2::new(f.x, f.y));
        Ok(JoinContext::new(group)
            .with_others(others)
            .with_obstacles(self.obstacle_shapes()?)
            .with_robot_radius(self.robot.radius))
    }

    /// The rules of the scene's truth.
    ///
    /// # Errors
    /// As [`Scene::join_context`]; [`SceneError::Rules`] when the rules cannot be built
    /// (an audience without `truth.focal`, a one-person queue of unknown facing).
    pub fn judge(&self) -> Result<Judge> {
        let ctx = self.join_context()?;
        Judge::new(&ctx).map_err(|source| {
            let field = match source {
                groupjoin_social::SocialError::MissingFocal => "truth.focal",
                _ => "truth.group",
            };
            SceneError::Rules { file: PathBuf::from(&self.name), field, source }
        })
    }
}
