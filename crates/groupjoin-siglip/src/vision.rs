//! The SigLIP vision tower (the paper's section "Hypothesis Ranking" scores each
//! hypothesis with the SigLIP2 image tower), written out so that attention can take an
//! additive bias: candle-transformers' tower takes no mask and keeps its encoder private.
//! Tensor names are Hugging Face's (`vision_model.embeddings.patch_embedding`,
//! `vision_model.encoder.layers.N.self_attn.{q,k,v,out}_proj`, `vision_model.post_layernorm`,
//! `vision_model.head.*`), so a checkpoint loads as it is; with no bias it computes
//! exactly what the stock tower does (a test checks).

use candle_core::{D, IndexOp, Module, Result, Tensor};
use candle_nn::{Conv2d, Conv2dConfig, LayerNorm, Linear, VarBuilder, conv2d, layer_norm, linear};
use candle_transformers::models::siglip::VisionConfig;

use crate::highlight::{self, Highlight, PixelBox};

/// Multi-head attention of queries over keys and values, with an optional additive bias
/// on the logits, broadcast over `(B, heads, Nq, Nk)`.
#[derive(Debug, Clone)]
struct Attention {
    q: Linear,
    k: Linear,
    v: Linear,
    out: Linear,
    heads: usize,
    /// Divide the logits by sqrt(head width) (PyTorch's packed attention) rather than
    /// multiply by its inverse (Hugging Face's encoder): the last bits differ.
    divide: bool,
}

impl Attention {
    /// Separate projections (the encoder's `self_attn.{q,k,v,out}_proj`).
    fn new(cfg: &VisionConfig, vb: VarBuilder) -> Result<Self> {
        let h = cfg.hidden_size;
        Ok(Self {
            q: linear(h, h, vb.pp("q_proj"))?,
            k: linear(h, h, vb.pp("k_proj"))?,
            v: linear(h, h, vb.pp("v_proj"))?,
            out: linear(h, h, vb.pp("out_proj"))?,
            heads: cfg.num_attention_heads,
            divide: false,
        })
    }

    /// PyTorch's packed `nn.MultiheadAttention` (the pooling head's `in_proj_*`).
    fn packed(cfg: &VisionConfig, vb: VarBuilder) -> Result<Self> {
        let h = cfg.hidden_size;
        let w = vb.get((3 * h, h), "in_proj_weight")?.chunk(3, 0)?;
        let b = vb.get(3 * h, "in_proj_bias")?.chunk(3, 0)?;
        let part = |i: usize| Linear::new(w[i].clone(), Some(b[i].clone()));
        let out = linear(h, h, vb.pp("out_proj"))?;
        Ok(Self { q: part(0), k: part(1), v: part(2), out, heads: cfg.num_attention_heads, divide: true })
    }

    fn forward(&self, q: &Tensor, kv: &Tensor, bias: Option<&Tensor>) -> Result<Tensor> {
        let (b, nq, d) = q.dims3()?;
        let nk = kv.dim(1)?;
        let dh = d / self.heads;
        let split = |t: Tensor, n: usize| t.reshape((b, n, self.heads, dh))?.transpose(1, 2)?.contiguous();
        let qh = split(self.q.forward(q)?, nq)?;
        let kh = split(self.k.forward(kv)?, nk)?;
        let vh = split(self.v.forward(kv)?, nk)?;
        let dots = qh.matmul(&kh.t()?)?;
        let mut logits = if self.divide { (dots / (dh as f64).sqrt())? } else { (dots * (dh as f64).powf(-0.5))? };
        if let Some(bias) = bias {
            logits = logits.broadcast_add(bias)?;
        }
        let weights = candle_nn::ops::softmax_last_dim(&logits)?;
        let mixed = weights.matmul(&vh)?.transpose(1, 2)?.reshape((b, nq, d))?;
        self.out.forward(&mixed)
    }
}

/// The two-layer MLP of every block and of the pooling head.
#[derive(Debug, Clone)]
struct Mlp {
    fc1: Linear,
    fc2: Linear,
    act: candle_nn::Activation,
}

