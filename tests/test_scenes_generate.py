"""Scene generation, the PCD + JSON output of ``objcat simulate`` and its determinism."""

from __future__ import annotations

import json

import numpy as np
import pytest

from objcat.cli import main
from objcat.io import read_pcd
from objcat.scenes.generate import (
    CONFIGS,
    camera_pose,
    footprint,
    generate_scene,
    rectangles_overlap,
    scene_rng,
    simulate_scene,
)
from objcat.sensors.presets import get_sensor


def test_camera_pose_looks_along_x_tilted_down():
    pose = camera_pose(0.5, 30.0)
    forward = pose[:3, :3] @ [0, 0, 1]
    np.testing.assert_allclose(forward, [np.cos(np.radians(30)), 0, -np.sin(np.radians(30))],
                               atol=1e-12)
    np.testing.assert_allclose(pose[:3, :3] @ [1, 0, 0], [0, -1, 0], atol=1e-12)  # x right
    np.testing.assert_allclose(pose[:3, 3], [0, 0, 0.5])
    rolled = camera_pose(0.5, 0.0, roll_deg=10.0)
    assert (rolled[:3, :3] @ [1, 0, 0])[2] < 0  # rolled clockwise: image x tips down


def test_rectangles_overlap():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert rectangles_overlap(square, square + 0.5)
    assert not rectangles_overlap(square, square + [1.1, 0])
    diamond = np.array([[0, -0.7], [0.7, 0], [0, 0.7], [-0.7, 0]]) + [1.55, 1.55]
    assert not rectangles_overlap(square, diamond)  # bounding boxes overlap, shapes do not


@pytest.mark.parametrize("family", sorted(CONFIGS))
def test_objects_do_not_intersect_and_stand_on_their_support(family):
    sensor = get_sensor("kinect")
    for index in range(8):
        scene = generate_scene(CONFIGS[family], sensor, scene_rng(3, index))
        assert scene.objects
        on_floor = [p for p in scene.objects if p.on is None]
        for i, a in enumerate(on_floor):
            assert a.mesh.bounds[0][2] == pytest.approx(0.0, abs=1e-9)
            for b in on_floor[i + 1:]:
                assert not rectangles_overlap(footprint(a.obj, a.pose, 0.0),
                                              footprint(b.obj, b.pose, 0.0))
        for p in scene.objects:
            if p.on is not None:
                table = scene.objects[p.on]
                assert table.obj.class_name == "table"
                assert p.mesh.bounds[0][2] == pytest.approx(table.obj.size[2])


