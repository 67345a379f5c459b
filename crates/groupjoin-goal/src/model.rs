//! The goal-prediction network (the paper's section "Goal Prediction" and its
//! architecture figure), candle style: [`Config`] + [`Model::new`] + [`Model::forward`].
//!
//! - **People Encoder**: each person token `(x, y, u, v)` (map units, canonical frame)
//!   through a two-layer MLP, plus an additive membership embedding (member / bystander,
//!   each with known or unknown facing);
//! - **FiLM conditioning**: the global scale (`ln s`, through its own small encoder) is
//!   concatenated with the instruction embedding into a condition vector that modulates
//!   the person features, `h (1 + delta_gamma) + beta`, and again the decoder bottleneck;
//! - the person features are pooled (members and bystanders separately, masked means) and
//!   **reshaped** into a `(bottleneck, size / 8, size / 8)` map (`(64, 6, 6)` with the
//!   shipped config) that a **transposed-convolution Pose Decoder** upsamples to
//!   `size x size` with 3 channels: energy, cos, sin.
//!
//! One deviation, for precision: the decoder also sees the scene raster of
//! [`crate::features`] (people, metric distances, attention, the occupancy / free-space
//! mask) through a small strided-convolution encoder whose levels are skip-connected into
//! the decoder (a U-Net). The paper's global vector alone cannot place a 0.7 m wide valid
//! band to within a cell.
//!
//! The convolutions run through [`groupjoin_nn::conv`], one matrix product per layer
//! with candle's weights and results, because candle's own CPU kernels are slow at these
//! small shapes.
//!
//! Shapes: `raster (B, CHANNELS, S, S)`, `people (B, P, 4)`, `membership (B, P)` u32,
//! `mask (B, P)`, `text (B, text_dim)`, `log_scale (B, 1)` -> `(B, 3, S, S)`, with `S` a
//! multiple of 8. Only differentiable ops are used (no fused layer norm, no
//! `softmax_last_dim`), so every weight trains; a test checks it.

use candle_core::{DType, Result, Tensor};
use candle_nn::{
    Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig, Embedding, Linear, Module, VarBuilder, embedding,
    linear,
};
use serde::{Deserialize, Serialize};

use groupjoin_nn::conv::{conv_transpose2d, conv2d};
use groupjoin_nn::layers::{film, masked_mean};

use crate::features::{CHANNELS, MEMBERSHIP_CODES, PERSON_FEATURES};

/// The network's configuration (`weights/goal/config.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Cells per side of the map (a multiple of 8; default: `48`, 0.1 m cells for a
    /// pair, 0.2 m for a queue of eight: trained in minutes on two cores).
    #[serde(default = "default_size")]
    pub size: usize,
    /// Half the map's side in units of the global scale (default: `3.0`).
    #[serde(default = "default_half")]
    pub half: f64,
    /// Person tokens kept (members first, then the nearest others; default: `32`).
    #[serde(default = "default_people")]
    pub max_people: usize,
    /// Width of the person features (default: `64`).
    #[serde(default = "default_person_dim")]
    pub person_dim: usize,
    /// Width of the instruction embedding (default: `384`, all-MiniLM-L6-v2).
    #[serde(default = "default_text_dim")]
    pub text_dim: usize,
    /// Channels of the first raster level; doubled twice going down (default: `10`; the
    /// first weights had `16`).
    #[serde(default = "default_base")]
    pub base: usize,
    /// Sampling temperature on the energy (default: `0.05`).
    #[serde(default = "default_temperature")]
    pub temperature: f64,
    /// Width of the condition vector (instruction + scale) that drives FiLM
    /// (default: `128`).
    #[serde(default = "default_cond_dim")]
    pub cond_dim: usize,
    /// Width of the global scale's encoding (default: `16`).
    #[serde(default = "default_scale_dim")]
    pub scale_dim: usize,
    /// Raster channels read, the first of [`crate::features::CHANNELS`] (default: `14`;
    /// `10`, [`crate::features::LEGACY_CHANNELS`], when a `config.json` leaves it out, as
    /// those written before the local channels did).
    #[serde(default = "legacy_channels")]
    pub channels: usize,
    /// Channels at the bottleneck, `size / 8` cells a side (default: `64`).
    #[serde(default = "default_bottleneck")]
    pub bottleneck: usize,
    /// Whether a queue given in line order is seen in its tail's frame
    /// ([`crate::frame::of_queue_tail`]) rather than the group's (default: `true`;
    /// `false` when a `config.json` leaves it out, as those written before it did).
    #[serde(default)]
    pub tail_frame: bool,
    /// With `tail_frame`, whether that frame's origin is the tail
    /// ([`crate::frame::of_queue_at_tail`]) rather than the group's centroid (default:
    /// `true`; `false` when a `config.json` leaves it out, as those written before it
    /// did). Without `tail_frame` it has no effect.
    #[serde(default)]
    pub tail_origin: bool,
    /// With `tail_frame`, how many members of a queue in line order, counted from its
    /// tail, the decoder reads as the group; the members ahead of them are read as other
    /// people ([`crate::features::Features::for_model`]). `0` (the default, and what a
    /// `config.json` without it means) reads the whole line.
    #[serde(default)]
    pub tail_window: usize,
}

