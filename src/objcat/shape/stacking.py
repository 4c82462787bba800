"""The scene stacker: one calibrated decision from the view descriptor's neighbours and the
candidate's geometry, fitted on simulated scene candidates.

Why: a candidate is not a model view. On simulated home scenes the kNN over placed model
views names 0.67 of the extracted objects right (seed 202), and its score, calibrated on
held-out model views, is too confident (ECE 0.18): mugs and cups are the same partial
cylinder to a scale-normalised descriptor, chair fragments look like nothing in the
database, clutter gets a class. A random forest over (a) the class votes of the 20 nearest
views (no size prior), (b) which classes the upright size prior allows, (c) the nearest
view's distance and (d) the geometric features of :mod:`objcat.shape.geometric` (size in
metres, taper, handle, open top) learns what the votes mean on real candidates, and a
class ``unknown`` for candidates that are no object of the database (fragments, walls,
clutter, classes it does not know).

It is fitted on the candidates of labelled simulated scenes (``objcat models calibrate DB
--scenes DIR ...``: the extracted candidate of every ground-truth object, its oracle
candidate, and every candidate matching no object as ``unknown``); the winning class's
forest probability is then mapped through an isotonic calibration fitted out of fold
(scenes in K groups, each group's probabilities from the forest fitted on the others), so
the score means the chance of being right on scene candidates, not on model views. The
forest is stored as plain arrays (JSON in the database's ``meta`` table) and evaluated by
a compiled walk of the trees (no scikit-learn at query time).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from objcat.errors import InputError
from objcat.shape.calibration import Calibration, isotonic, reliability
from objcat.shape.classes import fits_upright
from objcat.shape.geometric import FEATURES, geometric_features

STACKER_KEY = "stacker"
UNKNOWN = "unknown"
NEIGHBOURS = 20
"""Nearest views whose classes vote (no size prior: the forest sees the prior apart)."""
UPRIGHT_TOLERANCE = 0.2
"""Slack of the upright size prior whose verdict per class is a feature (the kNN's)."""


def feature_names(classes: Sequence[str]) -> list[str]:
    return ([f"vote_{c}" for c in classes] + [f"allowed_{c}" for c in classes]
            + ["nearest_distance"] + list(FEATURES))


def stack_features(knn, descriptor: np.ndarray, points: np.ndarray, box,
                   nearest: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The stacker's features of one candidate: ``knn`` a fitted
    :class:`objcat.shape.knn.ShapeClassifier` (its views, classes and size ranges);
    ``box`` the candidate's :class:`OrientedBox` on the support plane; ``nearest``: the
    descriptor's NEIGHBOURS nearest views (index, distance) when already found."""
    classes = knn.class_names_
    index, distance = nearest if nearest is not None else \
        knn.index_.kneighbors(descriptor, NEIGHBOURS)
    votes = np.zeros(len(classes))
    weights = 1.0 / (distance + 1e-6)
    np.add.at(votes, knn.class_codes_[index], weights)
    votes /= max(votes.sum(), 1e-12)
    ranges = knn.class_ranges_
    mask = np.array([float(c not in ranges or fits_upright(*ranges[c], box.size,
                                                            UPRIGHT_TOLERANCE))
                     for c in classes])
    nearest = float(distance[0]) if len(distance) else 1.0
    geometry = geometric_features(points, box.center, box.axes, box.size)
    return np.concatenate([votes, mask, [nearest], geometry])


@dataclass(frozen=True, eq=False)
class Forest:
    """A fitted random forest as flat arrays: every tree's nodes concatenated, children
    as global node numbers (-1 at leaves), per node the class probabilities."""

    classes: tuple[str, ...]
    roots: np.ndarray
    left: np.ndarray
    right: np.ndarray
    feature: np.ndarray
    threshold: np.ndarray
    value: np.ndarray
    depth: int

    @classmethod
    def from_sklearn(cls, forest) -> Forest:
        lefts, rights, feats, thresholds, values, roots = [], [], [], [], [], []
        offset, depth = 0, 0
        for est in forest.estimators_:
            t = est.tree_
            roots.append(offset)
            left = np.where(t.children_left >= 0, t.children_left + offset, -1)
            right = np.where(t.children_right >= 0, t.children_right + offset, -1)
            lefts.append(left)
            rights.append(right)
            feats.append(np.maximum(t.feature, 0))
            thresholds.append(t.threshold)
            v = t.value[:, 0, :]
            values.append(v / np.maximum(v.sum(axis=1, keepdims=True), 1e-12))
            offset += t.node_count
            depth = max(depth, int(t.max_depth))
        return cls(tuple(str(c) for c in forest.classes_), np.array(roots, np.int64),
                   np.concatenate(lefts).astype(np.int64),
                   np.concatenate(rights).astype(np.int64),
                   np.concatenate(feats).astype(np.int64),
                   np.concatenate(thresholds).astype(np.float64),
                   np.concatenate(values).astype(np.float64), depth)

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        """Mean leaf probabilities of all trees for one feature vector (n_classes,)."""
        return _walk(self.roots, self.left, self.right, self.feature, self.threshold,
                     self.value, np.ascontiguousarray(x, dtype=np.float64))

    def to_dict(self) -> dict:
        return {"classes": list(self.classes), "roots": self.roots.tolist(),
                "left": self.left.tolist(), "right": self.right.tolist(),
                "feature": self.feature.tolist(),
                "threshold": [float(v) for v in self.threshold],
                "value": np.round(self.value, 6).tolist(), "depth": self.depth}

    @classmethod
    def from_dict(cls, data: dict) -> Forest:
        return cls(tuple(data["classes"]), np.array(data["roots"], np.int64),
                   np.array(data["left"], np.int64), np.array(data["right"], np.int64),
                   np.array(data["feature"], np.int64), np.array(data["threshold"], float),
                   np.array(data["value"], float), int(data["depth"]))


@dataclass(frozen=True, eq=False)
class Stacker:
    """The fitted stacker: the forest, the calibration of its winning probability, the
    database classes its votes are over, and how many views the database had."""

    forest: Forest
    calibration: Calibration
    classes: tuple[str, ...]
    views: int
    report: dict

    def predict(self, features: np.ndarray) -> tuple[str, float, dict[str, float]]:
        """(winning class or ``unknown``, its calibrated probability, all classes'
        scores: the winner's calibrated, the others their share of the rest)."""
        proba = self.forest.predict_proba(np.asarray(features, float))
        order = np.argsort(-proba, kind="stable")
        top = int(order[0])
        label = self.forest.classes[top]
        p = float(self.calibration(float(proba[top])))
        rest = 1.0 - float(proba[top])
        scores = {}
        for k, c in enumerate(self.forest.classes):
            if c == UNKNOWN:
                continue
            scores[c] = p if k == top else (float(proba[k]) * (1.0 - p) / rest
                                            if rest > 1e-12 else 0.0)
        return label, p, scores

    def dumps(self) -> str:
        return json.dumps({"forest": self.forest.to_dict(),
                           "calibration": self.calibration.to_dict(),
                           "classes": list(self.classes), "views": self.views,
                           "report": self.report})

    @classmethod
    def loads(cls, text: str, source: str = "stacker") -> Stacker:
        try:
            data = json.loads(text)
            return cls(Forest.from_dict(data["forest"]),
                       Calibration.from_dict(data["calibration"], source),
                       tuple(data["classes"]), int(data["views"]), data.get("report", {}))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(source, f"bad scene stacker entry ({exc})") from None


def fit_forest(x: np.ndarray, y: np.ndarray, seed: int = 0, trees: int = 200):
    """200 trees, leaves of at least 2 candidates, classes weighted to balance (a scene
    holds many more false candidates and tables than mugs): chosen by leave-one-seed-out
    on simulated home seeds 101, 103, 105, 107 (extracted objects named right 0.84,
    against 0.80 unweighted and 0.81 for extra trees; docs/shape.md)."""
    from sklearn.ensemble import RandomForestClassifier

    return RandomForestClassifier(trees, min_samples_leaf=2, random_state=seed, n_jobs=1,
                                  class_weight="balanced_subsample").fit(x, y)


def fit_stacker(x: np.ndarray, y: np.ndarray, groups: np.ndarray, classes: Sequence[str],
                views: int, folds: int = 5, seed: int = 0) -> Stacker:
    """Fit the forest on all samples and the calibration of its winning probability out
    of fold (``groups``: one label per sample, e.g. its scene, kept in one fold)."""
    x, y, groups = np.asarray(x, float), np.asarray(y), np.asarray(groups)
    if len(set(y.tolist())) < 2:
        raise InputError("scenes", "need candidates of at least two classes to fit on")
    names = np.unique(groups)
    fold_of = {g: i % folds for i, g in
               enumerate(np.random.default_rng(seed).permutation(names))}
    fold = np.array([fold_of[g] for g in groups])
    top, right = np.zeros(len(y)), np.zeros(len(y), bool)
    for f in range(min(folds, len(names))):
        test = fold == f
        if not test.any() or len(set(y[~test].tolist())) < 2:
            continue
        forest = Forest.from_sklearn(fit_forest(x[~test], y[~test], seed))
        for i in np.flatnonzero(test):
            proba = forest.predict_proba(x[i])
            k = int(np.argmax(proba))
            top[i], right[i] = proba[k], forest.classes[k] == y[i]
    calibration = isotonic(top, right)
    report = {"samples": int(len(y)), "folds": folds,
              "raw": reliability(top, right),
              "calibrated": reliability(_cross_calibrated(top, right, fold), right)}
    forest = Forest.from_sklearn(fit_forest(x, y, seed))
    return Stacker(forest, calibration, tuple(classes), views, report)


def _cross_calibrated(top: np.ndarray, right: np.ndarray, fold: np.ndarray) -> np.ndarray:
    """Each fold's winning probabilities through the isotonic map fitted on the others
    (the out-of-fold check of the calibration itself)."""
    out = np.empty(len(top))
    for f in np.unique(fold):
        test = fold == f
        out[test] = isotonic(top[~test], right[~test])(top[test]) if (~test).any() \
            else top[test]
    return out


@njit(cache=True)
def _walk(roots, left, right, feature, threshold, value, x):
    """Every tree from its root to the leaf ``x`` falls in (scikit-learn's rule: left
    when the feature is <= the threshold); the mean of the leaves' class probabilities."""
    out = np.zeros(value.shape[1])
    for root in roots:
        node = root
        while left[node] >= 0:
            node = left[node] if x[feature[node]] <= threshold[node] else right[node]
        out += value[node]
    return out / len(roots)
