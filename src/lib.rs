//! groupjoin: language-guided robot group joining.
#![doc = "Re-exports the crates of the workspace; see the README."]
pub use groupjoin_geometry as geometry;
pub use groupjoin_scene as scene;
