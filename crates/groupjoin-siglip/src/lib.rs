//! The SigLIP2 image and text towers of the ranker (the paper's section "Hypothesis
//! Ranking": each hypothesis is scored by showing the SigLIP2 image tower the image with
//! its members highlighted, fused with the GeoEncoder by FiLM and compared with the text
//! embedding).
//!
//! [`Siglip::from_dir`] loads a Hugging Face directory (`config.json`,
//! `model.safetensors`, `tokenizer.json`) of a fixed-resolution SigLIP or SigLIP2
//! checkpoint (`google/siglip2-base-patch16-224`, ...; NaFlex variants are not
//! supported). [`preprocess::pixel_values`] prepares frames as Hugging Face does, and
//! [`highlight`] shows the tower one hypothesis at a time, all of a frame's hypotheses in
//! one batch. The text tower is candle-transformers' (its tensor names are Hugging
//! Face's); the vision tower is [`vision::VisionTower`], which takes attention biases.
//!
//! Parity with the reference implementation is tested at tensor level on a small,
//! randomly initialised checkpoint written by `fixtures/make_fixture.py` with the PyPI
//! `transformers` package (see the README).

pub mod highlight;
pub mod preprocess;
pub mod vision;

use std::path::{Path, PathBuf};

use candle_core::{D, DType, Device, Module, Tensor};
use candle_nn::VarBuilder;
use candle_transformers::models::siglip::{Config, TextModel};

pub use crate::highlight::{Highlight, PixelBox};
pub use crate::vision::VisionTower;

/// The environment variable naming a SigLIP2 directory when the caller gives none.
pub const DIR_VARIABLE: &str = "GROUPJOIN_SIGLIP2_DIR";

