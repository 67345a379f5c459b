//! The shared-scene hypothesis readout of the GeoEncoder (the paper's section
//! "Hypothesis Ranking", reshaped for crowds; [`crate::model::Readout::Shared`]).
//!
//! The paper's ranker embeds the membership into every token and runs person-person
//! self-attention per hypothesis, which costs hypotheses x people^2 and made 208 people
//! take 10.6 s. Here the self-attention runs once per scene ([`crate::GeoEncoder::encode`])
//! and each hypothesis is read from the shared tokens by a few attention queries whose
//! keys and values carry the membership:
//!
//! - the key and value of token `i` are a projection of its scene token (computed once
//!   per scene) plus a learned vector for its membership code and a linear map of a few
//!   per-hypothesis token features ([`TOKEN_FEATURES`]: how near the nearest member is,
//!   how many of its neighbours are members, how it faces the members' centroid and how
//!   it faces like them; with [`crate::Config::gaze_features`], how many of those it looks
//!   at, and of those who look at it, are members: [`GAZE_FEATURES`]). Projections are
//!   linear, so the per-hypothesis work is additions
//!   and one attention over the tokens: hypotheses x people, not hypotheses x people^2;
//! - the queries are the members' mean token, projected, plus one learned offset per
//!   query: one can look for the members' common shape, another for the non-member that
//!   would complete or break it (the boundary errors of one member too many or too few).

use candle_core::{D, DType, Module, Result, Tensor};
use candle_nn::{Embedding, Init, Linear, VarBuilder, embedding, linear, linear_no_bias};
use groupjoin_nn::layers::{LayerNorm, masked_mean};

use crate::model::{LANDMARK, MEMBER, MEMBERSHIP_CODES, PADDING};

/// Per-hypothesis features of every token (listed in `token_features`).
pub const TOKEN_FEATURES: usize = 6;

/// The gaze features `token_features` adds with [`crate::Config::gaze_features`]: the
/// share of members among the people a token looks at, and among those who look at it.
pub const GAZE_FEATURES: usize = 2;

/// Reach of a look, metres: people farther off are not what someone looks at in a group.
pub const GAZE_REACH_M: f64 = 2.0;

/// Widths, in metres, of the neighbourhoods whose share of members is a token feature.
pub const NEIGHBOURHOODS_M: [f64; 2] = [1.0, 2.5];

/// Largest value of the distance features, in units of the config's scale: a token this
/// far from the group is simply far.
const FAR: f64 = 1.0;

/// What the readout reads of an encoded scene, row-gathered per hypothesis.
pub(crate) struct ReadoutInput<'a> {
    /// `(B, N, d)` scene tokens after self-attention; with `index`, the `(M, d)` tokens of
    /// the one scene the local scenes were cut from.
    pub tokens: &'a Tensor,
    /// `(B, N)`, 1 for real tokens.
    pub token_mask: &'a Tensor,
    /// `(B, N, 2)` token positions in scale units.
    pub positions: &'a Tensor,
    /// `(B, N, 3)` facing (cos, sin, known), zeros for landmarks.
    pub facing: &'a Tensor,
    /// `(B, N, N)` distances in scale units; with `index`, the `(M, M)` distances between
    /// the tokens of the one scene.
    pub distances: &'a Tensor,
    /// For local scenes cut from one encoding ([`crate::model::Encoded::local`]): each
    /// token slot's row among `tokens` (`None` for padding), `B * N` of them.
    pub index: Option<&'a [Option<usize>]>,
    /// The config's metres per unit.
    pub scale: f64,
}

