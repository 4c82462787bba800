"""RGB-D folders: the TUM RGB-D layout and plain depth/colour PNG pairs, made from a real
mOSD frame, stream back as that frame (within the depth images' resolution)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from objcat.camera import fit_intrinsics
from objcat.cli import main
from objcat.io import read_cloud
from objcat.io.frames import open_frames
from objcat.io.rgbd import TUM_DEPTH_SCALE


@pytest.fixture(scope="module")
def frame(mosd_learn):
    cloud = read_cloud(mosd_learn / "learn5.pcd")
    return cloud.with_(intrinsics=fit_intrinsics(cloud.points))


def depth_png(cloud, scale: float, path) -> None:
    z = np.nan_to_num(cloud.points[..., 2], nan=0.0).astype(np.float64)
    Image.fromarray(np.rint(z * scale).astype(np.uint16)).save(path)


def assert_same_frame(got, want, tolerance: float) -> None:
    valid = want.valid
    assert np.array_equal(got.valid, valid)
    assert np.abs(got.points[valid] - want.points[valid]).max() < tolerance
    assert np.array_equal(got.colors, want.colors)


def test_tum_folder(tmp_path, frame):
    (tmp_path / "depth").mkdir()
    (tmp_path / "rgb").mkdir()
    depth_lines, rgb_lines = ["# depth maps"], ["# color images"]
    for k in range(3):
        t = 1305031102.0 + k / 30
        depth_png(frame, TUM_DEPTH_SCALE, tmp_path / "depth" / f"{t:.6f}.png")
        Image.fromarray(frame.colors).save(tmp_path / "rgb" / f"{t + 0.01:.6f}.png")
        depth_lines.append(f"{t:.6f} depth/{t:.6f}.png")
        rgb_lines.append(f"{t + 0.01:.6f} rgb/{t + 0.01:.6f}.png")
    (tmp_path / "depth.txt").write_text("\n".join(depth_lines) + "\n")
    (tmp_path / "rgb.txt").write_text("\n".join(rgb_lines) + "\n")
    (tmp_path / "intrinsics.json").write_text(frame.intrinsics.to_json())
    frames = list(open_frames(tmp_path, every=2))
    assert [f.index for f in frames] == [0, 2]
    assert frames[1].timestamp == pytest.approx(2 / 30, abs=1e-5)
    for f in frames:
        assert_same_frame(f.cloud, frame, 0.5 / TUM_DEPTH_SCALE + 1e-6)


def test_png_pairs_and_segment_stream(tmp_path, frame, capsys):
    (tmp_path / "depth").mkdir()
    (tmp_path / "rgb").mkdir()
    for name in ("a", "b"):
        depth_png(frame, 1000.0, tmp_path / "depth" / f"{name}.png")
        Image.fromarray(frame.colors).save(tmp_path / "rgb" / f"{name}.png")
    code = main(["segment", str(tmp_path), "--out", str(tmp_path / "out"), "--json"])
    err = capsys.readouterr().err
    assert code == 2 and "intrinsics.json" in err and "--intrinsics" in err
    (tmp_path / "cam.json").write_text(frame.intrinsics.to_json())
    frames = list(open_frames(tmp_path, intrinsics=tmp_path / "cam.json"))
    assert [f.name for f in frames] == ["a", "b"]
    assert_same_frame(frames[0].cloud, frame, 0.5e-3 + 1e-6)
    code = main(["segment", str(tmp_path), "--intrinsics", str(tmp_path / "cam.json"),
                 "--out", str(tmp_path / "out"), "--json", "--png-every", "1"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["frames"] == 2
    lines = (tmp_path / "out" / f"{tmp_path.name}_planes.jsonl").read_text().splitlines()
    assert len(lines) == 2 and len(json.loads(lines[0])["planes"]) >= 2
    assert (tmp_path / "out" / f"{tmp_path.name}_a.png").is_file()
