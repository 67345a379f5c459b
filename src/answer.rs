//! The answer to one query: the grounded group, its topology, every ranked candidate,
//! the energy map and the joining poses (the paper's section "Method", its output).

use groupjoin_geometry::PersonId;
use groupjoin_goal::{EnergyMap, ScoredPose};
use groupjoin_scene::{Grounding, JoinResult, RESULT_SCHEMA, RankedHypothesis, ResultPose, Timing, Topology};

/// Per-stage wall time of one query, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    /// People placement.
    pub project: f64,
    /// Candidate generation (0 for [`Pipeline::join_group`](crate::Pipeline::join_group)).
    pub hypotheses: f64,
    /// Encoding the instruction and landmark labels.
    pub text: f64,
    /// Ranking (0 for [`Pipeline::join_group`](crate::Pipeline::join_group)).
    pub ranking: f64,
    /// Goal prediction and pose extraction.
    pub goal: f64,
    /// The whole query.
    pub total: f64,
}

/// How many poses to extract, the sampling seed, and the group's topology when the
/// caller knows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JoinOptions {
    /// Distinct low-energy modes (default: `5`).
    pub modes: usize,
    /// Poses sampled from the predicted distribution (default: `10`).
    pub samples: usize,
    /// Seed of the sampling (default: `0`).
    pub seed: u64,
    /// The group's topology for [`Pipeline::join_group`](crate::Pipeline::join_group)
    /// (default: `None`; grounding sets the ranker's): with it, the rules of that topology
    /// over the members in the order given (a queue's head first) are trusted, so poses
    /// come from the cells they accept with the heading they ask for, every pose carries
    /// its check, and a conversation's map gets the joiners' preference.
    pub topology: Option<Topology>,
}

impl Default for JoinOptions {
    fn default() -> Self {
        Self { modes: 5, samples: 10, seed: 0, topology: None }
    }
}

/// The answer to one query. It serialises (serde) whole, the energy map's channels
/// included; [`JoinGoal::to_result`] gives the smaller `groupjoin.result/1` record.
#[derive(Debug, Clone, serde::Serialize)]
pub struct JoinGoal {
    /// The grounded group's member ids: a queue's in line order, head first (inferred from
    /// their positions and facings when grounded), others in id order.
    pub group: Vec<PersonId>,
    /// Its topology: the ranker's, or the caller's [`JoinOptions::topology`] for
    /// [`Pipeline::join_group`](crate::Pipeline::join_group).
    pub topology: Option<Topology>,
    /// The ranker's probabilities of queue, conversation, audience.
    pub topology_probs: Option<[f32; Topology::COUNT]>,
    /// Every candidate with its score, best first (empty from [`Pipeline::join_group`](crate::Pipeline::join_group)).
    pub hypotheses: Vec<RankedHypothesis>,
    /// The energy-orientation map.
    pub map: EnergyMap,
    /// The distinct low-energy modes, lowest first. Like the samples, each has passed the
    /// exact check against the obstacle shapes and everyone's clearance
    /// ([`groupjoin_goal::clearance`]): moved to free space, or dropped; none lies where the
    /// decoder's energy is above [`groupjoin_goal::ENERGY_CUTOFF`]; and each carries its
    /// check against the topology's rules (`check`: valid, or the rule it breaks) when
    /// the topology is known.
    pub modes: Vec<ScoredPose>,
    /// Poses sampled from the map, lowest energy first (repeats allowed).
    pub samples: Vec<ScoredPose>,
    /// Stage timings.
    pub timing: StageTimes,
    /// How sure the grounding is: the calibrated probability that `group` is exactly the
    /// group the instruction names, and `no_group_fits` when no candidate fits it (the
    /// asked-for group is not in view). Then `group`, `modes` and `samples` are empty,
    /// and `map` is the best-ranked candidate's, for inspection only. `None` from
    /// [`Pipeline::join_group`](crate::Pipeline::join_group), which does not ground.
    pub grounding: Option<Grounding>,
}

impl JoinGoal {
    /// Whether a group was grounded (false when no candidate fits the instruction).
    pub fn found(&self) -> bool {
        !self.group.is_empty()
    }

    /// The lowest-energy pose.
    pub fn best(&self) -> Option<&ScoredPose> {
        self.modes.first()
    }

    /// As a `groupjoin.result/1` record: the samples as poses when there are any, else
    /// the modes; either way lowest energy first, so `poses[0]` is the lowest-energy
    /// pose returned.
    pub fn to_result(&self, scene: &str) -> JoinResult {
        let poses = if self.samples.is_empty() { &self.modes } else { &self.samples };
        let t = &self.timing;
        let ranked = !self.hypotheses.is_empty();
        JoinResult {
            schema: RESULT_SCHEMA.to_owned(),
            scene: scene.to_owned(),
            group: self.group.clone(),
            topology: self.topology,
            poses: poses
                .iter()
                .map(|p| ResultPose { x: p.pose.x, y: p.pose.y, yaw: p.pose.yaw, energy: Some(f64::from(p.energy)) })
                .collect(),
            hypotheses: self.hypotheses.clone(),
            timing_ms: Timing {
                project: Some(t.project),
                hypotheses: ranked.then_some(t.hypotheses),
                // The text encoding serves both models; it is counted with the ranking.
                ranking: ranked.then_some(t.text + t.ranking),
                goal: Some(if ranked { t.goal } else { t.text + t.goal }),
                total: t.total,
            },
            grounding: self.grounding,
        }
    }
}
