//! Sentence embeddings for groupjoin's instructions: the frozen pretrained
//! all-MiniLM-L6-v2 sentence encoder (sentence-transformers, Apache-2.0) on candle, shared
//! by the ranker and the goal decoder (the paper conditions both on the instruction:
//! sections "Hypothesis Ranking" and "Goal Prediction").
//!
//! In the workspace it sits on `groupjoin-nn` only (model directories, the sentence
//! width).
//!
//! [`TextEncoder::from_dir`] loads `config.json`, `model.safetensors` and
//! `tokenizer.json` from a directory (the shipped copy is `weights/text-encoder/`, f16
//! weights widened to f32 on load). [`TextEncoder::embed`] gives the sentence embedding
//! exactly as sentence-transformers computes it for this model: mean of the last hidden
//! states over the attention mask, then L2 normalisation. [`TextEncoder::encode`] also
//! returns the token states, for cross-attention.
//!
//! ```no_run
//! use groupjoin_text::TextEncoder;
//! let enc = TextEncoder::from_dir("weights/text-encoder")?;
//! let a = enc.embed("join the queue at the coffee stall")?;
//! let b = enc.embed("get in line for coffee")?;
//! let c = enc.embed("watch the street performer")?;
//! assert!(groupjoin_text::cosine(&a, &b) > groupjoin_text::cosine(&a, &c));
//! # Ok::<(), groupjoin_text::TextError>(())
//! ```
//!
//! The tokenizer's own padding to 128 tokens is switched off: one instruction is encoded
//! at its own length (about 8x cheaper), and batches are padded to their longest member.
//!
//! ## Limitations
//! English only; inputs longer than 256 word pieces are truncated, as the original does.

mod cache;
pub mod colours;
pub mod slips;

use std::path::{Path, PathBuf};

pub use cache::{DEFAULT_CAPACITY, EmbeddingCache};

use candle_core::{DType, Device, IndexOp, Tensor};
use candle_nn::VarBuilder;
use candle_transformers::models::bert::{BertModel, Config};
use tokenizers::{PaddingParams, PaddingStrategy, Tokenizer, TruncationParams};

/// Dimension of the embeddings.
pub const EMBEDDING_DIM: usize = groupjoin_nn::SENTENCE_DIM;
/// Longest input, in word pieces (sentence-transformers' `max_seq_length` for this model).
pub const MAX_TOKENS: usize = 256;

/// Everything that can go wrong loading or running the encoder.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TextError {
    /// A model file is missing or malformed (`config.json`, `model.safetensors`).
    #[error(transparent)]
    Model(#[from] groupjoin_nn::NnError),
    /// `tokenizer.json` could not be read.
    #[error("{}: {source}", file.display())]
    TokenizerFile {
        /// The file.
        file: PathBuf,
        /// The tokenizer's error.
        #[source]
        source: tokenizers::Error,
    },
    /// The tokenizer failed on an input.
    #[error("tokenizer: {source}")]
    Tokenizer {
        /// The tokenizer's error.
        #[source]
        source: tokenizers::Error,
    },
    /// A tensor operation failed (a weight missing or of the wrong shape, typically).
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// The input holds no text.
    #[error("the instruction is empty")]
    Empty,
}

/// `Result` with [`TextError`].
pub type Result<T, E = TextError> = std::result::Result<T, E>;

/// An encoded instruction.
#[derive(Debug, Clone)]
pub struct TextEncoding {
    /// The sentence embedding, L2-normalised, `[EMBEDDING_DIM]`.
    pub embedding: Vec<f32>,
    /// The last hidden state of every token (with `[CLS]` and `[SEP]`), `(tokens, 384)`.
    pub tokens: Tensor,
}

/// The frozen sentence encoder.
#[derive(Debug)]
pub struct TextEncoder {
    model: BertModelDebug,
    tokenizer: Tokenizer,
    device: Device,
}

/// `BertModel` does not implement `Debug`.
struct BertModelDebug(BertModel);

impl std::fmt::Debug for BertModelDebug {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BertModel(all-MiniLM-L6-v2)")
    }
}

