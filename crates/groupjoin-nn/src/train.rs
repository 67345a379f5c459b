//! The training loop both networks use: AdamW over shuffled mini-batches with a cosine
//! schedule, a checkpoint per epoch that a rerun resumes from, one JSON line per epoch in
//! `log.jsonl`, and a progress bar with the running loss (hidden when stderr is not a
//! terminal). The model crate supplies the loss of a batch and the validation figure.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::Tensor;
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};
use indicatif::{ProgressBar, ProgressStyle};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};

use crate::{NnError, Result};

/// The log file of a run directory.
pub const LOG_FILE: &str = "log.jsonl";

/// Settings of a run. [`TrainOptions::new`] gives the defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOptions {
    /// Epochs in all; a resumed run goes on to this number (default: `10`).
    pub epochs: usize,
    /// Mini-batch size (default: `32`).
    pub batch_size: usize,
    /// AdamW's peak learning rate (default: `1e-3`).
    pub learning_rate: f64,
    /// AdamW's decoupled weight decay (default: `1e-4`).
    pub weight_decay: f64,
    /// The schedule's floor as a fraction of the peak rate (default: `0.1`).
    pub final_lr_fraction: f64,
    /// Seed of the initialisation and of the shuffles (default: `7`).
    pub seed: u64,
    /// Directory for `epoch_N.safetensors` checkpoints and `log.jsonl`.
    pub run_dir: PathBuf,
    /// Weights to start from instead of the random initialisation (fine-tuning), as a
    /// safetensors file of the same variables; a checkpoint in `run_dir` still wins
    /// (default: `None`).
    pub init: Option<PathBuf>,
}

impl TrainOptions {
    /// The defaults, writing to `run_dir`.
    pub fn new(run_dir: impl Into<PathBuf>) -> Self {
        Self {
            epochs: 10,
            batch_size: 32,
            learning_rate: 1e-3,
            weight_decay: 1e-4,
            final_lr_fraction: 0.1,
            seed: 7,
            run_dir: run_dir.into(),
            init: None,
        }
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`NnError::Option`] naming the option.
    pub fn validate(&self) -> Result<()> {
        let bad = |option, reason: &str| Err(NnError::Option { option, reason: reason.to_owned() });
        if self.epochs == 0 {
            return bad("epochs", "must be at least 1");
        }
        if self.batch_size == 0 {
            return bad("batch_size", "must be at least 1");
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad("learning_rate", "must be a positive number");
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return bad("weight_decay", "must be a non-negative number");
        }
        if !(0.0..=1.0).contains(&self.final_lr_fraction) {
            return bad("final_lr_fraction", "must lie in [0, 1]");
        }
        Ok(())
    }

    /// The learning rate of epoch `epoch` (1-based): cosine decay from the peak to
    /// `final_lr_fraction` of it over the whole run.
    pub fn learning_rate_at(&self, epoch: usize) -> f64 {
        let progress = epoch.saturating_sub(1) as f64 / self.epochs.max(1) as f64;
        let f = self.final_lr_fraction;
        self.learning_rate * (f + (1.0 - f) * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos()))
    }

    /// The checkpoint file of an epoch.
    pub fn checkpoint(&self, epoch: usize) -> PathBuf {
        self.run_dir.join(format!("epoch_{epoch}.safetensors"))
    }
}

/// How [`reseed`] draws each variable, by substrings of its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReseedRules<'a> {
    /// Variables drawn from normal(0, 1) (embeddings).
    pub normal: &'a [&'a str],
    /// Variables left as built (layer norms).
    pub keep: &'a [&'a str],
}

/// Re-draws every variable of a freshly built model from a seeded RNG, in name order:
/// uniform with each variable's initial standard deviation, normal(0, 1) for the
/// `normal` names, untouched for the `keep` names. candle's CPU device has no settable
/// seed, and runs must be reproducible.
///
/// # Errors
/// candle's, for a variable that cannot be read or set.
pub fn reseed(varmap: &VarMap, seed: u64, rules: ReseedRules<'_>) -> Result<()> {
    let data = varmap.data().lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let normal = rand_distr::Normal::new(0.0f32, 1.0).expect("a valid normal");
    let has = |name: &str, list: &[&str]| list.iter().any(|s| name.contains(s));
    for name in names {
        if has(name, rules.keep) {
            continue;
        }
        let var = &data[name];
        let shape = var.shape().clone();
        let n = shape.elem_count();
        let values: Vec<f32> = if has(name, rules.normal) {
            (0..n).map(|_| rand_distr::Distribution::sample(&normal, &mut rng)).collect()
        } else {
            let std = var.as_tensor().flatten_all()?.sqr()?.mean_all()?.to_scalar::<f32>()?.sqrt();
            let bound = std * 3f32.sqrt();
            if bound > 0.0 { (0..n).map(|_| rng.random_range(-bound..bound)).collect() } else { vec![0.0; n] }
        };
        var.set(&Tensor::from_vec(values, shape, var.device())?)?;
    }
    Ok(())
}

