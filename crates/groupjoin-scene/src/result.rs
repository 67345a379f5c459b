//! The `groupjoin.result/1` document: what `join_goal` answers for one scene
//! (`scene-format.md`).

use std::path::Path;

use groupjoin_geometry::PersonId;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::load::parse_versioned;
use crate::scene::Topology;

/// The schema string of a result.
pub const RESULT_SCHEMA: &str = "groupjoin.result/1";

/// One joining pose in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ResultPose {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians in (-pi, pi].
    pub yaw: f64,
    /// The predictor's energy there (lower is better); absent for predictors without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<f64>,
}

/// A ranked candidate group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RankedHypothesis {
    /// Member ids.
    pub members: Vec<PersonId>,
    /// The ranker's score (higher is better).
    pub score: f64,
}

/// Wall time per stage, milliseconds; a stage that did not run is absent.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Timing {
    /// People placement and occupancy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub project: Option<f64>,
    /// Hypothesis generation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hypotheses: Option<f64>,
    /// Ranking.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ranking: Option<f64>,
    /// Goal prediction and pose extraction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<f64>,
    /// The whole query.
    pub total: f64,
}

/// The answer for one scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JoinResult {
    /// Always [`RESULT_SCHEMA`].
    pub schema: String,
    /// The scene's name.
    pub scene: String,
    /// The grounded member ids.
    pub group: Vec<PersonId>,
    /// The topology the pipeline believes the group has; `null` when unknown.
    pub topology: Option<Topology>,
    /// Joining poses: K samples, or the modes lowest energy first.
    pub poses: Vec<ResultPose>,
    /// Every ranked candidate, best first.
    #[serde(default)]
    pub hypotheses: Vec<RankedHypothesis>,
    /// Stage timings.
    #[serde(default)]
    pub timing_ms: Timing,
    /// How sure the grounding is; absent with `--oracle-group` and for the baselines.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grounding: Option<Grounding>,
}

/// The grounding's verdict: the calibrated probability that `group` is exactly the
/// group the instruction names, and whether any candidate fits at all.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grounding {
    /// The calibrated probability, in `[0, 1]`.
    pub probability: f64,
    /// `ok`, or `no_group_fits` (then `group` and `poses` are empty).
    pub status: GroundingStatus,
}

/// Whether a candidate fits the instruction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GroundingStatus {
    /// The best candidate fits: `group` is the answer.
    Ok,
    /// No candidate fits (the asked-for group is not in view).
    NoGroupFits,
}

impl GroundingStatus {
    /// The name the result format uses (`ok`, `no_group_fits`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::NoGroupFits => "no_group_fits",
        }
    }
}

impl JoinResult {
    /// Parses one JSON line, checking the schema; `file` names the source in errors.
    pub fn from_json(file: &Path, text: &str) -> Result<Self> {
        parse_versioned(file, text, RESULT_SCHEMA)
    }

    /// One JSON line.
    pub fn to_json_line(&self) -> String {
        serde_json::to_string(self).expect("a result always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_names_are_the_serialised_ones() {
        for s in [GroundingStatus::Ok, GroundingStatus::NoGroupFits] {
            assert_eq!(serde_json::to_string(&s).unwrap(), format!("\"{}\"", s.as_str()));
        }
    }
}
