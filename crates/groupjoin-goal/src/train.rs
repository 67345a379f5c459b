//! Training the goal decoder: AdamW over shuffled mini-batches, a checkpoint per epoch that
//! a later run resumes from, and a log line per epoch with the loss and a validation figure
//! supplied by the caller (the training crate does not know the scoring rules).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use rand::SeedableRng;
use rand::seq::SliceRandom;

use crate::features::Features;
use crate::model::{Config, Model, loss};
use crate::{GoalError, Result, batch};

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

/// Settings of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOptions {
    /// Epochs in all (a resumed run goes on to this number).
    pub epochs: usize,
    /// Mini-batch size.
    pub batch_size: usize,
    /// AdamW learning rate.
    pub learning_rate: f64,
    /// Seed of the initialisation and of the shuffles.
    pub seed: u64,
    /// Directory for `epoch_N.safetensors` checkpoints and `log.jsonl`.
    pub run_dir: PathBuf,
}

/// Re-draws every variable of a freshly built model from a seeded RNG with the same mean
/// spread as candle's initialisation (uniform with each variable's initial standard
/// deviation; normal(0, 1) for embeddings): candle's CPU device has no settable seed, and
/// runs must be reproducible.
pub fn reseed(varmap: &VarMap, seed: u64) -> Result<()> {
    use rand::RngExt;
    let data = varmap.data().lock().expect("the var map lock is never poisoned");
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for name in names {
        let var = &data[name];
        let shape = var.shape().clone();
        let n = shape.elem_count();
        let values: Vec<f32> = if name.contains("membership") {
            let normal = rand_distr::Normal::new(0.0f32, 1.0).expect("valid");
            (0..n).map(|_| rand_distr::Distribution::sample(&normal, &mut rng)).collect()
        } else {
            let t = var.as_tensor().flatten_all()?;
            let std = t.sqr()?.mean_all()?.to_scalar::<f32>()?.sqrt();
            if std == 0.0 {
                vec![0.0; n]
            } else {
                let bound = std * 3f32.sqrt();
                (0..n).map(|_| rng.random_range(-bound..bound)).collect()
            }
        };
        var.set(&Tensor::from_vec(values, shape, var.device())?)?;
    }
    Ok(())
}

/// Trains `varmap`'s model on `train`, calling `validate` after every epoch; resumes from
/// the newest checkpoint in `run_dir`. Returns the per-epoch `(loss, validation)` log.
pub fn train<V>(
    cfg: &Config,
    varmap: &mut VarMap,
    train: &[Sample],
    opts: &TrainOptions,
    mut validate: V,
) -> Result<Vec<(f64, f64)>>
where
    V: FnMut(&Model, usize) -> Result<f64>,
{
    let device = Device::Cpu;
    let io = |file: &Path, source| GoalError::Io { file: file.to_owned(), source };
    std::fs::create_dir_all(&opts.run_dir).map_err(|e| io(&opts.run_dir, e))?;
    let model = Model::new(cfg, VarBuilder::from_varmap(varmap, DType::F32, &device))?;
    reseed(varmap, opts.seed)?;
    let mut start = 0;
    for epoch in (1..=opts.epochs).rev() {
        let ckpt = opts.run_dir.join(format!("epoch_{epoch}.safetensors"));
        if ckpt.is_file() {
            varmap.load(&ckpt)?;
            start = epoch;
            eprintln!("resumed from {}", ckpt.display());
            break;
        }
    }
    let mut opt = AdamW::new(
        varmap.all_vars(),
        ParamsAdamW { lr: opts.learning_rate, weight_decay: 1e-4, ..Default::default() },
    )?;
    let log_path = opts.run_dir.join("log.jsonl");
    let mut history = Vec::new();
    let mut order: Vec<usize> = (0..train.len()).collect();
    for epoch in (start + 1)..=opts.epochs {
        let t0 = Instant::now();
        // A fresh, reproducible shuffle per epoch, independent of where a run resumed.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed.wrapping_add(epoch as u64));
        order.shuffle(&mut rng);
        // Cosine decay of the learning rate over the whole run.
        let progress = (epoch - 1) as f64 / opts.epochs.max(1) as f64;
        opt.set_learning_rate(opts.learning_rate * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos())));
        let (mut total, mut batches) = (0.0, 0);
        for chunk in order.chunks(opts.batch_size) {
            let samples: Vec<&Sample> = chunk.iter().map(|&i| &train[i]).collect();
            let feats: Vec<&Features> = samples.iter().map(|s| &s.features).collect();
            let texts: Vec<&[f32]> = samples.iter().map(|s| s.text.as_slice()).collect();
            let x = batch(&feats, &texts, &device)?;
            let size = cfg.size;
            let target: Vec<f32> = samples.iter().flat_map(|s| s.target.iter().copied()).collect();
            let weight: Vec<f32> = samples.iter().flat_map(|s| s.weight.iter().copied()).collect();
            let target = Tensor::from_vec(target, (samples.len(), 3, size, size), &device)?;
            let weight = Tensor::from_vec(weight, (samples.len(), 2, size, size), &device)?;
            let l = loss(&model.forward(&x)?, &target, &weight)?;
            opt.backward_step(&l)?;
            total += f64::from(l.to_scalar::<f32>()?);
            batches += 1;
        }
        let mean = total / batches.max(1) as f64;
        let ckpt = opts.run_dir.join(format!("epoch_{epoch}.safetensors"));
        varmap.save(&ckpt)?;
        let val = validate(&model, epoch)?;
        let secs = t0.elapsed().as_secs_f64();
        let line = serde_json::json!({"epoch": epoch, "loss": mean, "validation": val, "seconds": secs});
        let mut log =
            std::fs::OpenOptions::new().create(true).append(true).open(&log_path).map_err(|e| io(&log_path, e))?;
        writeln!(log, "{line}").map_err(|e| io(&log_path, e))?;
        eprintln!("{line}");
        history.push((mean, val));
    }
    Ok(history)
}
