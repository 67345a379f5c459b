//! The Rust port of all-MiniLM-L6-v2 (f16 weights shipped in `weights/text-encoder/`)
//! against embeddings from the original Python implementation in float32
//! (`fixtures/make_reference.py`).

use std::path::{Path, PathBuf};

use groupjoin_text::{EMBEDDING_DIM, TextEncoder, TextError, cosine};
use serde::Deserialize;

#[derive(Deserialize)]
struct Fixture {
    sentences: Vec<Reference>,
}

#[derive(Deserialize)]
struct Reference {
    text: String,
    embedding: Vec<f32>,
}

fn weights() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/text-encoder")
}

fn fixture() -> Fixture {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/reference.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn embeddings_match_the_python_reference() {
    let enc = TextEncoder::from_dir(weights()).unwrap();
    let fixture = fixture();
    let mut worst = 1.0f32;
    for r in &fixture.sentences {
        let e = enc.embed(&r.text).unwrap();
        assert_eq!(e.len(), EMBEDDING_DIM);
        let c = cosine(&e, &r.embedding);
        worst = worst.min(c);
        assert!(c >= 0.999, "{:?}: cosine {c}", r.text);
        let norm: f32 = e.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-4);
    }
    eprintln!("lowest cosine to the float32 Python reference: {worst:.6}");
    // A batch (padded to its longest member) gives the same embeddings as one at a time.
    let texts: Vec<&str> = fixture.sentences.iter().map(|r| r.text.as_str()).collect();
    let batch = enc.encode_batch(&texts).unwrap();
    for (b, r) in batch.iter().zip(&fixture.sentences) {
        assert!(cosine(&b.embedding, &enc.embed(&r.text).unwrap()) > 0.99999, "{:?}", r.text);
        assert_eq!(b.tokens.dims()[1], EMBEDDING_DIM);
    }
}

#[test]
fn a_paraphrase_is_nearer_than_another_activity() {
    let enc = TextEncoder::from_dir(weights()).unwrap();
    let q = enc.embed("join the queue at the coffee stall").unwrap();
    let para = enc.embed("get in line for coffee").unwrap();
    let other = enc.embed("watch the street performer").unwrap();
    assert!(cosine(&q, &para) > cosine(&q, &other) + 0.1, "{} vs {}", cosine(&q, &para), cosine(&q, &other));
}

#[test]
fn token_states_cover_the_words_and_bad_input_is_an_error() {
    let enc = TextEncoder::from_dir(weights()).unwrap();
    let t = enc.encode("join the queue").unwrap();
    assert_eq!(t.tokens.dims(), &[5, EMBEDDING_DIM], "[CLS] join the queue [SEP]");
    assert!(matches!(enc.embed("   "), Err(TextError::Empty)));
    let missing = TextEncoder::from_dir("/nonexistent").unwrap_err();
    assert!(missing.to_string().contains("/nonexistent/config.json"), "{missing}");
}
