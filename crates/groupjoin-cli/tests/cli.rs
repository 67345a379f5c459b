//! The `groupjoin` binary against the command-line contract of `scene-format.md`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_groupjoin"))
}

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenes/queue_coffee_rgbd.json")
}

#[test]
fn hypotheses_prints_one_line_per_scene_and_reports_bad_ones() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"schema": "groupjoin.scene/2"}"#).unwrap();
    let out = bin().arg("hypotheses").arg(sample()).arg(&bad).arg(sample()).output().unwrap();
    assert!(!out.status.success(), "a failed scene makes the exit status non-zero");
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "the good scenes still run: {stdout}");
    assert!(lines[0].starts_with(r#"{"scene":"queue_coffee_rgbd","hypotheses":[["#), "{}", lines[0]);
    let v: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    let hyps = v["hypotheses"].as_array().unwrap();
    assert!(hyps.iter().any(|h| h == &serde_json::json!([0, 1, 2, 3])), "the queue is a candidate");
    assert!(hyps.iter().all(|h| h.as_array().unwrap().len() >= 2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("bad.json") && stderr.contains("schema"), "{stderr}");
}

#[test]
fn help_explains_the_commands() {
    let out = bin().arg("--help").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("hypotheses") && text.contains("eval"), "{text}");
}