/// Per-hypothesis token features `(R, N, TOKEN_FEATURES)`, from the scenes `rows (R)`
/// of `input` and the membership codes `(R, N)`:
/// 0. distance to the nearest other member (capped);
/// 1. and 2. the share of members among the other people nearby, each neighbour weighted
///    by a Gaussian of its distance ([`NEIGHBOURHOODS_M`]);
/// 3. distance to the members' centroid (capped);
/// 4. the cosine between the token's facing and the direction to that centroid (0 when
///    the facing is unknown);
/// 5. the cosine between the token's facing and the members' mean facing (0 when either
///    is unknown).
///
/// They are inputs, not learnt (no gradient flows into them), so they are computed in
/// plain loops over the scene's numbers: as candle ops they took a dozen passes over
/// `(R, N, N)` tensors per batch of hypotheses.
///
/// # Errors
/// candle's, for mismatched shapes.
pub(crate) fn token_features(
    input: &ReadoutInput<'_>,
    rows: &Tensor,
    membership: &Tensor,
    gaze: bool,
) -> Result<Tensor> {
    let (r, n) = membership.dims2()?;
    let width = TOKEN_FEATURES + if gaze { GAZE_FEATURES } else { 0 };
    let reach = gaze.then_some((GAZE_REACH_M / input.scale) as f32);
    let codes: Vec<u32> = membership.flatten_all()?.to_vec1()?;
    let rows: Vec<u32> = rows.to_vec1()?;
    let pos: Vec<f32> = input.positions.flatten_all()?.to_vec1()?;
    let fac: Vec<f32> = input.facing.flatten_all()?.to_vec1()?;
    let widths = NEIGHBOURHOODS_M.map(|w| (input.scale / w) as f32);
    let gauss = |d: f32| widths.map(|k| (-0.5 * (d * k).powi(2)).exp());
    let mut out = vec![0f32; r * n * width];
    let rows = rows.iter().zip(codes.chunks(n)).zip(out.chunks_mut(n * width));
    match input.index {
        // Local scenes of one crowd: every pair's weights once, looked up per hypothesis.
        Some(index) => {
            let crowd = input.distances;
            let m = crowd.dim(0)?;
            let pairs: Vec<(f32, [f32; 2])> =
                crowd.flatten_all()?.to_vec1::<f32>()?.into_iter().map(|d| (d, gauss(d))).collect();
            for ((&b, code), out) in rows {
                let b = b as usize;
                let slot = &index[b * n..][..n];
                // Padding never comes here: its own features stay zero and it is no neighbour.
                let pair = |i: usize, j: usize| pairs[slot[i].unwrap_or(0) * m + slot[j].unwrap_or(0)];
                let scene = (&pos[b * n * 2..][..n * 2], &fac[b * n * 3..][..n * 3]);
                hypothesis_token_features(code, scene, pair, out);
                if let Some(reach) = reach {
                    gaze_features(code, scene, |i, j| pair(i, j).0, reach, out);
                }
            }
        }
        None => {
            let dist: Vec<f32> = input.distances.flatten_all()?.to_vec1()?;
            for ((&b, code), out) in rows {
                let b = b as usize;
                let dist = &dist[b * n * n..][..n * n];
                let pair = |i: usize, j: usize| (dist[i * n + j], gauss(dist[i * n + j]));
                let scene = (&pos[b * n * 2..][..n * 2], &fac[b * n * 3..][..n * 3]);
                hypothesis_token_features(code, scene, pair, out);
                if let Some(reach) = reach {
                    gaze_features(code, scene, |i, j| dist[i * n + j], reach, out);
                }
            }
        }
    }
    Tensor::from_vec(out, (r, n, width), membership.device())
}

