"""The per-frame scene pipeline: support planes, object candidates, and their classes.

Candidates come from :class:`objcat.segment.candidates.CandidateExtractor`; each is
then shown to the classifiers the robot has (the model database's kNN with the size
prior, the relational rules learned over planes, or both). A classifier returns a score
per class it knows and an explanation; with several classifiers the per-class scores are
averaged with the given weights (a class one classifier does not know scores 0 there), so
a candidate's class is the one the classifiers agree on most. When the classifiers name
classes at different grains (a database's ``mug``, ``bowl``... and rules for
``cylindric``), a class map first renames the finer classes (scores of classes merged
into one add), so both vote on the same vocabulary.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from threadpoolctl import threadpool_limits

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.geometry.plane import Plane
from objcat.segment.candidates import Candidate, CandidateExtractor
from objcat.segment.support import RobotGeometry

UNKNOWN = "unknown"


@dataclass(frozen=True)
class ClassScores:
    """A classifier's verdict on one candidate: a score in [0, 1] per class it considered
    (higher is more likely) and plain data saying why (nearest views, the rule that
    fired...)."""

    scores: dict[str, float]
    explanation: dict = field(default_factory=dict)


@runtime_checkable
class CandidateClassifier(Protocol):
    """Anything that can name a candidate: ``name`` keys its explanation in the output."""

    name: str

    def classify(self, cloud: Cloud, candidate: Candidate) -> ClassScores: ...


@dataclass(frozen=True)
class Detection:
    """A classified candidate: ``label`` is the best class (``unknown`` without
    classifiers, when every score is 0 or the best is below the pipeline's
    ``min_score``), ``score`` the best class's combined score."""

    candidate: Candidate
    label: str
    score: float
    scores: dict[str, float]
    explanation: dict

    def to_dict(self) -> dict:
        return {"class": self.label, "score": float(self.score),
                "bbox": self.candidate.box.to_dict(),
                "indices": self.candidate.indices.tolist(),
                "support": self.candidate.support,
                "scores": {k: float(v) for k, v in self.scores.items()},
                "explanation": self.explanation}


@dataclass(frozen=True)
class SceneResult:
    """Everything the pipeline found in one frame."""

    supports: list[Plane]
    detections: list[Detection]
    rejected: list[tuple[Candidate, str]]
    timings_ms: dict[str, float]

    def to_dict(self, *, plane_indices: bool = True) -> dict:
        """The per-frame JSON: ``{"support_planes", "detections", "ms"}``; indices are flat
        row-major into the organized cloud."""
        planes = []
        for plane in self.supports:
            entry = plane.to_dict()
            entry["hull"] = plane.hull.tolist()
            if not plane_indices:
                entry.pop("indices")
            planes.append(entry)
        return {
            "support_planes": planes,
            "detections": [d.to_dict() for d in self.detections],
            "rejected": [{"reason": why, "support": c.support, "points": len(c.indices),
                          "bbox": c.box.to_dict()} for c, why in self.rejected],
            "ms": {k: round(float(v), 3) for k, v in self.timings_ms.items()},
        }


def combine(verdicts: Sequence[tuple[str, ClassScores]],
            weights: dict[str, float] | None = None,
            class_map: Mapping[str, str] | None = None) -> tuple[str, float, dict[str, float]]:
    """Weighted mean of the classifiers' per-class scores, after renaming classes by
    ``class_map`` (merged classes add); (best class, its score, all)."""
    total: dict[str, float] = {}
    weight_sum = 0.0
    for name, verdict in verdicts:
        w = 1.0 if weights is None else float(weights.get(name, 1.0))
        weight_sum += w
        for cls, score in verdict.scores.items():
            cls = class_map.get(cls, cls) if class_map else cls
            total[cls] = total.get(cls, 0.0) + w * float(score)
    if weight_sum <= 0 or not total:
        return UNKNOWN, 0.0, {}
    scores = {cls: s / weight_sum for cls, s in sorted(total.items())}
    best = max(scores, key=lambda c: (scores[c], c))
    if scores[best] <= 0:
        return UNKNOWN, 0.0, scores
    return best, scores[best], scores


class ScenePipeline:
    """Extract candidates from a frame and classify each.

    extractor:   the candidate extractor (default parameters when None).
    classifiers: zero or more :class:`CandidateClassifier`.
    weights:     per classifier name, its weight in the combined score (default 1 each).
    class_map:   class -> the class it counts as in the combined score (None: as named).
    min_score:   a candidate whose best combined score is below this is ``unknown``
                 (scores are calibrated probabilities, see objcat.shape.calibration).
    """

    def __init__(self, extractor: CandidateExtractor | None = None,
                 classifiers: Sequence[CandidateClassifier] = (),
                 weights: dict[str, float] | None = None,
                 class_map: Mapping[str, str] | None = None,
                 min_score: float = 0.0):
        self.extractor = extractor
        self.classifiers = classifiers
        self.weights = weights
        self.class_map = class_map
        self.min_score = min_score

    def run(self, cloud: Cloud, robot: RobotGeometry | None = None,
            scene: int | str = 0) -> SceneResult:
        if cloud.n_valid == 0:
            raise InputError("cloud", "has no valid points")
        start = time.perf_counter()
        extractor = self.extractor or CandidateExtractor()
        found = extractor.extract(cloud, robot, scene)
        timings = dict(found.timings_ms)
        clock = time.perf_counter()
        detections = []
        with threadpool_limits(1, user_api="blas"):  # small products, see extract()
            for cand in found.candidates:
                verdicts = [(c.name, c.classify(cloud, cand)) for c in self.classifiers]
                label, score, scores = combine(verdicts, self.weights, self.class_map)
                if score < self.min_score:
                    label = UNKNOWN
                detections.append(Detection(cand, label, score, scores,
                                            {name: v.explanation for name, v in verdicts}))
        timings["classify"] = (time.perf_counter() - clock) * 1000.0
        timings["total"] = (time.perf_counter() - start) * 1000.0
        order = sorted(range(len(detections)), key=lambda i: -detections[i].score)
        return SceneResult(found.supports, [detections[i] for i in order], found.rejected,
                           timings)


def candidate_points(cloud: Cloud, candidate: Candidate) -> np.ndarray:
    """The candidate's (N, 3) points in the sensor frame."""
    return cloud.flat()[candidate.indices].astype(np.float64)
