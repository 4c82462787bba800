"""Scoring the scene pipeline against per-point ground truth.

Ground truth is a per-point object id (0 unlabelled, 1 the support, >= 2 objects: the
mOSD convention ``label // 10``) plus a class per object when known. A ground-truth
object counts as *extracted* when a candidate overlaps it with IoU >= 0.5 (IoU over the
object's valid points and the candidate's points); because candidates are disjoint at
most one can pass that bar per object, so no assignment step is needed. Precision is the
fraction of candidates that extract an object.

Classes: a detector's class names (the model database's: ``mug``, ``cereal_box``...)
are mapped to the ground truth's vocabulary (mOSD knows only ``box`` and ``cylindric``)
by a class map; the per-class precision-recall curve ranks every detection by its
combined score for the (mapped) class.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objcat.cloud import Cloud
from objcat.io import datasets
from objcat.io.pictures import save_figure
from objcat.relational.truth import GroundTruth
from objcat.scene.pipeline import UNKNOWN, SceneResult
from objcat.scenes.record import find_record, sidecar_path

#: model-database classes -> mOSD's two classes (its scene categories' objects)
MOSD_CLASS_MAP = {
    "box": "box", "cereal_box": "box", "small_box": "box", "tea_box": "box", "carton": "box",
    "mug": "cylindric", "cup": "cylindric", "bowl": "cylindric", "plate": "cylindric",
    "can": "cylindric", "bottle": "cylindric",
}


def ground_truth(cloud: Cloud, path: str | Path) -> GroundTruth | None:
    """The ground truth that comes with a frame, or None.

    A JSON sidecar (``scene.json`` next to ``scene.pcd``, as ``objcat simulate`` writes)
    with ``"objects": [{"class": name, "labels": [20 + 10 k, ...]}, ...]`` names the
    objects; an mOSD file name
    (``learn12.pcd``) gives the class by scene category (and maps database classes to
    mOSD's two by :data:`MOSD_CLASS_MAP`); labels alone give the objects without classes.
    """
    if cloud.labels is None:
        return None
    ids = datasets.object_ids(cloud.labels).reshape(-1)
    present = [int(i) for i in np.unique(ids) if i > datasets.TABLE_ID]
    classes = dict.fromkeys(present, UNKNOWN)
    parsed = datasets.parse_scene_name(path)
    record = find_record(path)
    if record is not None:
        for obj in record["objects"]:
            oid = obj["labels"][0] // 10  # the simulator's labels: 20 + 10 k
            if oid in classes:
                classes[oid] = obj["class"]
        return GroundTruth(ids, classes, category=str(record.get("family", "")))
    # a sidecar of another shape: objects stay without classes
    if parsed is not None and not sidecar_path(path).is_file():
        return GroundTruth(ids, dict.fromkeys(present, datasets.object_class(*parsed)),
                           category=datasets.scene_category(*parsed), class_map=MOSD_CLASS_MAP)
    return GroundTruth(ids, classes)


@dataclass(frozen=True)
class FrameScore:
    """One frame's matches. objects: (id, class, points, best IoU, matched detection
    index or -1) per ground-truth object; detections: (label, per-class scores, matched
    object id or 0, IoU) per detection."""

    name: str
    category: str
    objects: list[tuple[int, str, int, float, int]]
    detections: list[tuple[str, dict[str, float], int, float]]


def overlaps(object_ids: np.ndarray, candidates: Sequence[np.ndarray]) -> tuple[
        np.ndarray, np.ndarray]:
    """(IoU matrix (candidates x object ids 0..max), object sizes)."""
    n_ids = int(object_ids.max(initial=0)) + 1
    sizes = np.bincount(object_ids, minlength=n_ids)
    iou = np.zeros((len(candidates), n_ids))
    for k, idx in enumerate(candidates):
        inter = np.bincount(object_ids[idx], minlength=n_ids)
        iou[k] = inter / np.maximum(len(idx) + sizes - inter, 1)
    return iou, sizes


def evaluate_frame(result: SceneResult, truth: GroundTruth, name: str = "",
                   class_map: Mapping[str, str] | None = None,
                   min_iou: float = 0.5) -> FrameScore:
    """Match one frame's detections to its ground-truth objects (``class_map`` defaults
    to the ground truth's own)."""
    class_map = truth.class_map if class_map is None else class_map
    iou, sizes = overlaps(truth.object_ids, [d.candidate.indices for d in result.detections])
    objects = []
    matched_object = np.zeros(len(result.detections), dtype=int)
    for oid, cls in sorted(truth.classes.items()):
        column = iou[:, oid] if len(iou) else np.zeros(0)
        best = int(np.argmax(column)) if len(column) else -1
        best_iou = float(column[best]) if best >= 0 else 0.0
        hit = best if best_iou >= min_iou else -1
        if hit >= 0:
            matched_object[hit] = oid
        objects.append((oid, cls, int(sizes[oid]), best_iou, hit))
    detections = []
    for k, det in enumerate(result.detections):
        oid = int(matched_object[k])
        detections.append((map_class(det.label, class_map), mapped_scores(det.scores,
                           class_map), oid, float(iou[k, oid]) if oid else 0.0))
    return FrameScore(name, truth.category, objects, detections)


