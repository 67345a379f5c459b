//! The `groupjoin` command line on the sample scenes and on malformed scenes, against the
//! contract of `scene-format.md` ("The command-line contract").
//!
//! The binary belongs to the `groupjoin-cli` package; the test builds it (a no-op when
//! `cargo test --workspace` already did) in the profile the test itself runs in.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> Command {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    let path = PATH.get_or_init(|| {
        // target/<profile>/deps/<this test> -> target/<profile>/groupjoin
        let profile_dir = std::env::current_exe().unwrap().parent().unwrap().parent().unwrap().to_owned();
        let mut build = Command::new(env!("CARGO"));
        build.current_dir(root()).args(["build", "--quiet", "-p", "groupjoin-cli", "--bin", "groupjoin"]);
        if profile_dir.file_name().is_some_and(|n| n == "release") {
            build.arg("--release");
        }
        let status = build.status().expect("cargo runs");
        assert!(status.success(), "building the groupjoin binary failed");
        profile_dir.join(format!("groupjoin{}", std::env::consts::EXE_SUFFIX))
    });
    let mut cmd = Command::new(path);
    cmd.current_dir(root());
    cmd
}

fn scene(name: &str) -> PathBuf {
    root().join("examples/scenes").join(format!("{name}.json"))
}

const SAMPLES: [&str; 5] =
    ["queue_coffee", "conversation_fountain", "audience_stage", "two_groups", "queue_coffee_rgbd"];

fn lines(out: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).expect("a JSON line")).collect()
}

fn truth(name: &str) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(scene(name)).unwrap()).unwrap();
    v["truth"].clone()
}

