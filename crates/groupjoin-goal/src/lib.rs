//! The goal decoder of groupjoin: given the grounded group, the scene and the instruction,
//! an energy-orientation map of joining poses (the paper's section "Goal Prediction").
//!
//! In the workspace it sits on `groupjoin-geometry`, `groupjoin-social` (the group frame)
//! and `groupjoin-nn` (layers, model directories, the training loop); the instruction
//! embedding comes from the caller, usually `groupjoin-text`.
//!
//! - [`features`]: the group-centred top-down inputs ([`GoalInput`] -> [`Features`]);
//! - [`model`]: the network ([`Config`], [`Model`]), People Encoder + FiLM + transposed-
//!   convolution Pose Decoder;
//! - [`energy`]: [`EnergyMap`] with world <-> cell mapping, [`EnergyMap::modes`] and
//!   [`EnergyMap::sample`];
//! - [`GoalModel`]: the shipped weights loaded once, `predict` per query;
//! - [`clearance`]: the exact check of returned poses against obstacle shapes and
//!   people, which moves a pose to free space or drops it;
//! - [`regression`]: the paper's per-size regression baseline;
//! - [`train`]: the decoder's training step on [`groupjoin_nn::train`] (AdamW, checkpoints
//!   that resume, a per-epoch log, a progress bar).
//!
//! ```no_run
//! use groupjoin_geometry::{math::Point2, Person};
//! use groupjoin_goal::{GoalInput, GoalModel};
//!
//! let model = GoalModel::from_dir("weights/goal")?;
//! let queue: Vec<Person> = (0..4).map(|i| Person::new(i, Point2::new(-0.8 * i as f64, 0.0), Some(0.0))).collect();
//! let text = vec![0.0f32; 384]; // the instruction's embedding, from groupjoin-text
//! // The queue in line order, head first.
//! let input = GoalInput { in_line: true, ..GoalInput::new(&queue, &[], &[], 0.3, &text) };
//! let map = model.predict(&input)?;
//! let best = map.modes(1)[0];
//! println!("join at ({:.2}, {:.2}) facing {:.2}", best.pose.x, best.pose.y, best.pose.yaw);
//! # Ok::<(), groupjoin_goal::GoalError>(())
//! ```

pub use candle_core;
pub use candle_nn;

pub mod clearance;
pub mod energy;
pub mod features;
pub mod frame;
pub mod model;
pub mod preference;
pub mod regression;
pub mod train;

use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};

pub use energy::{ENERGY_CUTOFF, EnergyMap, MapChannels, PoseCheck, ScoredPose};
pub use features::{Features, GoalInput};
pub use frame::MapFrame;
pub use model::{Config, Model};
pub use preference::Preference;

