//! Ranker inputs in the robot's frame (the paper's section "Hypothesis Ranking": person
//! tokens with position, facing, bearing and distance from the robot; landmark tokens with
//! label and extent), and their padding into [`SceneBatch`]es.

use candle_core::{Device, Tensor};
use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Person, PersonId, Pose2};
use groupjoin_text::TextEncoding;

use crate::model::{
    HYPOTHESIS_FEATURES, LANDMARK, LANDMARK_FEATURES, MEMBER, NON_MEMBER, PADDING, PERSON_FEATURES, SceneBatch,
};
use crate::{RankerError, Result};

/// A landmark the ranker can relate groups to.
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkInput {
    /// The sentence embedding of its label (from `groupjoin-text`).
    pub label_embedding: Vec<f32>,
    /// Its outline in the world frame (one vertex is enough for a point landmark).
    pub outline: Vec<Point2>,
}

/// One scene as the ranker sees it.
#[derive(Debug, Clone, Copy)]
pub struct SceneInput<'a> {
    /// The robot's pose in the world frame.
    pub robot: Pose2,
    /// Everyone the robot sees.
    pub people: &'a [Person],
    /// The labelled landmarks.
    pub landmarks: &'a [LandmarkInput],
}

/// Per-scene features: flat row-major arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneFeatures {
    /// Person ids, in token order.
    pub ids: Vec<PersonId>,
    /// `ids.len() x 8`.
    pub people: Vec<f32>,
    /// `landmarks x 3`.
    pub landmarks: Vec<f32>,
    /// `landmarks x text_dim`.
    pub labels: Vec<f32>,
}

impl SceneFeatures {
    /// Number of landmarks.
    pub fn landmark_count(&self) -> usize {
        self.landmarks.len() / LANDMARK_FEATURES
    }

    /// The people `indices` (token indices, in the order given) with every landmark's
    /// geometry, for a local scene cut from this one: a person's features do not depend on
    /// who else is in view. The label embeddings are not carried (`labels` is empty):
    /// a local scene is scored from an encoding that already holds them. Indices must be
    /// below `ids.len()`.
    pub(crate) fn local_geometry(&self, indices: &[usize]) -> SceneFeatures {
        SceneFeatures {
            ids: indices.iter().map(|&i| self.ids[i]).collect(),
            people: indices
                .iter()
                .flat_map(|&i| self.people[i * PERSON_FEATURES..(i + 1) * PERSON_FEATURES].iter().copied())
                .collect(),
            landmarks: self.landmarks.clone(),
            labels: Vec::new(),
        }
    }

    /// Each person's token index, by id (for [`SceneFeatures::member_indices_in`]).
    pub(crate) fn token_index(&self) -> std::collections::HashMap<PersonId, usize> {
        self.ids.iter().enumerate().map(|(i, &id)| (id, i)).collect()
    }

    /// As [`SceneFeatures::member_indices`], from a [`SceneFeatures::token_index`].
    pub(crate) fn member_indices_in(
        &self,
        hypothesis: &[PersonId],
        index: &std::collections::HashMap<PersonId, usize>,
    ) -> Result<Vec<usize>> {
        hypothesis.iter().map(|id| index.get(id).copied().ok_or(RankerError::UnknownMember { id: *id })).collect()
    }

    /// Token indices of a hypothesis's members.
    ///
    /// # Errors
    /// [`RankerError::UnknownMember`] for an id that is not in the scene.
    pub fn member_indices(&self, hypothesis: &[PersonId]) -> Result<Vec<usize>> {
        hypothesis
            .iter()
            .map(|id| self.ids.iter().position(|i| i == id).ok_or(RankerError::UnknownMember { id: *id }))
            .collect()
    }
}

/// An instruction as the ranker reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct TextFeatures {
    /// `len x text_dim` token states.
    pub tokens: Vec<f32>,
    /// Number of tokens.
    pub len: usize,
    /// The sentence embedding.
    pub embedding: Vec<f32>,
}

#[cfg(test)]
impl TextFeatures {
    /// A random instruction of `len` tokens of width `dim`, for tests: token states in
    /// `[-1, 1)`, then the sentence embedding in `[-0.1, 0.1)`.
    pub(crate) fn random(rng: &mut impl rand::RngExt, len: usize, dim: usize) -> Self {
        Self {
            tokens: (0..len * dim).map(|_| rng.random_range(-1.0..1.0)).collect(),
            len,
            embedding: (0..dim).map(|_| rng.random_range(-0.1..0.1)).collect(),
        }
    }
}

impl TextFeatures {
    /// From an encoder output.
    ///
    /// # Errors
    /// [`RankerError::Candle`] when the tensor cannot be read.
    pub fn from_encoding(text: &TextEncoding) -> Result<Self> {
        let len = text.tokens.dim(0)?;
        Ok(Self { tokens: text.tokens.flatten_all()?.to_vec1()?, len, embedding: text.embedding.clone() })
    }
}

