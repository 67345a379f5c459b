//! The GeoEncoder (the paper's section "Hypothesis Ranking" and its grounding figure),
//! candle style: [`Config`] + [`GeoEncoder::new`] + a scene pass and a hypothesis pass.
//!
//! - **Tokens**: one per person (robot-frame position, facing, bearing and distance) and
//!   one per landmark (its label's sentence embedding plus centroid and extent);
//! - **person-language cross-attention** of every token over the instruction's token
//!   states. It does not depend on the hypothesis, so [`GeoEncoder::encode`] runs it once
//!   per scene and instruction;
//! - per hypothesis ([`GeoEncoder::score`]), one of two readouts ([`Readout`]):
//!   - [`Readout::PerHypothesis`], the paper's: an additive membership embedding
//!     (member, non-member, landmark), two layers of **person-person self-attention**,
//!     masked mean pools of members and of everyone. It costs hypotheses x people^2;
//!   - [`Readout::Shared`]: the two self-attention layers run once per scene in
//!     [`GeoEncoder::encode`] (each token attending to its nearest people in a crowd),
//!     and each hypothesis is read from the shared tokens by attention queries whose
//!     keys carry the membership ([`crate::readout`]). It costs hypotheses x people;
//!
//!   then a group token attends to the instruction once more;
//! - a few per-hypothesis summaries that mean pools cannot see (size, spread, the gap
//!   to the nearest non-member, the largest gap inside, place relative to the robot)
//!   join the pools;
//! - the pooled geometry becomes **FiLM parameters** `(delta_gamma, beta)` that modulate
//!   the **image embedding**, `e (1 + delta_gamma) + beta`. The image embedding is an
//!   input: top-down scenes pass `None` and get a learned embedding in its place, and
//!   the SigLIP2 image tower will pass its own;
//! - the fused embedding's **cosine with the projected text embedding** is the score, and
//!   a **topology head** reads the fused embedding, the text and the members' pool (the
//!   shape alone must decide when the instruction names no topology).
//!
//! Only differentiable ops are used: layer norm is written out and the attention softmax
//! is `candle_nn::ops::softmax` (candle 0.11's fused layer norm and `softmax_last_dim`
//! have no backward). A test checks that every variable gets a gradient.
//!
//! Shapes: `people (B, P, 8)`, `person_mask (B, P)`, `landmarks (B, L, 3)`,
//! `labels (B, L, text_dim)`, `landmark_mask (B, L)`, `text_tokens (B, T, text_dim)`,
//! `text_mask (B, T)`, `text_embedding (B, text_dim)`; hypothesis rows `rows (R)` u32 into
//! `B`, `stats (R, 9)`, `membership (R, P + L)` u32 codes ([`NON_MEMBER`], [`MEMBER`], [`LANDMARK`],
//! [`PADDING`]) -> `scores (R)`, `topology (R, Topology::COUNT)`.

use candle_core::{D, DType, Module, Result, Tensor};
use candle_nn::{Embedding, Init, Linear, VarBuilder, embedding, linear};
use groupjoin_nn::layers::{LayerNorm, film, masked_mean};
use groupjoin_social::Topology;
use serde::{Deserialize, Serialize};

use crate::readout::{ReadoutInput, SharedReadout};

/// Features of a person token.
pub const PERSON_FEATURES: usize = 8;
/// Geometric features of a landmark token.
pub const LANDMARK_FEATURES: usize = 3;
/// Per-hypothesis geometric summaries ([`crate::features::hypothesis_features`]).
pub const HYPOTHESIS_FEATURES: usize = 9;
/// Membership code of a person outside the hypothesis.
pub const NON_MEMBER: u32 = 0;
/// Membership code of a member.
pub const MEMBER: u32 = 1;
/// Membership code of a landmark token.
pub const LANDMARK: u32 = 2;
/// Membership code of padding.
pub const PADDING: u32 = 3;
/// Number of membership codes: the rows of the membership embedding.
pub const MEMBERSHIP_CODES: usize = 4;

/// How each hypothesis is read from the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Readout {
    /// The paper's: the membership is embedded into every token, then `layers` of
    /// person-person self-attention run per hypothesis. Costs hypotheses x people^2. The
    /// value of files without the field, so that older weights load as they were trained.
    PerHypothesis,
    /// `layers` of self-attention once per scene, each token attending to its
    /// [`crate::local::LOCAL_CONTEXT`] nearest people and every landmark, then a
    /// membership-conditioned attention readout per hypothesis
    /// ([`crate::readout`]). Costs hypotheses x people.
    Shared,
}

fn legacy_readout() -> Readout {
    Readout::PerHypothesis
}

