//! Every kind of bad scene gives its own error, naming the file and the field.

use std::path::Path;

use groupjoin_scene::{LoadedScene, SceneError};
use image::{GrayImage, ImageBuffer, Luma, RgbImage};
use serde_json::{Value, json};

const W: u32 = 64;
const H: u32 = 48;

fn base() -> Value {
    json!({
        "schema": "groupjoin.scene/1",
        "name": "t",
        "instruction": "join the queue",
        "robot": {"x": 0.0, "y": 0.0, "yaw": 0.0},
        "people": [
            {"id": 0, "x": 2.0, "y": 0.0, "yaw": 3.1},
            {"id": 1, "bbox": [10, 5, 20, 40]}
        ],
        "obstacles": [{"circle": {"x": 1.0, "y": 1.0, "r": 0.2}}],
        "camera": {"width": W, "height": H, "fx": 50.0, "fy": 50.0, "cx": 31.5, "cy": 23.5,
                   "mount": {"x": 0.0, "y": 0.0, "z": 1.2, "roll": 0.0, "pitch": 0.0, "yaw": 0.0}},
        "rgb": "t.rgb.png",
        "depth": "t.depth.png",
        "depth_scale": 0.001
    })
}

fn write_images(dir: &Path) {
    RgbImage::new(W, H).save(dir.join("t.rgb.png")).unwrap();
    let depth: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::from_pixel(W, H, Luma([3000]));
    depth.save(dir.join("t.depth.png")).unwrap();
    GrayImage::new(W, H).save(dir.join("t.depth8.png")).unwrap();
    let small: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::from_pixel(W / 2, H / 2, Luma([3000]));
    small.save(dir.join("t.small.png")).unwrap();
}

/// Sets (or adds) the value at a JSON pointer.
fn set(v: &mut Value, pointer: &str, new: Value) {
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    match v.pointer_mut(parent).unwrap_or_else(|| panic!("{pointer}")) {
        Value::Array(a) => a[key.parse::<usize>().unwrap()] = new,
        Value::Object(o) => {
            o.insert(key.to_owned(), new);
        }
        _ => panic!("{pointer}"),
    }
}

fn remove(v: &mut Value, pointer: &str) {
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    v.pointer_mut(parent).unwrap().as_object_mut().unwrap().remove(key);
}

#[test]
fn the_base_scene_loads() {
    let dir = tempfile::tempdir().unwrap();
    write_images(dir.path());
    let path = dir.path().join("t.json");
    std::fs::write(&path, base().to_string()).unwrap();
    let loaded = LoadedScene::load(&path).unwrap();
    assert_eq!(loaded.depth.as_ref().unwrap().depth_at(3, 3), Some(3.0));
    let people = loaded.place_people(&Default::default()).unwrap();
    assert_eq!(people.len(), 2);
    // A flat wall 3 m ahead. The torso window covers columns 12..=17, median 14.5, so the
    // surface point is at y = (31.5 - 14.5) / 50 * 3 m, and the body centre lies a body
    // radius (0.15 m) further along the horizontal ray from the camera at the origin.
    let surface = groupjoin_geometry::math::Vector2::new(3.0, (31.5 - 14.5) / 50.0 * 3.0);
    let expected = surface + surface.normalize() * 0.15;
    assert!((people[1].person.position.coords - expected).norm() < 1e-9, "{:?}", people[1]);
}