/// Loads into `varmap` every variable that `file` holds, and returns the names of those
/// it does not hold, which keep their initialisation: a model grown from an older one
/// (a new head, say) starts from the older one's weights wherever the names agree.
///
/// A stored variable with fewer input channels (dimension 1, all others equal: a first
/// convolution or linear layer before new input channels were added) is widened with
/// zeros, so the grown model computes what the older one did until training moves the
/// new weights; its name is not returned.
///
/// # Errors
/// [`NnError::Weights`] for a file that cannot be read, holds none of the variables, or
/// holds one with another shape (another configuration).
pub fn load_matching(varmap: &VarMap, file: &Path) -> Result<Vec<String>> {
    let weights_error = |source| NnError::Weights { file: file.to_path_buf(), source };
    let data = varmap.data().lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let device = data.values().next().map_or(candle_core::Device::Cpu, |v| v.device().clone());
    let stored = candle_core::safetensors::load(file, &device).map_err(weights_error)?;
    let mut fresh = Vec::new();
    for (name, var) in data.iter() {
        match stored.get(name) {
            Some(t) if t.shape() == var.shape() => var.set(t).map_err(weights_error)?,
            Some(t) if fewer_inputs(t.dims(), var.dims()) => {
                let missing = var.dim(1).map_err(weights_error)? - t.dim(1).map_err(weights_error)?;
                let mut pad = t.dims().to_vec();
                pad[1] = missing;
                let zeros = Tensor::zeros(pad, t.dtype(), t.device()).map_err(weights_error)?;
                var.set(&Tensor::cat(&[t, &zeros], 1).map_err(weights_error)?).map_err(weights_error)?;
            }
            Some(t) => {
                return Err(weights_error(candle_core::Error::Msg(format!(
                    "{name}: stored shape {:?}, the model's {:?}",
                    t.shape(),
                    var.shape()
                ))));
            }
            None => fresh.push(name.clone()),
        }
    }
    if fresh.len() == data.len() {
        return Err(weights_error(candle_core::Error::Msg("none of the model's variables is stored here".into())));
    }
    fresh.sort();
    Ok(fresh)
}

/// Whether `stored` differs from `wanted` only by fewer entries along dimension 1.
fn fewer_inputs(stored: &[usize], wanted: &[usize]) -> bool {
    stored.len() == wanted.len()
        && stored.len() >= 2
        && stored[1] < wanted[1]
        && stored.iter().zip(wanted).enumerate().all(|(i, (a, b))| i == 1 || a == b)
}

/// Loads the newest `epoch_N.safetensors` (N up to `opts.epochs`) into `varmap`; returns
/// N, or 0 when there is none.
///
/// # Errors
/// [`NnError::Weights`] for a checkpoint that does not match the model.
pub fn resume(varmap: &mut VarMap, opts: &TrainOptions) -> Result<usize> {
    for epoch in (1..=opts.epochs).rev() {
        let file = opts.checkpoint(epoch);
        if file.is_file() {
            varmap.load(&file).map_err(|source| NnError::Weights { file: file.clone(), source })?;
            eprintln!("resumed from {}", file.display());
            return Ok(epoch);
        }
    }
    Ok(0)
}

