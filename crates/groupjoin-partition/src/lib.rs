//! Candidate social groups for an observation of people: the hypothesis generator of
//! the paper "Where Should I Join?" (section "Hypothesis Generation"). Rather than
//! ranking all `2^N - 1 - N` subsets, it proposes a compact, structured set by recursive
//! spectral bisection of a self-tuning affinity graph (Zelnik-Manor & Perona 2004), with a
//! sweep of thresholds over each Fiedler vector instead of one zero-crossing cut.
//!
//! In the workspace it sits on `groupjoin-geometry` only.
//!
//! - [`HypothesisParams`]: the parameters (builder, checked into
//!   [`ValidHypothesisParams`]);
//! - [`ValidHypothesisParams::generate`]: people in, [`HypothesisSet`] out;
//! - [`hypotheses`]: the same with the defaults;
//! - [`single_linkage`], [`with_single_linkage`], [`spectral_and_linkage`]: the merges of the single-linkage
//!   dendrogram, which the end-to-end pipeline ranks together with the spectral set;
//! - [`queue_chains`]: queues found as chains of people each facing the back of the one
//!   ahead (curved, L-shaped, unevenly spaced, through unknown facings);
//! - [`attending_core`], [`facing_core`], [`with_attending`]: a candidate
//!   without the members who attend elsewhere (a passer-by right behind an audience), or
//!   who do not face where the others face (a bystander in a crowd);
//! - [`pipeline_candidates`]: all of them, as the pipeline ranks them.
//!
//! The algorithm and its choices (which cut the recursion follows, disconnected graphs,
//! coincident people) are documented in [`spectral`].
//!
//! ```
//! use groupjoin_geometry::{math::Point2, Person};
//! use groupjoin_partition::{hypotheses, HypothesisParams};
//!
//! // Two conversations of three, 6 m apart.
//! let at = |id, x, y| Person::new(id, Point2::new(x, y), None);
//! let people = [at(0, 0.0, 0.0), at(1, 1.0, 0.0), at(2, 0.5, 0.8),
//!               at(3, 6.0, 0.0), at(4, 7.0, 0.0), at(5, 6.5, 0.8)];
//! let set = hypotheses(&people)?;
//! assert!(set.contains(&[0, 1, 2]) && set.contains(&[3, 4, 5]));
//! assert!(set.iter().all(|h| h.len() >= 2));
//!
//! let coarse = HypothesisParams::paper().intervals(2).check()?;
//! assert!(coarse.generate(&people)?.len() <= set.len());
//! # Ok::<(), groupjoin_partition::PartitionError>(())
//! ```
//!
//! ## Limitations
//! Groups are found from geometry (and facing) alone: two groups standing closer to
//! each other than their own members are hard to separate, and the instruction does not
//! steer the proposals; that is the ranker's job.

pub mod attending;
pub mod chains;
mod error;
pub mod fixtures;
pub mod linkage;
mod params;
pub mod spectral;

pub use attending::{AttendingParams, attending_core, face_to_face_closure, facing_core};
pub use chains::{ChainParams, chain_order, continue_queue, queue_chains};
pub use error::{PartitionError, Result};
pub use fixtures::{AtFixture, fixture_closure};
pub use linkage::{
    pipeline_candidates, single_linkage, spectral_and_linkage, with_attending, with_chains, with_single_linkage,
};
pub use params::{Affinity, HypothesisParams, ValidHypothesisParams};
pub use spectral::{Hypothesis, HypothesisSet};

use groupjoin_geometry::Person;

/// Hypotheses with the default parameters.
pub fn hypotheses(people: &[Person]) -> Result<HypothesisSet> {
    HypothesisParams::new().check()?.generate(people)
}

/// The types most users need.
pub mod prelude {
    #[doc(no_inline)]
    pub use crate::{Affinity, HypothesisParams, HypothesisSet, PartitionError, hypotheses};
}

/// The people in id order: every generator starts from it, so that the candidates do not
/// depend on the order in which a tracker lists people.
pub(crate) fn by_id(people: &[groupjoin_geometry::Person]) -> Vec<groupjoin_geometry::Person> {
    let mut sorted = people.to_vec();
    sorted.sort_by_key(|p| p.id);
    sorted
}
