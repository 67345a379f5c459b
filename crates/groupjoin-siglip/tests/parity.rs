//! Parity with the reference implementation at tensor level, on the small randomly
//! initialised checkpoint `fixtures/tiny` that `fixtures/make_fixture.py` wrote with the
//! PyPI `transformers` package (its versions are in `fixtures/tiny/reference.json`).
//! The facade's `tests/siglip.rs` runs the same cases
//! (`cargo test --release --features siglip siglip`).

include!("cases/parity.rs");