/// The network's configuration (`weights/ranker/config.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// Token width (default: `64`).
    #[serde(default = "default_dim")]
    pub dim: usize,
    /// Attention heads (default: `4`).
    #[serde(default = "default_heads")]
    pub heads: usize,
    /// Self-attention layers per hypothesis (default: `2`).
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// Width of the image embedding and of the score space (default: `128`).
    #[serde(default = "default_embed")]
    pub embed_dim: usize,
    /// Width of the text encoder's states (default: `384`, all-MiniLM-L6-v2).
    #[serde(default = "default_text_dim")]
    pub text_dim: usize,
    /// Metres per unit of the position features (default: `4.0`).
    #[serde(default = "default_scale")]
    pub scale: f64,
    /// How hypotheses are read (default: [`Readout::Shared`]; files without the field:
    /// [`Readout::PerHypothesis`]).
    #[serde(default = "legacy_readout")]
    pub readout: Readout,
    /// Attention queries of the shared readout (default: `2`).
    #[serde(default = "default_queries")]
    pub readout_queries: usize,
    /// Score taken off per member a hypothesis has too many or too few when the
    /// instruction states a count ([`crate::count::count_prior`]; default:
    /// [`crate::count::COUNT_PENALTY`]). It is not learned: it is fitted after training on
    /// the selection seed, because a model with sharper scores needs a stronger prior.
    #[serde(default = "default_count_penalty")]
    pub count_penalty: f32,
    /// How many times likelier the topology an instruction names by a word
    /// ([`crate::evidence::named_topology`]: "queue", "chatting", "audience") is taken to
    /// be when the best candidate's topology is picked ([`crate::Ranking::topology`];
    /// `topology_probs` stay the network's). `1` (the default, and files without the
    /// field) leaves the network's choice alone. Like `count_penalty`, fitted after
    /// training on the selection seed.
    #[serde(default = "default_topology_word_prior")]
    pub topology_word_prior: f32,
    /// Whether the shared readout also reads, for every person token, whom it looks at
    /// and who looks at it ([`crate::readout::GAZE_FEATURES`]; default `false`, as files
    /// without the field). A half of a table, or a queue cut in two, has members who look
    /// at non-members close by.
    #[serde(default)]
    pub gaze_features: bool,
    /// A best candidate read as a queue is continued past its tail to the people standing
    /// in line behind it, each at most this many times the longest gap inside the line
    /// ([`groupjoin_partition::continue_queue`]), when the instruction states no count.
    /// `None` (the default, and files without the field) leaves the pick alone. The
    /// candidates hold every head-anchored part of a line, and a ranker trained on
    /// straight and L-shaped lines picks a part where a snaking line doubles back. Not
    /// learned: chosen on the selection seed, like `count_penalty`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub queue_continuation: Option<f64>,
    /// A best candidate read as a conversation takes in everyone who stands face to
    /// face with its members ([`groupjoin_partition::face_to_face_closure`]) when the
    /// instruction states no count and that group is a candidate too. `None` (the
    /// default, and files without the field) leaves the pick alone. Not learned: chosen
    /// on the selection seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub face_to_face: Option<FaceToFace>,
    /// A best candidate read as a conversation takes in everyone else standing at a
    /// landmark most of its members stand at, facing it
    /// ([`groupjoin_partition::fixture_closure`]: the far end of a long table), when the
    /// instruction states no count and that group is a candidate too. A best candidate
    /// read as an audience, when the instruction names none, is completed so too if that
    /// takes in someone facing a member from across the fixture (one side of a table),
    /// and is then a conversation. `None` (the default, and files without the field)
    /// leaves the pick alone. Not learned: chosen on the selection seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixture_closure: Option<AtFixture>,
}

/// When a person stands at a landmark ([`Config::fixture_closure`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AtFixture {
    /// Farthest from the landmark's outline, metres.
    pub reach: f64,
    /// Largest angle, radians, between the person's facing and the direction to the
    /// outline's nearest point.
    pub cone: f64,
}

impl From<AtFixture> for groupjoin_partition::AtFixture {
    fn from(a: AtFixture) -> Self {
        Self { reach: a.reach, cone: a.cone }
    }
}

/// When two people stand face to face ([`Config::face_to_face`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaceToFace {
    /// Farthest apart, metres.
    pub reach: f64,
    /// Largest angle, radians, between each one's facing and the direction to the other.
    pub cone: f64,
}

fn default_dim() -> usize {
    64
}
fn default_heads() -> usize {
    4
}
fn default_layers() -> usize {
    2
}
fn default_embed() -> usize {
    128
}
fn default_text_dim() -> usize {
    groupjoin_text::EMBEDDING_DIM
}
fn default_scale() -> f64 {
    4.0
}
fn default_queries() -> usize {
    2
}
fn default_count_penalty() -> f32 {
    crate::count::COUNT_PENALTY
}
fn default_topology_word_prior() -> f32 {
    1.0
}

impl Default for Config {
    fn default() -> Self {
        Self {
            dim: default_dim(),
            heads: default_heads(),
            layers: default_layers(),
            embed_dim: default_embed(),
            text_dim: default_text_dim(),
            scale: default_scale(),
            readout: Readout::Shared,
            readout_queries: default_queries(),
            count_penalty: default_count_penalty(),
            topology_word_prior: default_topology_word_prior(),
            gaze_features: false,
            queue_continuation: None,
            face_to_face: None,
            fixture_closure: None,
        }
    }
}