/// [`token_features`] of one hypothesis: its membership codes `(N)`, its scene's
/// positions `(N, 2)` and facings `(N, 3)`, and `pair(i, j)`, the distance between
/// tokens `i` and `j` with its Gaussian weight at each of [`NEIGHBOURHOODS_M`]; into
/// the first [`TOKEN_FEATURES`] of each token's `out.len() / N` values. Padding tokens
/// keep zeros.
fn hypothesis_token_features(
    code: &[u32],
    (pos, fac): (&[f32], &[f32]),
    pair: impl Fn(usize, usize) -> (f32, [f32; 2]),
    out: &mut [f32],
) {
    let n = code.len();
    let member = |i: usize| code[i] == MEMBER;
    let count = (0..n).filter(|&i| member(i)).count() as f32;
    let (mut cx, mut cy, mut fx, mut fy) = (0f32, 0f32, 0f32, 0f32);
    for i in (0..n).filter(|&i| member(i)) {
        (cx, cy) = (cx + pos[2 * i], cy + pos[2 * i + 1]);
        (fx, fy) = (fx + fac[3 * i] * fac[3 * i + 2], fy + fac[3 * i + 1] * fac[3 * i + 2]);
    }
    let (cx, cy) = (cx / (count + 1e-6), cy / (count + 1e-6));
    let norm = (fx * fx + fy * fy).sqrt() + 1e-6;
    let (fx, fy) = (fx / norm, fy / norm);
    let width = out.len() / n;
    for (i, f) in out.chunks_mut(width).enumerate().filter(|(i, _)| code[*i] != PADDING) {
        let mut nearest = FAR as f32;
        let mut share = [(0f32, 0f32); 2];
        for j in (0..n).filter(|&j| j != i && code[j] < LANDMARK) {
            let (d, w) = pair(i, j);
            if member(j) {
                nearest = nearest.min(d);
            }
            for ((num, den), w) in share.iter_mut().zip(w) {
                *den += w;
                if member(j) {
                    *num += w;
                }
            }
        }
        let (tx, ty) = (cx - pos[2 * i], cy - pos[2 * i + 1]);
        let to_centroid = (tx * tx + ty * ty + 1e-12).sqrt();
        let (c, s, known) = (fac[3 * i], fac[3 * i + 1], fac[3 * i + 2]);
        f[0] = nearest;
        f[1] = share[0].0 / (share[0].1 + 1e-3);
        f[2] = share[1].0 / (share[1].1 + 1e-3);
        f[3] = to_centroid.min(2.0 * FAR as f32);
        f[4] = (c * tx + s * ty) / (to_centroid + 1e-3) * known;
        f[5] = (c * fx + s * fy) * known;
    }
}

/// The [`GAZE_FEATURES`] of one hypothesis, after its [`TOKEN_FEATURES`] in each
/// token's values of `out`: for every person token, the share of members among the people
/// it looks at, and among the people who look at it. A look at `j` from `i` weighs
/// `(1 - (d / reach)^2)^2` by distance (`dist(i, j)`, scale units) times the squared cosine
/// between `i`'s facing and the direction to `j`, in front only; an unknown facing looks
/// at nobody. Shares are of the weight, zero when nobody is looked at.
fn gaze_features(
    code: &[u32],
    (pos, fac): (&[f32], &[f32]),
    dist: impl Fn(usize, usize) -> f32,
    reach: f32,
    out: &mut [f32],
) {
    let n = code.len();
    let width = out.len() / n;
    let person = |i: usize| code[i] < LANDMARK;
    // How much `i` looks at `j`.
    let look = |i: usize, j: usize| {
        let d = dist(i, j);
        if d >= reach || d <= 1e-6 || fac[3 * i + 2] == 0.0 {
            return 0.0;
        }
        let c = (fac[3 * i] * (pos[2 * j] - pos[2 * i]) + fac[3 * i + 1] * (pos[2 * j + 1] - pos[2 * i + 1])) / d;
        let near = 1.0 - (d / reach).powi(2);
        if c > 0.0 { near * near * c * c } else { 0.0 }
    };
    for i in (0..n).filter(|&i| person(i)) {
        let (mut at, mut by) = ((0f32, 0f32), (0f32, 0f32));
        for j in (0..n).filter(|&j| j != i && person(j)) {
            let m = if code[j] == MEMBER { 1.0 } else { 0.0 };
            let (w_at, w_by) = (look(i, j), look(j, i));
            at = (at.0 + w_at * m, at.1 + w_at);
            by = (by.0 + w_by * m, by.1 + w_by);
        }
        let f = &mut out[i * width + TOKEN_FEATURES..][..GAZE_FEATURES];
        f[0] = at.0 / (at.1 + 1e-3);
        f[1] = by.0 / (by.1 + 1e-3);
    }
}

/// The readout: membership-carrying keys and values, queries from the members' mean.
#[derive(Debug, Clone)]
pub(crate) struct SharedReadout {
    norm: LayerNorm,
    query_norm: LayerNorm,
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    membership_k: Embedding,
    membership_v: Embedding,
    features_k: Linear,
    features_v: Linear,
    /// The gaze features' key and value maps, `(d, GAZE_FEATURES)` each, with
    /// [`crate::Config::gaze_features`]; they start at zero, so a ranker fine-tuned with
    /// them starts as the ranker it came from.
    gaze: Option<(Tensor, Tensor)>,
    queries: Tensor,
    norm2: LayerNorm,
    up: Linear,
    down: Linear,
    heads: usize,
}

