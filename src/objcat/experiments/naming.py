"""Where the naming loss comes from: extraction versus classification.

For every labelled frame the candidate extractor runs once; each ground-truth object
then yields up to two samples: the candidate that extracted it (IoU >= 0.5, what the
robot sees) and an *oracle* candidate made of exactly its ground-truth points standing
on the support plane under it (what a perfect extractor would give). Classifying both
with the same classifier separates the two losses:

- objects not extracted at all (the extractor's loss),
- extracted objects named wrongly (the classifier's loss on real candidates),
- oracle objects named wrongly (the classifier's loss with perfect segmentation).

Samples keep their points and boxes, so many classifier settings can be scored on one
extraction (:func:`name_samples`). Frames come from a folder of ``objcat simulate``
output (PCD + JSON sidecar) or mOSD files; ground truth is read by
:func:`objcat.scene.evaluate.ground_truth`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.geometry.plane import Plane
from objcat.scene.evaluate import GroundTruth, ground_truth, map_class, overlaps
from objcat.scene.pipeline import UNKNOWN
from objcat.segment.candidates import CandidateExtractor, OrientedBox, support_box

#: the simulator's chair classes, named ``chair`` at the meta-class level
CHAIR_META = {"dining_chair": "chair", "office_chair": "chair", "armchair": "chair"}


@dataclass(frozen=True, eq=False)
class Sample:
    """One object as a classifier sees it. kind: ``extracted`` (the candidate matching a
    ground-truth object), ``oracle`` (its ground-truth points), ``false`` (a candidate
    matching no object); truth: its ground-truth class (``unknown`` for false
    candidates); box: [length, width, height] on its support plane; upright: that box
    itself (its axes give the support frame the geometric features are measured in)."""

    frame: str
    object_id: int
    truth: str
    kind: str
    points: np.ndarray
    box: np.ndarray
    iou: float
    upright: OrientedBox | None = None


def support_under(points: np.ndarray, supports: Sequence[Plane]) -> Plane | None:
    """The support plane an object stands on: among the planes that (almost) all its
    points are above, the one its lowest points are nearest to."""
    best, best_gap = None, np.inf
    for plane in supports:
        heights = points @ plane.normal + plane.offset
        low = float(np.percentile(heights, 2))
        if np.mean(heights > -0.02) < 0.95 or low > 0.3:
            continue
        if abs(low) < best_gap:
            best, best_gap = plane, abs(low)
    return best


def frame_samples(cloud: Cloud, truth: GroundTruth, extractor: CandidateExtractor,
                  robot=None, name: str = "", min_iou: float = 0.5,
                  class_map: Mapping[str, str] | None = None) -> list[Sample]:
    """Extracted, oracle and false samples of one frame (see the module docstring)."""
    found = extractor.extract(cloud, robot, name or 0)
    flat = cloud.flat().astype(np.float64)
    ids = truth.object_ids
    iou, _ = overlaps(ids, [c.indices for c in found.candidates])
    samples = []
    matched = set()
    for oid, cls in sorted(truth.classes.items()):
        cls = map_class(cls, class_map)
        column = iou[:, oid] if len(iou) else np.zeros(0)
        if len(column) and column.max() >= min_iou:
            k = int(np.argmax(column))
            matched.add(k)
            cand = found.candidates[k]
            samples.append(Sample(name, oid, cls, "extracted", flat[cand.indices],
                                  cand.box.size.copy(), float(column[k]), cand.box))
        index = np.flatnonzero(ids == oid)
        pts = flat[index]
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) < 20:
            continue
        plane = support_under(pts, found.supports)
        if plane is None:
            continue
        box = support_box(pts, plane)
        samples.append(Sample(name, oid, cls, "oracle", pts, box.size, 1.0, box))
    for k, cand in enumerate(found.candidates):
        if k not in matched:
            samples.append(Sample(name, 0, UNKNOWN, "false", flat[cand.indices],
                                  cand.box.size.copy(), float(iou[k].max()) if len(iou) else 0,
                                  cand.box))
    return samples


def folder_samples(folder: str | Path, extractor: CandidateExtractor | None = None,
                   pattern: str = "*.pcd", limit: int | None = None,
                   progress: Callable[[Iterable], Iterable] | None = None) -> list[Sample]:
    """Samples of every labelled frame in ``folder`` (simulator output or mOSD files)."""
    from objcat.io import read_cloud
    from objcat.segment.support import frame_robot

    extractor = extractor or CandidateExtractor()
    files = sorted(Path(folder).glob(pattern))[:limit]
    samples: list[Sample] = []
    for path in (progress(files) if progress else files):
        cloud = read_cloud(path)
        truth = ground_truth(cloud, path)
        if truth is None:
            continue
        samples += frame_samples(cloud, truth, extractor, frame_robot(path, None), path.stem)
    return samples


def name_samples(samples: Sequence[Sample], classify: Callable[[Sample], tuple[str, float]]
                 ) -> list[tuple[str, float]]:
    """(label, score) per sample from ``classify``."""
    return [classify(s) for s in samples]


def confusion(truth: Sequence[str], labels: Sequence[str]) -> dict[str, dict[str, int]]:
    """truth class -> {predicted label: count}."""
    out: dict[str, dict[str, int]] = {}
    for t, p in zip(truth, labels, strict=True):
        row = out.setdefault(t, {})
        row[p] = row.get(p, 0) + 1
    return {t: dict(sorted(r.items(), key=lambda kv: -kv[1])) for t, r in sorted(out.items())}


def decomposition(samples: Sequence[Sample], labels: Sequence[str],
                  classes: Sequence[str] | None = None,
                  class_map: Mapping[str, str] | None = None) -> list[dict]:
    """Per ground-truth class (and ``all``): objects, extracted, extracted and named right,
    oracle named right. ``classes``: only these ground-truth classes (None: every class
    but ``unknown``); ``class_map`` renames labels and truths first (e.g. to meta-classes).
    """
    rows: dict[str, dict[str, int]] = {}
    for s, label in zip(samples, labels, strict=True):
        if s.kind == "false":
            continue
        truth = map_class(s.truth, class_map)
        if truth == UNKNOWN or (classes is not None and s.truth not in classes):
            continue
        r = rows.setdefault(truth, {"objects": 0, "extracted": 0, "named": 0,
                                    "oracle": 0, "oracle_named": 0})
        right = int(map_class(label, class_map) == truth)
        if s.kind == "oracle":
            r["objects"] += 1
            r["oracle"] += 1
            r["oracle_named"] += right
        else:
            r["extracted"] += 1
            r["named"] += right
    total = {k: sum(r[k] for r in rows.values()) for k in
             ("objects", "extracted", "named", "oracle", "oracle_named")}
    out = []
    for cls, r in sorted(rows.items()) + [("all", total)]:
        out.append({"class": cls, **r,
                    "extraction_recall": r["extracted"] / max(r["objects"], 1),
                    "named_of_extracted": r["named"] / max(r["extracted"], 1),
                    "named_of_objects": r["named"] / max(r["objects"], 1),
                    "oracle_accuracy": r["oracle_named"] / max(r["oracle"], 1)})
    return out


def stacker_data(samples: Sequence[Sample], classifier, classes: Sequence[str],
                 group: str = "") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(features, truth, group) per sample for the scene stacker: a ground-truth class the
    database does not have is ``unknown`` (the right answer for it), as is a candidate
    matching no object; groups are ``group/frame`` (a frame's samples stay in one fold).
    ``classifier``: a :class:`objcat.scene.classify.DatabaseClassifier`."""
    known = set(classes)
    x, y, g = [], [], []
    for s in samples:
        if s.upright is None:
            continue
        x.append(classifier.features(s.points, s.upright))
        y.append(s.truth if s.truth in known else UNKNOWN)
        g.append(f"{group}/{s.frame}")
    return np.array(x), np.array(y), np.array(g)