#[test]
fn join_grounds_every_sample_scene_and_answers_in_order() {
    let out = bin().arg("join").args(SAMPLES.map(scene)).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let results = lines(&out);
    assert_eq!(results.len(), SAMPLES.len());
    for (r, name) in results.iter().zip(SAMPLES) {
        assert_eq!(r["schema"], "groupjoin.result/1");
        assert_eq!(r["scene"], name);
        let mut group: Vec<u64> = r["group"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        let mut want: Vec<u64> = truth(name)["group"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        group.sort_unstable();
        want.sort_unstable();
        assert_eq!(group, want, "{name}: grounded the wrong group");
        assert_eq!(r["topology"], truth(name)["topology"], "{name}");
        let poses = r["poses"].as_array().unwrap();
        assert!(!poses.is_empty() && poses.len() <= 5, "{name}: modes");
        let energies: Vec<f64> = poses.iter().map(|p| p["energy"].as_f64().unwrap()).collect();
        assert!(energies.windows(2).all(|w| w[0] <= w[1]), "{name}: modes lowest energy first");
        let hyps = r["hypotheses"].as_array().unwrap();
        assert!(hyps.len() >= 2, "{name}: every candidate is reported");
        let scores: Vec<f64> = hyps.iter().map(|h| h["score"].as_f64().unwrap()).collect();
        assert!(scores.windows(2).all(|w| w[0] >= w[1]), "{name}: best first");
        assert_eq!(hyps[0]["members"], r["group"], "{name}: the group is the best candidate");
        let t = &r["timing_ms"];
        for stage in ["project", "hypotheses", "ranking", "goal", "total"] {
            assert!(t[stage].as_f64().is_some_and(|v| v >= 0.0), "{name}: timing_ms.{stage}");
        }
    }
}

#[test]
fn samples_are_exactly_k_and_reproducible_and_oracle_png_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let run = || {
        bin()
            .args(["join", "--samples", "4", "--seed", "3", "--png"])
            .arg(dir.path())
            .arg(scene("two_groups"))
            .output()
            .unwrap()
    };
    let (a, b) = (run(), run());
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let (ra, rb) = (lines(&a), lines(&b));
    assert_eq!(ra[0]["poses"].as_array().unwrap().len(), 4);
    assert_eq!(ra[0]["poses"], rb[0]["poses"], "same seed, same samples");
    assert!(dir.path().join("two_groups.model.png").is_file());

    let out = bin().args(["join", "--oracle-group"]).arg(scene("queue_coffee")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = &lines(&out)[0];
    assert_eq!(r["group"], truth("queue_coffee")["group"]);
    assert_eq!(r["hypotheses"], serde_json::json!([]), "no ranking with the oracle group");
}

#[test]
fn malformed_scenes_are_reported_one_line_each_and_do_not_stop_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good = std::fs::read_to_string(scene("queue_coffee")).unwrap();
    let cases = [
        (write("bad_json.json", "{\"schema\": \"groupjoin.scene/1\", "), "bad_json.json", "EOF"),
        (
            write("unknown_schema.json", &good.replace("groupjoin.scene/1", "groupjoin.scene/9")),
            "unknown_schema.json",
            "schema",
        ),
        (
            write(
                "missing_image.json",
                &std::fs::read_to_string(scene("queue_coffee_rgbd"))
                    .unwrap()
                    .replace("queue_coffee_rgbd.rgb.png", "nowhere.png"),
            ),
            "missing_image.json",
            "nowhere.png",
        ),
        (write("nan.json", &good.replacen("\"x\": 5.4", "\"x\": NaN", 1)), "nan.json", "people[0]"),
    ];
    let mut cmd = bin();
    cmd.arg("join").arg(scene("queue_coffee"));
    for (path, _, _) in &cases {
        cmd.arg(path);
    }
    let out = cmd.arg(scene("two_groups")).output().unwrap();
    assert!(!out.status.success(), "failures make the exit status non-zero");
    let results = lines(&out);
    assert_eq!(results.len(), 2, "the good scenes still run");
    assert_eq!(
        (results[0]["scene"].as_str(), results[1]["scene"].as_str()),
        (Some("queue_coffee"), Some("two_groups"))
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    let errors: Vec<&str> = stderr.lines().collect();
    assert_eq!(errors.len(), cases.len(), "{stderr}");
    for ((_, file, reason), line) in cases.iter().zip(&errors) {
        assert!(line.starts_with("error: ") && line.contains(file) && line.contains(reason), "{file}: {line}");
    }
}

#[test]
fn hypotheses_and_help() {
    let out = bin().arg("hypotheses").args(SAMPLES.map(scene)).output().unwrap();
    assert!(out.status.success());
    let results = lines(&out);
    assert_eq!(results.len(), SAMPLES.len());
    for (r, name) in results.iter().zip(SAMPLES) {
        assert_eq!(r["scene"], name);
        assert!(
            r["hypotheses"].as_array().unwrap().contains(&truth(name)["group"]),
            "{name}: the true group is a candidate"
        );
    }
    for sub in [&["--help"][..], &["join", "--help"], &["hypotheses", "--help"], &["eval", "grounding", "--help"]] {
        let out = bin().args(sub).output().unwrap();
        assert!(out.status.success(), "{sub:?}");
        assert!(String::from_utf8_lossy(&out.stdout).len() > 200, "{sub:?} explains itself");
    }
}

#[test]
fn join_works_from_a_folder_outside_the_checkout() {
    let elsewhere = tempfile::tempdir().unwrap();
    let out = bin()
        .current_dir(elsewhere.path())
        .env_remove("GROUPJOIN_WEIGHTS")
        .args(["join"])
        .arg(scene("queue_coffee"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(lines(&out)[0]["scene"], "queue_coffee");
    // GROUPJOIN_WEIGHTS is honoured, as by the library: a folder without models fails
    // naming where it looked.
    let out = bin()
        .current_dir(elsewhere.path())
        .env("GROUPJOIN_WEIGHTS", elsewhere.path())
        .arg("join")
        .arg(scene("queue_coffee"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&elsewhere.path().join("text-encoder").display().to_string()), "{err}");
}

#[test]
fn navigate_answers_every_scene_with_a_trajectory_and_reports_bad_ones() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(scene("queue_coffee")).unwrap();
    let bad = dir.path().join("bad_path.json");
    let moving = good.replacen(
        "\"yaw\": -1.2",
        "\"yaw\": -1.2, \"path\": [{\"t\": 2.0, \"x\": 1.0, \"y\": 4.0, \"yaw\": 0.0}, {\"t\": 1.0, \"x\": 2.0, \"y\": 4.0, \"yaw\": 0.0}]",
        1,
    );
    assert_ne!(moving, good);
    std::fs::write(&bad, moving).unwrap();
    let png = dir.path().join("png");
    let out = bin()
        .args(["navigate", "--max-time", "40", "--png"])
        .arg(&png)
        .arg(scene("queue_coffee"))
        .arg(&bad)
        .arg(scene("conversation_fountain"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad_path.json") && stderr.contains("people[5].path[1].t"), "{stderr}");
    let trajectories = lines(&out);
    assert_eq!(trajectories.len(), 2);
    for (t, name) in trajectories.iter().zip(["queue_coffee", "conversation_fountain"]) {
        assert_eq!(t["schema"], "groupjoin.trajectory/1");
        assert_eq!(t["scene"], name);
        assert_eq!(t["stopped"], true, "{t}");
        assert_eq!(t["goal_updates"][0]["reason"], "initial");
        let states = t["states"].as_array().unwrap();
        assert!(states.len() > 10 && states[0]["t"] == 0.0);
        for key in ["x", "y", "yaw"] {
            assert!(t["final"][key].is_f64());
        }
        assert!(png.join(format!("{name}.trial.png")).exists());
    }
}