impl SharedReadout {
    pub(crate) fn new(cfg: &crate::Config, vb: VarBuilder) -> Result<Self> {
        let (dim, heads, queries) = (cfg.dim, cfg.heads, cfg.readout_queries);
        if queries == 0 {
            candle_core::bail!("config.readout_queries must be at least 1");
        }
        Ok(Self {
            norm: LayerNorm::new(dim, vb.pp("norm"))?,
            query_norm: LayerNorm::new(dim, vb.pp("query_norm"))?,
            q: linear(dim, dim, vb.pp("q"))?,
            k: linear(dim, dim, vb.pp("k"))?,
            v: linear(dim, dim, vb.pp("v"))?,
            o: linear(queries * dim, dim, vb.pp("o"))?,
            membership_k: embedding(MEMBERSHIP_CODES, dim, vb.pp("membership_k"))?,
            membership_v: embedding(MEMBERSHIP_CODES, dim, vb.pp("membership_v"))?,
            features_k: linear_no_bias(TOKEN_FEATURES, dim, vb.pp("features_k"))?,
            features_v: linear_no_bias(TOKEN_FEATURES, dim, vb.pp("features_v"))?,
            gaze: if cfg.gaze_features {
                let zero = |name: &str| vb.pp(name).get_with_hints((dim, GAZE_FEATURES), "weight", Init::Const(0.0));
                Some((zero("gaze_k")?, zero("gaze_v")?))
            } else {
                None
            },
            queries: vb.get_with_hints((queries, dim), "queries", Init::Randn { mean: 0.0, stdev: 0.5 })?,
            norm2: LayerNorm::new(dim, vb.pp("norm2"))?,
            up: linear(dim, 2 * dim, vb.pp("mlp.up"))?,
            down: linear(2 * dim, dim, vb.pp("mlp.down"))?,
            heads,
        })
    }

    /// `(members (R, d), everyone (R, d))` for the hypotheses `rows (R)` / `membership
    /// (R, N)` of the scenes in `input`.
    ///
    /// Each token's key and value is a projection of its scene token plus the membership
    /// code's vector plus a linear map of the [`token_features`]: the scene part is linear
    /// in the token, so it is projected once per scene, and the per-hypothesis part is one
    /// product of the codes and features `(R, N, 10)`. Local scenes cut from one crowd
    /// ([`ReadoutInput::index`]) never build per-hypothesis keys and values at all
    /// ([`SharedReadout::attend_factorised`]).
    pub(crate) fn forward(
        &self,
        input: &ReadoutInput<'_>,
        rows: &Tensor,
        membership: &Tensor,
    ) -> Result<(Tensor, Tensor)> {
        let member = membership.eq(MEMBER)?.to_dtype(DType::F32)?;
        let mask = input.token_mask.index_select(rows, 0)?;
        let (r, n) = membership.dims2()?;
        let codes = Tensor::eye(MEMBERSHIP_CODES, DType::F32, membership.device())?
            .index_select(&membership.flatten_all()?, 0)?
            .reshape((r, n, MEMBERSHIP_CODES))?;
        let per = Tensor::cat(&[&codes, &token_features(input, rows, membership, self.gaze.is_some())?], 2)?;
        let mut maps = vec![
            Tensor::cat(&[self.membership_k.embeddings(), self.membership_v.embeddings()], 1)?,
            Tensor::cat(&[self.features_k.weight(), self.features_v.weight()], 0)?.t()?,
        ];
        if let Some((k, v)) = &self.gaze {
            maps.push(Tensor::cat(&[k, v], 0)?.t()?);
        }
        let per_kv = Tensor::cat(&maps, 0)?;
        // Keys and values of the scene tokens in one product (both layers have biases).
        let biases: Option<Vec<Tensor>> = [&self.k, &self.v].iter().map(|l| l.bias().cloned()).collect();
        let scene_kv = Linear::new(
            Tensor::cat(&[self.k.weight(), self.v.weight()], 0)?,
            biases.map(|b| Tensor::cat(&b, 0)).transpose()?,
        )
        .forward(&self.norm.forward(input.tokens)?)?;
        let d = self.queries.dim(1)?;
        let (members, everyone, read) = match input.index {
            None => {
                let tokens = input.tokens.index_select(rows, 0)?;
                let (members, everyone) = (masked_mean(&tokens, &member)?, masked_mean(&tokens, &mask)?);
                let kv = (scene_kv.index_select(rows, 0)? + per.broadcast_matmul(&per_kv)?)?;
                let q = self.queries_of(&members)?;
                let read = self.attend(&q, (&kv.narrow(2, 0, d)?, &kv.narrow(2, d, d)?), &mask)?;
                (members, everyone, read)
            }
            Some(index) => {
                let slots = local_slots(index, rows, n)?;
                let pool = |w: &Tensor| -> Result<Tensor> {
                    let m = input.tokens.dim(0)?;
                    let spread = Tensor::zeros((r, m), DType::F32, w.device())?.scatter_add(&slots, w, 1)?;
                    spread.matmul(input.tokens)?.broadcast_div(&(w.sum_keepdim(1)? + 1e-6)?)
                };
                let (members, everyone) = (pool(&member)?, pool(&mask)?);
                let q = self.queries_of(&members)?;
                let read = self.attend_factorised(&q, &scene_kv, (&per, &per_kv), &slots, &mask)?;
                (members, everyone, read)
            }
        };
        let x = (members + self.o.forward(&read)?)?;
        let x = (&x + self.down.forward(&self.up.forward(&self.norm2.forward(&x)?)?.gelu_erf()?)?)?;
        Ok((x, everyone))
    }

