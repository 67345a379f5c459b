//! `Prepared::rank`, which the evaluation's rows without the count prior and the training
//! validation use, ranks a crowd as the pipeline does (each candidate in its local scene),
//! not the whole crowd at once: the two give different scores, and the whole-crowd pass
//! costs time quadratic in the people per candidate.

use groupjoin_data::ranker::{Labels, Prepared, encode_all, grounding_scenes};
use groupjoin_ranker::Ranker;
use groupjoin_scene::PersonSpec;
use groupjoin_text::TextEncoder;

const WEIGHTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../weights");

#[test]
fn a_crowd_is_ranked_in_local_scenes_with_or_without_the_instruction_priors() -> anyhow::Result<()> {
    let encoder = TextEncoder::from_dir(format!("{WEIGHTS}/text-encoder"))?;
    let ranker = Ranker::from_dir(format!("{WEIGHTS}/ranker"))?;
    let labels = Labels::new(&encoder);
    let mut sim = grounding_scenes(13, 1, "crowd_")?.remove(0);
    let first = sim.scene.people.iter().map(|p| p.id).max().unwrap_or(0) + 1;
    // A loose grid of bystanders 30 m out, well past everyone's local scene.
    for k in 0..40u32 {
        let (x, y) = (30.0 + f64::from(k % 8) * 1.5, f64::from(k / 8) * 1.5);
        let yaw = Some(f64::from(k % 9) * 0.7);
        sim.scene.people.push(PersonSpec { id: first + k, x: Some(x), y: Some(y), yaw, bbox: None, path: Vec::new() });
    }
    let prep = Prepared::new(&sim, &labels, ranker.model().config())?;
    assert!(prep.people.len() > groupjoin_ranker::local::LOCAL_CONTEXT);
    // No count word, so the count prior is silent and the scores must agree.
    let instruction = "Join them.";
    let text = encode_all(&encoder, &[instruction.to_string()])?.remove(0);
    let plain = prep.rank(ranker.model(), &text)?;
    let pipeline = prep.rank_instruction(ranker.model(), instruction, &text)?;
    assert_eq!(plain.scores.len(), prep.candidates.len());
    for (a, b) in plain.scores.iter().zip(&pipeline.scores) {
        assert!((a - b).abs() < 1e-5, "{a} against {b}");
    }
    let whole = groupjoin_ranker::rank_features_with(ranker.model(), &prep.features, &text, &prep.members)?;
    let differ = whole.scores.iter().zip(&plain.scores).any(|(a, b)| (a - b).abs() > 1e-3);
    assert!(differ, "the whole-crowd pass gave the local scores: the test cannot tell them apart");
    Ok(())
}
