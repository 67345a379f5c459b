"""The Python package against the command line, numpy in and out, errors, threads, and
the README's example. Run against the installed package: `pytest crates/groupjoin-py/tests`."""

import json
import os
import re
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import groupjoin

ROOT = Path(__file__).resolve().parents[3]
SAMPLES = ["queue_coffee", "conversation_fountain", "audience_stage", "two_groups", "queue_coffee_rgbd"]


@pytest.fixture(scope="module")
def pipeline():
    return groupjoin.Pipeline()


@pytest.fixture(scope="module")
def cli():
    """The release binary, built if `cargo test --workspace --release` has not built it."""
    binary = ROOT / "target" / "release" / "groupjoin"
    if not binary.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "groupjoin-cli"], cwd=ROOT, check=True)
    return binary


def cli_results(cli, paths):
    out = subprocess.run([str(cli), "join", *map(str, paths)], cwd=ROOT, check=True, capture_output=True, text=True)
    return [json.loads(line) for line in out.stdout.splitlines()]


def same_answer(ours, theirs):
    assert ours["scene"] == theirs["scene"]
    assert ours["group"] == theirs["group"], ours["scene"]
    assert ours["topology"] == theirs["topology"], ours["scene"]
    assert len(ours["poses"]) == len(theirs["poses"])
    for a, b in zip(ours["poses"], theirs["poses"]):
        for k in ("x", "y", "yaw"):
            assert a[k] == pytest.approx(b[k], abs=1e-6), ours["scene"]


def test_sample_scenes_match_the_command_line(pipeline, cli):
    paths = [ROOT / "examples" / "scenes" / f"{n}.json" for n in SAMPLES]
    for ours, theirs in zip([pipeline.join_scene(str(p)) for p in paths], cli_results(cli, paths)):
        same_answer(ours, theirs)


def test_simulated_scenes_match_the_command_line_also_as_dicts(pipeline, cli, tmp_path):
    subprocess.run([str(cli), "simulate", "--count", "12", "--seed", "21", "--out", str(tmp_path)], check=True)
    paths = sorted(tmp_path.glob("*.json"))
    assert len(paths) == 12
    for path, theirs in zip(paths, cli_results(cli, paths)):
        same_answer(pipeline.join_scene(path), theirs)
        scene = json.loads(path.read_text())
        same_answer(pipeline.join_scene(scene), theirs)


def coffee_queue():
    queue = np.array([[4.0 - 0.8 * i, 0.0, 0.0] for i in range(4)])
    stall = [(4.8, -0.4), (5.4, -0.4), (5.4, 0.4), (4.8, 0.4)]
    return queue, stall


def test_numpy_in_and_out(pipeline):
    queue, stall = coffee_queue()
    goal = pipeline.join_goal(queue, "Join the queue at the coffee stall.", robot=(0.0, -3.0, 0.5),
                              landmarks=[("coffee stall", np.array(stall))], obstacles=[(2.0, -1.5, 0.3)],
                              ids=[10, 11, 12, 13], samples=6, seed=3)
    assert sorted(goal.group) == [10, 11, 12, 13] and goal.topology == "queue"
    assert goal.poses.shape == (6, 4) and goal.poses.dtype == np.float64
    assert np.all(np.diff(goal.poses[:, 3]) >= 0), "lowest energy first"
    assert goal.poses[0, 0] < 1.6, "behind the tail"
    assert len(goal.checks) == 6 and goal.checks[0] == "valid", goal.checks
    size = goal.energy_map.shape[0]
    assert goal.energy_map.shape == (size, size) and goal.energy_map.dtype == np.float32
    assert np.isnan(goal.energy_map).any() and np.isfinite(goal.energy_map).any()
    assert goal.extent.shape == (4, 2)
    assert set(goal.timings) == {"project", "hypotheses", "text", "ranking", "goal", "total"}
    assert goal.hypotheses[0][0] == goal.group
    assert goal.topology_probs.shape == (3,)
    record = goal.to_dict()
    assert record["schema"] == "groupjoin.result/1" and record["group"] == goal.group
    probability, status = goal.grounding
    assert 0.0 <= probability <= 1.0 and status == "ok"
    assert record["grounding"] == {"probability": probability, "status": "ok"}
    # Unknown facings (NaN) and positions only (N, 2) are accepted.
    unknown = queue.copy()
    unknown[1, 2] = np.nan
    assert pipeline.join_goal(unknown, "Join the queue at the coffee stall.", landmarks=[("coffee stall", stall)]).group
    assert pipeline.join_goal(queue[:, :2], "Join the queue.").poses.shape[1] == 4