    /// The queries `(R, nq, d)`: the members' mean token, projected, plus each learned
    /// offset.
    fn queries_of(&self, members: &Tensor) -> Result<Tensor> {
        self.q.forward(&self.query_norm.forward(members)?)?.unsqueeze(1)?.broadcast_add(&self.queries.unsqueeze(0)?)
    }

    /// Multi-head attention of the queries `q (R, nq, d)` over the keys and values
    /// `(R, N, d)` with the key mask `(R, N)`: the read `(R, nq * d)`.
    fn attend(&self, q: &Tensor, (k, v): (&Tensor, &Tensor), mask: &Tensor) -> Result<Tensor> {
        let (r, n, d) = k.dims3()?;
        let nq = q.dim(1)?;
        let (h, dh) = (self.heads, d / self.heads);
        let split = |t: &Tensor, len: usize| t.reshape((r, len, h, dh))?.transpose(1, 2)?.contiguous();
        let att = (split(q, nq)?.matmul(&split(k, n)?.t()?)? / (dh as f64).sqrt())?;
        let att = att.broadcast_add(&((mask - 1.0)? * 1e9)?.reshape((r, 1, 1, n))?)?;
        let att = candle_nn::ops::softmax(&att, D::Minus1)?;
        att.matmul(&split(v, n)?)?.transpose(1, 2)?.reshape((r, nq * d))
    }

