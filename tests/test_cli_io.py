"""`objcat info` and `objcat view` through objcat.cli.main: output, pictures, and one clear
error line with exit code 2 for every kind of bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from objcat.camera import Intrinsics
from objcat.cli import main
from objcat.cloud import Cloud
from objcat.io.pcd import encode_pcd, write_pcd


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_clear_error(code: int, err: str, *fragments: str) -> None:
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def test_info_lists_mosd_objects(capsys, mosd_learn):
    code, out, _ = run(capsys, "info", mosd_learn / "learn40.pcd")
    assert code == 0
    assert "learn 40 (cylindric)" in out
    rows = [line.split() for line in out.splitlines() if line.split()[:1] in (["2"], ["3"])]
    assert [r[1] for r in rows] == ["cylindric", "cylindric"]


def test_info_json_matches_labels(capsys, mosd_learn):
    code, out, _ = run(capsys, "info", mosd_learn / "learn30.pcd", "--json")
    summary = json.loads(out)
    assert code == 0 and summary["mosd"]["category"] == "occluded"
    labels = {int(k): v for k, v in summary["labels"].items()}
    for obj in summary["mosd"]["objects"]:
        assert obj["class"] == "unknown"
        assert obj["points"] == sum(v for k, v in labels.items() if k // 10 == obj["id"]
                                    and k >= 20)
    assert summary["valid"] == summary["points"] - labels[0]


def test_info_on_a_mesh(capsys, tmp_path):
    (tmp_path / "t.off").write_text("OFF\n3 1 0\n0 0 0\n2 0 0\n0 1 0\n3 0 1 2\n")
    code, out, _ = run(capsys, "info", tmp_path / "t.off", "--json")
    summary = json.loads(out)
    assert code == 0 and summary["faces"] == 1 and summary["extent"] == [2, 1, 0]


@pytest.mark.parametrize("modes,panels", [((), 3), (("depth",), 1),
                                          (("labels", "color"), 2)])
def test_view_draws_side_by_side(capsys, tmp_path, mosd_learn, modes, panels):
    args = ["view", mosd_learn / "learn0.pcd", "--out", tmp_path / "v.png"]
    for mode in modes:
        args += ["--mode", mode]
    code, out, _ = run(capsys, *args)
    assert code == 0 and "wrote" in out
    picture = np.asarray(Image.open(tmp_path / "v.png"))
    assert picture.shape[1] == panels * 640 + (panels - 1) * 8
    body = picture[-480:, :640]
    # Invalid pixels are black, valid ones are not (in the first panel at least).
    from objcat.io.pcd import read_pcd
    valid = read_pcd(mosd_learn / "learn0.pcd").valid
    assert (body[~valid] == 0).all()
    assert (body[valid].sum(axis=1) > 0).mean() > 0.99


def test_view_labels_get_distinct_colours(capsys, tmp_path, mosd_learn):
    run(capsys, "view", mosd_learn / "learn40.pcd", "--out", tmp_path / "l.png",
        "--mode", "labels")
    picture = np.asarray(Image.open(tmp_path / "l.png"))[-480:]
    from objcat.io.pcd import read_pcd
    labels = read_pcd(mosd_learn / "learn40.pcd").labels
    colours = {v: tuple(picture[labels == v][0]) for v in np.unique(labels)}
    assert len(set(colours.values())) == len(colours)  # 7 labels, 7 colours
    for v in colours:  # one colour per label everywhere
        assert (picture[labels == v] == colours[v]).all()


def test_view_projects_an_unorganized_cloud(capsys, tmp_path, data_dir):
    code, _, _ = run(capsys, "view", data_dir / "pcl" / "region_growing_tutorial.pcd",
                     "--out", tmp_path / "r.png", "--mode", "depth")
    assert code == 0 and Image.open(tmp_path / "r.png").size[0] == 640


def test_view_depth_png_with_intrinsics(capsys, tmp_path):
    camera = Intrinsics(32, 24, 30.0, 30.0, 15.5, 11.5)
    Image.fromarray(np.full((24, 32), 1200, np.uint16)).save(tmp_path / "d.png")
    (tmp_path / "cam.json").write_text(camera.to_json())
    code, _, _ = run(capsys, "view", tmp_path / "d.png", "--intrinsics", tmp_path / "cam.json",
                     "--out", tmp_path / "v.png")
    assert code == 0 and Image.open(tmp_path / "v.png").size == (32, 24 + 16)


def test_demo_writes_a_picture(capsys, tmp_path):
    code, out, _ = run(capsys, "demo", "--out", tmp_path)
    assert code == 0
    assert Image.open(tmp_path / "scene.png").size == (2 * 640 + 8, 480 + 16)
    assert "learned staircase rules, no noise:" in out
    assert "recognise the objects of a fresh scan" in out
    assert Image.open(tmp_path / "detect" / "fresh_scan_detections.png").size == (640, 480)


# ---------------------------------------------------------------------- bad input

def _corrupt(mosd_learn, how: str) -> bytes:
    raw = (mosd_learn / "learn3.pcd").read_bytes()
    start = raw.index(b"DATA binary_compressed\n") + 23
    if how == "truncated":
        return raw[: len(raw) // 2]
    if how == "data_size":  # the size word promises a different raw size
        return raw[:start + 4] + np.array([123456], "<u4").tobytes() + raw[start + 8:]
    if how == "lzf":  # first control byte a back reference: invalid LZF
        return raw[:start + 8] + b"\xff" * 64 + raw[start + 8 + 64:]
    if how == "fields":
        return raw.replace(b"TYPE U F F F U", b"TYPE U F F F")
    raise AssertionError(how)


@pytest.mark.parametrize("how,problem", [("truncated", "truncated"),
                                         ("data_size", "header promises"),
                                         ("lzf", "not valid LZF"),
                                         ("fields", "5 FIELDS but 4 TYPE")])
@pytest.mark.parametrize("command", ["info", "view"])
def test_corrupt_pcd(capsys, tmp_path, mosd_learn, how, problem, command):
    path = tmp_path / f"{how}.pcd"
    path.write_bytes(_corrupt(mosd_learn, how))
    args = [command, path] + (["--out", tmp_path / "x.png"] if command == "view" else [])
    code, _, err = run(capsys, *args)
    assert_clear_error(code, err, str(path), problem)
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("shape", [(0,), (4, 5)])
def test_empty_or_all_nan_cloud(capsys, tmp_path, shape):
    path = tmp_path / "nan.pcd"
    write_pcd(Cloud(points=np.full(shape + (3,), np.nan, np.float32)), path)
    code, out, _ = run(capsys, "info", path, "--json")
    assert code == 0 and json.loads(out)["valid"] == 0 and "bounds" not in json.loads(out)
    code, _, err = run(capsys, "view", path, "--out", tmp_path / "x.png")
    assert_clear_error(code, err, str(path), "nothing to draw")


def test_mesh_without_faces(capsys, tmp_path):
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\n")
    code, _, err = run(capsys, "info", tmp_path / "m.obj")
    assert_clear_error(code, err, "m.obj", "mesh has no faces")


def test_view_refuses_a_mesh(capsys, tmp_path):
    (tmp_path / "t.off").write_text("OFF\n3 1 0\n0 0 1\n1 0 1\n0 1 1\n3 0 1 2\n")
    code, _, err = run(capsys, "view", tmp_path / "t.off", "--out", tmp_path / "x.png")
    assert_clear_error(code, err, "t.off", "is a mesh")


@pytest.mark.parametrize("name", ["gone.pcd", "gone.ply", "gone.png", "gone.npz",
                                  "gone.stl"])
def test_missing_file(capsys, tmp_path, name):
    code, _, err = run(capsys, "info", tmp_path / name)
    assert_clear_error(code, err, name, "no such file")


def test_view_without_colours_asked_for_colour(capsys, tmp_path):
    path = tmp_path / "d.pcd"
    path.write_bytes(encode_pcd(Cloud(points=np.ones((4, 5, 3), np.float32))))
    code, _, err = run(capsys, "view", path, "--mode", "color", "--out", tmp_path / "x.png")
    assert_clear_error(code, err, str(path), "no colours")
