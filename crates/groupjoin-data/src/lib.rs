//! Training and evaluation inputs for groupjoin's two trained models (the paper's
//! sections "Hypothesis Ranking" and "Goal Prediction", and "Experiments" for the
//! oracle-group methods). Neither the evaluation crate (which measures) nor the command
//! line (which parses flags) builds data; this crate does:
//!
//! - [`goal`]: the goal decoder's energy and heading targets from the social rules, the
//!   queue-as-audience twins, instruction embeddings, and the per-epoch validation;
//! - [`appearance`]: dressed, rendered grounding scenes for the appearance cue;
//! - [`ranker`]: ranker samples from simulated grounding scenes, the true group first,
//!   spectral candidates and [`negatives`] that differ by a member or two;
//! - [`oracle`]: oracle-group predictors over scene files: the handcrafted rule, the
//!   regression, the trained decoder and the recorded joiner, for `eval poses` and
//!   `eval loo`.
//!
//! ```
//! use groupjoin_data::negatives::f1;
//! assert!((f1(&[1, 2], &[1, 2, 3]) - 0.8).abs() < 1e-6);
//! ```

pub mod appearance;
mod error;
pub mod goal;
pub mod negatives;
pub mod oracle;
pub mod ranker;

pub use error::{DataError, Result};

/// FNV-1a of a name: a stable per-scene seed offset, so that a scene's samples do not
/// depend on which other scenes run in the same call.
pub fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}
