//! The paper's two oracle-group baselines (section "Experiments"):
//!
//! - [`handcrafted`]: the F-formation rule of thumb after Barua et al. (2024): a queue is
//!   joined behind its tail at the queue's own spacing, facing along it; a conversation in
//!   the widest gap of its o-space circle at the members' radius, facing the centre; an
//!   audience at the best free spot behind the last row, not blocking anyone, facing the
//!   focal point;
//! - [`Regression`]: after Hedayati et al., a separate linear (ridge) regression per
//!   formation size from the members' positions and facings in a canonical frame to the
//!   joining position and heading, fitted on simulated scenes with `truth.joiner`.
//!
//! Both are *oracle-group* methods: they are given the members (a queue in line order) and
//! the topology. The audience's focal point is not given: it is estimated as the
//! least-squares meeting point of the members' lines of sight. Free space (obstacles at
//! the robot radius, 0.4 m from people) is a perception check both may use; the scoring
//! rules of `metrics.md` are not consulted.

use std::f64::consts::PI;
use std::path::Path;

use groupjoin_geometry::math::{Point2, Vector2, angle_diff, facing, heading_of, normalize_angle};
use groupjoin_geometry::{Obstacle, Person, Pose2};
use groupjoin_scene::{Scene, Topology};
use nalgebra::{DMatrix, DVector};

use crate::error::{EvalError, Result};

/// A group member as the baselines see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Member {
    /// Position.
    pub position: Point2,
    /// Facing, when known.
    pub yaw: Option<f64>,
}

/// What an oracle-group method is given about one scene.
#[derive(Debug, Clone)]
pub struct OracleInput {
    /// The group's members (a queue in line order, head first).
    pub members: Vec<Member>,
    /// The group's topology.
    pub topology: Topology,
    /// Everyone else's position.
    pub others: Vec<Point2>,
    /// Static obstacles.
    pub obstacles: Vec<Obstacle>,
    /// The robot's footprint radius.
    pub robot_radius: f64,
}

impl OracleInput {
    /// The oracle input of a scene with truth and positions for everyone.
    pub fn from_scene(scene: &Scene) -> Result<Self> {
        let invalid = |field: String, reason: &str| EvalError::Invalid {
            file: scene.name.clone().into(),
            field,
            reason: reason.to_owned(),
        };
        let truth = scene.truth.as_ref().ok_or_else(|| invalid("truth".into(), "is missing"))?;
        let mut members = Vec::with_capacity(truth.group.len());
        for (i, id) in truth.group.iter().enumerate() {
            let p = scene.people.iter().find(|p| p.id == *id).and_then(|p| Some((p.position()?, p.yaw)));
            let (position, yaw) = p.ok_or_else(|| invalid(format!("truth.group[{i}]"), "has no position"))?;
            members.push(Member { position, yaw });
        }
        let others =
            scene.people.iter().filter(|p| !truth.group.contains(&p.id)).filter_map(|p| p.position()).collect();
        let obstacles = scene.obstacles.iter().filter_map(|o| o.to_obstacle().ok()).collect();
        Ok(Self { members, topology: truth.topology, others, obstacles, robot_radius: scene.robot.radius })
    }

    fn is_free(&self, p: &Point2) -> bool {
        self.obstacles.iter().all(|o| o.distance(p) >= self.robot_radius)
            && self.members.iter().map(|m| m.position).chain(self.others.iter().copied()).all(|q| (q - p).norm() >= 0.4)
    }

    fn centroid(&self) -> Point2 {
        crate::validity::centroid(&self.members.iter().map(|m| m.position).collect::<Vec<_>>())
    }
}

/// The handcrafted F-formation rule; `None` when no free pose is found.
pub fn handcrafted(input: &OracleInput) -> Option<Pose2> {
    if input.members.is_empty() {
        return None;
    }
    match input.topology {
        Topology::Queue => handcrafted_queue(input),
        Topology::Conversation => handcrafted_conversation(input),
        Topology::Audience => handcrafted_audience(input),
    }
}

