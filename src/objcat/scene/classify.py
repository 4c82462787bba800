"""Classifiers for scene candidates: the model database's kNN (shape descriptors learned
from rendered CAD / procedural models) with the bounding-box size prior, and the
relational rules the ILP learner learned over planes.

A candidate is described exactly as the database's views were (same descriptor, same
settings, read from the database's meta table), so a database built with SH or with ESF
works unchanged. The size prior gets the candidate's box on its support plane (footprint
length and width, height from the plane), which is closer to the object's real size than
the extents of the visible points: the plane hides nothing of an object's height, so a
class whose objects are all taller or all lower than the candidate is dropped too.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.geometry.plane import Plane
from objcat.ilp.engine import BUILTINS, TESTS, KnowledgeBase
from objcat.ilp.theory import Rule, Theory, read_theory
from objcat.prolog import Struct, format_term, indicator, make_list
from objcat.relational.dataset import EXAMPLES_FILE
from objcat.relational.describe import ARITY
from objcat.relational.describe import describe as describe_planes
from objcat.relational.examples import load_examples
from objcat.relational.params import DescriptionParams
from objcat.scene.pipeline import UNKNOWN, ClassScores, candidate_points
from objcat.segment import KINECT_PARAMS, SegmentationParams, segment_planes
from objcat.segment.candidates import Candidate, OrientedBox
from objcat.shape.database import ModelDatabase
from objcat.shape.descriptors import describe
from objcat.shape.knn import ShapeClassifier
from objcat.shape.stacking import NEIGHBOURS, stack_features

SCAN = "scan"
"""Plane ids of a new scan are ``plscan_<k>``: never an id of a training scene
(``pl<number>_<k>``), so a theory's ground facts (``staircase([pl05_3]).``, the single
positives no clause generalised) cannot name a plane of the scan."""


class DatabaseClassifier:
    """kNN over a model database. k: voting neighbours; size_prior / tolerance: the
    bounding-box prior (see :class:`objcat.shape.knn.ShapeClassifier`); upright: use the
    candidate's box on its support plane in its upright form (height range of each
    class, both ends; :func:`objcat.shape.classes.fits_upright`); neighbours: how
    many nearest model views the explanation lists; max_points: a candidate is described
    from at most this many of its points (evenly strided; the database's views hold a few
    thousand, and the voxelised descriptor hardly changes while its cost drops);
    upright_fallback: when the upright box fits no class, use the view-independent prior
    (True) or name nothing (False: the candidate is ``unknown``); stacked: name a
    candidate that has a box on a support plane with the database's scene stacker
    (:mod:`objcat.shape.stacking`, fitted by ``objcat models calibrate --scenes``) when
    it has a current one, instead of the kNN vote."""

    name = "shape"

    def __init__(self, database: str | Path, k: int = 5, size_prior: bool = True,
                 tolerance: float = 0.15, neighbours: int = 3, max_points: int = 6000,
                 seed: int = 0, upright: bool = True, upright_fallback: bool = False,
                 stacked: bool = True):
        path = Path(database)
        if not path.is_file():
            raise InputError(path, "no such model database")
        with ModelDatabase.open(path) as db:
            config = db.config.resolved()
            self.knn = ShapeClassifier.from_database(db, k=k, size_prior=size_prior,
                                                     tolerance=tolerance,
                                                     upright_fallback=upright_fallback)
            stacker = db.stacker() if stacked else None
        if stacker is not None and (stacker.views != len(self.knn.classes_)
                                    or list(stacker.classes) != self.knn.class_names_):
            stacker = None  # fitted before models were added: stale
        self.stacker = stacker
        self.database = path
        self.descriptor = config.descriptor
        self.settings = config.settings
        self.neighbours = neighbours
        self.max_points = max_points
        self.seed = seed
        self.upright = upright

    @property
    def classes(self) -> list[str]:
        return list(self.knn.class_names_)

    def describe(self, points: np.ndarray) -> np.ndarray:
        """The database's descriptor of an (N, 3) point set (at most max_points of it)."""
        points = points[:: max(1, len(points) // self.max_points)]
        return describe(points, self.descriptor, self.settings, seed=self.seed)

    def features(self, points: np.ndarray, box: OrientedBox) -> np.ndarray:
        """The scene stacker's features of one candidate (its points, its box on the
        support plane)."""
        return stack_features(self.knn, self.describe(points), points, box)

    def classify_points(self, points: np.ndarray, extents: np.ndarray | None,
                        upright: np.ndarray | None = None,
                        box: OrientedBox | None = None) -> ClassScores:
        """Scores for an (N, 3) point set of one object (sensor frame); ``upright``: its
        [length, width, height] box on a support plane, when it stands on one; ``box``:
        that box itself (with a stacker, the stacker names the object)."""
        if self.stacker is not None and box is not None:
            return self._stacked(points, box)
        descriptor = self.describe(points)
        result = self.knn.classify(descriptor, extents,
                                   upright=upright if self.upright else None)
        explanation = result.to_dict()
        explanation["neighbours"] = explanation["neighbours"][: self.neighbours]
        explanation["size_prior_dropped"] = result.dropped
        explanation.pop("ranking")
        return ClassScores({str(c): float(v) for c, v in result.ranking}, explanation)

    def _stacked(self, points: np.ndarray, box: OrientedBox) -> ClassScores:
        """The stacker's verdict: the winner's calibrated probability (every class 0 when
        the winner is ``unknown``), the nearest views and the unknown probability."""
        descriptor = self.describe(points)
        index, distance = self.knn.index_.kneighbors(descriptor, NEIGHBOURS)
        label, p, scores = self.stacker.predict(
            stack_features(self.knn, descriptor, points, box, (index, distance)))
        if label == UNKNOWN:
            scores = dict.fromkeys(scores, 0.0)
        index, distance = index[: self.neighbours], distance[: self.neighbours]
        explanation = {"stacked": True, "winner": label, "probability": round(p, 6),
                       "neighbours": [{"model": str(self.knn.models_[i]),
                                       "class": str(self.knn.classes_[i]),
                                       "view": int(self.knn.views_[i]),
                                       "distance": round(float(d), 6)}
                                      for i, d in zip(index, distance, strict=True)]}
        return ClassScores(scores, explanation)

    def classify(self, cloud: Cloud, candidate: Candidate) -> ClassScores:
        box = candidate.box.size
        return self.classify_points(candidate_points(cloud, candidate), box, box,
                                    candidate.box)


class RulesClassifier:
    """The relational rules learned by the ILP learner (``objcat learn``), over the planes
    of each candidate.

    A candidate is described exactly as the learner's examples were (``objcat dataset
    build``): the whole frame is segmented into planes with the dataset's segmentation
    parameters, every plane is described with its description parameters, and a
    candidate's plane set is the planes more than half of whose points lie in it (the
    dataset gives a plane to the object holding most of its points). A class's rules
    cover the set or not; a covering rule scores the Laplace estimate of its training
    counts, ``(pos + 1) / (pos + neg + 2)`` (0.5 for a hand-written rule without counts),
    and a class scores its best covering rule (0 when none covers). The explanation gives
    the candidate's plane ids, per class the number of its best covering rule
    (``fired``), and the best of those over all classes (``rule``: class, number in the
    class's theory, clause, training counts).

    rules: one or more rules files (``objcat learn --out``); each theory's head names a
        class, ``cls(+planeset)``. segmentation / description: the parameters the
        rules' dataset was built with (default: ``dataset build``'s own defaults);
        :meth:`from_dataset` reads them from the dataset folder.
    """

    name = "rules"

    def __init__(self, rules: str | Path | Sequence[str | Path],
                 segmentation: SegmentationParams = KINECT_PARAMS,
                 description: DescriptionParams | None = None):
        paths = [Path(rules)] if isinstance(rules, str | Path) else [Path(p) for p in rules]
        if not paths:
            raise InputError("rules", "no rules file given")
        self.theories: dict[str, Theory] = {}
        self.helpers: list[Theory] = []    # invented predicates a class's rules call
        sources = {}
        read = [(path, theory) for path in paths for theory in read_theory(path)]
        called = {indicator(lit) for _, t in read for r in t.rules for lit in r.body
                  if isinstance(lit, Struct | str) and not isinstance(lit, int | float)}
        for path, theory in read:
            if theory.target[1] != 1 and theory.target in called:
                self.helpers.append(theory)
                continue
            if theory.target[0] in self.theories:
                raise InputError(path, f"a second theory for class {theory.target[0]!r}")
            self.theories[theory.target[0]] = theory
            sources[theory.target[0]] = path
        heads = {t.target for t in self.theories.values()} | {t.target for t in self.helpers}
        for cls, theory in self.theories.items():
            check_theory(theory, sources[cls], heads)
        self.rules = paths
        self.segmentation = segmentation
        self.description = description or DescriptionParams()
        self._frame: tuple[Cloud, KnowledgeBase, list[Plane]] | None = None

    @classmethod
    def from_dataset(cls, rules, dataset: str | Path) -> RulesClassifier:
        """Rules learned from an ``objcat dataset build`` folder, described with its
        parameters (from its examples.json)."""
        path = Path(dataset)
        examples = load_examples(path / EXAMPLES_FILE if path.is_dir() else path)
        try:
            segmentation = SegmentationParams(**examples.segmentation)
        except TypeError as exc:
            raise InputError(path, f"bad segmentation parameters ({exc})") from None
        return cls(rules, segmentation,
                   DescriptionParams.from_dict(examples.description, str(path)))

    @property
    def classes(self) -> list[str]:
        return list(self.theories)

    def frame(self, cloud: Cloud) -> tuple[KnowledgeBase, list[Plane]]:
        """The frame's planes and their facts as a knowledge base (computed once per
        frame: the pipeline asks for every candidate of the same cloud in turn)."""
        if self._frame is None or self._frame[0] is not cloud:
            planes = segment_planes(cloud, self.segmentation, scene=SCAN).planes
            kb = KnowledgeBase()
            for key in ARITY.items():
                kb.declare(key)  # a predicate without facts in this frame fails, no error
            for fact in describe_planes(planes, self.description, cloud.pose):
                kb.add_fact(Struct(fact.pred, fact.args) if fact.args else fact.pred)
            for theory in [*self.theories.values(), *self.helpers]:  # rules may use others'
                theory.add_to(kb)
            self._frame = (cloud, kb, planes)
        return self._frame[1], self._frame[2]

    def classify(self, cloud: Cloud, candidate: Candidate) -> ClassScores:
        kb, planes = self.frame(cloud)
        members = candidate_planes(planes, candidate.indices)
        ids = [planes[k].id for k in members]
        scores = dict.fromkeys(self.theories, 0.0)
        fired = {}
        if ids:
            for cls, theory in self.theories.items():
                rows = kb.intern_examples([Struct(cls, (make_list(ids),))])
                for k, rule in enumerate(theory.rules, 1):
                    if indicator(rule.head) != theory.target:
                        continue
                    quality = rule_quality(rule)
                    if quality > scores[cls] and kb.covers(rule.head, rule.body, rows)[0]:
                        scores[cls] = quality
                        fired[cls] = k
        best = max(fired, key=lambda c: (scores[c], c)) if fired else None
        rule = self.theories[best].rules[fired[best] - 1] if best else None
        explanation = {"planes": ids, "fired": fired,
                       "rule": {"class": best, "rule": fired[best], "clause": rule.clause,
                                "pos": rule.pos, "neg": rule.neg} if rule else None}
        return ClassScores(scores, explanation)


def rule_quality(rule: Rule) -> float:
    """Laplace estimate of a rule's precision on its training data (0.5 without counts)."""
    if rule.pos is None or rule.neg is None:
        return 0.5
    return (rule.pos + 1) / (rule.pos + rule.neg + 2)


def candidate_planes(planes: Sequence[Plane], indices: np.ndarray) -> list[int]:
    """Numbers of the planes more than half of whose points are among ``indices``."""
    if not len(planes):
        return []
    inside = np.zeros(max(int(p.indices.max(initial=0)) for p in planes) + 1, dtype=bool)
    indices = indices[indices < len(inside)]
    inside[indices] = True
    return [p.index for p in planes if len(p.indices) and 2 * inside[p.indices].sum()
            > len(p.indices)]


def check_theory(theory: Theory, path: Path, heads: set[tuple[str, int]]) -> None:
    """A theory usable on candidates: a one-argument head (the plane set) and bodies over
    the relational description's predicates, the plane-set built-ins, tests and the
    other classes' heads (concept reuse)."""
    name, arity = theory.target
    if arity != 1:
        raise InputError(path, f"rules for {name}/{arity}: a class's rules take one "
                         "argument, its plane set (cls(+planeset))")
    known = set(ARITY.items()) | BUILTINS | TESTS | heads
    for rule in theory.rules:
        for literal in rule.body:
            negated = isinstance(literal, Struct) and literal.functor in ("\\+", "not") \
                and len(literal.args) == 1
            goal = literal.args[0] if negated else literal
            if not isinstance(goal, Struct | str) or indicator(goal) not in known:
                raise InputError(path, f"rule {rule.clause} uses {format_term(goal)}, which "
                                 "is not a predicate of the relational description")
