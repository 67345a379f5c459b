//! Pictures of an answer (feature `eval`): [`JoinGoal::save_picture`] draws what
//! [`groupjoin_eval::picture::join_picture`] shows, from the observation it answered.

use std::path::Path;

use groupjoin_eval::picture::{EnergyLayer, JoinDrawing, SceneView, join_picture};

use crate::{JoinGoal, Observation, Result};

impl JoinGoal {
    /// Draws this answer over the whole observation into `path` (SVG when it ends in
    /// `.svg`, PNG otherwise): the instruction as the title, the grounded group and the
    /// best other candidates with their scores, the energy map with a colour bar and
    /// its heading field, the numbered modes, the samples, the robot, a legend and a
    /// metre scale bar. RGB-D people are placed on the ground plane as
    /// [`Observation::place`] does.
    pub fn save_picture(&self, observation: &Observation, instruction: &str, path: impl AsRef<Path>) -> Result<()> {
        let view = SceneView {
            people: observation.place()?,
            obstacles: observation.obstacles.clone(),
            landmarks: observation.landmarks.clone(),
            robot: observation.robot,
            robot_radius: observation.robot_radius,
        };
        self.draw(&view, instruction, path.as_ref())
    }

    /// Draws this answer over `view`, as [`JoinGoal::save_picture`] does.
    pub fn draw(&self, view: &SceneView, instruction: &str, path: &Path) -> Result<()> {
        let map = &self.map;
        let modes: Vec<_> = self.modes.iter().map(|m| (m.pose, f64::from(m.energy))).collect();
        let samples: Vec<_> = self.samples.iter().map(|s| s.pose).collect();
        let drawing = JoinDrawing {
            instruction,
            group: &self.group,
            topology: self.topology.map(|t| t.as_str()),
            candidates: &self.hypotheses,
            map: Some(EnergyLayer {
                frame: *map.frame(),
                energy: map.energies(),
                heading: &|i| map.heading(i),
                free: &|i| map.is_free(i),
            }),
            modes: &modes,
            samples: &samples,
        };
        Ok(join_picture(view, &drawing, path)?)
    }
}
