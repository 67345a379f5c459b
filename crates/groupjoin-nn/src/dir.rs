//! A model directory: `config.json` (the model's `Config`, serde) beside
//! `model.safetensors`, the layout of every folder under `weights/`.

use std::path::Path;

use candle_core::DType;
use candle_nn::{VarBuilder, VarMap};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::{NnError, Result, device};

/// The configuration file of a model directory.
pub const CONFIG_FILE: &str = "config.json";
/// The weights file of a model directory.
pub const WEIGHTS_FILE: &str = "model.safetensors";

/// Reads `config.json` of a model directory.
///
/// # Errors
/// [`NnError::Io`] or [`NnError::Config`] naming the file.
pub fn read_config<C: DeserializeOwned>(dir: &Path) -> Result<C> {
    let file = dir.join(CONFIG_FILE);
    let text = std::fs::read(&file).map_err(NnError::io(&file))?;
    serde_json::from_slice(&text).map_err(|source| NnError::Config { file, source })
}

/// Loads a model directory: its configuration and an f32 [`VarBuilder`] over its weights
/// on [`device`], for the model's own `new(cfg, vb)`.
///
/// # Errors
/// As [`read_config`]; [`NnError::Io`] or [`NnError::Weights`] for the weights file.
pub fn load<C: DeserializeOwned>(dir: &Path) -> Result<(C, VarBuilder<'static>)> {
    let cfg = read_config(dir)?;
    let file = dir.join(WEIGHTS_FILE);
    let bytes = std::fs::read(&file).map_err(NnError::io(&file))?;
    let vb = VarBuilder::from_buffered_safetensors(bytes, DType::F32, &device())
        .map_err(|source| NnError::Weights { file, source })?;
    Ok((cfg, vb))
}

/// Writes a model directory: `config.json` (pretty, newline-terminated) and the
/// variables of `varmap`.
///
/// # Errors
/// [`NnError::Io`] or [`NnError::Weights`] naming the file.
pub fn save<C: Serialize>(dir: &Path, cfg: &C, varmap: &VarMap) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(NnError::io(dir))?;
    let file = dir.join(WEIGHTS_FILE);
    varmap.save(&file).map_err(|source| NnError::Weights { file, source })?;
    write_config(dir, cfg)
}

/// Writes `config.json` into `dir`, pretty and newline-terminated.
fn write_config<C: Serialize>(dir: &Path, cfg: &C) -> Result<()> {
    let file = dir.join(CONFIG_FILE);
    let text = serde_json::to_string_pretty(cfg).map_err(|source| NnError::Config { file: file.clone(), source })?;
    std::fs::write(&file, text + "\n").map_err(NnError::io(&file))
}

/// Writes to `out` the weight-space blend of two directories of one model: every tensor
/// is `(1 - t) * from + t * to`, and the configuration is theirs. `C` is the model's
/// `Config`: the two are compared as parsed, so that a field one file leaves to its
/// default still matches.
///
/// Blending a fine-tuned model with the one it started from (WiSE-FT, Wortsman et al.
/// 2022) keeps part of what the fine-tuning taught while staying closer to the start,
/// which often holds up better on data neither was tuned on. It only makes sense where
/// `to` was trained from `from`; nothing here can check that. Other files of the
/// directories (a ranker's `calibration.json`) are not copied: refit them.
///
/// # Errors
/// [`NnError::Option`] if `t` is not in [0, 1]; [`NnError::Mismatch`] if the
/// configurations differ or the tensors differ in name or shape; else as [`load`] and
/// [`save`].
pub fn blend<C: DeserializeOwned + Serialize + PartialEq>(from: &Path, to: &Path, t: f64, out: &Path) -> Result<()> {
    if !(0.0..=1.0).contains(&t) {
        return Err(NnError::Option { option: "t", reason: format!("{t} is not in [0, 1]") });
    }
    let mismatch = |what: String| NnError::Mismatch { from: from.to_path_buf(), to: to.to_path_buf(), what };
    let cfg: C = read_config(from)?;
    if read_config::<C>(to)? != cfg {
        return Err(mismatch("the configurations differ".into()));
    }
    let read = |dir: &Path| {
        let file = dir.join(WEIGHTS_FILE);
        candle_core::safetensors::load(&file, &device()).map_err(|source| NnError::Weights { file, source })
    };
    let (a, b) = (read(from)?, read(to)?);
    let mut blended = std::collections::HashMap::new();
    for (name, x) in &a {
        let y = b.get(name).ok_or_else(|| mismatch(format!("tensor {name} is only in the first")))?;
        if x.dims() != y.dims() {
            return Err(mismatch(format!("tensor {name} is {:?} against {:?}", x.dims(), y.dims())));
        }
        blended.insert(name.clone(), ((x * (1.0 - t))? + (y * t)?)?);
    }
    if let Some(name) = b.keys().find(|k| !a.contains_key(*k)) {
        return Err(mismatch(format!("tensor {name} is only in the second")));
    }
    std::fs::create_dir_all(out).map_err(NnError::io(out))?;
    let file = out.join(WEIGHTS_FILE);
    candle_core::safetensors::save(&blended, &file).map_err(|source| NnError::Weights { file, source })?;
    write_config(out, &cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_saved_directory_loads_back_and_missing_files_are_named() {
        let dir = tempfile::tempdir().expect("tempdir");
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &device());
        let w = vb.get_with_hints(3, "w", candle_nn::Init::Const(2.0)).expect("var");
        save(dir.path(), &serde_json::json!({"width": 3}), &varmap).expect("save");
        let (cfg, vb): (serde_json::Value, _) = load(dir.path()).expect("load");
        assert_eq!(cfg["width"], 3);
        let back = vb.get(3, "w").expect("the variable");
        assert_eq!(back.to_vec1::<f32>().expect("vec"), w.to_vec1::<f32>().expect("vec"));
        let Err(missing) = load::<serde_json::Value>(&dir.path().join("nowhere")) else { panic!("loaded nothing") };
        assert!(missing.to_string().contains("nowhere/config.json"), "{missing}");
    }

    fn one_tensor(dir: &Path, width: usize, value: f64) {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &device());
        vb.get_with_hints(width, "w", candle_nn::Init::Const(value)).expect("var");
        save(dir, &serde_json::json!({"width": 3}), &varmap).expect("save");
    }

    #[test]
    fn a_blend_lies_between_its_ends_and_refuses_other_shapes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b, c, out) = (dir.path().join("a"), dir.path().join("b"), dir.path().join("c"), dir.path().join("o"));
        one_tensor(&a, 3, 1.0);
        one_tensor(&b, 3, 3.0);
        one_tensor(&c, 4, 3.0);
        blend::<serde_json::Value>(&a, &b, 0.25, &out).expect("blend");
        let (cfg, vb): (serde_json::Value, _) = load(&out).expect("load");
        assert_eq!(cfg["width"], 3);
        assert_eq!(vb.get(3, "w").expect("w").to_vec1::<f32>().expect("vec"), vec![1.5; 3]);
        let Err(e) = blend::<serde_json::Value>(&a, &c, 0.5, &out) else { panic!("blended two shapes") };
        assert!(matches!(e, NnError::Mismatch { .. }) && e.to_string().contains("tensor w"), "{e}");
        assert!(matches!(blend::<serde_json::Value>(&a, &b, 1.5, &out), Err(NnError::Option { option: "t", .. })));
    }
}