fn handcrafted_queue(input: &OracleInput) -> Option<Pose2> {
    let m = &input.members;
    let tail = m.last()?.position;
    let dir = if m.len() >= 2 { (m[m.len() - 2].position - tail).try_normalize(1e-9)? } else { facing(m[0].yaw?) };
    let spacing = if m.len() >= 2 {
        let total: f64 = m.windows(2).map(|w| (w[0].position - w[1].position).norm()).sum();
        (total / (m.len() - 1) as f64).clamp(0.6, 1.1)
    } else {
        0.8
    };
    let heading = heading_of(&dir)?;
    // Straight behind first; then fan out and shorten or lengthen the step.
    for turn in [0.0f64, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0] {
        for step in [spacing, spacing - 0.2, spacing + 0.2] {
            let back = normalize_angle(heading + PI + turn.to_radians());
            let p = tail + facing(back) * step.clamp(0.55, 1.15);
            if input.is_free(&p) {
                return Some(Pose2::new(p.x, p.y, heading));
            }
        }
    }
    None
}

fn handcrafted_conversation(input: &OracleInput) -> Option<Pose2> {
    let c = input.centroid();
    let radius =
        (input.members.iter().map(|m| (m.position - c).norm()).sum::<f64>() / input.members.len() as f64).max(0.45);
    let mut angles: Vec<f64> = input.members.iter().filter_map(|m| heading_of(&(m.position - c))).collect();
    if angles.is_empty() {
        angles.push(0.0);
    }
    angles.sort_by(f64::total_cmp);
    // Gaps between angular neighbours (circularly), widest first.
    let mut gaps: Vec<(f64, f64)> = (0..angles.len())
        .map(|i| {
            let a = angles[i];
            let b = if i + 1 < angles.len() { angles[i + 1] } else { angles[0] + 2.0 * PI };
            let width = if angles.len() == 1 { 2.0 * PI } else { b - a };
            (width, a + width / 2.0)
        })
        .collect();
    gaps.sort_by(|x, y| y.0.total_cmp(&x.0));
    for (_, mid) in gaps {
        for r in [radius, radius * 1.15, radius * 1.3] {
            let p = c + facing(mid) * r;
            if input.is_free(&p) {
                return Some(Pose2::new(p.x, p.y, heading_of(&(c - p))?));
            }
        }
    }
    None
}

/// The least-squares meeting point of the members' lines of sight; `None` when they are
/// (nearly) parallel or no facing is known.
pub fn estimate_focal(members: &[Member]) -> Option<Point2> {
    let mut a = nalgebra::Matrix2::<f64>::zeros();
    let mut b = nalgebra::Vector2::<f64>::zeros();
    let mut n = 0;
    for m in members {
        let Some(yaw) = m.yaw else { continue };
        let d = facing(yaw);
        let proj = nalgebra::Matrix2::identity() - d * d.transpose();
        a += proj;
        b += proj * m.position.coords;
        n += 1;
    }
    if n < 2 || a.determinant().abs() < 1e-3 * n as f64 {
        return None;
    }
    let f = Point2::from(a.try_inverse()? * b);
    // The point must lie in front of the viewers, not behind them.
    let ahead =
        members.iter().filter_map(|m| m.yaw.map(|y| facing(y).dot(&(f - m.position)))).filter(|&d| d > 0.0).count();
    (ahead * 2 > n).then_some(f)
}