/// A batch of scenes with their instructions.
#[derive(Debug, Clone)]
pub struct SceneBatch {
    /// `(B, P, 8)`.
    pub people: Tensor,
    /// `(B, P)`, 1 for real people.
    pub person_mask: Tensor,
    /// `(B, L, 3)`.
    pub landmarks: Tensor,
    /// `(B, L, text_dim)`: the landmark labels' sentence embeddings.
    pub labels: Tensor,
    /// `(B, L)`, 1 for real landmarks.
    pub landmark_mask: Tensor,
    /// `(B, T, text_dim)`.
    pub text_tokens: Tensor,
    /// `(B, T)`, 1 for real tokens.
    pub text_mask: Tensor,
    /// `(B, text_dim)`.
    pub text_embedding: Tensor,
    /// `(B, P + L, P + L)`: distances between tokens (people and landmark centres), in
    /// units of `scale`; 0 for padding.
    pub distances: Tensor,
    /// `(B, embed_dim)`: the image embedding; `None` for top-down scenes.
    pub image: Option<Tensor>,
}

/// What [`GeoEncoder::encode`] keeps of a scene for scoring its hypotheses.
#[derive(Debug, Clone)]
pub struct Encoded {
    /// `(B, N, d)`; for local scenes cut from one encoding ([`Encoded::local`]), that
    /// encoding's tokens `(M, d)`, which `index` points into.
    tokens: Tensor,
    /// For local scenes: each token slot's row among `tokens` (`None` for padding), `B * N`
    /// of them, so that what is linear in a token is computed once per crowd member, not
    /// once per local copy. The instruction's and the image's tensors then stay the one
    /// scene's (first axis 1): every local scene reads them.
    index: Option<Vec<Option<usize>>>,
    /// `(B, N, N)`; for local scenes, the `(M, M)` distances between the crowd's tokens
    /// (a local scene's own are built only when asked for: [`Encoded::row_distances`]).
    distances: Tensor,
    token_mask: Tensor,
    positions: Tensor,
    facing: Tensor,
    /// The group-text attention's keys and values of the instruction's tokens
    /// `(B, T, d)` each: they do not depend on the hypothesis.
    text_kv: (Tensor, Tensor),
    text_mask: Tensor,
    text_vec: Tensor,
    image: Tensor,
}

impl Encoded {
    /// Local scenes cut from a one-scene encoding: scene `r` holds the person tokens
    /// `people[r]` (indices into the scene's first `persons` token slots, in order) and
    /// every landmark slot. With [`Readout::PerHypothesis`] the scene pass attends to the
    /// instruction only, never token to token, so this equals encoding each local scene
    /// on its own, at the cost of one gather. With [`Readout::Shared`] the tokens keep
    /// what they saw of their neighbours in the whole scene, and are not copied per local
    /// scene: the readout works through the whole scene's tokens and the slots' indices.
    ///
    /// # Errors
    /// Candle's, for an encoding of more than one scene or an index out of range.
    pub fn local(&self, people: &[Vec<usize>], persons: usize) -> Result<Encoded> {
        let (_, n_tok, _) = self.tokens.dims3()?;
        let (n, p) = (people.len(), people.iter().map(Vec::len).max().unwrap_or(0));
        let k = p + n_tok.saturating_sub(persons);
        let full_mask: Vec<f32> = self.token_mask.squeeze(0)?.to_vec1()?;
        let rows: Vec<Option<usize>> = people
            .iter()
            .flat_map(|set| {
                set.iter()
                    .map(|&i| Some(i))
                    .chain(std::iter::repeat_n(None, p - set.len()))
                    .chain((persons..n_tok).map(Some))
            })
            .collect();
        let mask: Vec<f32> = rows.iter().map(|a| a.map_or(0.0, |a| full_mask[a])).collect();
        let device = self.tokens.device();
        let index = slot_tensor(&rows, device)?;
        let gather = |t: &Tensor| -> Result<Tensor> {
            let w = t.dim(2)?;
            t.squeeze(0)?.index_select(&index, 0)?.reshape((n, k, w))
        };
        Ok(Encoded {
            tokens: self.tokens.squeeze(0)?,
            positions: gather(&self.positions)?,
            facing: gather(&self.facing)?,
            distances: self.distances.squeeze(0)?,
            token_mask: Tensor::from_vec(mask, (n, k), device)?,
            text_kv: self.text_kv.clone(),
            text_mask: self.text_mask.clone(),
            text_vec: self.text_vec.clone(),
            image: self.image.clone(),
            index: Some(rows),
        })
    }

