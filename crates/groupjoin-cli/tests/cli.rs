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

fn weights() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/regression")
}

#[test]
fn simulate_then_join_with_both_baselines_then_eval() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = dir.path().join("scenes");
    let out = bin().args(["simulate", "--count", "4", "--seed", "11", "--out"]).arg(&scenes).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let files: Vec<PathBuf> = (0..4).map(|i| scenes.join(format!("sim_{i:05}.json"))).collect();
    for method in ["handcrafted", "regression"] {
        let out = bin()
            .args(["join", "--method", method, "--oracle-group", "--samples", "3", "--regression"])
            .arg(weights())
            .args(&files)
            .output()
            .unwrap();
        assert!(out.status.success(), "{method}: {}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8(out.stdout).unwrap();
        let lines: Vec<serde_json::Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        assert_eq!(lines.len(), 4);
        for (i, v) in lines.iter().enumerate() {
            assert_eq!(v["schema"], "groupjoin.result/1");
            assert_eq!(v["scene"], format!("sim_{i:05}"), "results come in the order given");
            assert_eq!(v["poses"].as_array().unwrap().len(), 3, "{method}: --samples 3 gives 3 poses");
        }
        let results = dir.path().join(format!("{method}.jsonl"));
        std::fs::write(&results, &stdout).unwrap();
        let out = bin()
            .args(["eval", "poses", "--samples", "3", "--scenes"])
            .arg(&scenes)
            .arg("--results")
            .arg(&results)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let table = String::from_utf8(out.stdout).unwrap();
        assert!(table.contains("| overall | 4 |"), "{table}");
    }
}

#[test]
fn join_refuses_what_it_cannot_do() {
    let out = bin().args(["join", "--method", "handcrafted"]).arg(sample()).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--oracle-group"));
    // The sample RGB-D scene has bbox-only people: placed from depth, then joined.
    let out = bin().args(["join", "--method", "handcrafted", "--oracle-group"]).arg(sample()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["group"], serde_json::json!([0, 1, 2, 3]));
    let pose = &v["poses"][0];
    // Behind the tail (person 3 at about (4.6, -0.92)), facing along the queue (+y).
    assert!((pose["x"].as_f64().unwrap() - 4.6).abs() < 0.3 && pose["y"].as_f64().unwrap() < -1.3, "{v}");
    assert!((pose["yaw"].as_f64().unwrap() - std::f64::consts::FRAC_PI_2).abs() < 0.5, "{v}");
}

#[test]
fn join_with_the_trained_model_writes_modes_samples_and_a_picture() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let out = bin()
            .args(["join", "--method", "model", "--oracle-group", "--goal"])
            .arg(root.join("weights/goal"))
            .arg("--text")
            .arg(root.join("weights/text-encoder"))
            .arg("--ranker")
            .arg(root.join("weights/ranker"))
            .args(extra)
            .arg(sample())
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let modes = run(&["--png", dir.path().to_str().unwrap(), "--svg", dir.path().to_str().unwrap()]);
    let poses = modes["poses"].as_array().unwrap();
    assert!(!poses.is_empty() && poses.len() <= 5);
    let energies: Vec<f64> = poses.iter().map(|p| p["energy"].as_f64().unwrap()).collect();
    assert!(energies.windows(2).all(|w| w[0] <= w[1]), "modes come lowest energy first: {energies:?}");
    // The queue's tail (person 3) is at about (4.6, -0.92) and the queue runs along +y:
    // the best pose is behind it, 0.5 to 1.2 m away and within 45 degrees of the line's
    // axis (the rules allow 60).
    let best = &poses[0];
    let (dx, dy) = (best["x"].as_f64().unwrap() - 4.6, best["y"].as_f64().unwrap() + 0.92);
    let off_axis = dx.atan2(-dy).abs().to_degrees();
    assert!((0.5..=1.2).contains(&dx.hypot(dy)) && dy < 0.0 && off_axis < 45.0, "{best}: {off_axis:.0} degrees off");
    assert!(dir.path().join("queue_coffee_rgbd.model.png").is_file());
    let svg = std::fs::read_to_string(dir.path().join("queue_coffee_rgbd.model.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("Join the queue at the coffee stall"),
        "the SVG has the instruction as its title"
    );
    let sampled = run(&["--samples", "7", "--seed", "3"]);
    assert_eq!(sampled["poses"].as_array().unwrap().len(), 7);
    assert_eq!(sampled["poses"], run(&["--samples", "7", "--seed", "3"])["poses"], "seeded samples are reproducible");
    assert_ne!(sampled["poses"], run(&["--samples", "7", "--seed", "4"])["poses"], "the seed is used");
}