/// Computes the features of a scene. `scale` is the config's metres per unit.
///
/// # Errors
/// [`RankerError::NoPeople`], [`RankerError::RobotPose`], [`RankerError::People`] (see
/// [`groupjoin_geometry::validate_people`]), [`RankerError::LandmarkOutline`] or
/// [`RankerError::EmbeddingWidth`].
pub fn scene_features(scene: &SceneInput<'_>, scale: f64, text_dim: usize) -> Result<SceneFeatures> {
    if scene.people.is_empty() {
        return Err(RankerError::NoPeople);
    }
    if !scene.robot.is_finite() {
        return Err(RankerError::RobotPose);
    }
    groupjoin_geometry::validate_people(scene.people)?;
    let mut ids = Vec::with_capacity(scene.people.len());
    let mut people = Vec::with_capacity(scene.people.len() * PERSON_FEATURES);
    for p in scene.people {
        ids.push(p.id);
        let local = scene.robot.inverse_transform_point(&p.position);
        let dist = local.coords.norm();
        let bearing = local.y.atan2(local.x);
        let (c, s, known) = match p.yaw {
            Some(yaw) => ((yaw - scene.robot.yaw).cos(), (yaw - scene.robot.yaw).sin(), 1.0),
            None => (0.0, 0.0, 0.0),
        };
        people.extend(
            [local.x / scale, local.y / scale, c, s, known, dist / scale, bearing.cos(), bearing.sin()]
                .map(|v| v as f32),
        );
    }
    let mut landmarks = Vec::with_capacity(scene.landmarks.len() * LANDMARK_FEATURES);
    let mut labels = Vec::with_capacity(scene.landmarks.len() * text_dim);
    for (i, l) in scene.landmarks.iter().enumerate() {
        if l.outline.is_empty() || l.outline.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(RankerError::LandmarkOutline { index: i });
        }
        if l.label_embedding.len() != text_dim {
            return Err(RankerError::EmbeddingWidth {
                what: format!("landmarks[{i}]"),
                expected: text_dim,
                found: l.label_embedding.len(),
            });
        }
        let n = l.outline.len() as f64;
        let centre = Point2::from(l.outline.iter().fold(Point2::origin().coords, |a, p| a + p.coords) / n);
        let extent = l.outline.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
        let local = scene.robot.inverse_transform_point(&centre);
        landmarks.extend([local.x / scale, local.y / scale, extent / scale].map(|v| v as f32));
        labels.extend_from_slice(&l.label_embedding);
    }
    Ok(SceneFeatures { ids, people, landmarks, labels })
}

/// Pads scenes and their instructions into one batch (`image: None`).
///
/// # Errors
/// [`RankerError::BatchMismatch`], [`RankerError::EmptyInstruction`] or
/// [`RankerError::EmbeddingWidth`].
pub fn scene_batch(
    scenes: &[&SceneFeatures],
    texts: &[&TextFeatures],
    text_dim: usize,
    device: &Device,
) -> Result<SceneBatch> {
    if scenes.len() != texts.len() || scenes.is_empty() {
        return Err(RankerError::BatchMismatch { scenes: scenes.len(), texts: texts.len() });
    }
    if texts.iter().any(|t| t.len == 0) {
        return Err(RankerError::EmptyInstruction);
    }
    let b = scenes.len();
    let p = scenes.iter().map(|s| s.ids.len()).max().unwrap_or(0);
    // At least one landmark slot, so that the shapes never have a zero dimension.
    let l = scenes.iter().map(|s| s.landmark_count()).max().unwrap_or(0).max(1);
    let t = texts.iter().map(|t| t.len).max().unwrap_or(0);
    let mut people = vec![0f32; b * p * PERSON_FEATURES];
    let mut person_mask = vec![0f32; b * p];
    let mut landmarks = vec![0f32; b * l * LANDMARK_FEATURES];
    let mut labels = vec![0f32; b * l * text_dim];
    let mut landmark_mask = vec![0f32; b * l];
    let mut tokens = vec![0f32; b * t * text_dim];
    let mut text_mask = vec![0f32; b * t];
    let mut embedding = Vec::with_capacity(b * text_dim);
    let n_tok = p + l;
    let mut distances = vec![0f32; b * n_tok * n_tok];
    for (i, (s, x)) in scenes.iter().zip(texts).enumerate() {
        // Token positions: people first, then landmark centres, as in the token order.
        let mut at: Vec<Option<(f32, f32)>> = vec![None; n_tok];
        for (slot, f) in at.iter_mut().zip(s.people.chunks(PERSON_FEATURES)) {
            *slot = Some((f[0], f[1]));
        }
        for (slot, f) in at[p..].iter_mut().zip(s.landmarks.chunks(LANDMARK_FEATURES)) {
            *slot = Some((f[0], f[1]));
        }
        for (u, a) in at.iter().enumerate() {
            for (v, c) in at.iter().enumerate() {
                if let (Some(a), Some(c)) = (a, c) {
                    distances[(i * n_tok + u) * n_tok + v] = ((a.0 - c.0).powi(2) + (a.1 - c.1).powi(2)).sqrt();
                }
            }
        }
        let n = s.ids.len();
        people[i * p * PERSON_FEATURES..][..n * PERSON_FEATURES].copy_from_slice(&s.people);
        person_mask[i * p..][..n].fill(1.0);
        let m = s.landmark_count();
        landmarks[i * l * LANDMARK_FEATURES..][..m * LANDMARK_FEATURES].copy_from_slice(&s.landmarks);
        labels[i * l * text_dim..][..m * text_dim].copy_from_slice(&s.labels);
        landmark_mask[i * l..][..m].fill(1.0);
        tokens[i * t * text_dim..][..x.len * text_dim].copy_from_slice(&x.tokens);
        text_mask[i * t..][..x.len].fill(1.0);
        if x.embedding.len() != text_dim {
            return Err(RankerError::EmbeddingWidth {
                what: "instruction".into(),
                expected: text_dim,
                found: x.embedding.len(),
            });
        }
        embedding.extend_from_slice(&x.embedding);
    }
    Ok(SceneBatch {
        people: Tensor::from_vec(people, (b, p, PERSON_FEATURES), device)?,
        person_mask: Tensor::from_vec(person_mask, (b, p), device)?,
        landmarks: Tensor::from_vec(landmarks, (b, l, LANDMARK_FEATURES), device)?,
        labels: Tensor::from_vec(labels, (b, l, text_dim), device)?,
        landmark_mask: Tensor::from_vec(landmark_mask, (b, l), device)?,
        text_tokens: Tensor::from_vec(tokens, (b, t, text_dim), device)?,
        text_mask: Tensor::from_vec(text_mask, (b, t), device)?,
        text_embedding: Tensor::from_vec(embedding, (b, text_dim), device)?,
        distances: Tensor::from_vec(distances, (b, n_tok, n_tok), device)?,
        image: None,
    })
}