    /// The same local scenes with their tokens gathered and no crowd to point into, so
    /// that the readout takes its direct path: for tests of the factorised one.
    #[cfg(test)]
    pub(crate) fn materialised(&self) -> Result<Encoded> {
        let b = self.token_mask.dim(0)?;
        let all = Tensor::arange(0u32, b as u32, self.tokens.device())?;
        let one = Tensor::zeros(b, DType::U32, self.tokens.device())?;
        let copies = |t: &Tensor| t.index_select(&one, 0);
        Ok(Encoded {
            tokens: self.row_tokens(&all)?,
            distances: self.row_distances(&all)?,
            index: None,
            text_kv: (copies(&self.text_kv.0)?, copies(&self.text_kv.1)?),
            text_mask: copies(&self.text_mask)?,
            text_vec: copies(&self.text_vec)?,
            image: copies(&self.image)?,
            ..self.clone()
        })
    }

    /// Which instruction and image each of the scenes `rows (R)` reads: its own, or for
    /// local scenes the one crowd's.
    fn context_rows(&self, rows: &Tensor) -> Result<Tensor> {
        match self.index {
            None => Ok(rows.clone()),
            Some(_) => rows.zeros_like(),
        }
    }

    /// The tokens `(R, N, d)` of the scenes `rows (R)`.
    fn row_tokens(&self, rows: &Tensor) -> Result<Tensor> {
        match &self.index {
            None => self.tokens.index_select(rows, 0),
            Some(slots) => {
                let (b, n) = self.token_mask.dims2()?;
                let d = self.tokens.dim(1)?;
                let gathered = self.tokens.index_select(&slot_tensor(slots, self.tokens.device())?, 0)?;
                gathered.reshape((b, n, d))?.index_select(rows, 0)
            }
        }
    }

    /// The token distances `(R, N, N)` of the scenes `rows (R)`; a local scene's are
    /// looked up in the crowd's (0 for padding).
    fn row_distances(&self, rows: &Tensor) -> Result<Tensor> {
        let Some(local) = &self.index else { return self.distances.index_select(rows, 0) };
        let n = self.token_mask.dim(1)?;
        let m = self.distances.dim(0)?;
        let crowd: Vec<f32> = self.distances.flatten_all()?.to_vec1()?;
        let rows: Vec<u32> = rows.to_vec1()?;
        let mut out = vec![0f32; rows.len() * n * n];
        for (r, &b) in rows.iter().enumerate() {
            let slots = &local[b as usize * n..][..n];
            for (u, a) in slots.iter().enumerate() {
                for (v, c) in slots.iter().enumerate() {
                    if let (Some(a), Some(c)) = (a, c) {
                        out[(r * n + u) * n + v] = crowd[a * m + c];
                    }
                }
            }
        }
        Tensor::from_vec(out, (rows.len(), n, n), self.distances.device())
    }
}

/// Multi-head attention of `x (B, N, d)` over `ctx (B, M, d)` with a key mask `(B, M)`.
#[derive(Debug, Clone)]
struct Attention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    heads: usize,
}

impl Attention {
    fn new(dim: usize, heads: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            q: linear(dim, dim, vb.pp("q"))?,
            k: linear(dim, dim, vb.pp("k"))?,
            v: linear(dim, dim, vb.pp("v"))?,
            o: linear(dim, dim, vb.pp("o"))?,
            heads,
        })
    }

    /// The keys and values of `ctx (B, M, d)`.
    fn project(&self, ctx: &Tensor) -> Result<(Tensor, Tensor)> {
        Ok((self.k.forward(ctx)?, self.v.forward(ctx)?))
    }

    /// Attention of `x (R, 1, d)`, one query per row, over one context shared by every row,
    /// projected: `(keys, values)` `(M, d)` each with the key mask `(M)`. The same numbers
    /// as [`Attention::attend`] over `R` copies of the context, as a product per head
    /// instead of `R x heads` one-row products.
    fn attend_shared(&self, x: &Tensor, (k, v): (&Tensor, &Tensor), key_mask: &Tensor) -> Result<Tensor> {
        let (r, _, d) = x.dims3()?;
        let m = k.dim(0)?;
        let (h, dh) = (self.heads, d / self.heads);
        let heads = |t: &Tensor, len: usize| t.reshape((len, h, dh))?.transpose(0, 1)?.contiguous();
        let q = heads(&self.q.forward(x)?.squeeze(1)?, r)?;
        let att = (q.matmul(&heads(k, m)?.t()?)? / (dh as f64).sqrt())?;
        let att = att.broadcast_add(&((key_mask - 1.0)? * 1e9)?.reshape((1, 1, m))?)?;
        let att = candle_nn::ops::softmax(&att, D::Minus1)?;
        let out = att.matmul(&heads(v, m)?)?.transpose(0, 1)?.reshape((r, 1, d))?;
        self.o.forward(&out)
    }

    /// Attention of `x (B, N, d)` over the projected context `(keys, values)`.
    fn attend(
        &self,
        x: &Tensor,
        (k, v): (&Tensor, &Tensor),
        key_mask: &Tensor,
        bias: Option<&Tensor>,
    ) -> Result<Tensor> {
        let (b, n, d) = x.dims3()?;
        let m = k.dim(1)?;
        let (h, dh) = (self.heads, d / self.heads);
        let split = |t: &Tensor, len: usize| t.reshape((b, len, h, dh))?.transpose(1, 2)?.contiguous();
        let q = split(&self.q.forward(x)?, n)?;
        let k = split(k, m)?;
        let v = split(v, m)?;
        let att = (q.matmul(&k.t()?)? / (dh as f64).sqrt())?;
        // Masked keys get a large negative logit; every row has at least one real key.
        let mask = ((key_mask - 1.0)? * 1e9)?.reshape((b, 1, 1, m))?;
        let mut att = att.broadcast_add(&mask)?;
        if let Some(bias) = bias {
            att = att.broadcast_add(bias)?;
        }
        let att = candle_nn::ops::softmax(&att, D::Minus1)?;
        let out = att.matmul(&v)?.transpose(1, 2)?.reshape((b, n, d))?;
        self.o.forward(&out)
    }
}