/// Everything that can go wrong loading or running the towers.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SiglipError {
    /// A file of the model directory could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// `config.json` is not a SigLIP configuration.
    #[error("{}: not a SigLIP configuration: {source}", path.display())]
    Config {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
    /// The tokenizer could not be loaded or could not encode.
    #[error("{}: tokenizer: {message}", path.display())]
    Tokenizer {
        /// `tokenizer.json`.
        path: PathBuf,
        /// What the tokenizers crate said.
        message: String,
    },
    /// No directory was given and [`DIR_VARIABLE`] is not set.
    #[error("no SigLIP2 directory: pass one or set {DIR_VARIABLE}")]
    NoDirectory,
    /// A frame could not be read.
    #[error("{}: {source}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// A tensor operation failed (a weight missing from the checkpoint, a wrong shape).
    #[error("SigLIP tensors: {0}")]
    Candle(#[from] candle_core::Error),
}

/// `Result` with [`SiglipError`].
pub type Result<T, E = SiglipError> = std::result::Result<T, E>;

/// A loaded SigLIP / SigLIP2 checkpoint: both towers, the logit scale and bias, and the
/// tokenizer.
#[derive(Debug)]
pub struct Siglip {
    /// The parsed `config.json`.
    pub config: Config,
    vision: VisionTower,
    text: TextModel,
    logit_scale: Tensor,
    logit_bias: Tensor,
    tokenizer: tokenizers::Tokenizer,
    tokenizer_path: PathBuf,
    /// Lower-case instructions before tokenizing, as SigLIP2's text tower was trained
    /// (default `true`).
    pub lowercase: bool,
    device: Device,
}

impl Siglip {
    /// Loads the Hugging Face directory `dir` (f32, on the CPU).
    ///
    /// # Errors
    /// [`SiglipError`] naming the file that is missing or malformed.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let path = dir.join("config.json");
        let text = std::fs::read_to_string(&path).map_err(|source| SiglipError::Io { path: path.clone(), source })?;
        let config: Config = serde_json::from_str(&text).map_err(|source| SiglipError::Config { path, source })?;
        let weights = dir.join("model.safetensors");
        if !weights.is_file() {
            let source = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
            return Err(SiglipError::Io { path: weights, source });
        }
        let device = groupjoin_nn::device();
        let vb = VarBuilder::from_tensors(candle_core::safetensors::load(&weights, &device)?, DType::F32, &device);
        let tokenizer_path = dir.join("tokenizer.json");
        let tokenizer = tokenizers::Tokenizer::from_file(&tokenizer_path)
            .map_err(|e| SiglipError::Tokenizer { path: tokenizer_path.clone(), message: e.to_string() })?;
        Ok(Self {
            vision: VisionTower::new(&config.vision_config, vb.pp("vision_model"))?,
            text: TextModel::new(&config.text_config, vb.pp("text_model"))?,
            logit_scale: vb.get(1, "logit_scale")?,
            logit_bias: vb.get(1, "logit_bias")?,
            config,
            tokenizer,
            tokenizer_path,
            lowercase: true,
            device,
        })
    }

    /// [`Siglip::from_dir`] on `dir`, else on [`DIR_VARIABLE`]'s value.
    ///
    /// # Errors
    /// [`SiglipError::NoDirectory`] when neither is given, else as [`Siglip::from_dir`].
    pub fn from_dir_or_env(dir: Option<&Path>) -> Result<Self> {
        match (dir, std::env::var_os(DIR_VARIABLE)) {
            (Some(d), _) => Self::from_dir(d),
            (None, Some(d)) => Self::from_dir(PathBuf::from(d)),
            (None, None) => Err(SiglipError::NoDirectory),
        }
    }

    /// The vision tower.
    pub fn vision(&self) -> &VisionTower {
        &self.vision
    }

    /// The tower's square input resolution.
    pub fn image_size(&self) -> usize {
        self.config.vision_config.image_size
    }

    /// Token ids `(B, L)` of `texts`, truncated and padded to the text tower's length with
    /// its pad id (Hugging Face's `padding="max_length"`).
    ///
    /// # Errors
    /// [`SiglipError::Tokenizer`].
    pub fn token_ids(&self, texts: &[&str]) -> Result<Tensor> {
        let cfg = &self.config.text_config;
        let len = cfg.max_position_embeddings;
        let mut ids = Vec::with_capacity(texts.len() * len);
        for text in texts {
            let text = if self.lowercase { text.to_lowercase() } else { (*text).to_owned() };
            let enc = self
                .tokenizer
                .encode(text, true)
                .map_err(|e| SiglipError::Tokenizer { path: self.tokenizer_path.clone(), message: e.to_string() })?;
            let mut row: Vec<u32> = enc.get_ids().iter().copied().take(len).collect();
            row.resize(len, cfg.pad_token_id);
            ids.extend(row);
        }
        Ok(Tensor::from_vec(ids, (texts.len(), len), &self.device)?)
    }

    /// Text embeddings `(B, D)` of token ids `(B, L)`, as Hugging Face's
    /// `get_text_features`.
    ///
    /// # Errors
    /// Candle's.
    pub fn text_features(&self, ids: &Tensor) -> Result<Tensor> {
        Ok(self.text.forward(ids)?)
    }

    /// Text embeddings `(B, D)` of `texts`.
    ///
    /// # Errors
    /// As [`Siglip::token_ids`].
    pub fn embed_texts(&self, texts: &[&str]) -> Result<Tensor> {
        self.text_features(&self.token_ids(texts)?)
    }

    /// Image embeddings `(B, D)` of pixel values `(B, 3, S, S)`.
    ///
    /// # Errors
    /// Candle's, and for a resolution other than the tower's.
    pub fn image_features(&self, pixels: &Tensor) -> Result<Tensor> {
        Ok(self.vision.forward(pixels)?)
    }

    /// The image-text logits `(texts, images)`: cosine similarity times
    /// `exp(logit_scale)` plus `logit_bias`, as Hugging Face's `logits_per_text`.
    ///
    /// # Errors
    /// Candle's, for embeddings of different widths.
    pub fn logits(&self, text: &Tensor, image: &Tensor) -> Result<Tensor> {
        let t = vision::l2_normalise(text)?;
        let i = vision::l2_normalise(image)?;
        let cos = t.matmul(&i.t()?)?;
        Ok(cos.broadcast_mul(&self.logit_scale.exp()?)?.broadcast_add(&self.logit_bias)?)
    }

    /// One image embedding per hypothesis `(H, D)` of one frame's `pixels (3, S, S)`,
    /// each hypothesis shown by `method` ([`VisionTower::hypothesis_features`]).
    ///
    /// # Errors
    /// Candle's.
    pub fn hypothesis_features(
        &self,
        pixels: &Tensor,
        hypotheses: &[Vec<PixelBox>],
        method: Highlight,
    ) -> Result<Tensor> {
        Ok(self.vision.hypothesis_features(pixels, hypotheses, method)?)
    }

    /// The zero-shot late fusion for a user with real SigLIP2 weights but no retrained
    /// ranker: each hypothesis's geometric score plus `weight` times its image
    /// embedding's cosine with the instruction's text embedding.
    ///
    /// # Errors
    /// Candle's, for a `geometric` of another length than the hypotheses.
    pub fn late_fusion(&self, geometric: &[f32], hypotheses: &Tensor, text: &Tensor, weight: f32) -> Result<Vec<f32>> {
        let cos = vision::l2_normalise(hypotheses)?.matmul(&vision::l2_normalise(text)?.t()?)?.squeeze(D::Minus1)?;
        let cos: Vec<f32> = cos.to_vec1()?;
        if cos.len() != geometric.len() {
            return Err(candle_core::Error::Msg(format!(
                "{} geometric scores for {} hypotheses",
                geometric.len(),
                cos.len()
            ))
            .into());
        }
        Ok(geometric.iter().zip(cos).map(|(g, c)| g + weight * c).collect())
    }
}

/// Reads a frame from a PNG file.
///
/// # Errors
/// [`SiglipError::Image`] naming the file.
pub fn load_frame(path: impl AsRef<Path>) -> Result<image::RgbImage> {
    let path = path.as_ref();
    Ok(image::open(path).map_err(|source| SiglipError::Image { path: path.to_owned(), source })?.to_rgb8())
}
