//! Which simulator a command's scenes come from: the first generator, the broad one
//! (issue 12's domain randomisation) or the broad one's shifted split.

use groupjoin::sim::{QueueFamily, SimParams, Split, Variation};
use groupjoin::social::Topology;

/// The generator flags shared by `simulate`, `eval grounding` and `train`.
#[derive(clap::Args, Debug, Clone, Default)]
#[command(group = clap::ArgGroup::new("breadth").args(["broad", "shifted"]).multiple(true))]
pub(crate) struct GeneratorArgs {
    /// The broad generator: formation families (queues of 2 to 20, 0.4 to 1.6 m apart,
    /// curved and L-shaped; circles, arcs, pairs, tables; rows and arcs with gaps),
    /// crowds of up to 60 people, parallel queues, bystanders at the target, unknown
    /// facings, 400+ templates and typos. Its in-distribution half.
    #[arg(long)]
    pub(crate) broad: bool,
    /// The broad generator's shifted split: held-out formation families (zig-zag and
    /// snaking queues, table sides, rings), templates, landmark labels and activities,
    /// and more typos. Never used for training or model selection.
    #[arg(long, conflicts_with = "shifted_queues")]
    pub(crate) shifted: bool,
    /// The first generator with targets from the held-out queue families (zig-zag and
    /// snaking), queues only for grounding.
    #[arg(long)]
    pub(crate) shifted_queues: bool,
    /// With `--broad` or `--shifted`: the chance that a conversation around a table
    /// stands at a long one, seated nearest its middle
    /// (`groupjoin_sim::Variation::long_tables`; 0, the default, gives the scenes as
    /// they were).
    #[arg(long, default_value_t = 0.0, value_parser = chance, requires = "breadth")]
    pub(crate) long_tables: f64,
    /// With `--broad` or `--shifted`: the chance that a group's landmark takes its label
    /// from another topology's pool of the split (a conversation by a ticket window), so
    /// that a label alone does not say what the people at it do
    /// (`groupjoin_sim::Variation::mixed_labels`; 0, the default, gives the scenes as
    /// they were).
    #[arg(long, default_value_t = 0.0, value_parser = chance, requires = "breadth")]
    pub(crate) mixed_labels: f64,
}

/// A probability in [0, 1].
fn chance(s: &str) -> Result<f64, String> {
    let p: f64 = s.parse().map_err(|e| format!("{s:?} is not a number: {e}"))?;
    if (0.0..=1.0).contains(&p) { Ok(p) } else { Err(format!("{p} is not a chance in [0, 1]")) }
}

impl GeneratorArgs {
    /// The broad generator's split, `None` for the first generator.
    pub(crate) fn split(&self) -> Option<Split> {
        if self.shifted {
            Some(Split::Shifted)
        } else if self.broad {
            Some(Split::InDistribution)
        } else {
            None
        }
    }

    /// Sets the flags' variation knobs in `v`.
    pub(crate) fn edit_variation(&self, v: &mut Variation) {
        v.long_tables = self.long_tables;
        v.mixed_labels = self.mixed_labels;
    }

    /// `params` with the flags' variation knobs.
    fn knobs(&self, params: SimParams) -> SimParams {
        params.with_variation(|v| self.edit_variation(v))
    }

    /// Settings for grounding scenes.
    pub(crate) fn grounding(&self) -> SimParams {
        match self.split() {
            Some(split) => self.knobs(SimParams::broad_grounding(split)),
            None if self.shifted_queues => SimParams {
                topologies: vec![Topology::Queue],
                queue_family: QueueFamily::Shifted,
                ..SimParams::grounding()
            },
            None => SimParams::grounding(),
        }
    }

    /// Settings for goal-prediction scenes (the robot a few metres from its target).
    pub(crate) fn goal(&self) -> SimParams {
        match self.split() {
            Some(split) => self.knobs(SimParams::broad(split)),
            None if self.shifted_queues => SimParams { queue_family: QueueFamily::Shifted, ..SimParams::default() },
            None => SimParams::default(),
        }
    }

    /// A name for reports.
    pub(crate) fn describe(&self) -> &'static str {
        match self.split() {
            Some(Split::Shifted) => "broad generator, shifted split",
            Some(Split::InDistribution) => "broad generator, in distribution",
            None if self.shifted_queues => "first generator, held-out queue families",
            None => "first generator",
        }
    }
}