/// A pre-norm block: attention over a context, then a two-layer MLP, both residual.
/// Self-attention blocks also learn, per head, how fast attention decays with the
/// distance between two tokens: dot products of absolute positions cannot express
/// "near me", which is what a formation is made of.
#[derive(Debug, Clone)]
struct Block {
    distance: Option<Tensor>,
    norm1: LayerNorm,
    attention: Attention,
    norm2: LayerNorm,
    up: Linear,
    down: Linear,
}

impl Block {
    fn new(dim: usize, heads: usize, spatial: bool, vb: VarBuilder) -> Result<Self> {
        let distance = if spatial { Some(vb.get_with_hints(heads, "distance", Init::Const(0.5))?) } else { None };
        Ok(Self {
            distance,
            norm1: LayerNorm::new(dim, vb.pp("norm1"))?,
            attention: Attention::new(dim, heads, vb.pp("attention"))?,
            norm2: LayerNorm::new(dim, vb.pp("norm2"))?,
            up: linear(dim, 2 * dim, vb.pp("mlp.up"))?,
            down: linear(2 * dim, dim, vb.pp("mlp.down"))?,
        })
    }

    /// Self-attention when `ctx` is `None`; `distances (B, N, N)` for spatial blocks;
    /// `extra` an additive logit bias broadcast to `(B, heads, N, M)`.
    fn forward(
        &self,
        x: &Tensor,
        ctx: Option<&Tensor>,
        key_mask: &Tensor,
        distances: Option<&Tensor>,
        extra: Option<&Tensor>,
    ) -> Result<Tensor> {
        let h = self.norm1.forward(x)?;
        let (k, v) = self.attention.project(ctx.unwrap_or(&h))?;
        let bias = match (&self.distance, distances) {
            (Some(w), Some(d)) => {
                let (b, n, m) = d.dims3()?;
                // softplus keeps the decay non-negative.
                let rate = (w.exp()? + 1.0)?.log()?.reshape((1, w.dim(0)?, 1, 1))?;
                Some(d.reshape((b, 1, n, m))?.broadcast_mul(&rate)?.neg()?)
            }
            _ => None,
        };
        let bias = match (bias, extra) {
            (Some(a), Some(e)) => Some(a.broadcast_add(e)?),
            (a, e) => a.or_else(|| e.cloned()),
        };
        self.residual(x, &h, (&k, &v), key_mask, bias.as_ref())
    }

    /// As [`Block::forward`] over a context already projected by this block's attention
    /// ([`Attention::project`]), without distances.
    fn forward_projected(&self, x: &Tensor, kv: (&Tensor, &Tensor), key_mask: &Tensor) -> Result<Tensor> {
        self.residual(x, &self.norm1.forward(x)?, kv, key_mask, None)
    }

    /// As [`Block::forward_projected`] for one query per row `x (R, 1, d)` over one
    /// context shared by every row ([`Attention::attend_shared`]).
    fn forward_shared(&self, x: &Tensor, kv: (&Tensor, &Tensor), key_mask: &Tensor) -> Result<Tensor> {
        let attended = self.attention.attend_shared(&self.norm1.forward(x)?, kv, key_mask)?;
        self.mlp(&(x + attended)?)
    }

    /// The block's attention of the normed `h` added to `x`, then the MLP.
    fn residual(
        &self,
        x: &Tensor,
        h: &Tensor,
        kv: (&Tensor, &Tensor),
        key_mask: &Tensor,
        bias: Option<&Tensor>,
    ) -> Result<Tensor> {
        self.mlp(&(x + self.attention.attend(h, kv, key_mask, bias)?)?)
    }

    /// The residual MLP.
    fn mlp(&self, x: &Tensor) -> Result<Tensor> {
        x + self.down.forward(&self.up.forward(&self.norm2.forward(x)?)?.gelu_erf()?)?
    }
}