def map_class(label: str, class_map: Mapping[str, str] | None) -> str:
    return label if class_map is None else class_map.get(label, label)


def mapped_scores(scores: Mapping[str, float],
                  class_map: Mapping[str, str] | None) -> dict[str, float]:
    """Per-class scores in the ground truth's vocabulary (scores of merged classes add)."""
    out: dict[str, float] = {}
    for cls, s in scores.items():
        key = map_class(cls, class_map)
        out[key] = out.get(key, 0.0) + float(s)
    return out


def extraction_table(frames: Sequence[FrameScore]) -> list[dict]:
    """Per category (and ``all``): objects, extracted, recall, candidates, precision, mean
    best IoU."""
    groups: dict[str, list[FrameScore]] = {}
    for f in frames:
        groups.setdefault(f.category or "all", []).append(f)
    if len(groups) > 1 or "all" not in groups:
        groups["all"] = list(frames)
    rows = []
    for cat, fs in groups.items():
        objs = [o for f in fs for o in f.objects]
        dets = [d for f in fs for d in f.detections]
        extracted = sum(1 for o in objs if o[4] >= 0)
        true_dets = sum(1 for d in dets if d[2] > 0)
        rows.append({
            "category": cat, "frames": len(fs), "objects": len(objs), "extracted": extracted,
            "recall": extracted / len(objs) if objs else 0.0,
            "candidates": len(dets), "precision": true_dets / len(dets) if dets else 0.0,
            "mean_best_iou": float(np.mean([o[3] for o in objs])) if objs else 0.0,
        })
    return rows


def extraction_by_class(frames: Sequence[FrameScore]) -> list[dict]:
    """Per ground-truth class (simulated scenes name every object; mOSD's classes are its
    categories' box/cylindric): objects, extracted at the IoU bar, recall."""
    counts: dict[str, list[int]] = {}
    for f in frames:
        for _, cls, _, _, hit in f.objects:
            if cls == UNKNOWN:
                continue
            entry = counts.setdefault(cls, [0, 0])
            entry[0] += 1
            entry[1] += int(hit >= 0)
    return [{"class": c, "objects": n, "extracted": k, "recall": k / n if n else 0.0}
            for c, (n, k) in sorted(counts.items())]


def classification_table(frames: Sequence[FrameScore]) -> list[dict]:
    """Per ground-truth class: extracted objects and how many got their class right."""
    counts: dict[str, list[int]] = {}
    for f in frames:
        for _, cls, _, _, hit in f.objects:
            if cls == UNKNOWN or hit < 0:
                continue
            right = f.detections[hit][0] == cls
            entry = counts.setdefault(cls, [0, 0])
            entry[0] += 1
            entry[1] += int(right)
    rows = [{"class": c, "extracted": n, "correct": k, "accuracy": k / n if n else 0.0}
            for c, (n, k) in sorted(counts.items())]
    if rows:
        n = sum(r["extracted"] for r in rows)
        k = sum(r["correct"] for r in rows)
        rows.append({"class": "all", "extracted": n, "correct": k,
                     "accuracy": k / n if n else 0.0})
    return rows


def pr_curves(frames: Sequence[FrameScore]) -> dict[str, dict]:
    """Per ground-truth class: precision and recall down the ranking of all detections
    by their score for that class, and the average precision (area under the curve)."""
    gt_classes = sorted({o[1] for f in frames for o in f.objects if o[1] != UNKNOWN})
    curves = {}
    for cls in gt_classes:
        n_true = sum(1 for f in frames for o in f.objects if o[1] == cls)
        ranked = []
        for f in frames:
            gt_class = {o[0]: o[1] for o in f.objects}
            for _, scores, oid, _ in f.detections:
                ranked.append((scores.get(cls, 0.0), oid > 0 and gt_class.get(oid) == cls))
        ranked.sort(key=lambda t: -t[0])
        hits = np.cumsum([hit for _, hit in ranked]) if ranked else np.zeros(0)
        precision = hits / np.arange(1, len(ranked) + 1) if ranked else np.zeros(0)
        recall = hits / max(n_true, 1)
        gains = np.diff(np.concatenate([[0.0], recall]))
        curves[cls] = {"precision": precision.tolist(), "recall": recall.tolist(),
                       "scores": [s for s, _ in ranked], "objects": n_true,
                       "average_precision": float((gains * precision).sum())}
    return curves


def plot_pr_curves(curves: Mapping[str, dict], path: str | Path, title: str = "") -> None:
    """Precision-recall curves, one line per class, as a PNG (written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4), dpi=100)
    for cls, c in curves.items():
        ax.step(c["recall"], c["precision"], where="post",
                label=f"{cls} (AP {c['average_precision']:.2f}, n={c['objects']})")
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_title(title or "detections: precision-recall per class", fontsize=9)
    ax.grid(alpha=0.3)
    if curves:
        ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