def test_sidecar_matches_the_labels():
    sensor = get_sensor("kinect")
    rendering, record = simulate_scene("home", sensor, seed=4, index=0)
    labels = rendering.cloud.labels
    assert labels.shape == (480, 640)
    assert np.isnan(rendering.cloud.points[labels == 0]).all()
    assert np.isfinite(rendering.cloud.points[labels > 0]).all()
    objects = record["objects"]
    for obj in objects:
        mine = labels[labels // 10 == obj["id"] + 2]
        assert len(mine) == obj["points"]
        assert set(np.unique(mine)) <= {p["label"] for p in obj["parts"]}
        assert (rendering.object_id[labels // 10 == obj["id"] + 2] == obj["id"]).all()
    present = set(np.unique(labels[labels >= 20]) // 10 - 2)
    assert present <= {o["id"] for o in objects}
    assert set(np.unique(labels[(labels > 0) & (labels < 20)])) <= {
        p["label"] for p in record["support"]["parts"]}
    assert (labels == 1).sum() > 1000  # the floor is seen
    np.testing.assert_allclose(record["camera"]["pose"], rendering.cloud.pose, atol=1e-9)


def _run(tmp_path, name, *extra):
    out = tmp_path / name
    code = main(["simulate", "arena", "--scenes", "2", "--seed", "5", "--sensor", "sr3000",
                 "--out", str(out), *extra])
    assert code == 0
    return out


def test_cli_output_is_byte_identical_for_the_same_seed(tmp_path, capsys):
    a, b = _run(tmp_path, "a"), _run(tmp_path, "b")
    names = sorted(p.name for p in a.iterdir())
    assert names == ["scene_0000.json", "scene_0000.pcd", "scene_0001.json", "scene_0001.pcd"]
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes()
    c = _run(tmp_path, "c", "--start", "1")
    assert (c / "scene_0001.pcd").read_bytes() == (a / "scene_0001.pcd").read_bytes()
    cloud = read_pcd(a / "scene_0000.pcd")
    assert cloud.shape == (144, 176) and cloud.labels is not None and cloud.normals is None
    record = json.loads((a / "scene_0000.json").read_text())
    assert record["sensor"] == "sr3000" and record["objects"]
    np.testing.assert_allclose(cloud.pose, record["camera"]["pose"], atol=1e-9)


def test_cli_seed_changes_the_output(tmp_path):
    a = _run(tmp_path, "a")
    out = tmp_path / "other"
    assert main(["simulate", "arena", "--scenes", "1", "--seed", "6", "--sensor", "sr3000",
                 "--out", str(out)]) == 0
    assert (a / "scene_0000.pcd").read_bytes() != (out / "scene_0000.pcd").read_bytes()


def test_cli_preview_and_json(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["simulate", "home", "--scenes", "1", "--sensor", "stereo", "--out", str(out),
                 "--preview", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scenes"] == 1 and summary["sensor"] == "stereo"
    assert (out / "scene_0000.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_bad_input_exits_2(tmp_path, capsys):
    assert main(["simulate", "arena", "--scenes", "0", "--out", str(tmp_path)]) == 2
    assert "--scenes" in capsys.readouterr().err
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["simulate", "arena", "--out", str(target)]) == 2
    assert "not a folder" in capsys.readouterr().err


@pytest.mark.slow  # starts a local Dask cluster
def test_cli_workers_write_the_same_bytes(tmp_path):
    a = _run(tmp_path, "a")
    b = _run(tmp_path, "b", "--workers", "2")
    for path in a.iterdir():
        assert path.read_bytes() == (b / path.name).read_bytes()


def test_approach_camera_sees_the_whole_object():
    """``approach``: one floor object, every corner of its bounding box inside the image,
    facing the robot, nothing but small clutter beside it."""
    from dataclasses import replace

    from objcat.scenes.generate import ARENA, CAMERAS

    sensor = get_sensor("kinect")
    intr = sensor.intrinsics
    config = replace(ARENA, floor_classes=("staircase",), **CAMERAS["approach"])
    for index in range(6):
        scene = generate_scene(config, sensor, scene_rng(5, index))
        obj = scene.objects[0]
        assert [p.obj.class_name for p in scene.objects[1:]] == \
            ["clutter"] * (len(scene.objects) - 1)
        hx, hy, top = obj.obj.size[0] / 2, obj.obj.size[1] / 2, obj.obj.size[2]
        corners = np.array([[x, y, z, 1.0] for x in (-hx, hx) for y in (-hy, hy)
                            for z in (0.0, top)]) @ obj.pose.T
        cam = (np.linalg.inv(scene.camera_pose) @ corners.T).T[:, :3]
        assert (cam[:, 2] > 0).all()
        u = intr.fx * cam[:, 0] / cam[:, 2] + intr.cx
        v = intr.fy * cam[:, 1] / cam[:, 2] + intr.cy
        assert (u >= 0).all() and (u < intr.width).all()
        assert (v >= 0).all() and (v < intr.height).all()
        assert np.linalg.norm(obj.pose[:2, 3]) < sensor.max_range
        front = obj.pose[:3, :3] @ [-1.0, 0.0, 0.0]  # the object's front faces the robot
        assert front @ -obj.pose[:3, 3] > 0