/// Membership codes of one hypothesis row for a batch padded to `people` person slots and
/// `landmarks` landmark slots.
pub fn membership_row(scene: &SceneFeatures, members: &[usize], people: usize, landmarks: usize) -> Vec<u32> {
    let mut row = vec![PADDING; people + landmarks];
    row[..scene.ids.len()].fill(NON_MEMBER);
    for &m in members {
        row[m] = MEMBER;
    }
    row[people..people + scene.landmark_count()].fill(LANDMARK);
    row
}

/// Summaries of one hypothesis that mean pools cannot see, in units of the config's
/// scale: its size (over 10, and as a share of everyone), its spread (largest distance
/// from its centroid), the gap to the nearest non-member (2 when there is none), the
/// largest distance from a member to its nearest fellow member, its centroid's distance
/// and bearing (cos, sin) from the robot, and how much its members face their centroid.
pub fn hypothesis_features(scene: &SceneFeatures, members: &[usize]) -> [f32; HYPOTHESIS_FEATURES] {
    let pos = |k: usize| (scene.people[k * PERSON_FEATURES], scene.people[k * PERSON_FEATURES + 1]);
    let dist = |a: (f32, f32), b: (f32, f32)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
    let n = members.len().max(1) as f32;
    let c = members.iter().map(|&k| pos(k)).fold((0.0, 0.0), |a, q| (a.0 + q.0 / n, a.1 + q.1 / n));
    let spread = members.iter().map(|&k| dist(pos(k), c)).fold(0.0, f32::max);
    let gap_out = (0..scene.ids.len())
        .filter(|k| !members.contains(k))
        .flat_map(|k| members.iter().map(move |&m| (k, m)))
        .map(|(k, m)| dist(pos(k), pos(m)))
        .fold(2.0, f32::min);
    let gap_in = members
        .iter()
        .map(|&a| members.iter().filter(|&&b| b != a).map(|&b| dist(pos(a), pos(b))).fold(f32::INFINITY, f32::min))
        .filter(|d| d.is_finite())
        .fold(0.0, f32::max);
    let range = (c.0 * c.0 + c.1 * c.1).sqrt();
    let (bc, bs) = if range > 1e-6 { (c.0 / range, c.1 / range) } else { (1.0, 0.0) };
    let (mut inward, mut known) = (0.0, 0.0);
    for &k in members {
        let f = &scene.people[k * PERSON_FEATURES..(k + 1) * PERSON_FEATURES];
        let to = (c.0 - f[0], c.1 - f[1]);
        let norm = (to.0 * to.0 + to.1 * to.1).sqrt();
        if f[4] > 0.5 && norm > 1e-6 {
            inward += (f[2] * to.0 + f[3] * to.1) / norm;
            known += 1.0;
        }
    }
    let inward = if known > 0.0 { inward / known } else { 0.0 };
    [
        members.len() as f32 / 10.0,
        members.len() as f32 / scene.ids.len().max(1) as f32,
        spread,
        gap_out,
        gap_in,
        range,
        bc,
        bs,
        inward,
    ]
}