    /// [`SharedReadout::attend`] for local scenes cut from one crowd, without building
    /// the keys and values `(R, N, d)`: slot `j` of hypothesis `r` holds crowd token
    /// `slots[r, j]`, and its key is `K[slots[r, j]] + per[r, j] W`. So a query's logits
    /// are its products with every crowd token's key, gathered at the slots, plus its
    /// product with `W` applied to the slot's codes and features; and the read is the
    /// attention scattered back onto the crowd's tokens times their values, plus the
    /// attention-weighted codes and features times `W`. The same numbers, with work per
    /// hypothesis of `crowd + slots x 10` per query instead of `slots x d`.
    fn attend_factorised(
        &self,
        q: &Tensor,
        scene_kv: &Tensor,
        (per, per_kv): (&Tensor, &Tensor),
        slots: &Tensor,
        mask: &Tensor,
    ) -> Result<Tensor> {
        let (r, nq, d) = q.dims3()?;
        let (m, n, c) = (scene_kv.dim(0)?, slots.dim(1)?, per.dim(2)?);
        let (h, dh) = (self.heads, d / self.heads);
        // Heads first: `(h, R * nq, dh)` against `(h, dh, M)` crowd keys.
        let qh = q.reshape((r * nq, h, dh))?.transpose(0, 1)?.contiguous()?;
        let heads = |t: &Tensor, len: usize| t.reshape((len, h, dh))?.transpose(0, 1)?.contiguous();
        let (ks, vs) = (heads(&scene_kv.narrow(1, 0, d)?, m)?, heads(&scene_kv.narrow(1, d, d)?, m)?);
        // `(h, c, dh)` slices of the codes-and-features map.
        let per_heads = |t: &Tensor| t.reshape((c, h, dh))?.transpose(0, 1)?.contiguous();
        let (wk, wv) = (per_heads(&per_kv.narrow(1, 0, d)?)?, per_heads(&per_kv.narrow(1, d, d)?)?);
        let index = slots.unsqueeze(1)?.broadcast_as((r, nq, n))?.reshape((1, r * nq, n))?;
        let index = index.broadcast_as((h, r * nq, n))?.contiguous()?;
        let scene = qh.matmul(&ks.t()?)?.gather(&index, 2)?;
        // `(R, h * nq, c)` query maps against `(R, c, N)` slot codes and features.
        let qw = qh.matmul(&wk.t()?)?.reshape((h, r, nq, c))?.permute((1, 0, 2, 3))?.reshape((r, h * nq, c))?;
        let own = qw.matmul(&per.t()?.contiguous()?)?.reshape((r, h, nq, n))?.permute((1, 0, 2, 3))?;
        let att = ((scene + own.reshape((h, r * nq, n))?)? / (dh as f64).sqrt())?;
        let masked = ((mask - 1.0)? * 1e9)?.unsqueeze(1)?.broadcast_as((r, nq, n))?.reshape((1, r * nq, n))?;
        let att = candle_nn::ops::softmax(&att.broadcast_add(&masked)?, D::Minus1)?;
        let spread = Tensor::zeros((h, r * nq, m), DType::F32, q.device())?.scatter_add(&index, &att, 2)?;
        let from_scene = spread.matmul(&vs)?;
        let att_r = att.reshape((h, r, nq, n))?.permute((1, 0, 2, 3))?.reshape((r, h * nq, n))?;
        let weighted = att_r.matmul(&per.contiguous()?)?.reshape((r, h, nq, c))?.permute((1, 0, 2, 3))?;
        let from_own = weighted.reshape((h, r * nq, c))?.matmul(&wv)?;
        // `(h, R * nq, dh)` -> `(R, nq, h, dh)` -> `(R, nq * d)`.
        (from_scene + from_own)?.reshape((h, r, nq, dh))?.permute((1, 2, 0, 3))?.reshape((r, nq * d))
    }
}

