"""Damaged meshes are errors naming the file, never silently other geometry; one such file
in a model folder is skipped with a warning naming it, the rest of the build goes on."""

from __future__ import annotations

import json

import numpy as np
import pytest

from objcat.cli import main
from objcat.errors import InputError
from objcat.io.meshes import read_mesh

PLY_HEAD = ("ply\nformat ascii 1.0\nelement vertex {v}\nproperty float x\nproperty float y\n"
            "property float z\nelement face {f}\nproperty list uchar int vertex_indices\n"
            "end_header\n")
SQUARE = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n"

BAD = {
    "index_out_of_range.ply": (PLY_HEAD.format(v=4, f=1) + SQUARE + "3 0 1 7\n",
                               "vertex 7, but the mesh has 4"),
    "negative_index.ply": (PLY_HEAD.format(v=4, f=1) + SQUARE + "3 0 1 -1\n", "vertex -1"),
    "truncated.ply": (PLY_HEAD.format(v=4, f=2) + SQUARE + "3 0 1 2\n", "truncated"),
    "short_face.ply": (PLY_HEAD.format(v=4, f=2) + SQUARE + "3 0 1 2\n3 1 3\n",
                       "face 1 declares '3' corners and lists 2"),
    "two_coordinates.obj": ("v 0 0 0\nv 1 0\nv 0 1 0\nv 1 1 1\nf 1 2 3\nf 1 3 4\n",
                            "x y z"),
    "short_face.off": ("OFF\n4 1 0\n" + SQUARE + "4 0 1 2\n",
                       "face 0 declares 4 corners and lists 3"),
    "out_of_range.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", None),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_damaged_meshes_are_input_errors(tmp_path, name):
    text, problem = BAD[name]
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InputError, match=problem) as caught:
        read_mesh(path)
    assert caught.value.source == str(path)


def test_good_meshes_still_read(tmp_path):
    quad = tmp_path / "quad.ply"
    quad.write_text(PLY_HEAD.format(v=4, f=1) + SQUARE + "4 0 1 3 2\n")
    assert len(read_mesh(quad).faces) == 2
    relative = tmp_path / "relative.obj"  # OBJ's negative indices count back from the end
    relative.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n")
    mesh = read_mesh(relative)
    assert mesh.faces.tolist() == [[0, 1, 2]]
    off = tmp_path / "coloured.off"  # extra values after the corners are a face colour
    off.write_text("OFF\n4 1 0\n" + SQUARE + "4 0 1 3 2 255 0 0\n")
    assert len(read_mesh(off).faces) == 2


def test_models_build_skips_a_damaged_file_with_a_warning(tmp_path, capsys):
    import trimesh

    folder = tmp_path / "models" / "box"
    folder.mkdir(parents=True)
    trimesh.creation.box((0.3, 0.2, 0.25)).export(folder / "good.stl")
    bad = folder / "bad.ply"
    bad.write_text(BAD["index_out_of_range.ply"][0])
    db = tmp_path / "db.sqlite"
    code = main(["models", "build", "--classes", "box", "--models", str(tmp_path / "models"),
                 "--out", str(db), "--json"])
    captured = capsys.readouterr()
    assert code == 0
    summary = json.loads(captured.out)
    assert summary["added_models"] == 1 and len(summary["unreadable_models"]) == 1
    warning = [line for line in captured.err.splitlines() if "warning" in line]
    assert len(warning) == 1 and str(bad) in warning[0] and "vertex 7" in warning[0]
    assert np.isfinite([c["views"] for c in summary["classes"]]).all()