/// Everything that can go wrong loading, running or training the goal decoder.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GoalError {
    /// Loading, saving or training failed (a file, the config, a checkpoint).
    #[error(transparent)]
    Model(#[from] groupjoin_nn::NnError),
    /// A tensor operation failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// The group to join has no members.
    #[error("goal input: the group has no members")]
    EmptyGroup,
    /// The instruction embedding's width is not the model's.
    #[error("goal input: the instruction embedding has {found} values, the model reads {expected}")]
    TextWidth {
        /// The model's `text_dim`.
        expected: usize,
        /// The embedding's length.
        found: usize,
    },
    /// The network's output does not cover the map (a model of another map size).
    #[error("goal output: {found} values for a map that needs {expected}")]
    OutputSize {
        /// `3 x size x size`.
        expected: usize,
        /// What came out.
        found: usize,
    },
    /// The regression baseline's files are malformed.
    #[error("{}: {field}: {reason}", file.display())]
    Regression {
        /// The file.
        file: PathBuf,
        /// The tensor or field at fault.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The preference network's configuration is not one it can be built from.
    #[error("preference config: {field}: {reason}")]
    Preference {
        /// The field at fault.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The caller's per-epoch validation failed.
    #[error("validation: {source}")]
    Validation {
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// `Result` with [`GoalError`].
pub type Result<T, E = GoalError> = std::result::Result<T, E>;

/// Stacks features and instruction embeddings into a [`model::Batch`].
pub fn batch(features: &[&Features], texts: &[&[f32]], device: &Device) -> Result<model::Batch> {
    let b = features.len();
    let p = features.first().map_or(0, |f| f.people.len());
    let size = features.first().map_or(0, |f| f.frame.size);
    let raster: Vec<f32> = features.iter().flat_map(|f| f.raster.iter().copied()).collect();
    let people: Vec<f32> = features.iter().flat_map(|f| f.people.iter().flatten().copied()).collect();
    let membership: Vec<u32> = features.iter().flat_map(|f| f.membership.iter().copied()).collect();
    let mask: Vec<f32> = features.iter().flat_map(|f| f.mask.iter().copied()).collect();
    let member_mask: Vec<f32> =
        features.iter().flat_map(|f| (0..f.membership.len()).map(|k| if f.is_member(k) { 1.0 } else { 0.0 })).collect();
    let text_dim = texts.first().map_or(0, |t| t.len());
    let text: Vec<f32> = texts.iter().flat_map(|t| t.iter().copied()).collect();
    let log_scale: Vec<f32> = features.iter().map(|f| f.log_scale).collect();
    Ok(model::Batch {
        raster: Tensor::from_vec(raster, (b, features::CHANNELS, size, size), device)?,
        people: Tensor::from_vec(people, (b, p, features::PERSON_FEATURES), device)?,
        membership: Tensor::from_vec(membership, (b, p), device)?,
        mask: Tensor::from_vec(mask, (b, p), device)?,
        member_mask: Tensor::from_vec(member_mask, (b, p), device)?,
        text: Tensor::from_vec(text, (b, text_dim), device)?,
        log_scale: Tensor::from_vec(log_scale, (b, 1), device)?,
    })
}

/// Turns one row of network output into an [`EnergyMap`] over the features' frame.
pub fn energy_map(out: &Tensor, features: &Features, temperature: f64) -> Result<EnergyMap> {
    let n = features.frame.len();
    let flat: Vec<f32> = out.flatten_all()?.to_vec1()?;
    if flat.len() != 3 * n {
        return Err(GoalError::OutputSize { expected: 3 * n, found: flat.len() });
    }
    let (e, rest) = flat.split_at(n);
    let (c, s) = rest.split_at(n);
    let free = (0..n).map(|i| !features.blocked(i)).collect();
    Ok(EnergyMap::new(features.frame, e.to_vec(), c.to_vec(), s.to_vec(), free, temperature))
}

/// Energy maps of prepared features from any model (a loaded one, or one in training),
/// in one forward pass.
pub fn predict_maps(
    model: &Model,
    features: &[&Features],
    texts: &[&[f32]],
    device: &Device,
) -> Result<Vec<EnergyMap>> {
    let out = model.forward(&batch(features, texts, device)?)?;
    features.iter().enumerate().map(|(i, f)| energy_map(&out.get(i)?, f, model.config().temperature)).collect()
}

/// The trained goal decoder, loaded once.
#[derive(Debug)]
pub struct GoalModel {
    model: Model,
    device: Device,
}

impl GoalModel {
    /// Loads `config.json` and `model.safetensors` from a directory, on the CPU.
    ///
    /// # Errors
    /// [`GoalError::Model`] naming the file that is missing or malformed.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let (cfg, vb) = groupjoin_nn::dir::load::<Config>(dir.as_ref())?;
        Ok(Self { model: Model::new(&cfg, vb)?, device: groupjoin_nn::device() })
    }

    /// Wraps a model (for example one just trained).
    pub fn from_model(model: Model) -> Self {
        Self { model, device: groupjoin_nn::device() }
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        self.model.config()
    }

    /// The features of a query at this model's map size.
    pub fn features(&self, input: &GoalInput<'_>) -> Result<Features> {
        if input.members.is_empty() {
            return Err(GoalError::EmptyGroup);
        }
        if input.text.len() != self.config().text_dim {
            return Err(GoalError::TextWidth { expected: self.config().text_dim, found: input.text.len() });
        }
        Ok(Features::for_model(input, self.config()))
    }

    /// The energy map of one query.
    pub fn predict(&self, input: &GoalInput<'_>) -> Result<EnergyMap> {
        let f = self.features(input)?;
        self.predict_features(&[&f], &[input.text]).map(|mut v| v.remove(0))
    }

    /// Energy maps of prepared features, in one forward pass.
    pub fn predict_features(&self, features: &[&Features], texts: &[&[f32]]) -> Result<Vec<EnergyMap>> {
        predict_maps(&self.model, features, texts, &self.device)
    }
}