fn handcrafted_audience(input: &OracleInput) -> Option<Pose2> {
    let c = input.centroid();
    let focal = estimate_focal(&input.members).or_else(|| {
        // Parallel sight lines: a point a few metres ahead of the mean facing.
        let mean: Vector2 = input.members.iter().filter_map(|m| m.yaw.map(facing)).sum();
        mean.try_normalize(1e-9).map(|d| c + d * 3.0)
    })?;
    let polar: Vec<(f64, f64)> = input
        .members
        .iter()
        .filter_map(|m| Some(((m.position - focal).norm(), heading_of(&(m.position - focal))?)))
        .collect();
    let r_last = polar.iter().map(|p| p.0).fold(0.0, f64::max);
    let mean_angle = heading_of(&(c - focal))?;
    let spread = polar.iter().map(|p| angle_diff(p.1, mean_angle).abs()).fold(0.0, f64::max) + 0.3;
    let mut best: Option<(f64, Pose2)> = None;
    for r in [r_last + 0.8, r_last + 0.6, r_last + 1.0] {
        let steps = (spread / 0.02).ceil() as i64;
        for k in -steps..=steps {
            let a = mean_angle + k as f64 * 0.02;
            let p = focal + facing(a) * r;
            let nearest = input.members.iter().map(|m| (m.position - p).norm()).fold(f64::INFINITY, f64::min);
            if !(0.55..=1.15).contains(&nearest) || !input.is_free(&p) {
                continue;
            }
            let cost = angle_diff(a, mean_angle).abs();
            if best.as_ref().is_none_or(|(bc, _)| cost < *bc) {
                best = Some((cost, Pose2::new(p.x, p.y, heading_of(&(focal - p))?)));
            }
        }
        if best.is_some() {
            break;
        }
    }
    best.map(|(_, p)| p)
}

/// The canonical frame of a formation: the goal decoder's group frame
/// ([`groupjoin_goal::frame::group_pose`]).
fn canonical_frame(members: &[Member]) -> Pose2 {
    let people: Vec<Person> = members.iter().map(|m| Person { id: 0, position: m.position, yaw: m.yaw }).collect();
    groupjoin_goal::frame::group_pose(&people)
}

/// The regression features of a formation in its canonical frame: members sorted by
/// their angle around the centroid, each `(x, y, cos, sin)`, then a constant 1.
fn features(members: &[Member], frame: &Pose2) -> Vec<f64> {
    let mut local: Vec<(f64, [f64; 4])> = members
        .iter()
        .map(|m| {
            let p = frame.inverse_transform_point(&m.position);
            let yaw = m.yaw.map_or(0.0, |y| y - frame.yaw);
            (p.y.atan2(p.x), [p.x, p.y, yaw.cos(), yaw.sin()])
        })
        .collect();
    local.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut f: Vec<f64> = local.into_iter().flat_map(|(_, v)| v).collect();
    f.push(1.0);
    f
}

/// Per-size linear regressions from canonical formation features to the joining pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Regression {
    /// `(size, coefficients)`; coefficients are `(4 size + 1) x 4`, row-major, mapping
    /// features to `(x, y, cos, sin)` of the joining pose in the canonical frame.
    pub models: Vec<(usize, Vec<f64>)>,
    /// The ridge penalty used in the fit.
    pub ridge: f64,
}

impl Regression {
    /// Fits one ridge regression per formation size from `(input, joiner)` examples;
    /// sizes with fewer examples than features are skipped.
    pub fn fit(examples: &[(OracleInput, Pose2)], ridge: f64) -> Self {
        let mut sizes: Vec<usize> = examples.iter().map(|(i, _)| i.members.len()).collect();
        sizes.sort_unstable();
        sizes.dedup();
        let mut models = Vec::new();
        for n in sizes {
            let rows: Vec<&(OracleInput, Pose2)> = examples.iter().filter(|(i, _)| i.members.len() == n).collect();
            let dim = 4 * n + 1;
            if rows.len() < dim {
                continue;
            }
            let mut x = DMatrix::<f64>::zeros(rows.len(), dim);
            let mut y = DMatrix::<f64>::zeros(rows.len(), 4);
            for (r, (input, joiner)) in rows.iter().enumerate() {
                let frame = canonical_frame(&input.members);
                for (c, v) in features(&input.members, &frame).into_iter().enumerate() {
                    x[(r, c)] = v;
                }
                let p = frame.inverse_transform_point(&joiner.position());
                let yaw = joiner.yaw - frame.yaw;
                for (c, v) in [p.x, p.y, yaw.cos(), yaw.sin()].into_iter().enumerate() {
                    y[(r, c)] = v;
                }
            }
            let xtx = x.transpose() * &x + DMatrix::<f64>::identity(dim, dim) * ridge;
            let Some(chol) = xtx.cholesky() else { continue };
            let w = chol.solve(&(x.transpose() * y));
            models.push((n, (0..dim).flat_map(|r| (0..4).map(move |c| (r, c))).map(|rc| w[rc]).collect()));
        }
        Self { models, ridge }
    }

