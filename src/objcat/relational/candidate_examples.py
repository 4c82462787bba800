"""Training examples made of the detector's own candidates: learn the way ``objcat detect``
tests.

The ground-truth examples of ``objcat dataset build`` are each object's planes; at
detection time the same rules are applied to the plane-set candidates of
:mod:`objcat.relational.plane_sets` (connected groups, neighbourhoods, single planes, runs),
most of which are not objects: a wall with the box against it, one riser of a
staircase, a ramp's side face. A theory learned only from objects never saw those, so
nothing taught it to reject them. Here every candidate of a training scan is an
example, labelled as the evaluation scores a detection (:mod:`objcat.scene.detect_eval`):

- a candidate whose best-overlapping object (IoU over points) reaches ``min_iou`` (0.5)
  is a positive of that object's class (after the build's renames);
- one that matches no object, or an object of a class the build skips (clutter,
  unknown), is an example of :data:`NEGATIVE`: a negative of every class, as a
  detection of it would be a false positive of whatever class it was given;
- one that matches a support surface (the floor, the simulator's room walls) gives no
  example: the evaluation ignores such detections.

The candidates are formed exactly as the detector forms them (same planes, same up
direction from the frame's pose, the description's adjacency gap), and described by the
same facts (the dataset's fact base covers every plane of the scan).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from objcat.geometry.plane import Plane
from objcat.relational.examples import Example
from objcat.relational.plane_sets import (
    PlaneSet,
    PlaneSetParams,
    plane_set_candidates,
    up_in_sensor,
)
from objcat.relational.truth import GroundTruth

NEGATIVE = "none"
"""The class of a candidate that is no object of a learned class: a negative of every
class (the confusion matrix's ``none`` row)."""
SOURCE = "candidate"


def best_matches(planes: Sequence[Plane], candidates: Sequence[PlaneSet],
                 object_ids: np.ndarray) -> list[tuple[int, float]]:
    """Per candidate, (id of the object it overlaps best, that IoU over points); object 0
    (no object) never counts, (0, 0.0) for a candidate overlapping nothing."""
    sizes = np.bincount(object_ids)
    out = []
    for cand in candidates:
        idx = np.concatenate([planes[k].indices for k in cand.members])
        inter = np.bincount(object_ids[idx], minlength=len(sizes))
        iou = inter / np.maximum(len(idx) + sizes - inter, 1)
        iou[0] = 0.0
        oid = int(np.argmax(iou))
        out.append((oid, float(iou[oid])) if iou[oid] > 0 else (0, 0.0))
    return out


def label_candidates(planes: Sequence[Plane], candidates: Sequence[PlaneSet],
                     truth: GroundTruth, rename: dict[str, str] | None = None,
                     skip_classes: Sequence[str] = (), min_iou: float = 0.5
                     ) -> list[str | None]:
    """Per candidate its training class: the matched object's class, :data:`NEGATIVE`,
    or None (matches a support surface: no example)."""
    rename = rename or {}
    labels: list[str | None] = []
    for oid, iou in best_matches(planes, candidates, truth.object_ids):
        if iou < min_iou:
            labels.append(NEGATIVE)
        elif oid in truth.support:
            labels.append(None)
        else:
            cls = truth.classes.get(oid, "unknown")
            cls = rename.get(cls, cls)
            labels.append(NEGATIVE if cls in skip_classes else cls)
    return labels


def candidate_examples(key: str, planes: Sequence[Plane], truth: GroundTruth,
                       pose: np.ndarray | None, gap: float,
                       rename: dict[str, str] | None = None,
                       skip_classes: Sequence[str] = (), min_iou: float = 0.5
                       ) -> list[Example]:
    """The examples of one scan's candidates (``pose``: sensor-to-world, as the detector
    gets it; ``gap``: the description's adjacency gap)."""
    candidates, _ = plane_set_candidates(planes, up_in_sensor(pose), PlaneSetParams(gap=gap))
    labels = label_candidates(planes, candidates, truth, rename, skip_classes, min_iou)
    return [Example(cls, key, tuple(sorted(planes[k].index for k in cand.members)), SOURCE)
            for cand, cls in zip(candidates, labels, strict=True) if cls is not None]
