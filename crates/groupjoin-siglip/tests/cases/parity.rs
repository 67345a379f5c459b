// The parity cases, included by this crate's `tests/parity.rs` and the facade's
// `tests/siglip.rs`.

use std::path::PathBuf;

use candle_core::{DType, Device, Tensor};
use groupjoin_siglip::{Highlight, Siglip, preprocess};

/// The fixture, from this crate's directory or the workspace root.
fn fixture() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    [root.join("fixtures/tiny"), root.join("crates/groupjoin-siglip/fixtures/tiny")]
        .into_iter()
        .find(|p| p.join("config.json").is_file())
        .expect("the SigLIP fixture")
}

fn reference() -> std::collections::HashMap<String, Tensor> {
    candle_core::safetensors::load(fixture().join("reference.safetensors"), &Device::Cpu).unwrap()
}

fn max_abs(a: &Tensor, b: &Tensor) -> f32 {
    assert_eq!(a.dims(), b.dims());
    (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap().to_scalar::<f32>().unwrap()
}

fn texts() -> Vec<String> {
    let text = std::fs::read_to_string(fixture().join("reference.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["texts"].as_array().unwrap().iter().map(|t| t.as_str().unwrap().to_owned()).collect()
}

#[test]
fn siglip_vision_tower_matches_the_reference() {
    let model = Siglip::from_dir(fixture()).unwrap();
    let r = reference();
    let pixels = &r["pixel_values"];
    let embeds = model.image_features(pixels).unwrap();
    let d = max_abs(&embeds, &r["image_embeds"]);
    eprintln!("image embeddings: max abs difference {d:e}");
    assert!(d <= 1e-4, "image embeddings differ by {d}");
    let v = model.vision();
    let hidden = v.encode(&v.embed(pixels).unwrap(), None).unwrap();
    let d = max_abs(&hidden, &r["vision_last_hidden_state"]);
    eprintln!("vision last hidden state: max abs difference {d:e}");
    assert!(d <= 1e-4, "last hidden state differs by {d}");
}

#[test]
fn siglip_text_tower_and_logits_match_the_reference() {
    let model = Siglip::from_dir(fixture()).unwrap();
    let r = reference();
    let texts = texts();
    let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
    let ids = model.token_ids(&refs).unwrap();
    let want: Vec<Vec<i64>> = r["input_ids"].to_vec2().unwrap();
    let got: Vec<Vec<u32>> = ids.to_vec2().unwrap();
    let got: Vec<Vec<i64>> = got.into_iter().map(|row| row.into_iter().map(i64::from).collect()).collect();
    assert_eq!(got, want, "token ids");
    let text = model.text_features(&ids).unwrap();
    let d = max_abs(&text, &r["text_embeds"]);
    eprintln!("text embeddings: max abs difference {d:e}");
    assert!(d <= 1e-4, "text embeddings differ by {d}");
    let image = model.image_features(&r["pixel_values"]).unwrap();
    let d = max_abs(&model.logits(&text, &image).unwrap(), &r["logits_per_text"]);
    eprintln!("logits: max abs difference {d:e}");
    assert!(d <= 1e-4, "logits differ by {d}");
}

#[test]
fn siglip_without_a_bias_is_the_stock_tower_exactly() {
    use candle_transformers::models::siglip::{Config, Model};
    let dir = fixture();
    let cfg: Config = serde_json::from_str(&std::fs::read_to_string(dir.join("config.json")).unwrap()).unwrap();
    let tensors = candle_core::safetensors::load(dir.join("model.safetensors"), &Device::Cpu).unwrap();
    let vb = candle_nn::VarBuilder::from_tensors(tensors, DType::F32, &Device::Cpu);
    let stock = Model::new(&cfg, vb).unwrap();
    let ours = Siglip::from_dir(&dir).unwrap();
    let pixels = &reference()["pixel_values"];
    let a = stock.get_image_features(pixels).unwrap();
    let v = ours.vision();
    let n = v.patches();
    let zero = Tensor::zeros((2, 1, n, n), DType::F32, &Device::Cpu).unwrap();
    let zero_pool = Tensor::zeros((2, 1, 1, n), DType::F32, &Device::Cpu).unwrap();
    let hidden = v.encode(&v.embed(pixels).unwrap(), Some(&zero)).unwrap();
    let b = v.pool(&hidden, Some(&zero_pool)).unwrap();
    assert_eq!(max_abs(&a, &b), 0.0, "a zero bias changes the stock tower's output");
    assert_eq!(max_abs(&a, &ours.image_features(pixels).unwrap()), 0.0);
}

#[test]
fn siglip_preprocessing_matches_the_reference_within_a_grey_level_or_two() {
    let model = Siglip::from_dir(fixture()).unwrap();
    let frame = groupjoin_siglip::load_frame(fixture().join("image.png")).unwrap();
    let ours = preprocess::pixel_values(&frame, model.image_size(), &Device::Cpu).unwrap();
    let want = reference()["pixel_values"].get(0).unwrap();
    let d = max_abs(&ours, &want);
    eprintln!("pixel values: max abs difference {d:e}");
    // One grey level is 2 / 255 = 0.0078 in [-1, 1].
    assert!(d <= 3.0 * 2.0 / 255.0, "pixel values differ by {d}");
}

#[test]
fn siglip_hypotheses_in_one_batch_are_each_as_alone() {
    let model = Siglip::from_dir(fixture()).unwrap();
    let pixels = reference()["pixel_values"].get(0).unwrap();
    let hyps = vec![vec![[0.0, 0.0, 16.0, 16.0]], vec![[8.0, 8.0, 32.0, 24.0], [0.0, 24.0, 8.0, 32.0]], vec![]];
    for method in [Highlight::Dim { keep: 0.3 }, Highlight::PoolBias { strength: 4.0 }] {
        let batch = model.hypothesis_features(&pixels, &hyps, method).unwrap();
        for (k, h) in hyps.iter().enumerate() {
            let alone = model.hypothesis_features(&pixels, std::slice::from_ref(h), method).unwrap();
            let d = max_abs(&batch.get(k).unwrap().unsqueeze(0).unwrap(), &alone);
            assert!(d <= 1e-5, "{method:?}, hypothesis {k}: {d}");
        }
        let (a, b) = (batch.get(0).unwrap(), batch.get(1).unwrap());
        assert!(max_abs(&a, &b) > 1e-3, "{method:?}: different members, same embedding");
    }
    // Nothing dimmed, or no bias: the plain image embedding.
    let plain = model.image_features(&pixels.unsqueeze(0).unwrap()).unwrap();
    let full = vec![vec![[0.0, 0.0, 32.0, 32.0]]];
    for method in [Highlight::Dim { keep: 0.0 }, Highlight::PoolBias { strength: 0.0 }] {
        let d = max_abs(&model.hypothesis_features(&pixels, &full, method).unwrap(), &plain);
        assert!(d <= 1e-5, "{method:?}: {d}");
    }
}

#[test]
fn siglip_bad_directories_name_the_file() {
    let dir = tempfile_dir();
    let err = Siglip::from_dir(&dir).unwrap_err().to_string();
    assert!(err.contains("config.json"), "{err}");
    std::fs::write(dir.join("config.json"), "{\"text_config\": 3}").unwrap();
    let err = Siglip::from_dir(&dir).unwrap_err().to_string();
    assert!(err.contains("config.json") && err.contains("not a SigLIP configuration"), "{err}");
    std::fs::copy(fixture().join("config.json"), dir.join("config.json")).unwrap();
    let err = Siglip::from_dir(&dir).unwrap_err().to_string();
    assert!(err.contains("model.safetensors"), "{err}");
}

fn tempfile_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("groupjoin-siglip-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// With real SigLIP2 weights (`GROUPJOIN_SIGLIP2_DIR`, e.g. a download of
/// `google/siglip2-base-patch16-224`): a picture of red and a picture of blue rank "a red
/// image" and "a blue image" the right way round. Run with `--ignored`.
#[test]
#[ignore = "needs real SigLIP2 weights in GROUPJOIN_SIGLIP2_DIR"]
fn siglip_real_weights_tell_red_from_blue() {
    let model = Siglip::from_dir_or_env(None).expect("set GROUPJOIN_SIGLIP2_DIR to a SigLIP2 directory");
    let size = model.image_size();
    let frame = |rgb: [u8; 3]| image::RgbImage::from_pixel(size as u32, size as u32, image::Rgb(rgb));
    let pixels = Tensor::stack(
        &[
            preprocess::pixel_values(&frame([220, 20, 20]), size, &Device::Cpu).unwrap(),
            preprocess::pixel_values(&frame([20, 20, 220]), size, &Device::Cpu).unwrap(),
        ],
        0,
    )
    .unwrap();
    let image = model.image_features(&pixels).unwrap();
    let text = model.embed_texts(&["a red image", "a blue image"]).unwrap();
    let logits: Vec<Vec<f32>> = model.logits(&text, &image).unwrap().to_vec2().unwrap();
    assert!(logits[0][0] > logits[0][1] && logits[1][1] > logits[1][0], "{logits:?}");
}
