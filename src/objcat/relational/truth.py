"""Per-point ground truth of a scene file: which object each point belongs to, and its class.

Two sources, both with labels in the mOSD convention (``label`` field: 0 = invalid,
1-9 = parts of the supporting table, 20-29 the first object's parts, 30-39 the second's,
...; object id = label // 10, the table as object 1):

- mOSD scenes (``learn<N>.pcd`` / ``test<N>.pcd``, read by :mod:`objcat.io.datasets`):
  the upstream scene numbering gives the class of every object in a scene (box for
  learn 0-24, cylindric for learn 33-44, unknown otherwise; the table is 'table');
- simulated scenes: a JSON sidecar next to the PCD (``scene.pcd`` -> ``scene.json``) names
  each object's class and parts (read by :func:`objcat.scenes.record.read_record`).

Step numbers of staircase parts (parts named ``step<k>_...``, e.g. ``step2_riser``) come
along so that the dataset builder can add the paper's extra positives of consecutive
steps. The support surface (mOSD's table, the simulator's floor) is object 1, the
simulator's room walls are objects 1002-1009 (class ``room_wall``); support objects give
no examples by default.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io import datasets as mosd
from objcat.io.datasets import TABLE_ID
from objcat.scenes.record import read_record, sidecar_path

NOT_A_CLASS = ("unknown", "invalid")
ROOM_WALL_IDS = 1000  # + label: the simulator's room walls (labels 2-9), apart from the floor
_STEP = re.compile(r"step_?(\d+)_", re.IGNORECASE)


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """object_ids: (N,) int, one per point of the flattened cloud, 0 = no object.
    classes: object id -> class name. support: ids of support surfaces (table, floor),
    which give no examples by default. steps: (N,) int step number per point, -1 where
    the point is not on a numbered step part (None when the scene has no steps).
    category: the scene's category when the dataset has them (mOSD: boxes, stacked,
    occluded, cylindric; the simulator's family); class_map: detector classes -> these
    classes, for scoring detections (None: the same names). One value for the dataset
    builder and the scene evaluation."""

    object_ids: np.ndarray
    classes: dict[int, str]
    support: frozenset[int] = frozenset()
    steps: np.ndarray | None = None
    source: str = ""
    category: str = ""
    class_map: Mapping[str, str] | None = None


def _labels(cloud: Cloud, path: Path) -> np.ndarray:
    if cloud.labels is None:
        raise InputError(path, "no 'label' field: cannot take ground truth from this cloud")
    return np.asarray(cloud.labels).reshape(-1).astype(np.int64)


def step_labels(parts: list[dict]) -> dict[int, int]:
    """Label -> step number for labels that belong to one step only (``step3_tread``).

    A label shared by parts of different steps, or by a step and a non-step part (the
    capped units digit), says nothing certain and is left out.
    """
    steps: dict[int, set[int | None]] = {}
    for part in parts:
        match = _STEP.match(part["name"])
        steps.setdefault(part["label"], set()).add(int(match.group(1)) if match else None)
    return {label: next(iter(s)) for label, s in steps.items() if len(s) == 1 and None not in s}


def sidecar_truth(cloud: Cloud, path: str | Path, sidecar: dict) -> GroundTruth:
    """Ground truth of a simulated scene: classes and step parts from its sidecar."""
    labels = _labels(cloud, Path(path))
    ids = mosd.object_ids(labels).astype(np.int64)
    # The room: label 1 is the floor, labels 2-9 its walls (each its own support object).
    walls = (labels >= 2) & (labels <= 9)
    ids[walls] = ROOM_WALL_IDS + labels[walls]
    classes = {TABLE_ID: str(sidecar.get("support", {}).get("class", "floor")),
               **{ROOM_WALL_IDS + i: "room_wall" for i in range(2, 10)}}
    steps = np.full(len(labels), -1, dtype=np.int64)
    for obj in sidecar["objects"]:
        classes[obj["labels"][0] // 10] = obj["class"]
        for label, step in step_labels(obj.get("parts", [])).items():
            steps[labels == label] = step
    support = frozenset({TABLE_ID, *(ROOM_WALL_IDS + i for i in range(2, 10))})
    return GroundTruth(ids, classes, support, steps if np.any(steps >= 0) else None,
                       source="sidecar")


def scene_truth(cloud: Cloud, path: str | Path) -> GroundTruth:
    """Ground truth of a scene file: its sidecar if there is one, else the mOSD rules."""
    path = Path(path)
    side = sidecar_path(path)
    if side.is_file():
        return sidecar_truth(cloud, path, read_record(side))
    if mosd.parse_scene_name(path) is None:
        raise InputError(path, "no ground truth: neither a JSON sidecar nor an mOSD scene "
                         "name (learn<N>.pcd / test<N>.pcd)")
    scene = mosd.scene_from_cloud(cloud, path)
    ids = scene.object_ids.reshape(-1).astype(np.int64)
    classes = {int(i): scene.object_class(int(i)) for i in np.unique(ids) if i > 0}
    return GroundTruth(ids, classes, frozenset({TABLE_ID}), source="mosd")
