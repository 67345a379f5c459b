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
    let file = dir.join(CONFIG_FILE);
    let text = serde_json::to_string_pretty(cfg).map_err(|source| NnError::Config { file: file.clone(), source })?;
    std::fs::write(&file, text + "\n").map_err(NnError::io(&file))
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
}
