//! The F-formation loader on small hand-written files.

use groupjoin_eval::EvalError;
use groupjoin_eval::fformation::Dataset;

fn write(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mini.json");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

/// A dataset "Mini" of one frame, from its people's and groups' JSON.
fn one_frame(people: &str, groups: &str) -> Dataset {
    let text = format!(
        r#"{{"dataset": "Mini", "units": "cm", "frames": [
            {{"frame": 0, "sequence": "S", "people": [{people}], "groups": {groups}}}]}}"#
    );
    let (_dir, path) = write(&text);
    Dataset::load(&path).unwrap()
}

#[test]
fn groups_keep_only_people_with_positions() {
    let ds = one_frame(
        r#"{"id": 1, "x": 0, "y": 0, "theta": 0.0}, {"id": 2, "x": 80, "y": 0, "theta": 3.14},
            {"id": 3, "x": 500, "y": 0, "theta": null}"#,
        "[[1, 2, 9], [3, 8]]",
    );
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

#[test]
fn recorded_grounding_scenes_name_each_whole_group_from_outside() {
    use groupjoin_eval::fformation::grounding_scenes;
    use groupjoin_sim::Family;
    use groupjoin_sim::language::Cue;
    // A pair and a trio 4 m apart, a bystander, and a group that lacks a member's position.
    let ds = one_frame(
        r#"{"id": 1, "x": 0, "y": 0, "theta": 0.0}, {"id": 2, "x": 80, "y": 0, "theta": 3.14},
            {"id": 3, "x": 400, "y": 0, "theta": 0.0}, {"id": 4, "x": 480, "y": 50, "theta": 3.6},
            {"id": 5, "x": 480, "y": -50, "theta": 2.6}, {"id": 6, "x": 200, "y": 300, "theta": 1.0}"#,
        "[[1, 2], [3, 4, 5], [6, 7]]",
    );
    let scenes = grounding_scenes(&ds, 5);
    assert_eq!(scenes, grounding_scenes(&ds, 5), "seeded");
    assert_eq!(scenes.len(), 2, "[6, 7] is not whole, so it is no target");
    for (s, truth) in scenes.iter().zip([vec![1, 2], vec![3, 4, 5]]) {
        let t = s.scene.truth.as_ref().unwrap();
        assert_eq!(t.group, truth);
        assert_eq!(s.groups[0].members, truth, "the target first");
        assert_eq!(s.family, Family::Recorded);
        assert!(s.cues.contains(&s.cue) && !s.cues.contains(&Cue::Landmark), "{:?}", s.cues);
        // Sizes 2 and 3 differ, so each is named by its count among other cues.
        assert!(s.cues.contains(&Cue::Count), "{:?}", s.cues);
        assert!(!s.scene.instruction.trim().is_empty());
        // Metres, and the robot outside everyone.
        assert_eq!(s.scene.people[1].x, Some(0.8));
        let r = &s.scene.robot;
        let nearest =
            s.scene.people.iter().map(|p| (p.x.unwrap() - r.x).hypot(p.y.unwrap() - r.y)).fold(f64::INFINITY, f64::min);
        assert!(nearest > 1.0, "robot {r:?} stands {nearest} m from someone");
    }
}