/// The per-hypothesis part of the network.
#[derive(Debug)]
enum Head {
    /// [`Readout::PerHypothesis`]: the membership embedding and the self-attention layers.
    PerHypothesis { membership: Embedding, layers: Vec<Block> },
    /// [`Readout::Shared`]: the scene's self-attention layers and the readout.
    Shared { layers: Vec<Block>, readout: Box<SharedReadout> },
}

/// The GeoEncoder ranker.
#[derive(Debug)]
pub struct GeoEncoder {
    cfg: Config,
    person_in: Linear,
    person_hidden: Linear,
    landmark_in: Linear,
    label_in: Linear,
    text_in: Linear,
    cross: Block,
    head: Head,
    group_text: Block,
    film_hidden: Linear,
    film: Linear,
    image: Tensor,
    fused_out: Linear,
    text_out: Linear,
    topology_hidden: Linear,
    topology_out: Linear,
}

/// Refuses completion parameters ([`Config::queue_continuation`],
/// [`Config::face_to_face`], [`Config::fixture_closure`]) that would take in nobody or
/// everyone: a reach or stretch not finite and positive, a cone outside `(0, pi]`.
fn check_completions(cfg: &Config) -> Result<()> {
    if let Some(s) = cfg.queue_continuation.filter(|s| !(s.is_finite() && *s > 0.0)) {
        candle_core::bail!("config.queue_continuation ({s}) must be finite and positive");
    }
    let reaches = [
        ("face_to_face", cfg.face_to_face.map(|f| (f.reach, f.cone))),
        ("fixture_closure", cfg.fixture_closure.map(|f| (f.reach, f.cone))),
    ];
    for (field, (reach, cone)) in reaches.into_iter().filter_map(|(f, v)| v.map(|v| (f, v))) {
        if !(reach.is_finite() && reach > 0.0) {
            candle_core::bail!("config.{field}.reach ({reach}) must be finite and positive");
        }
        if !(cone > 0.0 && cone <= std::f64::consts::PI) {
            candle_core::bail!("config.{field}.cone ({cone}) must be in (0, pi] radians");
        }
    }
    Ok(())
}

impl GeoEncoder {
    /// Builds the model, its weights named under `vb`.
    pub fn new(cfg: &Config, vb: VarBuilder) -> Result<Self> {
        let (d, e, t) = (cfg.dim, cfg.embed_dim, cfg.text_dim);
        if d == 0 || cfg.heads == 0 || !d.is_multiple_of(cfg.heads) {
            candle_core::bail!("config.dim ({d}) must be a positive multiple of config.heads ({})", cfg.heads);
        }
        if !(cfg.count_penalty.is_finite() && cfg.count_penalty >= 0.0) {
            candle_core::bail!("config.count_penalty ({}) must be finite and not negative", cfg.count_penalty);
        }
        if !(cfg.topology_word_prior.is_finite() && cfg.topology_word_prior > 0.0) {
            candle_core::bail!("config.topology_word_prior ({}) must be finite and positive", cfg.topology_word_prior);
        }
        check_completions(cfg)?;
        Ok(Self {
            person_in: linear(PERSON_FEATURES, d, vb.pp("people.input"))?,
            person_hidden: linear(d, d, vb.pp("people.hidden"))?,
            landmark_in: linear(LANDMARK_FEATURES + 1, d, vb.pp("landmarks.input"))?,
            label_in: linear(t, d, vb.pp("landmarks.label"))?,
            text_in: linear(t, d, vb.pp("text.tokens"))?,
            cross: Block::new(d, cfg.heads, false, vb.pp("cross"))?,
            head: Self::head(cfg, vb.clone())?,
            group_text: Block::new(d, cfg.heads, false, vb.pp("group_text"))?,
            film_hidden: linear(3 * d + HYPOTHESIS_FEATURES, 2 * d, vb.pp("film.hidden"))?,
            film: linear(2 * d, 2 * e, vb.pp("film.out"))?,
            image: vb.get_with_hints(e, "image.topdown", Init::Randn { mean: 0.0, stdev: 1.0 })?,
            fused_out: linear(e, e, vb.pp("fused"))?,
            text_out: linear(t, e, vb.pp("text.embedding"))?,
            topology_hidden: linear(2 * e + d, d, vb.pp("topology.hidden"))?,
            topology_out: linear(d, Topology::COUNT, vb.pp("topology.out"))?,
            cfg: cfg.clone(),
        })
    }