impl TextEncoder {
    /// Loads the encoder from a directory with `config.json`, `model.safetensors` and
    /// `tokenizer.json`, on the CPU.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        Self::from_dir_on(dir, &Device::Cpu)
    }

    /// As [`TextEncoder::from_dir`], on a given device.
    pub fn from_dir_on(dir: impl AsRef<Path>, device: &Device) -> Result<Self> {
        let dir = dir.as_ref();
        let config: Config = groupjoin_nn::dir::read_config(dir)?;
        let file = dir.join(groupjoin_nn::dir::WEIGHTS_FILE);
        // Read into memory rather than mmap: no unsafe, and the file is small.
        let bytes = std::fs::read(&file).map_err(|source| groupjoin_nn::NnError::Io { file: file.clone(), source })?;
        let vb = VarBuilder::from_buffered_safetensors(bytes, DType::F32, device)
            .map_err(|source| groupjoin_nn::NnError::Weights { file, source })?;
        let model = BertModel::load(vb, &config)?;
        let file = dir.join("tokenizer.json");
        let mut tokenizer =
            Tokenizer::from_file(&file).map_err(|source| TextError::TokenizerFile { file: file.clone(), source })?;
        tokenizer.with_padding(Some(PaddingParams { strategy: PaddingStrategy::BatchLongest, ..Default::default() }));
        tokenizer
            .with_truncation(Some(TruncationParams { max_length: MAX_TOKENS, ..Default::default() }))
            .map_err(|source| TextError::TokenizerFile { file, source })?;
        Ok(Self { model: BertModelDebug(model), tokenizer, device: device.clone() })
    }

    /// The sentence embedding of one text.
    pub fn embed(&self, text: &str) -> Result<Vec<f32>> {
        Ok(self.encode(text)?.embedding)
    }

    /// Embedding and token states of one text.
    pub fn encode(&self, text: &str) -> Result<TextEncoding> {
        let mut batch = self.encode_batch(&[text])?;
        Ok(batch.pop().expect("one input, one output"))
    }

    /// Embeddings and token states of several texts in one forward pass (padded to the
    /// longest; padding never reaches the outputs).
    pub fn encode_batch(&self, texts: &[&str]) -> Result<Vec<TextEncoding>> {
        if texts.iter().any(|t| t.trim().is_empty()) {
            return Err(TextError::Empty);
        }
        let encodings =
            self.tokenizer.encode_batch(texts.to_vec(), true).map_err(|source| TextError::Tokenizer { source })?;
        let rows = encodings.len();
        let len = encodings.iter().map(|e| e.get_ids().len()).max().unwrap_or(0);
        let flat = |f: &dyn Fn(&tokenizers::Encoding) -> &[u32]| -> Vec<u32> {
            encodings.iter().flat_map(|e| f(e).iter().copied()).collect()
        };
        let ids = Tensor::from_vec(flat(&|e| e.get_ids()), (rows, len), &self.device)?;
        let types = Tensor::from_vec(flat(&|e| e.get_type_ids()), (rows, len), &self.device)?;
        let mask = Tensor::from_vec(flat(&|e| e.get_attention_mask()), (rows, len), &self.device)?;
        let hidden = self.model.0.forward(&ids, &types, Some(&mask))?; // (rows, len, 384)
        let maskf = mask.to_dtype(DType::F32)?.unsqueeze(2)?;
        let summed = hidden.broadcast_mul(&maskf)?.sum(1)?;
        let counts = maskf.sum(1)?;
        let mean = summed.broadcast_div(&counts)?;
        let norm = mean.sqr()?.sum_keepdim(1)?.sqrt()?.clamp(1e-12, f32::MAX)?;
        let pooled = mean.broadcast_div(&norm)?;
        let mut out = Vec::with_capacity(rows);
        for (r, e) in encodings.iter().enumerate() {
            let n = e.get_attention_mask().iter().filter(|&&m| m == 1).count();
            out.push(TextEncoding { embedding: pooled.i(r)?.to_vec1()?, tokens: hidden.i(r)?.narrow(0, 0, n)? });
        }
        Ok(out)
    }
}

/// Cosine similarity of two vectors (0 when either is zero).
pub fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
    let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
    if na == 0.0 || nb == 0.0 { 0.0 } else { dot / (na * nb) }
}
