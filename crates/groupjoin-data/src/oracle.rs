//! Oracle-group predictors over scene files (the paper's section "Experiments"): each
//! is given the scene's true group and topology and answers joining poses, which
//! `groupjoin_eval::poses::score` then judges.

use groupjoin_geometry::Pose2;
use groupjoin_goal::clearance::Clearance;
use groupjoin_goal::regression::Regression;
use groupjoin_goal::{EnergyMap, GoalInput, GoalModel, Preference};
use groupjoin_scene::Scene;
use groupjoin_social::JoinContext;
use groupjoin_text::TextEncoder;
use rand::SeedableRng;

use crate::{Result, name_hash};

/// The deterministic oracle-group baselines.
#[derive(Debug, Clone)]
pub enum Baseline {
    /// The handcrafted F-formation rule ([`groupjoin_social::handcrafted()`]).
    Handcrafted,
    /// The per-size regression.
    Regression(Regression),
    /// Where the held-out real person stood (`truth.joiner`): how strict the rules are.
    RealJoiner,
}

impl Baseline {
    /// The baseline's pose for a scene with truth; `None` when it has none to offer.
    pub fn predict(&self, scene: &Scene) -> Option<Pose2> {
        match self {
            Self::RealJoiner => scene.truth.as_ref()?.joiner.map(|j| Pose2::new(j.x, j.y, j.yaw)),
            Self::Handcrafted => groupjoin_social::handcrafted(&scene.join_context().ok()?),
            Self::Regression(r) => r.predict(&scene.join_context().ok()?),
        }
    }

    /// `k` poses: the one pose repeated (the baselines do not sample).
    pub fn poses(&self, scene: &Scene, k: usize) -> Vec<Pose2> {
        self.predict(scene).map(|p| vec![p; k]).unwrap_or_default()
    }
}

/// The trained goal decoder as an oracle-group predictor: the scene's truth group, the
/// instruction embedded by the text encoder, `k` poses sampled from the energy map (or
/// its `k` lowest modes), each through the exact clearance check as the pipeline does.
#[derive(Debug)]
pub struct GoalPredictor {
    /// The goal decoder.
    pub model: GoalModel,
    /// The text encoder.
    pub text: TextEncoder,
    /// The learnt joiners' preference, added to conversations' maps when given.
    pub preference: Option<Preference>,
    /// Whether poses come only from cells the truth's rules accept
    /// ([`EnergyMap::restricted_to_rules`]), as the pipeline restricts them by the rules
    /// it infers; false scores the model's raw poses.
    pub rule_filter: bool,
}

impl GoalPredictor {
    /// The energy map of a scene's truth group.
    ///
    /// # Errors
    /// [`crate::DataError::Scene`] for a scene without truth, and the models' own.
    pub fn map(&self, scene: &Scene) -> Result<EnergyMap> {
        self.map_in(&scene.join_context()?, &scene.instruction)
    }

    fn map_in(&self, ctx: &JoinContext, instruction: &str) -> Result<EnergyMap> {
        let text = self.text.embed(instruction)?;
        let map = self.model.predict(&GoalInput::from_context(ctx, &text))?;
        match &self.preference {
            Some(p) if Preference::applies(Some(ctx.group.topology)) => {
                Ok(p.apply(&ctx.group.members, &ctx.others, &map)?)
            }
            _ => Ok(map),
        }
    }

    /// `k` sampled poses (seeded per scene from `seed` and the scene's name), or the `k`
    /// lowest modes when `samples` is false.
    ///
    /// # Errors
    /// As [`GoalPredictor::map`].
    pub fn poses(&self, scene: &Scene, k: usize, samples: bool, seed: u64) -> Result<Vec<Pose2>> {
        let ctx = scene.join_context()?;
        let mut map = self.map_in(&ctx, &scene.instruction)?;
        if self.rule_filter {
            map = map.restricted_to_rules(&scene.judge()?, true);
        }
        let clearance = Clearance::of_context(&ctx);
        let modes = clearance.modes(&map, map.modes(k));
        let poses = if samples {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ name_hash(&scene.name));
            clearance.samples(&map, map.sample(k, &mut rng), &modes)
        } else {
            modes
        };
        Ok(poses.into_iter().map(|p| p.pose).collect())
    }
}
