//! Evaluation for groupjoin, one implementation that every tool, test and benchmark
//! calls (`metrics.md`; the paper's section "Experiments").
//!
//! - [`fformation`]: the real F-formation recordings (CoffeeBreak, Cocktail Party, GDet,
//!   Synth);
//! - [`groups`]: GCFF group matching, detection precision/recall/F1, hypothesis hits;
//! - [`validity`]: the joining-pose validity rules; [`table`]: their rates over K
//!   samples in the paper's Table II layout;
//! - [`poses`]: scoring joining poses of baselines or result files over scene sets;
//! - [`picture`]: validity maps and scene drawings as PNG;
//! - [`goal_targets`]: the goal decoder's training targets from the rules;
//! - [`baselines`]: the handcrafted F-formation rule and the per-size regression;
//! - [`hypotheses`]: hypothesis recall of the spectral generator and its references
//!   (connected components at the same budget, the exhaustive ceiling).
//!
//! ```
//! use groupjoin_eval::groups::{gcff_match, T_CARDINALITY};
//! assert!(gcff_match(&[1, 2], &[1, 2, 3], T_CARDINALITY));
//! ```

pub mod baselines;
mod error;
pub mod fformation;
pub mod goal_targets;
pub mod grounding;
pub mod groups;
pub mod hypotheses;
pub mod picture;
pub mod poses;
pub mod table;
pub mod validity;

pub use error::{EvalError, Result};
