"""Recognising objects in a new scan with learned rules: plane-set candidates, scored.

The frame is segmented into planes with the rules' dataset parameters and every plane is
described exactly as the learner's examples were (:mod:`objcat.relational.describe`,
the dataset's bins); the plane adjacency graph without the floor gives the candidates
(:mod:`objcat.relational.plane_sets`), every class's theory scores every candidate
(:mod:`objcat.scene.rule_scores`), and the best disjoint candidates become detections,
each with the rule that named it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.geometry.plane import Plane
from objcat.relational.describe import describe
from objcat.relational.frame import up_from_pose
from objcat.relational.plane_sets import (
    PlaneSet,
    PlaneSetParams,
    plane_set_candidates,
    up_in_sensor,
)
from objcat.scene.classify import SCAN, RulesClassifier
from objcat.scene.rule_scores import (
    Verdict,
    knowledge_base,
    resolve_overlaps,
    score_candidates,
)
from objcat.segment import segment_planes
from objcat.segment.candidates import OrientedBox, support_box


@dataclass(frozen=True)
class PlaneDetection:
    """A named plane set. members: positions in the frame's plane list; rule: the rule
    that fired (class, number in its theory, clause, training counts)."""

    cls: str
    score: float
    members: tuple[int, ...]
    plane_ids: tuple[str, ...]
    indices: np.ndarray
    box: OrientedBox
    rule: dict
    kind: str
    scores: dict[str, float]

    def to_dict(self) -> dict:
        return {"class": self.cls, "score": self.score, "bbox": self.box.to_dict(),
                "indices": self.indices.tolist(), "planes": list(self.plane_ids),
                "rule": self.rule, "candidate": self.kind, "scores": self.scores}


@dataclass(frozen=True)
class PlaneDetections:
    """One frame: its planes, the floor's planes (positions), the candidates and the
    detections (highest score first), with timings in ms."""

    planes: list[Plane]
    floor: list[int]
    candidates: list[PlaneSet]
    detections: list[PlaneDetection]
    timings_ms: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"planes": len(self.planes), "floor": [self.planes[k].id for k in self.floor],
                "candidates": len(self.candidates),
                "detections": [d.to_dict() for d in self.detections],
                "ms": {k: round(float(v), 3) for k, v in self.timings_ms.items()}}


def hull_points(planes: Sequence[Plane]) -> np.ndarray:
    """The planes' convex-hull vertices in the sensor frame: the extremes of their
    points, a few dozen instead of thousands."""
    parts = [p.centroid + p.hull @ p.basis if len(p.hull) else p.centroid[None]
             for p in planes]
    return np.concatenate(parts).astype(np.float64)


def description_pose(cloud: Cloud, pose: np.ndarray | None) -> np.ndarray | None:
    """The pose a frame's planes are described with: the cloud's own (PCD viewpoint),
    as ``objcat dataset build`` describes training scans, else the pose given. Without
    it the gravity frame falls back to the floor plane, or to the sensor frame when no
    floor is in view: facts the rules never saw in training."""
    if up_from_pose(cloud.pose) is not None:
        return cloud.pose
    return pose


def plane_box(points: np.ndarray, floor: Plane | None) -> OrientedBox:
    """The detection's box from its points (or their hulls' vertices): standing on the
    floor when there is one, else axis-aligned in the sensor frame."""
    if floor is not None:
        return support_box(points, floor)
    lo, hi = points.min(axis=0), points.max(axis=0)
    return OrientedBox((lo + hi) / 2, np.eye(3), hi - lo)


class PlaneSetDetector:
    """Detect objects as plane sets named by learned theories.

    rules: a :class:`RulesClassifier` (its theories and the segmentation and description
        parameters of the dataset they were learned from). params: how candidates are
        formed. min_score: a candidate whose best rule scores at most this is not
        reported (Laplace scores lie in (0, 1); 0.5 means the rule was no better than a
        coin on its training data; 0.7 was chosen on simulator seed 12, docs/scene.md).
    """

    def __init__(self, rules: RulesClassifier, params: PlaneSetParams | None = None,
                 min_score: float = 0.7):
        self.rules = rules
        self.params = params or PlaneSetParams(gap=rules.description.adjacency_gap)
        self.min_score = min_score

    @property
    def classes(self) -> list[str]:
        return self.rules.classes

    def segment(self, cloud: Cloud) -> list[Plane]:
        """The frame's planes, segmented as the rules' dataset was."""
        if cloud.n_valid == 0:
            raise InputError("cloud", "has no valid points")
        return segment_planes(cloud, self.rules.segmentation, scene=SCAN).planes

    def detect(self, cloud: Cloud, pose: np.ndarray | None = None) -> PlaneDetections:
        """Segment ``cloud`` (sensor frame; ``pose``: sensor-to-world, z up, if known)
        and detect. A cloud without valid points is an input error; one without planes
        gives no detections."""
        start = time.perf_counter()
        planes = self.segment(cloud)
        segmented = time.perf_counter()
        result = self.detect_planes(cloud.flat(), planes, up_in_sensor(pose),
                                    pose=description_pose(cloud, pose))
        result.timings_ms["segment"] = 1000 * (segmented - start)
        result.timings_ms["total"] = 1000 * (time.perf_counter() - start)
        return result

    def detect_planes(self, points: np.ndarray, planes: Sequence[Plane], up: np.ndarray,
                      candidates: Sequence[PlaneSet] | None = None,
                      scorer: Callable[[Sequence[PlaneSet]], list[Verdict]] | None = None,
                      pose: np.ndarray | None = None) -> PlaneDetections:
        """Detections among already segmented ``planes`` of the (N, 3) ``points``.
        ``candidates`` / ``scorer`` replace the plane-set candidates or the rules (the
        oracles that decompose the loss, :mod:`objcat.scene.oracle`); ``pose``: the
        sensor-to-world pose the description's gravity frame takes up from, as the
        dataset builder gives it (:func:`description_pose`)."""
        t0 = time.perf_counter()
        planes = list(planes)
        found, floor = plane_set_candidates(planes, up, self.params)
        candidates = found if candidates is None else list(candidates)
        t1 = time.perf_counter()
        facts = describe(planes, self.rules.description, pose)
        kb = knowledge_base(facts, self.rules.theories)
        t2 = time.perf_counter()
        ids = [[planes[k].id for k in c.members] for c in candidates]
        verdicts = (score_candidates(kb, self.rules.theories, ids) if scorer is None
                    else scorer(candidates))
        kept = resolve_overlaps([c.members for c in candidates],
                                [v.score for v in verdicts], self.min_score)
        t3 = time.perf_counter()
        floor_plane = planes[floor[0]] if floor else None
        detections = []
        for i in kept:
            cand, verdict = candidates[i], verdicts[i]
            indices = np.sort(np.concatenate([planes[k].indices for k in cand.members]))
            number = verdict.rules.get(verdict.cls, 0)
            theory = self.rules.theories.get(verdict.cls)
            rule = theory.rules[number - 1] if theory is not None and number else None
            detections.append(PlaneDetection(
                verdict.cls, verdict.score, cand.members, tuple(ids[i]), indices,
                plane_box(hull_points([planes[k] for k in cand.members]), floor_plane),
                {"class": verdict.cls, "rule": number, "clause": rule.clause if rule else
                 "(oracle)", "pos": rule.pos if rule else None,
                 "neg": rule.neg if rule else None},
                cand.kind, {c: s for c, s in verdict.scores.items() if s > 0}))
        timings = {"candidates": 1000 * (t1 - t0), "describe": 1000 * (t2 - t1),
                   "score": 1000 * (t3 - t2), "after_segmentation": 1000 * (t3 - t0)}
        return PlaneDetections(planes, floor, candidates, detections, timings)