fn default_size() -> usize {
    48
}
fn default_half() -> f64 {
    3.0
}
fn default_people() -> usize {
    32
}
fn default_person_dim() -> usize {
    64
}
fn default_text_dim() -> usize {
    groupjoin_nn::SENTENCE_DIM
}
fn default_cond_dim() -> usize {
    128
}
fn default_scale_dim() -> usize {
    16
}
fn default_bottleneck() -> usize {
    64
}
fn legacy_channels() -> usize {
    crate::features::LEGACY_CHANNELS
}
fn default_base() -> usize {
    10
}
fn default_temperature() -> f64 {
    0.05
}

impl Default for Config {
    fn default() -> Self {
        Self {
            size: default_size(),
            half: default_half(),
            max_people: default_people(),
            person_dim: default_person_dim(),
            text_dim: default_text_dim(),
            base: default_base(),
            temperature: default_temperature(),
            cond_dim: default_cond_dim(),
            scale_dim: default_scale_dim(),
            bottleneck: default_bottleneck(),
            channels: CHANNELS,
            tail_frame: true,
            tail_origin: true,
            tail_window: 0,
        }
    }
}

/// A batch of inputs as tensors.
#[derive(Debug, Clone)]
pub struct Batch {
    /// `(B, 10, S, S)`.
    pub raster: Tensor,
    /// `(B, P, 4)`.
    pub people: Tensor,
    /// `(B, P)`, u32.
    pub membership: Tensor,
    /// `(B, P)`, 1 for real tokens.
    pub mask: Tensor,
    /// `(B, P)`, 1 for member tokens.
    pub member_mask: Tensor,
    /// `(B, text_dim)`.
    pub text: Tensor,
    /// `(B, 1)`.
    pub log_scale: Tensor,
}

fn conv(cin: usize, cout: usize, stride: usize, vb: VarBuilder) -> Result<Conv2d> {
    candle_nn::conv2d(cin, cout, 3, Conv2dConfig { padding: 1, stride, ..Default::default() }, vb)
}

fn up(cin: usize, cout: usize, vb: VarBuilder) -> Result<ConvTranspose2d> {
    // Kernel 4, stride 2, padding 1 doubles the side exactly.
    candle_nn::conv_transpose2d(cin, cout, 4, ConvTranspose2dConfig { padding: 1, stride: 2, ..Default::default() }, vb)
}

/// The goal decoder.
#[derive(Debug)]
pub struct Model {
    cfg: Config,
    person_in: Linear,
    person_hidden: Linear,
    membership: Embedding,
    scale_enc: Linear,
    cond: Linear,
    film_person: Linear,
    film_bottleneck: Linear,
    to_map: Linear,
    e1: Conv2d,
    e2: Conv2d,
    e3: Conv2d,
    e4: Conv2d,
    b: Conv2d,
    u3: ConvTranspose2d,
    d3: Conv2d,
    u2: ConvTranspose2d,
    d2: Conv2d,
    u1: ConvTranspose2d,
    d1: Conv2d,
    out: Conv2d,
}

