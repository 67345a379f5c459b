//! The SigLIP2 towers through the facade's `siglip` feature: the parity tests of
//! `crates/groupjoin-siglip/tests/parity.rs`, so that
//! `cargo test --release --features siglip siglip` runs them.
#![cfg(feature = "siglip")]

include!("../crates/groupjoin-siglip/tests/cases/parity.rs");