    /// Predicts the joining pose; `None` for a formation size that was not fitted.
    pub fn predict(&self, input: &OracleInput) -> Option<Pose2> {
        let n = input.members.len();
        let (_, w) = self.models.iter().find(|(size, _)| *size == n)?;
        let frame = canonical_frame(&input.members);
        let f = DVector::from_vec(features(&input.members, &frame));
        let w = DMatrix::from_row_slice(4 * n + 1, 4, w);
        let out = w.transpose() * f;
        let p = frame.transform_point(&Point2::new(out[0], out[1]));
        let yaw = out[3].atan2(out[2]) + frame.yaw;
        Some(Pose2::new(p.x, p.y, yaw))
    }

    /// Writes `model.safetensors` (one `size_N` f64 tensor per size) and `config.json`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let io = |file: &Path, source| EvalError::Io { file: file.to_owned(), source };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let bytes: Vec<(String, Vec<u8>, usize)> = self
            .models
            .iter()
            .map(|(n, w)| (format!("size_{n}"), w.iter().flat_map(|v| v.to_le_bytes()).collect(), *n))
            .collect();
        let views: Vec<(String, safetensors::tensor::TensorView<'_>)> = bytes
            .iter()
            .map(|(name, b, n)| {
                let view = safetensors::tensor::TensorView::new(safetensors::Dtype::F64, vec![4 * n + 1, 4], b)
                    .expect("shape matches the data");
                (name.clone(), view)
            })
            .collect();
        let path = dir.join("model.safetensors");
        let data = safetensors::tensor::serialize(views, None).map_err(|e| io(&path, std::io::Error::other(e)))?;
        std::fs::write(&path, data).map_err(|e| io(&path, e))?;
        let config = serde_json::json!({
            "model": "per-size ridge regression (Hedayati et al.), groupjoin-eval::baselines::Regression",
            "sizes": self.models.iter().map(|(n, _)| n).collect::<Vec<_>>(),
            "ridge": self.ridge,
            "features": "members sorted by angle around the centroid in the canonical frame, (x, y, cos yaw, sin yaw) each, then 1",
            "targets": "joining (x, y, cos yaw, sin yaw) in the canonical frame",
            "canonical_frame": "origin at the centroid; x along the mean facing, or towards the first member when |mean facing| <= 0.3",
        });
        let path = dir.join("config.json");
        std::fs::write(&path, serde_json::to_string_pretty(&config).expect("json") + "\n").map_err(|e| io(&path, e))
    }

    /// Loads what [`Regression::save`] wrote.
    pub fn load(dir: &Path) -> Result<Self> {
        let path = dir.join("config.json");
        let text = std::fs::read_to_string(&path).map_err(|source| EvalError::Io { file: path.clone(), source })?;
        let config: serde_json::Value = serde_json::from_str(&text).map_err(|source| EvalError::Json {
            file: path.clone(),
            field: ".".into(),
            source,
        })?;
        let ridge = config["ridge"].as_f64().unwrap_or(0.0);
        let path = dir.join("model.safetensors");
        let bytes = std::fs::read(&path).map_err(|source| EvalError::Io { file: path.clone(), source })?;
        let invalid = |field: String, reason: String| EvalError::Invalid { file: path.clone(), field, reason };
        let tensors = safetensors::SafeTensors::deserialize(&bytes).map_err(|e| invalid(".".into(), e.to_string()))?;
        let mut models = Vec::new();
        for (name, view) in tensors.tensors() {
            let n: usize = name
                .strip_prefix("size_")
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| invalid(name.clone(), "expected size_N".into()))?;
            if view.dtype() != safetensors::Dtype::F64 || view.shape() != [4 * n + 1, 4] {
                return Err(invalid(name, format!("expected f64 [{}, 4]", 4 * n + 1)));
            }
            let w: Vec<f64> =
                view.data().chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
            if w.iter().any(|v| !v.is_finite()) {
                return Err(invalid(name, "holds a non-finite coefficient".into()));
            }
            models.push((n, w));
        }
        models.sort_by_key(|(n, _)| *n);
        Ok(Self { models, ridge })
    }
}