    fn head(cfg: &Config, vb: VarBuilder) -> Result<Head> {
        let layers = (0..cfg.layers)
            .map(|i| Block::new(cfg.dim, cfg.heads, true, vb.pp(format!("self.{i}"))))
            .collect::<Result<_>>()?;
        Ok(match cfg.readout {
            Readout::PerHypothesis => {
                Head::PerHypothesis { membership: embedding(MEMBERSHIP_CODES, cfg.dim, vb.pp("membership"))?, layers }
            }
            Readout::Shared => Head::Shared { layers, readout: Box::new(SharedReadout::new(cfg, vb.pp("readout"))?) },
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The scene pass: tokens, their cross-attention over the instruction, the projected
    /// text embedding and the image embedding.
    pub fn encode(&self, x: &SceneBatch) -> Result<Encoded> {
        let b = x.people.dim(0)?;
        let people = self.person_hidden.forward(&self.person_in.forward(&x.people)?.gelu_erf()?)?;
        // How strongly the instruction names each landmark: the cosine of its label's
        // embedding with the instruction's (both are unit vectors from the same encoder).
        let named = x.labels.broadcast_mul(&x.text_embedding.unsqueeze(1)?)?.sum_keepdim(D::Minus1)?;
        let geometry = Tensor::cat(&[&x.landmarks, &named], D::Minus1)?;
        let landmarks = (self.landmark_in.forward(&geometry)? + self.label_in.forward(&x.labels)?)?;
        let tokens = Tensor::cat(&[&people, &landmarks], 1)?;
        let token_mask = Tensor::cat(&[&x.person_mask, &x.landmark_mask], 1)?;
        let text = self.text_in.forward(&x.text_tokens)?;
        let mut tokens = self.cross.forward(&tokens, Some(&text), &x.text_mask, None, None)?;
        if let Head::Shared { layers, .. } = &self.head {
            let near = neighbour_bias(&x.distances, &x.person_mask, crate::local::LOCAL_CONTEXT)?;
            for layer in layers {
                tokens = layer.forward(&tokens, None, &token_mask, Some(&x.distances), near.as_ref())?;
            }
        }
        let positions = Tensor::cat(&[&x.people.narrow(2, 0, 2)?, &x.landmarks.narrow(2, 0, 2)?], 1)?.contiguous()?;
        let no_facing = Tensor::zeros((b, x.landmarks.dim(1)?, 3), DType::F32, x.people.device())?;
        let facing = Tensor::cat(&[&x.people.narrow(2, 2, 3)?, &no_facing], 1)?.contiguous()?;
        let text_vec = normalize(&self.text_out.forward(&x.text_embedding)?)?;
        let image = match &x.image {
            Some(image) => image.clone(),
            None => self.image.unsqueeze(0)?.broadcast_as((b, self.cfg.embed_dim))?.contiguous()?,
        };
        Ok(Encoded {
            tokens,
            index: None,
            distances: x.distances.clone(),
            token_mask,
            positions,
            facing,
            text_kv: self.group_text.attention.project(&text)?,
            text_mask: x.text_mask.clone(),
            text_vec,
            image,
        })
    }

    /// The hypothesis pass: `rows (R)` picks each hypothesis's scene in the batch,
    /// `membership (R, P + L)` marks its members and `stats (R, HYPOTHESIS_FEATURES)` are
    /// its [`crate::features::hypothesis_features`]. Returns the scores `(R)` in `[-1, 1]`
    /// and the topology logits `(R, 3)`.
    pub fn score(&self, enc: &Encoded, rows: &Tensor, membership: &Tensor, stats: &Tensor) -> Result<(Tensor, Tensor)> {
        let r = rows.dim(0)?;
        let (members, everyone) = match &self.head {
            Head::PerHypothesis { membership: embed, layers } => {
                let mask = enc.token_mask.index_select(rows, 0)?;
                let distances = enc.row_distances(rows)?;
                let mut h = enc.row_tokens(rows)?.broadcast_add(&embed.forward(membership)?)?;
                for layer in layers {
                    h = layer.forward(&h, None, &mask, Some(&distances), None)?;
                }
                let member = membership.eq(MEMBER)?.to_dtype(DType::F32)?;
                (masked_mean(&h, &member)?, masked_mean(&h, &mask)?)
            }
            Head::Shared { readout, .. } => {
                let input = ReadoutInput {
                    tokens: &enc.tokens,
                    token_mask: &enc.token_mask,
                    positions: &enc.positions,
                    facing: &enc.facing,
                    distances: &enc.distances,
                    index: enc.index.as_deref(),
                    scale: self.cfg.scale,
                };
                readout.forward(&input, rows, membership)?
            }
        };
        let context = enc.context_rows(rows)?;
        let group = self.group_text_pass(enc, &context, &members)?;
        let params = self
            .film
            .forward(&self.film_hidden.forward(&Tensor::cat(&[&members, &everyone, &group, stats], 1)?)?.gelu_erf()?)?;
        let image = enc.image.index_select(&context, 0)?;
        let fused = self.fused_out.forward(&film(&image, &params, 1, self.cfg.embed_dim)?)?;
        let text_vec = enc.text_vec.index_select(&context, 0)?;
        let scores = (normalize(&fused)? * &text_vec)?.sum(1)?;
        let topology = self.topology_out.forward(
            &self.topology_hidden.forward(&Tensor::cat(&[&normalize(&fused)?, &text_vec, &members], 1)?)?.gelu_erf()?,
        )?;
        debug_assert_eq!(scores.dim(0)?, r);
        Ok((scores, topology))
    }
}

impl GeoEncoder {
    /// The group token `(R, d)`: the members' pool attending to the instruction of the
    /// scene `context (R)` it reads. When every row reads one instruction (one scene
    /// ranked, or local scenes of one crowd) the instruction is not copied per row.
    fn group_text_pass(&self, enc: &Encoded, context: &Tensor, members: &Tensor) -> Result<Tensor> {
        let x = members.unsqueeze(1)?;
        let read: Vec<u32> = context.to_vec1()?;
        let shared = read.first().filter(|&&r0| read.iter().all(|&r| r == r0)).copied();
        let group = match shared {
            Some(r0) => {
                let one = |t: &Tensor| t.get(r0 as usize);
                let (k, v, mask) = (one(&enc.text_kv.0)?, one(&enc.text_kv.1)?, one(&enc.text_mask)?);
                self.group_text.forward_shared(&x, (&k, &v), &mask)?
            }
            None => {
                let (k, v) = (enc.text_kv.0.index_select(context, 0)?, enc.text_kv.1.index_select(context, 0)?);
                self.group_text.forward_projected(&x, (&k, &v), &enc.text_mask.index_select(context, 0)?)?
            }
        };
        group.squeeze(1)
    }
}

/// Local token slots as a gather index `(len)` u32, padding pointing at token 0.
pub(crate) fn slot_tensor(slots: &[Option<usize>], device: &candle_core::Device) -> Result<Tensor> {
    Tensor::from_vec(slots.iter().map(|a| a.unwrap_or(0) as u32).collect(), slots.len(), device)
}

/// The additive attention bias `(B, 1, N, N)` that lets every token attend only to its
/// `context` nearest people (itself among them) and to every landmark; `None` when no
/// scene has more than `context` people, where it would mask nothing. The distances of
/// padding are 0, so only the real people of `person_mask (B, P)` are ranked by distance;
/// ties go to the earlier token, so that the neighbours do not depend on who else is far.
fn neighbour_bias(distances: &Tensor, person_mask: &Tensor, context: usize) -> Result<Option<Tensor>> {
    let persons = person_mask.dim(1)?;
    if persons <= context {
        return Ok(None);
    }
    let (b, n, _) = distances.dims3()?;
    let all: Vec<f32> = distances.flatten_all()?.to_vec1()?;
    let real: Vec<f32> = person_mask.flatten_all()?.to_vec1()?;
    let mut bias = vec![0f32; b * n * n];
    for (scene, (rows, d)) in bias.chunks_mut(n * n).zip(all.chunks(n * n)).enumerate() {
        let mut order: Vec<usize> = (0..persons).filter(|&i| real[scene * persons + i] > 0.5).collect();
        if order.len() <= context {
            continue;
        }
        for (row, d) in rows.chunks_mut(n).zip(d.chunks(n)) {
            order.select_nth_unstable_by(context, |&i, &j| d[i].total_cmp(&d[j]).then(i.cmp(&j)));
            for &far in &order[context..] {
                row[far] = -1e9;
            }
        }
    }
    Ok(Some(Tensor::from_vec(bias, (b, 1, n, n), distances.device())?))
}

fn normalize(x: &Tensor) -> Result<Tensor> {
    x.broadcast_div(&(x.sqr()?.sum_keepdim(1)? + 1e-12)?.sqrt()?)
}

/// The dynamic-margin ranking loss of one query (the paper's section "Hypothesis
/// Ranking"): for every pair of its hypotheses whose F1 with the truth differs by more
/// than `min_gap`, `max(0, hypothesis_margin * gap - (s_better - s_worse))`, averaged.
/// `scores (K)`; `f1` the K F1 values. `None` when no pair qualifies.
pub fn hypothesis_loss(scores: &Tensor, f1: &[f32], hypothesis_margin: f32, min_gap: f32) -> Result<Option<Tensor>> {
    let (mut better, mut worse, mut margins) = (Vec::new(), Vec::new(), Vec::new());
    for (i, &fi) in f1.iter().enumerate() {
        for (j, &fj) in f1.iter().enumerate() {
            if fi - fj > min_gap {
                better.push(i as u32);
                worse.push(j as u32);
                margins.push(hypothesis_margin * (fi - fj));
            }
        }
    }
    if better.is_empty() {
        return Ok(None);
    }
    let device = scores.device();
    let n = better.len();
    let sb = scores.index_select(&Tensor::from_vec(better, n, device)?, 0)?;
    let sw = scores.index_select(&Tensor::from_vec(worse, n, device)?, 0)?;
    let margins = Tensor::from_vec(margins, n, device)?;
    Ok(Some((margins - (sb - sw)?)?.relu()?.mean_all()?))
}

/// The text-pair term: `max(0, margin - (s_matching - s_mismatched))`, averaged over the
/// pairs. `positive` and `negative` are `(N)` scores of the same hypotheses.
pub fn text_loss(positive: &Tensor, negative: &Tensor, margin: f64) -> Result<Tensor> {
    ((negative - positive)? + margin)?.relu()?.mean_all()
}
