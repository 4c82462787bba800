"""Oracles that replace one part of plane-set detection by ground truth, to decompose
its loss (``objcat detect --oracle``).

- ``candidates``: the candidates are the ground-truth plane sets, exactly the dataset
  builder's examples (each object's planes: a plane goes to the object holding most of
  its points), for every object of the frame but the support surfaces; the learned
  rules name them. What is lost here is lost by the rules.
- ``rules``: the plane-set candidates are named by a perfect judge: a candidate that
  overlaps an object at IoU >= 0.5 gets the object's class with the IoU as its score
  (so the best-fitting candidate wins the overlap resolution), any other candidate no
  class. What is lost here is lost by the candidates (and the segmentation under them).
- ``both``: the ground-truth plane sets named by the perfect judge. What is lost here is
  lost by the segmentation alone (objects without planes, or whose planes cover less
  than half of their points).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from objcat.geometry.plane import Plane
from objcat.relational.candidate_examples import best_matches
from objcat.relational.dataset import plane_owners
from objcat.relational.plane_sets import PlaneSet
from objcat.relational.truth import GroundTruth
from objcat.scene.rule_scores import Verdict

ORACLES = ("candidates", "rules", "both")


def truth_candidates(planes: Sequence[Plane], truth: GroundTruth) -> list[PlaneSet]:
    """One candidate per non-support object: its planes, as the dataset builder gives."""
    members: dict[int, list[int]] = {}
    position = {p.index: k for k, p in enumerate(planes)}
    for index, obj in plane_owners(planes, truth.object_ids).items():
        if obj not in truth.support:
            members.setdefault(obj, []).append(position[index])
    return [PlaneSet(tuple(sorted(m)), "truth") for _, m in sorted(members.items())]


def perfect_scorer(planes: Sequence[Plane], truth: GroundTruth, classes: Sequence[str],
                   class_map: Mapping[str, str] | None = None, min_iou: float = 0.5):
    """A scorer (for :meth:`PlaneSetDetector.detect_planes`) that names each candidate
    by the object it overlaps best, when that overlap is at least ``min_iou`` and the
    object's class is one of ``classes`` (after ``class_map``; the scorer answers with
    the first of ``classes`` that maps to it)."""
    class_map = class_map or {}
    answer = {}
    for cls in classes:
        answer.setdefault(class_map.get(cls, cls), cls)

    def score(candidates: Sequence[PlaneSet]) -> list[Verdict]:
        out = []
        for oid, iou in best_matches(planes, candidates, truth.object_ids):
            cls = class_map.get(truth.classes.get(oid, ""), truth.classes.get(oid, ""))
            if iou >= min_iou and oid not in truth.support and cls in answer:
                name = answer[cls]
                out.append(Verdict(name, iou, {name: iou}, {}))
            else:
                out.append(Verdict(None, 0.0, {}, {}))
        return out

    return score