#[test]
fn bad_input_table() {
    type Edit = fn(&mut Value);
    type Kind = fn(&SceneError) -> bool;
    // (case, edit of the base scene, raw text override, expected variant, text expected in the message)
    let cases: Vec<(&str, Edit, Option<&str>, Kind, &str)> = vec![
        (
            "unknown schema",
            |v| set(v, "/schema", json!("groupjoin.scene/9")),
            None,
            |e| matches!(e, SceneError::Schema { .. }),
            "schema",
        ),
        ("missing schema", |v| remove(v, "/schema"), None, |e| matches!(e, SceneError::Schema { .. }), "missing"),
        (
            "missing instruction",
            |v| remove(v, "/instruction"),
            None,
            |e| matches!(e, SceneError::Json { .. }),
            "missing field `instruction`",
        ),
        (
            "missing person id",
            |v| remove(v, "/people/0/id"),
            None,
            |e| matches!(e, SceneError::Json { .. }),
            "people[0]: missing field `id`",
        ),
        (
            "wrong type",
            |v| set(v, "/robot/x", json!("zero")),
            None,
            |e| matches!(e, SceneError::Json { .. }),
            "robot.x",
        ),
        (
            "duplicate ids",
            |v| set(v, "/people/1/id", json!(0)),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "people[1].id: duplicate id 0",
        ),
        (
            "NaN literal",
            |_| {},
            Some(
                r#"{"schema": "groupjoin.scene/1", "instruction": "x",
            "robot": {"x": 0, "y": 0, "yaw": 0}, "people": [{"id": 0, "x": NaN, "y": 0}]}"#,
            ),
            |e| matches!(e, SceneError::Json { .. }),
            "people[0].x",
        ),
        (
            "infinite number",
            |_| {},
            Some(
                r#"{"schema": "groupjoin.scene/1", "instruction": "x",
            "robot": {"x": 0, "y": 0, "yaw": 1e999}, "people": []}"#,
            ),
            |e| matches!(e, SceneError::Json { .. }),
            "robot.yaw",
        ),
        (
            "neither position nor bbox",
            |v| remove(v, "/people/1/bbox"),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "people[1]: has neither a position",
        ),
        ("x without y", |v| remove(v, "/people/0/y"), None, |e| matches!(e, SceneError::Invalid { .. }), "people[0].y"),
        (
            "bbox outside the image",
            |v| set(v, "/people/1/bbox", json!([10, 5, 70, 40])),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "people[1].bbox",
        ),
        (
            "empty bbox",
            |v| set(v, "/people/1/bbox", json!([20, 5, 10, 40])),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "people[1].bbox",
        ),
        (
            "8-bit depth",
            |v| set(v, "/depth", json!("t.depth8.png")),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "depth: t.depth8.png is L8",
        ),
        (
            "depth size",
            |v| set(v, "/depth", json!("t.small.png")),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "depth: image is 32x24 but the camera is 64x48",
        ),
        (
            "missing image",
            |v| set(v, "/rgb", json!("nope.png")),
            None,
            |e| matches!(e, SceneError::MissingImage { field: "rgb", .. }),
            "nope.png not found",
        ),
        (
            "camera without depth",
            |v| remove(v, "/depth"),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "depth: is missing",
        ),
        (
            "bad focal length",
            |v| set(v, "/camera/fx", json!(-1.0)),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "camera.fx",
        ),
        (
            "bad depth scale",
            |v| set(v, "/depth_scale", json!(0.0)),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "depth_scale",
        ),
        (
            "bad robot radius",
            |v| set(v, "/robot/radius", json!(-0.3)),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "robot.radius",
        ),
        (
            "degenerate obstacle",
            |v| set(v, "/obstacles/0", json!({"polygon": [[0, 0], [1, 1]]})),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "obstacles[0].polygon",
        ),
        (
            "truth names a stranger",
            |v| set(v, "/truth", json!({"group": [0, 7], "topology": "queue"})),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "truth.group[1]: no person has id 7",
        ),
        (
            "audience without focal",
            |v| set(v, "/truth", json!({"group": [0, 1], "topology": "audience"})),
            None,
            |e| matches!(e, SceneError::Invalid { .. }),
            "truth.focal",
        ),
        (
            "unknown topology",
            |v| set(v, "/truth", json!({"group": [0], "topology": "dance"})),
            None,
            |e| matches!(e, SceneError::Json { .. }),
            "truth.topology",
        ),
        (
            "trailing garbage",
            |_| {},
            Some(r#"{"schema": "groupjoin.scene/1"} x"#),
            |e| matches!(e, SceneError::Json { .. }),
            "trailing",
        ),
        (
            "no usable depth",
            |v| set(v, "/depth", json!("t.zero.png")),
            None,
            |e| matches!(e, SceneError::Placement { .. }),
            "people[1].bbox: person 1: no usable depth",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    write_images(dir.path());
    let zero: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::from_pixel(W, H, Luma([0]));
    zero.save(dir.path().join("t.zero.png")).unwrap();
    // Every case starts from the base plus a valid truth, so that truth edits replace it.
    for (i, (case, edit, raw, is_kind, needle)) in cases.into_iter().enumerate() {
        let mut v = base();
        v.as_object_mut().unwrap().insert("truth".into(), json!({"group": [0, 1], "topology": "queue"}));
        edit(&mut v);
        let path = dir.path().join(format!("case{i}.json"));
        std::fs::write(&path, raw.map_or_else(|| v.to_string(), str::to_owned)).unwrap();
        let err = match LoadedScene::load(&path).and_then(|s| s.place_people(&Default::default())) {
            Ok(_) => panic!("{case}: loaded without error"),
            Err(e) => e,
        };
        let msg = err.to_string();
        assert!(is_kind(&err), "{case}: wrong variant: {err:?}");
        assert!(msg.contains(&format!("case{i}.json")), "{case}: file not named: {msg}");
        assert!(msg.contains(needle), "{case}: expected {needle:?} in {msg:?}");
    }
}

#[test]
fn unknown_fields_are_ignored_and_name_defaults_to_the_stem() {
    let dir = tempfile::tempdir().unwrap();
    let mut v = base();
    for key in ["camera", "rgb", "depth", "depth_scale", "name"] {
        v.as_object_mut().unwrap().remove(key);
    }
    v.as_object_mut().unwrap().get_mut("people").unwrap().as_array_mut().unwrap().pop();
    v.as_object_mut().unwrap().insert("future_field".into(), json!({"anything": 1}));
    let path = dir.path().join("street_03.json");
    std::fs::write(&path, v.to_string()).unwrap();
    let loaded = LoadedScene::load(&path).unwrap();
    assert_eq!(loaded.scene.name, "street_03");
    assert!(!loaded.scene.is_rgbd());
}