def fit_scene_stacker(database: str | Path, folders: Sequence[str | Path],
                      extractor: CandidateExtractor | None = None, folds: int = 5,
                      seed: int = 0,
                      progress: Callable[[Iterable], Iterable] | None = None):
    """Fit the scene stacker of ``database`` on the candidates of the labelled frames in
    ``folders`` (``objcat simulate`` output) and store it in the database's meta table;
    returns the :class:`objcat.shape.stacking.Stacker` (its ``report``: the out-of-fold
    reliability of its scores)."""
    from objcat.scene.classify import DatabaseClassifier
    from objcat.shape.database import ModelDatabase
    from objcat.shape.stacking import STACKER_KEY, fit_stacker

    classifier = DatabaseClassifier(database, stacked=False)
    parts = []
    for folder in folders:
        if not Path(folder).is_dir():
            raise InputError(folder, "no such scene folder")
        samples = folder_samples(folder, extractor, progress=progress)
        if not samples:
            raise InputError(folder, "has no labelled frames (objcat simulate output)")
        parts.append(stacker_data(samples, classifier, classifier.classes, str(folder)))
    x, y, g = (np.concatenate([p[i] for p in parts]) for i in range(3))
    stacker = fit_stacker(x, y, g, classifier.classes, len(classifier.knn.classes_), folds,
                          seed)
    with ModelDatabase.open(database) as db:
        db.set_meta(STACKER_KEY, stacker.dumps())
    return stacker