#[test]
fn recorded_grounding_ranks_the_chosen_datasets_and_names_unknown_ones() {
    let dir = tempfile::tempdir().unwrap();
    // A pair and a trio 4 m apart in every file, under the four names `load_dir` reads.
    for (file, name) in
        [("coffeebreak", "CoffeeBreak"), ("cocktailparty", "CocktailParty"), ("gdet", "GDet"), ("synth", "Synth")]
    {
        let text = format!(
            r#"{{"dataset": "{name}", "units": "cm", "frames": [{{"frame": 0, "sequence": "S", "people": [
                {{"id": 1, "x": 0, "y": 0, "theta": 0.0}}, {{"id": 2, "x": 80, "y": 0, "theta": 3.14}},
                {{"id": 3, "x": 400, "y": 0, "theta": 0.0}}, {{"id": 4, "x": 480, "y": 50, "theta": 3.6}},
                {{"id": 5, "x": 480, "y": -50, "theta": 2.6}}], "groups": [[1, 2], [3, 4, 5]]}}]}}"#
        );
        std::fs::write(dir.path().join(format!("{file}.json")), text).unwrap();
    }
    let run = |datasets: &str| {
        bin().args(["eval", "recorded-grounding", "--recorded"]).arg(dir.path()).args(["--datasets", datasets]).output()
    };
    let out = run("gdet").unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("| GDet, GeoEncoder ranker | 2 |") && !text.contains("Synth"), "{text}");
    assert!(text.contains("| all, GeoEncoder ranker | 2 |"), "{text}");
    let out = run("Nope").unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--datasets \"Nope\"") && err.contains("CocktailParty"), "{err}");
}

#[test]
fn simulate_seats_tables_long_only_when_asked_and_refuses_a_chance_above_one() {
    let dir = tempfile::tempdir().unwrap();
    let out =
        bin().args(["simulate", "--broad", "--long-tables", "1.5", "--count", "1", "--out"]).arg(dir.path()).output();
    let out = out.unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--long-tables") && stderr.contains("1.5"), "{stderr}");
    let out = bin().args(["simulate", "--long-tables", "0.5", "--count", "1", "--out"]).arg(dir.path()).output();
    let out = out.unwrap();
    assert!(!out.status.success(), "the first generator has no long tables to draw");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--broad") || stderr.contains("--shifted"), "{stderr}");
    let write = |name: &str, chance: Option<&str>| {
        let path = dir.path().join(name);
        let mut cmd = bin();
        cmd.args(["simulate", "--broad", "--count", "40", "--seed", "3", "--out"]).arg(&path);
        if let Some(chance) = chance {
            cmd.args(["--long-tables", chance]);
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        (0..40).map(|i| std::fs::read(path.join(format!("sim_{i:05}.json"))).unwrap()).collect::<Vec<_>>()
    };
    let (plain, zero, long) = (write("plain", None), write("zero", Some("0")), write("long", Some("1")));
    assert_eq!(plain, zero, "a chance of 0 gives the scenes as they were");
    let changed = plain.iter().zip(&long).filter(|(a, b)| a != b).count();
    assert!((1..40).contains(&changed), "only scenes with a table change: {changed} of 40");
}
