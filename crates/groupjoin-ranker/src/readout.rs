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
//!   it faces like them). Projections are linear, so the per-hypothesis work is additions
//!   and one attention over the tokens: hypotheses x people, not hypotheses x people^2;
//! - the queries are the members' mean token, projected, plus one learned offset per
//!   query: one can look for the members' common shape, another for the non-member that
//!   would complete or break it (the boundary errors of one member too many or too few).

use candle_core::{D, DType, Module, Result, Tensor};
use candle_nn::{Embedding, Init, Linear, VarBuilder, embedding, linear, linear_no_bias};
use groupjoin_nn::layers::{LayerNorm, masked_mean};

use crate::model::{LANDMARK, MEMBER, MEMBERSHIP_CODES};

/// Per-hypothesis features of every token (listed in `token_features`).
pub const TOKEN_FEATURES: usize = 6;

/// Widths, in metres, of the neighbourhoods whose share of members is a token feature.
pub const NEIGHBOURHOODS_M: [f64; 2] = [1.0, 2.5];

/// Largest value of the distance features, in units of the config's scale: a token this
/// far from the group is simply far.
const FAR: f64 = 1.0;

/// What the readout reads of an encoded scene, row-gathered per hypothesis.
pub(crate) struct ReadoutInput<'a> {
    /// `(B, N, d)` scene tokens after self-attention.
    pub tokens: &'a Tensor,
    /// `(B, N)`, 1 for real tokens.
    pub token_mask: &'a Tensor,
    /// `(B, N, 2)` token positions in scale units.
    pub positions: &'a Tensor,
    /// `(B, N, 3)` facing (cos, sin, known), zeros for landmarks.
    pub facing: &'a Tensor,
    /// `(B, N, N)` distances in scale units.
    pub distances: &'a Tensor,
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
/// # Errors
/// candle's, for mismatched shapes.
pub(crate) fn token_features(
    input: &ReadoutInput<'_>,
    rows: &Tensor,
    membership: &Tensor,
    member: &Tensor,
) -> Result<Tensor> {
    let (r, n) = member.dims2()?;
    let device = member.device();
    let pos = input.positions.index_select(rows, 0)?;
    let fac = input.facing.index_select(rows, 0)?;
    let dist = input.distances.index_select(rows, 0)?;
    let m3 = member.unsqueeze(2)?;
    let count = (member.sum_keepdim(1)? + 1e-6)?;
    let centroid = pos.broadcast_mul(&m3)?.sum(1)?.broadcast_div(&count)?;
    let to = centroid.unsqueeze(1)?.broadcast_sub(&pos)?;
    let to_centroid = (to.sqr()?.sum(2)? + 1e-12)?.sqrt()?;
    let (c, s, known) = (fac.narrow(2, 0, 1)?, fac.narrow(2, 1, 1)?, fac.narrow(2, 2, 1)?);
    let facing_dot =
        |x: &Tensor, y: &Tensor| -> Result<Tensor> { (c.broadcast_mul(x)? + s.broadcast_mul(y)?)?.squeeze(2) };
    let inward = facing_dot(&to.narrow(2, 0, 1)?, &to.narrow(2, 1, 1)?)?.div(&(&to_centroid + 1e-3)?)?;
    // The members' mean facing, over those whose facing is known.
    let known_members = known.broadcast_mul(&m3)?;
    let mean_facing = Tensor::cat(&[&c, &s], 2)?.broadcast_mul(&known_members)?.sum(1)?;
    let mean_facing = mean_facing.broadcast_div(&(mean_facing.sqr()?.sum_keepdim(1)?.sqrt()? + 1e-6)?)?.unsqueeze(1)?;
    let alike = facing_dot(&mean_facing.narrow(2, 0, 1)?, &mean_facing.narrow(2, 1, 1)?)?;
    // Neighbours are the other real people: landmarks, padding and the token itself are not.
    let people = membership.lt(LANDMARK)?.to_dtype(DType::F32)?;
    let not_self = (1.0 - Tensor::eye(n, DType::F32, device)?)?.unsqueeze(0)?;
    let neighbours = people.unsqueeze(1)?.broadcast_mul(&not_self)?;
    let nearest = dist
        .broadcast_add(&((1.0 - member.unsqueeze(1)?.broadcast_mul(&not_self)?)? * 1e3)?)?
        .min(2)?
        .clamp(0.0, FAR)?;
    let mut columns = vec![nearest];
    for width in NEIGHBOURHOODS_M {
        let k = input.scale / width;
        let w = ((&dist * k)?.sqr()? * -0.5)?.exp()?.mul(&neighbours)?;
        let share = w.matmul(&m3)?.squeeze(2)?.div(&(w.sum(2)? + 1e-3)?)?;
        columns.push(share);
    }
    columns.push(to_centroid.clamp(0.0, 2.0 * FAR)?);
    columns.push(inward.mul(&known.squeeze(2)?)?);
    columns.push(alike.mul(&known.squeeze(2)?)?);
    let f = Tensor::stack(&columns, 2)?;
    debug_assert_eq!(f.dims3()?, (r, n, TOKEN_FEATURES));
    Ok(f)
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
    queries: Tensor,
    norm2: LayerNorm,
    up: Linear,
    down: Linear,
    heads: usize,
}

