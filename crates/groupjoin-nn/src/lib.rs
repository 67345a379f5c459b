//! Model and training plumbing that groupjoin's networks share, so that each model crate
//! holds only its architecture and its loss (the paper's sections "Hypothesis Ranking"
//! and "Goal Prediction" train two such networks).
//!
//! - [`layers`]: layer norm written with differentiable ops, FiLM, masked mean pooling
//!   (candle 0.11's fused layer norm and `softmax_last_dim` have no backward);
//! - [`conv`]: 3 × 3 and transposed 4 × 4 convolutions as one matrix product each,
//!   with candle's weights and results (candle 0.11's CPU kernels are slow at these
//!   small shapes);
//! - [`dir`]: a model directory (`config.json` + `model.safetensors`), loaded and
//!   saved with errors that name the file, and two such directories blended in weight
//!   space (a fine-tuned model and its start, WiSE-FT);
//! - [`train`]: options with documented defaults, seeded initialisation, resume from
//!   the newest checkpoint, the cosine schedule, the JSON-lines log, a progress bar.
//!
//! Training lives here rather than behind a feature: it adds only `rand`, `indicatif` and
//! `serde_json`, which the model crates need anyway, and both models' `train` modules use
//! it.
//!
//! **Threads.** Every model runs on [`device`], the CPU. candle's CPU kernels run on
//! rayon's global pool and gemm's own threads, both sized by `RAYON_NUM_THREADS` (all
//! cores by default). One query already uses every core; several threads querying at once
//! share those pools rather than multiplying them, which is why the facade's `Pipeline`
//! serialises its model passes (see its docs).
//!
//! ```
//! use groupjoin_nn::layers::LayerNorm;
//! use candle_core::{Device, Tensor};
//!
//! let vb = candle_nn::VarBuilder::zeros(candle_core::DType::F32, &Device::Cpu);
//! let norm = LayerNorm::new(4, vb)?;
//! let y = norm.forward(&Tensor::new(&[[1f32, 2.0, 3.0, 4.0]], &Device::Cpu)?)?;
//! assert_eq!(y.dims(), &[1, 4]);
//! # Ok::<(), candle_core::Error>(())
//! ```

pub mod conv;
pub mod dir;
mod error;
pub mod layers;
pub mod train;

pub use error::{NnError, Result};

/// Width of the sentence embeddings every model reads: all-MiniLM-L6-v2's 384
/// (`groupjoin_text::EMBEDDING_DIM` is this number).
pub const SENTENCE_DIM: usize = 384;

/// The device every groupjoin model runs on: the CPU (the robots we build for have no
/// GPU to spare, and the latency budget is met on two cores).
pub fn device() -> candle_core::Device {
    candle_core::Device::Cpu
}