impl Mlp {
    fn new(cfg: &VisionConfig, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            fc1: linear(cfg.hidden_size, cfg.intermediate_size, vb.pp("fc1"))?,
            fc2: linear(cfg.intermediate_size, cfg.hidden_size, vb.pp("fc2"))?,
            act: cfg.hidden_act,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.fc2.forward(&self.act.forward(&self.fc1.forward(x)?)?)
    }
}

/// A pre-norm encoder block.
#[derive(Debug, Clone)]
struct Block {
    norm1: LayerNorm,
    attention: Attention,
    norm2: LayerNorm,
    mlp: Mlp,
}

impl Block {
    fn new(cfg: &VisionConfig, vb: VarBuilder) -> Result<Self> {
        let (h, eps) = (cfg.hidden_size, cfg.layer_norm_eps);
        Ok(Self {
            norm1: layer_norm(h, eps, vb.pp("layer_norm1"))?,
            attention: Attention::new(cfg, vb.pp("self_attn"))?,
            norm2: layer_norm(h, eps, vb.pp("layer_norm2"))?,
            mlp: Mlp::new(cfg, vb.pp("mlp"))?,
        })
    }

    fn forward(&self, x: &Tensor, bias: Option<&Tensor>) -> Result<Tensor> {
        let h = self.norm1.forward(x)?;
        let x = (x + self.attention.forward(&h, &h, bias)?)?;
        &x + self.mlp.forward(&self.norm2.forward(&x)?)?
    }
}

/// The multi-head attention pooling head: a learned probe attends over the patch tokens.
#[derive(Debug, Clone)]
struct PoolingHead {
    probe: Tensor,
    attention: Attention,
    norm: LayerNorm,
    mlp: Mlp,
}

impl PoolingHead {
    fn new(cfg: &VisionConfig, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            probe: vb.get((1, 1, cfg.hidden_size), "probe")?,
            attention: Attention::packed(cfg, vb.pp("attention"))?,
            norm: layer_norm(cfg.hidden_size, cfg.layer_norm_eps, vb.pp("layernorm"))?,
            mlp: Mlp::new(cfg, vb.pp("mlp"))?,
        })
    }

    /// `tokens (B, N, D)`, `bias` broadcast over `(B, heads, 1, N)` -> `(B, D)`.
    fn forward(&self, tokens: &Tensor, bias: Option<&Tensor>) -> Result<Tensor> {
        let probe = self.probe.repeat((tokens.dim(0)?, 1, 1))?;
        let x = self.attention.forward(&probe, tokens, bias)?;
        let x = (&x + self.mlp.forward(&self.norm.forward(&x)?)?)?;
        x.i((.., 0))
    }
}

/// The vision tower: patch embedding with learned positions, the encoder, the final
/// layer norm and the attention pooling head.
#[derive(Debug, Clone)]
pub struct VisionTower {
    patch: Conv2d,
    positions: Tensor,
    blocks: Vec<Block>,
    post_norm: LayerNorm,
    head: PoolingHead,
    cfg: VisionConfig,
}

