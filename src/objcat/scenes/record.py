"""What the simulator writes beside each frame, and the one reader of it.

``objcat simulate`` (and the experiments' scene cache) write ``scene_NNNN.pcd`` (organized,
mOSD labels) and ``scene_NNNN.json``, the *record*: camera (intrinsics, pose), the
support surface, and per object its class, labels and parts. Everything that takes
ground truth, a camera pose or object instances from a simulated frame reads the record
here: the dataset builder (``objcat.relational.truth``), the scene evaluation, the
experiments.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from objcat.cloud import Cloud
from objcat.console import to_json
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_text
from objcat.io.files import read_json, sidecar_path
from objcat.io.pcd import write_pcd

__all__ = ["camera_pose", "find_record", "read_record", "sidecar_path", "write_frame"]


def write_frame(stem: str | os.PathLike[str], cloud: Cloud, record: dict) -> Path:
    """``STEM.pcd`` and its record ``STEM.json``, each written atomically; the PCD path."""
    stem = Path(stem)
    pcd = stem.with_suffix(".pcd")
    write_pcd(cloud, pcd)
    atomic_write_text(sidecar_path(pcd), to_json(record, indent=1) + "\n")
    return pcd


def read_record(path: str | os.PathLike[str]) -> dict:
    """The simulator's JSON record, checked for what its readers use.

    ``{"support": {"class": "floor"}, "objects": [{"class": "staircase",
    "labels": [20, 29], "parts": [{"index": 0, "name": "step0_riser", "label": 20}, ...]},
    ...]}``: an object's id is ``labels[0] // 10``; a part's points carry its ``label``
    (the units digit is capped at 9, so parts from the tenth on share one label).
    """
    data = read_json(path)
    objects = data.get("objects") if isinstance(data, dict) else None
    if not isinstance(objects, list):
        raise InputError(path, "sidecar has no 'objects' list")
    for obj in objects:
        labels = obj.get("labels") if isinstance(obj, dict) else None
        if not (isinstance(labels, list) and labels and isinstance(labels[0], int)
                and labels[0] >= 20 and isinstance(obj.get("class"), str)):
            raise InputError(path, f"sidecar object needs 'class' and 'labels' [first, "
                             f"last] with first >= 20: {str(obj)[:80]}")
        for part in obj.get("parts", []):
            if not (isinstance(part, dict) and isinstance(part.get("name"), str)
                    and isinstance(part.get("label"), int)):
                raise InputError(path, f"sidecar part needs 'name' and 'label': {part!r}")
    return data


def find_record(frame: str | os.PathLike[str]) -> dict | None:
    """The record beside a frame file, None when there is no sidecar or the sidecar is
    another kind of JSON (no ``objects`` list, e.g. a depth image's intrinsics)."""
    side = sidecar_path(frame)
    if not side.is_file():
        return None
    try:
        return read_record(side)
    except InputError:
        return None


def camera_pose(frame: str | os.PathLike[str]) -> np.ndarray | None:
    """The 4 x 4 sensor-to-world pose the frame's record gives, else None."""
    side = sidecar_path(frame)
    if not side.is_file():
        return None
    try:
        pose = np.asarray(read_json(side)["camera"]["pose"], dtype=float)
    except (InputError, KeyError, TypeError, ValueError):
        return None
    return pose if pose.shape == (4, 4) else None