def test_an_answer_draws_itself(pipeline, tmp_path):
    queue, stall = coffee_queue()
    goal = pipeline.join_goal(queue, "Join the queue at the coffee stall.", landmarks=[("coffee stall", stall)])
    goal.save_picture(tmp_path / "queue.png")
    assert (tmp_path / "queue.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    goal.save_picture(str(tmp_path / "queue.svg"))
    assert "Join the queue at the coffee stall." in (tmp_path / "queue.svg").read_text()
    with pytest.raises(OSError, match="no-such-dir"):
        goal.save_picture(tmp_path / "no-such-dir" / "queue.png")


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"people": np.zeros((3, 4))}, "people"),
        ({"people": np.array([[np.nan, 0.0, 0.0], [1.0, 0.0, 0.0]])}, "people[0]"),
        ({"instruction": "  "}, "instruction"),
        ({"obstacles": ["nowhere"]}, "obstacles[0]"),
        ({"obstacles": [(1.0, 1.0, -0.5)]}, "obstacles[0]"),
        ({"ids": [1, 2]}, "ids"),
        ({"landmarks": [("stall", [(0.0, 0.0, 1.0)])]}, "landmarks[0][0]"),
    ],
)
def test_bad_input_raises_value_error_naming_the_field(pipeline, kwargs, field):
    queue, _ = coffee_queue()
    args = {"people": queue, "instruction": "Join the queue."}
    args.update(kwargs)
    with pytest.raises(ValueError, match=re.escape(field)):
        pipeline.join_goal(**args)


def test_bad_scene_files_raise_value_error_naming_the_file_and_field(pipeline, tmp_path):
    scene = json.loads((ROOT / "examples" / "scenes" / "queue_coffee.json").read_text())
    scene["people"][2]["x"] = "left"
    with pytest.raises(ValueError, match=r"people\[2\]\.x"):
        pipeline.join_scene(scene)
    with pytest.raises(ValueError, match="nowhere.json"):
        pipeline.join_scene(str(tmp_path / "nowhere.json"))