impl SharedReadout {
    pub(crate) fn new(dim: usize, heads: usize, queries: usize, vb: VarBuilder) -> Result<Self> {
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
            queries: vb.get_with_hints((queries, dim), "queries", Init::Randn { mean: 0.0, stdev: 0.5 })?,
            norm2: LayerNorm::new(dim, vb.pp("norm2"))?,
            up: linear(dim, 2 * dim, vb.pp("mlp.up"))?,
            down: linear(2 * dim, dim, vb.pp("mlp.down"))?,
            heads,
        })
    }

    /// `(members (R, d), everyone (R, d))` for the hypotheses `rows (R)` / `membership
    /// (R, N)` of the scenes in `input`.
    pub(crate) fn forward(
        &self,
        input: &ReadoutInput<'_>,
        rows: &Tensor,
        membership: &Tensor,
    ) -> Result<(Tensor, Tensor)> {
        let member = membership.eq(MEMBER)?.to_dtype(DType::F32)?;
        let mask = input.token_mask.index_select(rows, 0)?;
        let tokens = input.tokens.index_select(rows, 0)?;
        let (members, everyone) = (masked_mean(&tokens, &member)?, masked_mean(&tokens, &mask)?);
        let features = token_features(input, rows, membership, &member)?;
        // Linear in the scene token: its projections are made once per scene.
        let scene = self.norm.forward(input.tokens)?;
        let k = ((self.k.forward(&scene)?.index_select(rows, 0)? + self.membership_k.forward(membership)?)?
            + self.features_k.forward(&features)?)?;
        let v = ((self.v.forward(&scene)?.index_select(rows, 0)? + self.membership_v.forward(membership)?)?
            + self.features_v.forward(&features)?)?;
        let q = self
            .q
            .forward(&self.query_norm.forward(&members)?)?
            .unsqueeze(1)?
            .broadcast_add(&self.queries.unsqueeze(0)?)?;
        let (r, n, d) = k.dims3()?;
        let nq = q.dim(1)?;
        let (h, dh) = (self.heads, d / self.heads);
        let split = |t: &Tensor, len: usize| t.reshape((r, len, h, dh))?.transpose(1, 2)?.contiguous();
        let att = (split(&q, nq)?.matmul(&split(&k, n)?.t()?)? / (dh as f64).sqrt())?;
        let att = att.broadcast_add(&((&mask - 1.0)? * 1e9)?.reshape((r, 1, 1, n))?)?;
        let att = candle_nn::ops::softmax(&att, D::Minus1)?;
        let read = att.matmul(&split(&v, n)?)?.transpose(1, 2)?.reshape((r, nq * d))?;
        let x = (members + self.o.forward(&read)?)?;
        let x = (&x + self.down.forward(&self.up.forward(&self.norm2.forward(&x)?)?.gelu_erf()?)?)?;
        Ok((x, everyone))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{NON_MEMBER, PADDING};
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

    #[test]
    fn token_features_see_the_members_around_each_token() {
        let device = Device::Cpu;
        let (positions, facing, distances, mask) = input(&device);
        let tokens = Tensor::zeros((1, 5, 4), DType::F32, &device).unwrap();
        let input = ReadoutInput {
            tokens: &tokens,
            token_mask: &mask,
            positions: &positions,
            facing: &facing,
            distances: &distances,
            scale: 4.0,
        };
        let rows = Tensor::zeros(1, DType::U32, &device).unwrap();
        let membership = Tensor::new(&[[MEMBER, MEMBER, NON_MEMBER, LANDMARK, PADDING]], &device).unwrap();
        let member = membership.eq(MEMBER).unwrap().to_dtype(DType::F32).unwrap();
        let f: Vec<Vec<Vec<f32>>> = token_features(&input, &rows, &membership, &member).unwrap().to_vec3().unwrap();
        let f = &f[0];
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
