//! A long run of one [`JoinSession`] on a noisy, changing stream of frames: dropouts,
//! id swaps, people appearing and leaving. It checks that the session neither fails
//! nor grows, and counts how often the goal switches.

use groupjoin_dwa::RobotState;
use groupjoin_geometry::math::Vector2;
use groupjoin_geometry::{Person, PersonId};
use groupjoin_scene::Scene;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Perception, perceive, scene_frame};
use crate::error::Result;
use crate::observation::Detection;
use crate::pipeline::Pipeline;
use crate::session::JoinSession;

/// What a soak run saw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SoakReport {
    /// Frames fed.
    pub frames: usize,
    /// Frames the pipeline refused (too few people left after dropouts, ...).
    pub failed: usize,
    /// Goal switches.
    pub switches: usize,
    /// Membership switches among them.
    pub membership_switches: usize,
    /// The most people tracked at once.
    pub max_tracked: usize,
    /// The most switches held in the log at once.
    pub max_logged: usize,
    /// Velocity commands that were not finite (must be 0).
    pub bad_commands: usize,
}

/// Feeds `frames` frames of `scene` at 10 Hz to one session: each frame drops people at
/// 10 %, swaps two ids at 2 %, and visitors come (up to 8 at a time, new ids each time)
/// and go. Every frame also asks the planner for a command at the scene's robot pose.
///
/// # Errors
/// The session's setup errors; per-frame pipeline errors are counted, not returned.
pub fn soak(pipeline: &Pipeline, scene: &Scene, frames: usize, seed: u64) -> Result<SoakReport> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut session = JoinSession::new(pipeline, scene.instruction.clone())?;
    let base_people = scene.persons()?;
    let base = scene_frame(scene)?;
    let perception = Perception { dropout: 0.1, ..Perception::default() };
    let centre = groupjoin_social::group::centroid(&base_people.iter().map(|p| p.position).collect::<Vec<_>>());
    let mut visitors: Vec<Person> = Vec::new();
    let mut next_id: PersonId = base_people.iter().map(|p| p.id).max().unwrap_or(0) + 1000;
    let mut report = SoakReport { frames, ..SoakReport::default() };
    let state = RobotState::at_rest(scene.robot.pose());
    for k in 0..frames {
        let t = k as f64 * 0.1;
        if visitors.len() < 8 && rng.random_bool(0.05) {
            let angle = rng.random_range(0.0..std::f64::consts::TAU);
            let p = centre + Vector2::new(angle.cos(), angle.sin()) * rng.random_range(3.0..7.0);
            visitors.push(Person::new(next_id, p, Some(rng.random_range(-3.1..3.1))));
            next_id = next_id.wrapping_add(1);
        }
        if !visitors.is_empty() && rng.random_bool(0.04) {
            let i = rng.random_range(0..visitors.len());
            visitors.swap_remove(i);
        }
        let everyone: Vec<Person> = base_people.iter().chain(&visitors).copied().collect();
        let mut seen = perceive(&everyone, &scene.robot.pose(), &perception, &mut rng);
        if seen.len() >= 2 && rng.random_bool(0.02) {
            let (i, j) = (rng.random_range(0..seen.len()), rng.random_range(0..seen.len()));
            let (a, b) = (seen[i].id, seen[j].id);
            seen[i].id = b;
            seen[j].id = a;
        }
        let mut observation = base.clone();
        observation.people = seen.into_iter().map(Detection::Tracked).collect();
        match session.observe(t, &observation) {
            Ok(Some(s)) if s.reason == crate::SwitchReason::Membership => report.membership_switches += 1,
            Ok(_) => {}
            Err(_) => report.failed += 1,
        }
        if let Ok(Some(cmd)) = session.command(&state)
            && !(cmd.v.is_finite() && cmd.w.is_finite())
        {
            report.bad_commands += 1;
        }
        report.max_tracked = report.max_tracked.max(session.tracked());
        report.max_logged = report.max_logged.max(session.switches().count());
    }
    report.switches = session.switch_count();
    Ok(report)
}
