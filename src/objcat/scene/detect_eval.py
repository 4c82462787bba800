"""Scoring plane-set detections against per-point ground truth: per class precision and
recall at IoU >= 0.5, and a confusion matrix.

Ground truth is the dataset builder's (:func:`objcat.relational.truth.scene_truth`: the
simulator's sidecar or the mOSD file names). IoU is over points: a detection's points
(the union of its planes) against an object's labelled points. Detections and objects
are matched one to one, highest IoU first, at IoU >= ``min_iou``.

- An object counts (is *in view*) when its class is one the detector knows (after the
  class map) and at least ``min_points`` of its points are visible.
- A detection is *correct* when it matches an object of its class. One that matches a
  support surface (the floor, the simulator's room walls, mOSD's table) is *ignored*:
  the ground truth calls those background, not objects, so it neither helps nor hurts.
  Every other detection is a false positive of its class (no match, a match of the
  wrong class, or an object of a class nobody learned, such as clutter).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objcat.io.pictures import save_figure
from objcat.relational.truth import GroundTruth

NONE = "none"  # confusion row: detections of nothing (or of an unlearned class)
MISSED = "missed"  # confusion column: objects no detection matched


@dataclass(frozen=True)
class FrameMatch:
    """objects: (id, class, points, matched detection or -1, IoU of the match) per
    counted object; detections: (predicted class, matched object's class, or NONE, or
    ``None`` when ignored, IoU)."""

    name: str
    objects: list[tuple[int, str, int, int, float]]
    detections: list[tuple[str, str | None, float]]


def match_frame(detections: Sequence[tuple[str, np.ndarray]], truth: GroundTruth,
                classes: Sequence[str], class_map: Mapping[str, str] | None = None,
                min_iou: float = 0.5, min_points: int = 500, name: str = "") -> FrameMatch:
    """Match one frame's (class, point indices) detections to its objects."""
    class_map = class_map or {}
    ids = truth.object_ids
    n_ids = int(ids.max(initial=0)) + 1
    sizes = np.bincount(ids, minlength=n_ids)
    iou = np.zeros((len(detections), n_ids))
    for k, (_, idx) in enumerate(detections):
        inter = np.bincount(ids[idx], minlength=n_ids)
        iou[k] = inter / np.maximum(len(idx) + sizes - inter, 1)
    iou[:, 0] = 0.0
    pairs = sorted(((iou[d, o], d, o) for d, o in zip(*np.nonzero(iou >= min_iou),
                                                       strict=True)), reverse=True)
    det_obj, obj_det = {}, {}
    for _, d, o in pairs:
        if d not in det_obj and o not in obj_det:
            det_obj[int(d)], obj_det[int(o)] = int(o), int(d)
    known = set(classes)

    def gt_class(oid: int) -> str:
        cls = truth.classes.get(oid, "unknown")
        return class_map.get(cls, cls)

    objects = []
    for oid in range(1, n_ids):
        if sizes[oid] == 0 or oid in truth.support or gt_class(oid) not in known:
            continue
        if sizes[oid] < min_points:
            continue
        d = obj_det.get(oid, -1)
        objects.append((oid, gt_class(oid), int(sizes[oid]), d,
                        float(iou[d, oid]) if d >= 0 else 0.0))
    out = []
    for d, (cls, _) in enumerate(detections):
        o = det_obj.get(d)
        pred = class_map.get(cls, cls)
        if o is None:
            out.append((pred, NONE, float(iou[d].max(initial=0.0))))
        elif o in truth.support:
            out.append((pred, None, float(iou[d, o])))
        else:
            truth_cls = gt_class(o)
            out.append((pred, truth_cls if truth_cls in known else NONE, float(iou[d, o])))
    return FrameMatch(name, objects, out)


def class_table(frames: Sequence[FrameMatch], classes: Sequence[str]) -> list[dict]:
    """Per class (and ``all``): objects in view, detected and named right, recall;
    detections named so (not ignored), correct, precision."""
    rows = []
    totals = np.zeros(4, dtype=np.int64)
    for cls in classes:
        objects = [(f, o) for f in frames for o in f.objects if o[1] == cls]
        found = sum(1 for f, o in objects if o[3] >= 0 and f.detections[o[3]][0] == cls)
        named = [d for f in frames for d in f.detections if d[0] == cls and d[1] is not None]
        correct = sum(1 for d in named if d[1] == cls)
        counts = np.array([len(objects), found, len(named), correct])
        totals += counts
        rows.append(_row(cls, *counts.tolist()))
    rows.append(_row("all", *totals.tolist()))
    return rows


def _row(cls: str, objects: int, found: int, named: int, correct: int) -> dict:
    return {"class": cls, "objects": objects, "detected": found,
            "recall": found / objects if objects else 0.0, "detections": named,
            "correct": correct, "precision": correct / named if named else 0.0}


def confusion(frames: Sequence[FrameMatch], classes: Sequence[str]) -> tuple[
        list[str], list[str], np.ndarray]:
    """(rows: true classes + NONE, columns: predicted classes + MISSED, counts). An object
    matched by a detection counts under the detection's class, an unmatched one under
    MISSED; a detection of nothing under row NONE. Ignored detections are left out."""
    rows, cols = list(classes) + [NONE], list(classes) + [MISSED]
    matrix = np.zeros((len(rows), len(cols)), dtype=np.int64)
    for f in frames:
        for _, cls, _, d, _ in f.objects:
            pred = f.detections[d][0] if d >= 0 else MISSED
            matrix[rows.index(cls), cols.index(pred) if pred in cols else -1] += 1
        for pred, truth_cls, _ in f.detections:
            if truth_cls == NONE and pred in cols:
                matrix[rows.index(NONE), cols.index(pred)] += 1
    return rows, cols, matrix


def plot_confusion(rows: Sequence[str], cols: Sequence[str], matrix: np.ndarray,
                   path: str | Path, title: str = "") -> None:
    """The confusion matrix as a PNG with the counts written in (atomic write)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, ax = plt.subplots(figsize=(1.2 + 0.75 * len(cols), 1.0 + 0.6 * len(rows)), dpi=100)
    ax.imshow(matrix, cmap="Blues")
    ax.set_xticks(range(len(cols)), cols, rotation=35, ha="right", fontsize=8)
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    ax.set_xlabel("detected as")
    ax.set_ylabel("ground truth")
    high = matrix.max(initial=1)
    for (r, c), v in np.ndenumerate(matrix):
        ax.text(c, r, str(v), ha="center", va="center", fontsize=8,
                color="white" if v > high / 2 else "black")
    ax.set_title(title or "plane-set detections (IoU >= 0.5)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
