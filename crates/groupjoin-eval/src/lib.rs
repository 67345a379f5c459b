//! Evaluation for groupjoin, one implementation that every tool, test and benchmark
//! calls (`metrics.md`; the paper's section "Experiments"). A leaf that measures: it
//! depends on no model crate, and methods reach it as closures or result files.
//!
//! - [`fformation`]: the real F-formation recordings (CoffeeBreak, Cocktail Party, GDet,
//!   Synth);
//! - [`groups`]: GCFF group matching, detection precision/recall/F1, hypothesis hits;
//! - [`table`]: validity rates over K samples in the paper's Table II layout (the rules
//!   themselves are `groupjoin-social`'s, which every crate shares);
//! - [`poses`]: scoring joining poses of any method or result file over scene sets;
//! - [`navigation`]: closed-loop trials' SR, CR, NT and PSV;
//! - [`picture`]: validity maps, energy maps and scene drawings as PNG;
//! - [`hypotheses`]: hypothesis recall of the spectral generator and its references
//!   (connected components at the same budget, the exhaustive ceiling).
//!
//! ```
//! use groupjoin_eval::groups::{gcff_match, T_CARDINALITY};
//! assert!(gcff_match(&[1, 2], &[1, 2, 3], T_CARDINALITY));
//! ```

mod error;
pub mod fformation;
pub mod grounding;
pub mod groups;
pub mod hypotheses;
pub mod navigation;
pub mod picture;
pub mod poses;
pub mod table;

pub use error::{EvalError, Result};
