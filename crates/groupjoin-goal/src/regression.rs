//! The paper's regression baseline (section "Experiments"), after Hedayati et al.: a
//! separate linear (ridge) regression per formation size from the members' positions and
//! facings in the canonical group frame ([`groupjoin_social::group::group_pose`]) to the
//! joining position and heading, fitted on simulated scenes with `truth.joiner`. An
//! oracle-group method: it is given the members and the topology.

use std::path::Path;

use groupjoin_geometry::math::Point2;
use groupjoin_geometry::{Person, Pose2};
use groupjoin_social::JoinContext;
use groupjoin_social::group::group_pose;
use nalgebra::{DMatrix, DVector};

use crate::{GoalError, Result};

/// The regression features of a formation in its canonical frame: members sorted by
/// their angle around the centroid, each `(x, y, cos, sin)`, then a constant 1.
fn features(members: &[Person], frame: &Pose2) -> Vec<f64> {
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
    pub fn fit(examples: &[(JoinContext, Pose2)], ridge: f64) -> Self {
        let mut sizes: Vec<usize> = examples.iter().map(|(i, _)| i.group.members.len()).collect();
        sizes.sort_unstable();
        sizes.dedup();
        let mut models = Vec::new();
        for n in sizes {
            let rows: Vec<&(JoinContext, Pose2)> =
                examples.iter().filter(|(i, _)| i.group.members.len() == n).collect();
            let dim = 4 * n + 1;
            if rows.len() < dim {
                continue;
            }
            let mut x = DMatrix::<f64>::zeros(rows.len(), dim);
            let mut y = DMatrix::<f64>::zeros(rows.len(), 4);
            for (r, (input, joiner)) in rows.iter().enumerate() {
                let frame = group_pose(&input.group.members);
                for (c, v) in features(&input.group.members, &frame).into_iter().enumerate() {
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
    pub fn predict(&self, input: &JoinContext) -> Option<Pose2> {
        let n = input.group.members.len();
        let (_, w) = self.models.iter().find(|(size, _)| *size == n)?;
        let frame = group_pose(&input.group.members);
        let f = DVector::from_vec(features(&input.group.members, &frame));
        let w = DMatrix::from_row_slice(4 * n + 1, 4, w);
        let out = w.transpose() * f;
        let p = frame.transform_point(&Point2::new(out[0], out[1]));
        let yaw = out[3].atan2(out[2]) + frame.yaw;
        Some(Pose2::new(p.x, p.y, yaw))
    }

    /// Writes `model.safetensors` (one `size_N` f64 tensor per size) and `config.json`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let io = |file: &Path, source| GoalError::from(groupjoin_nn::NnError::Io { file: file.to_owned(), source });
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
            "model": "per-size ridge regression (Hedayati et al.), groupjoin_goal::regression::Regression",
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
        let config: serde_json::Value = groupjoin_nn::dir::read_config(dir)?;
        let ridge = config["ridge"].as_f64().unwrap_or(0.0);
        let path = dir.join("model.safetensors");
        let bytes = std::fs::read(&path)
            .map_err(|source| GoalError::from(groupjoin_nn::NnError::Io { file: path.clone(), source }))?;
        let invalid = |field: String, reason: String| GoalError::Regression { file: path.clone(), field, reason };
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