/// The loss of one mini-batch: the total that is minimised, and named parts that are
/// averaged into the log (the total is logged as `loss`).
#[derive(Debug)]
pub struct BatchLoss {
    /// The scalar to minimise.
    pub total: Tensor,
    /// Named parts for the log, in a fixed order.
    pub parts: Vec<(&'static str, f32)>,
}

/// One epoch of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct EpochRecord {
    /// The epoch, 1-based.
    pub epoch: usize,
    /// Mean total loss over its batches.
    pub loss: f64,
    /// Mean of each named part.
    pub parts: Vec<(&'static str, f64)>,
    /// The caller's validation figure after the epoch.
    pub validation: f64,
    /// Wall time of the epoch with its validation, seconds.
    pub seconds: f64,
}

impl EpochRecord {
    fn json(&self) -> serde_json::Value {
        let mut line = serde_json::json!({"epoch": self.epoch, "loss": self.loss});
        for (name, v) in &self.parts {
            line[*name] = serde_json::json!(v);
        }
        line["validation"] = serde_json::json!(self.validation);
        line["seconds"] = serde_json::json!(self.seconds);
        line
    }
}

fn append_log(path: &Path, line: &serde_json::Value) -> Result<()> {
    let mut log = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(NnError::io(path))?;
    writeln!(log, "{line}").map_err(NnError::io(path))
}

/// A progress bar over `len` items of `unit` with rate and ETA, for any long run (the
/// training loop's own, evaluation suites), with the bar's message (a running figure) at
/// its end; hidden when stderr is not a terminal.
pub fn progress_bar(len: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    let template = format!("[{{bar:30}}] {{pos}}/{{len}} {unit}, {{per_sec}}, eta {{eta}} {{msg}}");
    bar.set_style(ProgressStyle::with_template(&template).expect("a valid template").progress_chars("=> "));
    bar
}

fn progress(batches: usize, epoch: usize, epochs: usize) -> ProgressBar {
    let bar = ProgressBar::new(batches as u64);
    let style = ProgressStyle::with_template(
        "epoch {prefix} [{bar:30}] {pos}/{len} batches, {per_sec}, eta {eta} | loss {msg}",
    )
    .expect("a valid template")
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_prefix(format!("{epoch}/{epochs}"));
    bar
}

/// Trains the variables of `varmap` on `samples` examples: per epoch a seeded shuffle,
/// mini-batches of indices passed to `batch_loss`, an AdamW step on its total, a
/// checkpoint, then `validate(epoch)`. The variables must already be built (and reseeded);
/// a rerun resumes from the newest checkpoint in `opts.run_dir`.
///
/// # Errors
/// [`NnError::Option`] for bad options, I/O errors on the run directory, and the
/// closures' own.
pub fn fit<E, L, V>(
    varmap: &mut VarMap,
    samples: usize,
    opts: &TrainOptions,
    mut batch_loss: L,
    mut validate: V,
) -> std::result::Result<Vec<EpochRecord>, E>
where
    E: From<NnError> + From<candle_core::Error>,
    L: FnMut(&[usize]) -> std::result::Result<BatchLoss, E>,
    V: FnMut(usize) -> std::result::Result<f64, E>,
{
    opts.validate()?;
    std::fs::create_dir_all(&opts.run_dir).map_err(NnError::io(&opts.run_dir))?;
    let start = resume(varmap, opts)?;
    if let (0, Some(file)) = (start, &opts.init) {
        let fresh = load_matching(varmap, file)?;
        eprintln!("starting from {} ({} new variables: {})", file.display(), fresh.len(), fresh.join(", "));
    }
    let params = ParamsAdamW { lr: opts.learning_rate, weight_decay: opts.weight_decay, ..Default::default() };
    let mut opt = AdamW::new(varmap.all_vars(), params)?;
    let mut history = Vec::new();
    let mut order: Vec<usize> = (0..samples).collect();
    for epoch in (start + 1)..=opts.epochs {
        let t0 = Instant::now();
        // A fresh, reproducible shuffle per epoch, independent of where a run resumed.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed.wrapping_add(epoch as u64));
        order.shuffle(&mut rng);
        opt.set_learning_rate(opts.learning_rate_at(epoch));
        let bar = progress(order.len().div_ceil(opts.batch_size), epoch, opts.epochs);
        let (mut total, mut parts, mut batches) = (0.0f64, Vec::<(&'static str, f64)>::new(), 0usize);
        for chunk in order.chunks(opts.batch_size) {
            let loss = batch_loss(chunk)?;
            opt.backward_step(&loss.total)?;
            total += f64::from(loss.total.to_scalar::<f32>()?);
            if parts.is_empty() {
                parts = loss.parts.iter().map(|(n, _)| (*n, 0.0)).collect();
            }
            for (acc, (_, v)) in parts.iter_mut().zip(&loss.parts) {
                acc.1 += f64::from(*v);
            }
            batches += 1;
            bar.set_message(format!("{:.4}", total / batches as f64));
            bar.inc(1);
        }
        bar.finish_and_clear();
        let n = batches.max(1) as f64;
        let ckpt = opts.checkpoint(epoch);
        varmap.save(&ckpt).map_err(|source| NnError::Weights { file: ckpt, source })?;
        let validation = validate(epoch)?;
        let record = EpochRecord {
            epoch,
            loss: total / n,
            parts: parts.into_iter().map(|(name, v)| (name, v / n)).collect(),
            validation,
            seconds: t0.elapsed().as_secs_f64(),
        };
        let line = record.json();
        append_log(&opts.run_dir.join(LOG_FILE), &line)?;
        eprintln!("{line}");
        history.push(record);
    }
    Ok(history)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::DType;
    use candle_nn::{Init, VarBuilder};

    #[test]
    fn schedule_decays_from_the_peak_to_its_floor() {
        let opts = TrainOptions { epochs: 4, learning_rate: 1.0, ..TrainOptions::new("unused") };
        assert!((opts.learning_rate_at(1) - 1.0).abs() < 1e-12);
        assert!(opts.learning_rate_at(4) > 0.1 && opts.learning_rate_at(4) < opts.learning_rate_at(2));
        assert!(TrainOptions { batch_size: 0, ..opts.clone() }.validate().is_err());
        assert!(opts.validate().is_ok());
    }

    #[test]
    fn reseed_is_reproducible_and_keeps_what_it_is_told_to() {
        let draw = |seed| {
            let varmap = VarMap::new();
            let vb = VarBuilder::from_varmap(&varmap, DType::F32, &crate::device());
            vb.get_with_hints(4, "a.weight", Init::Const(0.5)).expect("var");
            vb.get_with_hints(4, "norm.weight", Init::Const(1.0)).expect("var");
            reseed(&varmap, seed, ReseedRules { normal: &[], keep: &["norm"] }).expect("reseed");
            let data = varmap.data().lock().expect("lock");
            let get = |n: &str| data[n].as_tensor().to_vec1::<f32>().expect("vec");
            (get("a.weight"), get("norm.weight"))
        };
        let (a1, n1) = draw(3);
        assert_eq!(draw(3).0, a1);
        assert_ne!(draw(4).0, a1);
        assert_eq!(n1, vec![1.0; 4]);
        assert!(a1.iter().all(|v| v.abs() <= 0.5 * 3f32.sqrt()));
    }

    #[test]
    fn fit_descends_checkpoints_logs_and_resumes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &crate::device());
        let w = vb.get_with_hints(1, "w", Init::Const(3.0)).expect("var");
        let opts = TrainOptions { epochs: 3, batch_size: 2, learning_rate: 0.1, ..TrainOptions::new(dir.path()) };
        let run = |varmap: &mut VarMap| {
            fit::<NnError, _, _>(
                varmap,
                4,
                &opts,
                |_| Ok(BatchLoss { total: w.sqr()?.sum_all()?, parts: vec![("square", 0.0)] }),
                |_| Ok(w.to_vec1::<f32>()?[0].into()),
            )
            .expect("fit")
        };
        let history = run(&mut varmap);
        assert_eq!(history.len(), 3);
        assert!(history[2].loss < history[0].loss, "{history:?}");
        assert!(opts.checkpoint(3).is_file());
        let log = std::fs::read_to_string(dir.path().join(LOG_FILE)).expect("log");
        assert_eq!(log.lines().count(), 3);
        assert!(log.contains("\"square\""));
        assert!(run(&mut varmap).is_empty(), "a finished run resumes at its end");
    }

    #[test]
    fn an_older_layer_with_fewer_inputs_is_widened_with_zeros() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("old.safetensors");
        let old = Tensor::from_vec(vec![1.0f32, 2.0, 3.0, 4.0], (2, 2), &crate::device()).expect("tensor");
        candle_core::safetensors::save(&std::collections::HashMap::from([("w".to_string(), old)]), &file)
            .expect("save");
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &crate::device());
        let w = vb.get_with_hints((2, 3), "w", Init::Const(9.0)).expect("var");
        assert!(load_matching(&varmap, &file).expect("load").is_empty());
        assert_eq!(w.to_vec2::<f32>().expect("vec"), vec![vec![1.0, 2.0, 0.0], vec![3.0, 4.0, 0.0]]);
        let narrower = VarMap::new();
        VarBuilder::from_varmap(&narrower, DType::F32, &crate::device())
            .get_with_hints((2, 1), "w", Init::Const(0.0))
            .expect("var");
        assert!(load_matching(&narrower, &file).is_err(), "more stored inputs than the model has is another model");
    }
}