/// The crowd token of every slot of the hypotheses `rows (R)`: `(R, N)` u32, from each
/// local scene's slots `index (B * N)`, padding pointing at token 0.
fn local_slots(index: &[Option<usize>], rows: &Tensor, n: usize) -> Result<Tensor> {
    let slots: Vec<Option<usize>> =
        rows.to_vec1::<u32>()?.iter().flat_map(|&b| index[b as usize * n..][..n].to_vec()).collect();
    crate::model::slot_tensor(&slots, rows.device())?.reshape((rows.dim(0)?, n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::NON_MEMBER;
    use candle_core::Device;

    /// Three people in a row along x, 1 m apart, in 4 m units; the first two face +x,
    /// the third faces back at them; then one landmark and one padding slot.
    fn input(device: &Device) -> (Tensor, Tensor, Tensor, Tensor) {
        let xs = [0.0f32, 1.0, 2.0, 0.5, 0.0];
        let positions: Vec<f32> = xs.iter().flat_map(|&x| [x / 4.0, if x == 0.5 { 0.5 } else { 0.0 }]).collect();
        let facing = [1.0f32, 0.0, 1.0, 1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let n = xs.len();
        let mut distances = vec![0f32; n * n];
        for i in 0..4 {
            for j in 0..4 {
                let (a, b) = (&positions[2 * i..2 * i + 2], &positions[2 * j..2 * j + 2]);
                distances[i * n + j] = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            }
        }
        let t = |v: Vec<f32>, shape: (usize, usize, usize)| Tensor::from_vec(v, shape, device).unwrap();
        let mask = Tensor::from_vec(vec![1f32, 1.0, 1.0, 1.0, 0.0], (1, n), device).unwrap();
        (t(positions, (1, n, 2)), t(facing.to_vec(), (1, n, 3)), t(distances, (1, n, n)), mask)
    }

    /// [`token_features`] of the [`input`] scene for one hypothesis's codes: `(N, width)`.
    fn features_of(codes: [u32; 5], gaze: bool) -> Vec<Vec<f32>> {
        let device = Device::Cpu;
        let (positions, facing, distances, mask) = input(&device);
        let tokens = Tensor::zeros((1, 5, 4), DType::F32, &device).unwrap();
        let input = ReadoutInput {
            tokens: &tokens,
            token_mask: &mask,
            positions: &positions,
            facing: &facing,
            distances: &distances,
            index: None,
            scale: 4.0,
        };
        let rows = Tensor::zeros(1, DType::U32, &device).unwrap();
        let membership = Tensor::new(&[codes], &device).unwrap();
        token_features(&input, &rows, &membership, gaze).unwrap().to_vec3().unwrap().remove(0)
    }

    #[test]
    fn gaze_features_say_whom_each_person_looks_at() {
        // People at x = 0 and 1 m facing +x and at 2 m facing -x, a landmark, padding; a
        // look reaches 2 m, so the first looks at the second, who looks at the third, who
        // looks back.
        let features = |codes: [u32; 5]| {
            let f = features_of(codes, true);
            assert!(f.iter().all(|t| t.len() == TOKEN_FEATURES + GAZE_FEATURES));
            f
        };
        let close = |a: f32, b: f32| (a - b).abs() < 1e-2;
        let pair = features([MEMBER, MEMBER, NON_MEMBER, LANDMARK, PADDING]);
        let gaze = |f: &Vec<f32>| (f[TOKEN_FEATURES], f[TOKEN_FEATURES + 1]);
        let is = |f: &Vec<f32>, (at, by): (f32, f32)| close(gaze(f).0, at) && close(gaze(f).1, by);
        // The second member looks at the outsider, looked at by the first and by it; the
        // outsider looks at a member who looks back: a sign it belongs in.
        assert!(is(&pair[0], (1.0, 0.0)) && is(&pair[1], (0.0, 0.5)) && is(&pair[2], (1.0, 1.0)), "{pair:?}");
        assert_eq!(gaze(&pair[3]), (0.0, 0.0), "a landmark looks at nobody");
        // The first alone: it looks at someone left out.
        let alone = features([MEMBER, NON_MEMBER, NON_MEMBER, LANDMARK, PADDING]);
        assert!(is(&alone[0], (0.0, 0.0)) && is(&alone[1], (0.0, 0.5)) && is(&alone[2], (0.0, 0.0)), "{alone:?}");
        // The first six features are those without gaze.
        let plain = features_of([MEMBER, MEMBER, NON_MEMBER, LANDMARK, PADDING], false);
        assert!(plain.iter().zip(&pair).all(|(a, b)| a[..] == b[..TOKEN_FEATURES]));
    }

    #[test]
    fn token_features_see_the_members_around_each_token() {
        let f = features_of([MEMBER, MEMBER, NON_MEMBER, LANDMARK, PADDING], false);
        let f = &f;
        // The features keep small guards against division by zero: hence the tolerance.
        let close = |a: f32, b: f64| (f64::from(a) - b).abs() < 1e-2;
        // The outsider stands 1 m (0.25 units) from the nearest member, and all its
        // neighbours are members.
        assert!(close(f[2][0], 0.25) && close(f[2][1], 1.0) && close(f[2][2], 1.0), "{:?}", f[2]);
        // The first member's only fellow is 1 m away; at the 1 m width the outsider 2 m
        // away weighs exp(-2) against the fellow's exp(-0.5).
        let share = (-0.5f64).exp() / ((-0.5f64).exp() + (-2.0f64).exp());
        assert!(close(f[0][0], 0.25) && close(f[0][1], share), "{:?}", f[0]);
        // The members' centroid is at x = 0.5 m: the outsider faces it, the first member
        // faces it too, the second faces away; the members' mean facing is +x.
        assert!(close(f[2][3], 0.375) && close(f[2][4], 1.0) && close(f[2][5], -1.0), "{:?}", f[2]);
        assert!(close(f[0][4], 1.0) && close(f[1][4], -1.0) && close(f[1][5], 1.0), "{:?}", f[..2].to_vec());
        // Landmarks have no facing.
        assert!(close(f[3][4], 0.0) && close(f[3][5], 0.0), "{:?}", f[3]);
    }
}
