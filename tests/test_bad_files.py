"""Files that are not files (named pipes, devices, folders, unreadable or too-long names)
and damaged NPZ / depth PNG files: an InputError naming the file, quickly, never a hang,
a traceback or a read of /dev/zero until memory runs out."""

from __future__ import annotations

import io
import json
import os
import struct
import threading
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from objcat.camera import Intrinsics
from objcat.cli import main
from objcat.errors import InputError
from objcat.ilp.theory import read_theory
from objcat.io.clouds import read_cloud
from objcat.io.files import read_json
from objcat.io.meshes import read_mesh
from objcat.prolog import read_file

READERS = {
    "cloud.pcd": read_cloud, "cloud.ply": read_cloud, "cloud.npz": read_cloud,
    "depth.png": lambda p: read_cloud(p, Intrinsics(4, 4, 1.0, 1.0, 2.0, 2.0)),
    "mesh.off": read_mesh, "mesh.obj": read_mesh, "mesh.stl": read_mesh,
    "rules.pl": read_file, "theory.pl": read_theory, "camera.json": read_json,
}


def not_files(folder: Path, name: str) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    cases = {"named pipe": folder / f"fifo_{name}",
             "symlink to /dev/zero": folder / f"zero_{name}",
             "folder": folder / f"dir_{name}", "name too long": folder / ("x" * 300 + name),
             "missing parent": folder / "nothing" / name,
             "parent is a file": folder / "plain" / name}
    os.mkfifo(cases["named pipe"])
    os.symlink("/dev/zero", cases["symlink to /dev/zero"])
    cases["folder"].mkdir()
    (folder / "plain").write_text("x")
    return cases


def within(seconds: float, call):
    """Run ``call`` in a daemon thread; its outcome, or 'hang' if it takes too long."""
    box = {}

    def run():
        try:
            box["result"] = call()
        except BaseException as exc:  # noqa: BLE001 - the test inspects it
            box["error"] = exc
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    return "hang" if thread.is_alive() else box


@pytest.mark.parametrize("name", sorted(READERS))
def test_files_that_are_not_files_are_input_errors(name, tmp_path):
    for case, path in not_files(tmp_path, name).items():
        outcome = within(20, lambda p=path: READERS[name](p))
        assert outcome != "hang", f"{case}: the reader blocks"
        error = outcome.get("error")
        assert isinstance(error, InputError), (case, error)
        assert error.source is not None and name in error.source, (case, error)


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads unreadable files")
def test_an_unreadable_file_is_an_input_error(tmp_path):
    path = tmp_path / "cloud.pcd"
    path.write_bytes(b"x")
    path.chmod(0)
    with pytest.raises(InputError, match="permission"):
        read_cloud(path)


def test_cli_names_a_named_pipe(tmp_path, capsys):
    pipe = tmp_path / "scene.pcd"
    os.mkfifo(pipe)
    outcome = within(20, lambda: main(["info", str(pipe)]))
    assert outcome != "hang" and outcome["result"] == 2
    assert f"{pipe}: is a named pipe" in capsys.readouterr().err


def write_npz(path: Path, **arrays) -> Path:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    path.write_bytes(buffer.getvalue())
    return path


GOOD_POINTS = np.zeros((2, 2, 3), np.float32) + [0, 0, 1]
CAMERA = {"width": 2, "height": 2, "fx": 1.0, "fy": 1.0, "cx": 1.0, "cy": 1.0}


@pytest.mark.parametrize("arrays, problem", [
    ({"points": GOOD_POINTS, "intrinsics": np.array("{not json")}, "not JSON"),
    ({"points": GOOD_POINTS, "intrinsics": np.array('{"width": 2}')}, "width, height"),
    ({"points": GOOD_POINTS, "intrinsics": np.array(json.dumps({**CAMERA, "fx": "NaN"}))},
     "finite"),
    ({"points": GOOD_POINTS, "intrinsics": np.array(json.dumps({**CAMERA, "cx": 1e999}))},
     "finite"),
    ({"points": GOOD_POINTS, "intrinsics": np.array("[1, 2]")}, "intrinsics"),
    ({"points": np.array([["a", "b", "c"]])}, "not numbers"),
    ({"points": np.zeros((4, 2), np.float32)}, "points must be"),
    ({"points": GOOD_POINTS, "labels": np.zeros(3, np.uint32)}, "labels shape"),
])
def test_damaged_npz_files_name_the_file(tmp_path, arrays, problem):
    path = write_npz(tmp_path / "frame.npz", **arrays)
    with pytest.raises(InputError, match=problem) as caught:
        read_cloud(path)
    assert caught.value.source.startswith(str(path))


@pytest.mark.parametrize("camera, problem", [
    ({**CAMERA, "fx": float("nan")}, "finite"), ({**CAMERA, "cy": float("inf")}, "finite"),
    ({**CAMERA, "width": 2.5}, "whole number"), ({**CAMERA, "height": True}, "whole number"),
])
def test_intrinsics_with_nan_or_infinity_are_refused(tmp_path, camera, problem):
    png = tmp_path / "depth.png"
    Image.fromarray(np.full((2, 2), 1000, np.uint16)).save(png)
    (tmp_path / "depth.json").write_text(json.dumps(camera))  # json writes NaN, Infinity
    with pytest.raises(InputError, match=problem) as caught:
        read_cloud(png)
    assert caught.value.source == str(tmp_path / "depth.json")


def png_header_only(width: int, height: int) -> bytes:
    """A 16-bit grey PNG that declares ``width`` x ``height`` (its pixel data cut short)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data)))
    header = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(b"\0" * 1000)) + chunk(b"IEND", b""))


def test_a_huge_depth_png_is_refused_without_decoding(tmp_path):
    """A 20000 x 20000 PNG (800 MB decoded)."""
    png = tmp_path / "huge.png"
    png.write_bytes(png_header_only(20000, 20000))
    camera = Intrinsics(20000, 20000, 500.0, 500.0, 10000.0, 10000.0)
    with pytest.raises(InputError, match="too large") as caught:
        read_cloud(png, camera)
    assert caught.value.source == str(png)