impl Model {
    /// Builds the model, its weights named under `vb`.
    pub fn new(cfg: &Config, vb: VarBuilder) -> Result<Self> {
        if !cfg.size.is_multiple_of(8) {
            candle_core::bail!("config.size must be a multiple of 8, got {}", cfg.size);
        }
        if !(1..=CHANNELS).contains(&cfg.channels) {
            candle_core::bail!("config.channels must be 1 to {CHANNELS}, got {}", cfg.channels);
        }
        let (p, c1) = (cfg.person_dim, cfg.base);
        let (c2, c3) = (2 * c1, 4 * c1);
        let (cond, scale, bottleneck) = (cfg.cond_dim, cfg.scale_dim, cfg.bottleneck);
        Ok(Self {
            person_in: linear(PERSON_FEATURES, p, vb.pp("people.input"))?,
            person_hidden: linear(p, p, vb.pp("people.hidden"))?,
            membership: embedding(MEMBERSHIP_CODES, p, vb.pp("people.membership"))?,
            scale_enc: linear(1, scale, vb.pp("scale"))?,
            cond: linear(cfg.text_dim + scale, cond, vb.pp("cond"))?,
            film_person: linear(cond, 2 * p, vb.pp("film.people"))?,
            film_bottleneck: linear(cond, 2 * bottleneck, vb.pp("film.bottleneck"))?,
            to_map: linear(2 * p, bottleneck * (cfg.size / 8).pow(2), vb.pp("to_map"))?,
            e1: conv(cfg.channels, c1, 1, vb.pp("enc1"))?,
            e2: conv(c1, c2, 2, vb.pp("enc2"))?,
            e3: conv(c2, c3, 2, vb.pp("enc3"))?,
            e4: conv(c3, bottleneck, 2, vb.pp("enc4"))?,
            b: conv(2 * bottleneck, bottleneck, 1, vb.pp("bottleneck"))?,
            u3: up(bottleneck, c3, vb.pp("up3"))?,
            d3: conv(2 * c3, c3, 1, vb.pp("dec3"))?,
            u2: up(c3, c2, vb.pp("up2"))?,
            d2: conv(2 * c2, c2, 1, vb.pp("dec2"))?,
            u1: up(c2, c1, vb.pp("up1"))?,
            d1: conv(2 * c1, c1, 1, vb.pp("dec1"))?,
            out: candle_nn::conv2d(c1, 3, 1, Conv2dConfig::default(), vb.pp("out"))?,
            cfg: cfg.clone(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// `(B, 3, S, S)`: energy, cos, sin (the heading channels are not normalised).
    pub fn forward(&self, x: &Batch) -> Result<Tensor> {
        let b = x.raster.dim(0)?;
        let s8 = self.cfg.size / 8;
        // Condition: instruction + encoded global scale.
        let scale = self.scale_enc.forward(&x.log_scale)?.relu()?;
        let cond = self.cond.forward(&Tensor::cat(&[&x.text, &scale], 1)?)?.relu()?;
        // People Encoder with additive membership embeddings, FiLM-modulated.
        let h = self.person_in.forward(&x.people)?.relu()?;
        let h = (self.person_hidden.forward(&h)? + self.membership.forward(&x.membership)?)?;
        let film_p = self.film_person.forward(&cond)?.unsqueeze(1)?; // (B, 1, 2p)
        let h = film(&h, &film_p, 2, self.cfg.person_dim)?.relu()?;
        let others = (&x.mask - &x.member_mask)?;
        let pooled = Tensor::cat(&[masked_mean(&h, &x.member_mask)?, masked_mean(&h, &others)?], 1)?;
        let bottleneck = self.cfg.bottleneck;
        let global = self.to_map.forward(&pooled)?.relu()?.reshape((b, bottleneck, s8, s8))?;
        // Raster encoder.
        let raster = if self.cfg.channels < x.raster.dim(1)? {
            x.raster.narrow(1, 0, self.cfg.channels)?.contiguous()?
        } else {
            x.raster.clone()
        };
        let e1 = conv2d(&self.e1, &raster)?.relu()?;
        let e2 = conv2d(&self.e2, &e1)?.relu()?;
        let e3 = conv2d(&self.e3, &e2)?.relu()?;
        let e4 = conv2d(&self.e4, &e3)?.relu()?;
        // Bottleneck with FiLM from the condition.
        let z = conv2d(&self.b, &Tensor::cat(&[&e4, &global], 1)?)?;
        let film_b = self.film_bottleneck.forward(&cond)?.unsqueeze(2)?.unsqueeze(3)?; // (B, 2C, 1, 1)
        let z = film(&z, &film_b, 1, bottleneck)?.relu()?;
        // Transposed-convolution Pose Decoder with skips.
        let y = conv_transpose2d(&self.u3, &z)?.relu()?;
        let y = conv2d(&self.d3, &Tensor::cat(&[&y, &e3], 1)?)?.relu()?;
        let y = conv_transpose2d(&self.u2, &y)?.relu()?;
        let y = conv2d(&self.d2, &Tensor::cat(&[&y, &e2], 1)?)?.relu()?;
        let y = conv_transpose2d(&self.u1, &y)?.relu()?;
        let y = conv2d(&self.d1, &Tensor::cat(&[&y, &e1], 1)?)?.relu()?;
        self.out.forward(&y)
    }
}

/// Training loss: mean squared error of the energy over free cells, plus the squared
/// error of (cos, sin) weighted towards the joinable region.
///
/// `target (B, 3, S, S)`: energy, cos, sin; `weight (B, 2, S, S)`: energy weight (0 on
/// blocked cells), heading weight.
pub fn loss(pred: &Tensor, target: &Tensor, weight: &Tensor) -> Result<Tensor> {
    let we = weight.narrow(1, 0, 1)?;
    let wh = weight.narrow(1, 1, 1)?;
    let de = (pred.narrow(1, 0, 1)? - target.narrow(1, 0, 1)?)?.sqr()?;
    let dh = (pred.narrow(1, 1, 2)? - target.narrow(1, 1, 2)?)?.sqr()?.sum_keepdim(1)?;
    let e = (de * &we)?.sum_all()? / (we.sum_all()?.to_dtype(DType::F32)?.to_scalar::<f32>()? as f64 + 1e-6);
    let h = (dh * &wh)?.sum_all()? / (wh.sum_all()?.to_dtype(DType::F32)?.to_scalar::<f32>()? as f64 + 1e-6);
    e? + h?
}
