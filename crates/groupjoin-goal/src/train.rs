//! Training the goal decoder on [`groupjoin_nn::train::fit`]: AdamW over shuffled
//! mini-batches, a checkpoint per epoch that a later run resumes from, and a log line per
//! epoch with the loss and a validation figure supplied by the caller (this crate does
//! not know the scoring rules).

use candle_core::{DType, Tensor};
use candle_nn::{VarBuilder, VarMap};
use groupjoin_nn::train::{BatchLoss, ReseedRules, fit};
pub use groupjoin_nn::train::{EpochRecord, TrainOptions};

use crate::features::Features;
use crate::model::{Config, Model, loss};
use crate::{Result, batch};

/// One training example: inputs and per-cell targets.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The inputs.
    pub features: Features,
    /// The instruction embedding.
    pub text: Vec<f32>,
    /// `3 x size x size`: target energy, cos, sin.
    pub target: Vec<f32>,
    /// `2 x size x size`: energy weight, heading weight.
    pub weight: Vec<f32>,
}

/// How the decoder's variables are initialised: the membership embedding from
/// normal(0, 1), the rest uniform at candle's spread.
pub const RESEED: ReseedRules<'static> = ReseedRules { normal: &["membership"], keep: &[] };

/// Re-draws every variable of a freshly built decoder from `seed` ([`RESEED`]).
///
/// # Errors
/// candle's.
pub fn reseed(varmap: &VarMap, seed: u64) -> Result<()> {
    Ok(groupjoin_nn::train::reseed(varmap, seed, RESEED)?)
}

/// The weighted loss of a mini-batch of samples.
///
/// # Errors
/// candle's, for samples of another map size than `cfg`'s.
pub fn batch_loss(model: &Model, samples: &[&Sample]) -> Result<Tensor> {
    let device = groupjoin_nn::device();
    let size = model.config().size;
    let feats: Vec<&Features> = samples.iter().map(|s| &s.features).collect();
    let texts: Vec<&[f32]> = samples.iter().map(|s| s.text.as_slice()).collect();
    let x = batch(&feats, &texts, &device)?;
    let target: Vec<f32> = samples.iter().flat_map(|s| s.target.iter().copied()).collect();
    let weight: Vec<f32> = samples.iter().flat_map(|s| s.weight.iter().copied()).collect();
    let target = Tensor::from_vec(target, (samples.len(), 3, size, size), &device)?;
    let weight = Tensor::from_vec(weight, (samples.len(), 2, size, size), &device)?;
    Ok(loss(&model.forward(&x)?, &target, &weight)?)
}

/// Builds a decoder in `varmap`, seeds it from `opts.seed` and trains it on `train`,
/// calling `validate` after every epoch; resumes from the newest checkpoint in
/// `opts.run_dir`. Returns the model and the per-epoch records.
///
/// # Errors
/// I/O errors on the run directory, tensor errors, and the validation's own.
pub fn train<V>(
    cfg: &Config,
    varmap: &mut VarMap,
    train: &[Sample],
    opts: &TrainOptions,
    mut validate: V,
) -> Result<(Model, Vec<EpochRecord>)>
where
    V: FnMut(&Model, usize) -> Result<f64>,
{
    let model = Model::new(cfg, VarBuilder::from_varmap(varmap, DType::F32, &groupjoin_nn::device()))?;
    reseed(varmap, opts.seed)?;
    let history = fit(
        varmap,
        train.len(),
        opts,
        |chunk| {
            let samples: Vec<&Sample> = chunk.iter().map(|&i| &train[i]).collect();
            Ok(BatchLoss { total: batch_loss(&model, &samples)?, parts: Vec::new() })
        },
        |epoch| validate(&model, epoch),
    )?;
    Ok((model, history))
}