impl VisionTower {
    /// Builds the tower from `vb` at `vision_model`'s level (`vb.pp("vision_model")`).
    ///
    /// # Errors
    /// Candle's, for a missing or misshapen tensor.
    pub fn new(cfg: &VisionConfig, vb: VarBuilder) -> Result<Self> {
        let side = cfg.image_size / cfg.patch_size;
        let conv = Conv2dConfig { stride: cfg.patch_size, ..Default::default() };
        let emb = vb.pp("embeddings");
        let patch = conv2d(cfg.num_channels, cfg.hidden_size, cfg.patch_size, conv, emb.pp("patch_embedding"))?;
        // Kept as a (1, D, side, side) grid and added before flattening, as the stock tower
        // does: the same values, and the same (non-contiguous) layer-norm input, so that
        // the outputs agree bit for bit.
        let positions = emb
            .pp("position_embedding")
            .get((side * side, cfg.hidden_size), "weight")?
            .reshape((1, side, side, cfg.hidden_size))?
            .permute((0, 3, 1, 2))?;
        let enc = vb.pp("encoder").pp("layers");
        let blocks = (0..cfg.num_hidden_layers).map(|i| Block::new(cfg, enc.pp(i))).collect::<Result<Vec<_>>>()?;
        Ok(Self {
            patch,
            positions,
            blocks,
            post_norm: layer_norm(cfg.hidden_size, cfg.layer_norm_eps, vb.pp("post_layernorm"))?,
            head: PoolingHead::new(cfg, vb.pp("head"))?,
            cfg: cfg.clone(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &VisionConfig {
        &self.cfg
    }

    /// Patch tokens per image.
    pub fn patches(&self) -> usize {
        (self.cfg.image_size / self.cfg.patch_size).pow(2)
    }

    /// The patch tokens with their positions, `(B, N, D)`, of `pixels (B, C, S, S)` at
    /// the native resolution `S = image_size` (the only one this tower takes: resizing
    /// the position grid is not what the checkpoint was trained with).
    ///
    /// # Errors
    /// Candle's; a wrong resolution is an error.
    pub fn embed(&self, pixels: &Tensor) -> Result<Tensor> {
        let (_, c, h, w) = pixels.dims4()?;
        let s = self.cfg.image_size;
        if (c, h, w) != (self.cfg.num_channels, s, s) {
            candle_core::bail!("pixels are {c} x {h} x {w}; this tower takes {} x {s} x {s}", self.cfg.num_channels);
        }
        self.patch.forward(pixels)?.broadcast_add(&self.positions)?.flatten_from(2)?.transpose(1, 2)
    }

    /// The encoder and final norm over `tokens (B, N, D)`, with an optional additive
    /// attention bias in every block, broadcast over `(B, heads, N, N)`: the last hidden
    /// state.
    ///
    /// # Errors
    /// Candle's, for mismatched shapes.
    pub fn encode(&self, tokens: &Tensor, bias: Option<&Tensor>) -> Result<Tensor> {
        let mut x = tokens.clone();
        for block in &self.blocks {
            x = block.forward(&x, bias)?;
        }
        self.post_norm.forward(&x)
    }

    /// The pooled embedding `(B, D)` of a last hidden state `(B, N, D)`, with an optional
    /// additive bias on the probe's attention over the patches, broadcast over
    /// `(B, heads, 1, N)`.
    ///
    /// # Errors
    /// Candle's, for mismatched shapes.
    pub fn pool(&self, hidden: &Tensor, bias: Option<&Tensor>) -> Result<Tensor> {
        self.head.forward(hidden, bias)
    }

    /// One image embedding per hypothesis `(H, D)` of one frame's `pixels (3, S, S)`,
    /// each shown by `method`: dimmed images through the whole tower, or the encoder run
    /// once and the pooling head biased per hypothesis ([`crate::highlight`]).
    ///
    /// # Errors
    /// As [`VisionTower::embed`].
    pub fn hypothesis_features(
        &self,
        pixels: &Tensor,
        hypotheses: &[Vec<PixelBox>],
        method: Highlight,
    ) -> Result<Tensor> {
        match method {
            Highlight::Dim { keep } => self.forward(&highlight::dim_outside(pixels, hypotheses, keep)?),
            Highlight::PoolBias { strength } => {
                let hidden = self.encode(&self.embed(&pixels.unsqueeze(0)?)?, None)?;
                let hidden = hidden.broadcast_as((hypotheses.len(), hidden.dim(1)?, hidden.dim(2)?))?.contiguous()?;
                let side = self.cfg.image_size / self.cfg.patch_size;
                let bias = highlight::pool_bias(hypotheses, side, self.cfg.patch_size, strength, pixels.device())?;
                self.pool(&hidden, Some(&bias))
            }
        }
    }

    /// The image embedding `(B, D)` of `pixels (B, C, S, S)`, as Hugging Face's
    /// `get_image_features`.
    ///
    /// # Errors
    /// As [`VisionTower::embed`].
    pub fn forward(&self, pixels: &Tensor) -> Result<Tensor> {
        self.pool(&self.encode(&self.embed(pixels)?, None)?, None)
    }
}

/// Rows of `x (B, D)` scaled to unit length.
///
/// # Errors
/// Candle's.
pub fn l2_normalise(x: &Tensor) -> Result<Tensor> {
    x.broadcast_div(&x.sqr()?.sum_keepdim(D::Minus1)?.sqrt()?)
}