def test_two_threads_share_one_pipeline(pipeline):
    queue, stall = coffee_queue()
    answers = [None] * 4

    def ask(i):
        answers[i] = pipeline.join_goal(queue, "Join the queue at the coffee stall.",
                                        landmarks=[("coffee stall", stall)]).poses

    threads = [threading.Thread(target=ask, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a in answers[1:]:
        np.testing.assert_array_equal(a, answers[0])


def test_the_readme_example_runs():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", readme, re.S)
    assert block, "the README has a Python example"
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(block.group(1), "README.md", "exec"), {})
    finally:
        os.chdir(cwd)


def test_a_session_drives_to_the_queue(pipeline):
    queue, stall = coffee_queue()
    session = groupjoin.Session(pipeline, "Join the queue at the coffee stall.")
    x, y, yaw, v, w = 0.0, -3.0, 0.5, 0.0, 0.0
    assert session.command(x, y, yaw) is None, "no goal before the first frame"
    first = session.observe(0.0, queue, robot=(x, y, yaw), landmarks=[("coffee stall", stall)])
    assert first["reason"] == "initial" and sorted(first["group"]) == [0, 1, 2, 3]
    mode = None
    for k in range(600):
        if k % 5 == 0:
            session.observe(0.1 * k, queue, robot=(x, y, yaw), landmarks=[("coffee stall", stall)])
        session.track(0.1 * k, queue)
        v, w, mode = session.command(x, y, yaw, v, w)
        if mode == "arrived":
            break
        # Exact unicycle step, as the planner's rollouts.
        if abs(w) < 1e-9:
            x, y = x + v * 0.1 * np.cos(yaw), y + v * 0.1 * np.sin(yaw)
        else:
            x, y = x + v / w * (np.sin(yaw + w * 0.1) - np.sin(yaw)), y - v / w * (np.cos(yaw + w * 0.1) - np.cos(yaw))
        yaw = yaw + w * 0.1
    assert mode == "arrived"
    gx, gy, _ = session.goal
    assert np.hypot(x - gx, y - gy) < 0.25 and x < 1.6
    assert session.switch_count == len(session.switches) >= 1
    with pytest.raises(ValueError, match="instruction"):
        groupjoin.Session(pipeline, " ")


CAMERA = {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5,
          "mount": {"x": 0.0, "y": 0.0, "z": 1.2, "roll": 0.0, "pitch": 0.0, "yaw": 0.0}}


def rgbd_frame(people):
    """A 640 x 480 depth image and person boxes of a level camera 1.2 m up, for people at
    (x, y) ahead of the robot at the origin facing +x: each box 0.5 m wide and 1.7 m tall,
    filled with its person's depth (millimetres), nothing read elsewhere."""
    depth = np.zeros((480, 640), dtype=np.uint16)
    boxes = []
    for x, y, yaw in people:
        u = CAMERA["cx"] - CAMERA["fx"] * y / x
        half = CAMERA["fx"] * 0.25 / x
        v0, v1 = CAMERA["cy"] - CAMERA["fy"] * 0.5 / x, CAMERA["cy"] + CAMERA["fy"] * 1.2 / x
        depth[int(v0):int(v1), int(u - half):int(u + half)] = int(x * 1000)
        boxes.append([u - half, v0, u + half, v1, yaw])
    return depth, np.array(boxes)


def test_people_seen_by_an_rgbd_camera_are_placed_and_joined(pipeline):
    # A queue of four across the view, 4 m ahead, facing -y towards a stall at y = -2.
    people = [(4.0, -1.2 + 0.8 * i, -np.pi / 2) for i in range(4)]
    depth, boxes = rgbd_frame(people)
    stall = [(3.6, -2.4), (4.4, -2.4), (4.4, -1.8), (3.6, -1.8)]
    goal = pipeline.join_rgbd(depth, boxes, "Join the queue at the coffee stall.", CAMERA,
                              landmarks=[("coffee stall", stall)])
    top = pipeline.join_goal(np.array(people), "Join the queue at the coffee stall.",
                             landmarks=[("coffee stall", stall)])
    assert goal.group == top.group == [0, 1, 2, 3] and goal.topology == "queue"
    # Behind the tail (4, 1.2), by the rules, as from the people's own positions.
    x, y, _, _ = goal.poses[0]
    assert y > 1.5 and abs(x - 4.0) < 0.8 and goal.checks[0] == "valid"
    assert abs(y - top.poses[0][1]) < 0.5
    # A colour image of the frame's size is read; one of another size is refused.
    rgb = np.full((480, 640, 3), 128, dtype=np.uint8)
    assert pipeline.join_rgbd(depth, boxes, "Join the queue.", CAMERA, rgb=rgb).group == [0, 1, 2, 3]
    with pytest.raises(ValueError, match="rgb"):
        pipeline.join_rgbd(depth, boxes, "Join the queue.", CAMERA, rgb=rgb[:100])


@pytest.mark.parametrize("change, field", [
    (lambda d, b, c: (d, b[:, :3], c), "boxes"),
    (lambda d, b, c: (d, b, {k: v for k, v in c.items() if k != "fx"}), "camera"),
    (lambda d, b, c: (d, b, {**c, "width": 320}), "camera"),
    (lambda d, b, c: (d, b + 1000.0, c), "people"),
])
def test_bad_rgbd_input_raises_value_error_naming_the_field(pipeline, change, field):
    depth, boxes, camera = change(*rgbd_frame([(4.0, 0.0, np.pi), (4.0, 0.8, np.pi)]), CAMERA)
    with pytest.raises(ValueError, match=field):
        pipeline.join_rgbd(depth, boxes, "Join the pair.", camera)
