//! The F-formation loader on small hand-written files.

use groupjoin_eval::EvalError;
use groupjoin_eval::fformation::Dataset;

fn write(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mini.json");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

#[test]
fn groups_keep_only_people_with_positions() {
    let (_dir, path) = write(
        r#"{"dataset": "Mini", "units": "cm", "frames": [
            {"frame": 0, "sequence": "S", "people": [
                {"id": 1, "x": 0, "y": 0, "theta": 0.0}, {"id": 2, "x": 80, "y": 0, "theta": 3.14},
                {"id": 3, "x": 500, "y": 0, "theta": null}],
             "groups": [[1, 2, 9], [3, 8]]}]}"#,
    );
    let ds = Dataset::load(&path).unwrap();
    assert_eq!(ds.name, "Mini");
    let f = &ds.frames[0];
    assert_eq!(f.groups, vec![vec![1, 2]]);
    assert_eq!(f.complete, vec![false], "member 9 has no position");
    assert_eq!(f.dropped_groups, 1, "[3, 8] has one member with a position");
    assert_eq!(f.people[2].yaw, None);
}

#[test]
fn bad_files_name_the_field() {
    let (_dir, path) =
        write(r#"{"dataset": "Mini", "frames": [{"frame": 0, "sequence": "S", "people": [{"id": 1}]}]}"#);
    let err = Dataset::load(&path).unwrap_err();
    assert!(matches!(err, EvalError::Scene(groupjoin_scene::SceneError::Json { .. })));
    assert!(err.to_string().contains("frames[0].people[0]"), "{err}");
    let (_dir, path) = write(
        r#"{"dataset": "Mini", "frames": [{"frame": 0, "sequence": "S",
            "people": [{"id": 1, "x": 0, "y": 0, "theta": 0}, {"id": 1, "x": 1, "y": 0, "theta": 0}], "groups": []}]}"#,
    );
    let err = Dataset::load(&path).unwrap_err();
    assert!(err.to_string().contains("frames[0].people[1].id: duplicate id 1"), "{err}");
}
