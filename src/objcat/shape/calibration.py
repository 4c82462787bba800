"""Calibrated class scores: what a kNN vote share means as a probability.

The k nearest views' distance-weighted vote share of the winning class is a ranking, not
a probability: after the size prior most votes fall on one class and the share is 1.000
whether the class is right or not. A calibration maps the raw share to the fraction of
answers with that share that were right, measured on views the classifier has not seen:
every model of the database is left out in turn and its views are classified against
the others' (leave-one-model-out, the same size prior with the model's upright box), so
the map is fitted without any scene data. The map is isotonic (pool adjacent violators:
monotone, no shape assumed), stored in the database's ``meta`` table, and applied by
:class:`objcat.shape.knn.ShapeClassifier`: the winning class's score becomes the
calibrated probability and the other classes share the rest in proportion to their votes.

The expected calibration error (ECE) is the view-weighted mean gap between confidence and
accuracy over 10 equal-width bins; the reliability diagram plots accuracy against
confidence per bin.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objcat.errors import InputError

META_KEY = "calibration"


@dataclass(frozen=True)
class Calibration:
    """A monotone map raw score -> probability: piecewise linear through (x, y)."""

    x: tuple[float, ...]
    y: tuple[float, ...]
    samples: int = 0
    views: int = 0
    """how many views the database had when fitted (a grown database needs a refit)."""
    max_distance: float = float("inf")
    """a query farther than this from its nearest view is like no view the calibration
    saw (the 99th percentile of the held-out views' nearest distances): its score is 0,
    so that clutter and fragments come out ``unknown`` instead of a confident class."""

    def __call__(self, raw: float | np.ndarray) -> float | np.ndarray:
        out = np.interp(raw, self.x, self.y)
        return float(out) if np.ndim(out) == 0 else out

    def to_dict(self) -> dict:
        out = {"method": "isotonic", "x": [float(v) for v in self.x],
               "y": [float(v) for v in self.y], "samples": self.samples,
               "views": self.views}
        if np.isfinite(self.max_distance):
            out["max_distance"] = float(self.max_distance)
        return out

    @classmethod
    def from_dict(cls, data: dict, source: str = "calibration") -> Calibration:
        try:
            x, y = tuple(float(v) for v in data["x"]), tuple(float(v) for v in data["y"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(source, f"bad calibration ({exc})") from None
        if len(x) != len(y) or not x or any(b < a for a, b in zip(x, x[1:], strict=False)):
            raise InputError(source, "bad calibration: x must be non-empty and ascending, "
                             "with one y per x")
        return cls(x, y, int(data.get("samples", 0)), int(data.get("views", 0)),
                   float(data.get("max_distance", float("inf"))))


def isotonic(raw: np.ndarray, correct: np.ndarray, min_count: int = 20) -> Calibration:
    """Fit the isotonic map by pool adjacent violators on (raw score, right or wrong);
    blocks of fewer than ``min_count`` answers are pooled with a neighbour so that no step
    rests on a handful of views."""
    xs = np.asarray(raw, float)
    ys = np.asarray(correct, float)
    if not len(xs):
        raise InputError("calibration", "no scored views to fit on")
    # one starting block per distinct raw value: [sum of y, count, sum of x]
    values, inverse = np.unique(xs, return_inverse=True)
    sums = np.bincount(inverse, weights=ys)
    counts = np.bincount(inverse).astype(float)
    blocks: list[list[float]] = []
    for v, y, n in zip(values, sums, counts, strict=True):
        blocks.append([y, n, v * n])
        while len(blocks) > 1 and (blocks[-2][0] / blocks[-2][1] >= blocks[-1][0] / blocks[-1][1]
                                   or blocks[-2][1] < min_count):
            y2, n2, x2 = blocks.pop()
            blocks[-1][0] += y2
            blocks[-1][1] += n2
            blocks[-1][2] += x2
    while len(blocks) > 1 and blocks[-1][1] < min_count:
        y2, n2, x2 = blocks.pop()
        blocks[-1] = [blocks[-1][0] + y2, blocks[-1][1] + n2, blocks[-1][2] + x2]
    px = [b[2] / b[1] for b in blocks]
    py = [b[0] / b[1] for b in blocks]
    if len(px) == 1:
        px, py = [0.0, 1.0], [py[0], py[0]]
    return Calibration(tuple(px), tuple(py), int(len(xs)))


def reliability(confidence: Sequence[float], correct: Sequence[bool], bins: int = 10
                ) -> dict:
    """Per equal-width confidence bin: count, mean confidence, accuracy; and the ECE."""
    conf = np.asarray(confidence, float)
    right = np.asarray(correct, float)
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.digitize(conf, edges[1:-1]), 0, bins - 1)
    rows, ece = [], 0.0
    for b in range(bins):
        sel = which == b
        n = int(sel.sum())
        if n == 0:
            continue
        c, a = float(conf[sel].mean()), float(right[sel].mean())
        ece += n / max(len(conf), 1) * abs(c - a)
        rows.append({"low": float(edges[b]), "high": float(edges[b + 1]), "count": n,
                     "confidence": c, "accuracy": a})
    return {"bins": rows, "ece": float(ece), "samples": int(len(conf)),
            "accuracy": float(right.mean()) if len(right) else 0.0}


def plot_reliability(curves: dict[str, dict], path: str | Path, title: str = "") -> None:
    """Reliability diagram (accuracy against confidence per bin, one line per curve,
    with the ECE in the legend) as a PNG, written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    from objcat.io.pictures import save_figure

    fig, ax = plt.subplots(figsize=(4.5, 4.2), dpi=100)
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, ls="--", label="perfect")
    for name, rel in curves.items():
        conf = [b["confidence"] for b in rel["bins"]]
        acc = [b["accuracy"] for b in rel["bins"]]
        ax.plot(conf, acc, marker="o", label=f"{name} (ECE {rel['ece']:.3f}, "
                f"n={rel['samples']})")
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("confidence (score of the named class)")
    ax.set_ylabel("accuracy")
    ax.set_title(title or "reliability", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)


def dumps(calibration: Calibration) -> str:
    return json.dumps(calibration.to_dict(), sort_keys=True)


def held_out_scores(classifier, model_boxes: dict[str, np.ndarray], stride: int = 1,
                    first_view: int = 0
                    ) -> tuple[np.ndarray, ...]:
    """Leave-one-model-out answers on the database's own views: for every ``stride``-th
    view, the raw vote share of the winning class, whether it is the view's class, and
    the winning class. The size prior gets the view's principal extents and the model's
    upright box ([length, width, height], ``model_boxes``), as a candidate standing on a
    support plane would give it. Only views numbered ``first_view`` or higher are asked
    (a database rendered at robot ranges asks its range views: they look like real
    candidates). Returns (view rows, raw shares, right, named, nearest distance).
    ``classifier``: a fitted, uncalibrated :class:`objcat.shape.knn.ShapeClassifier`."""
    descriptors = classifier.index_.descriptors_
    rows, raw, right, named, nearest = [], [], [], [], []
    asked = np.flatnonzero(classifier.views_ >= first_view)[::stride]
    for i in asked:
        model = str(classifier.models_[i])
        box = model_boxes.get(model)
        result = classifier.classify(descriptors[i], classifier.extents_[i]
                                     if classifier.extents_ is not None else None,
                                     exclude_model=model, upright=box, calibrated=False)
        if not result.ranking:
            continue
        label, share = result.ranking[0]
        rows.append(i)
        nearest.append(result.neighbours[0].distance)
        raw.append(share)
        right.append(label == classifier.classes_[i])
        named.append(label)
    return (np.asarray(rows), np.asarray(raw), np.asarray(right, bool), np.asarray(named),
            np.asarray(nearest))


def fit_database(path: str | Path, k: int = 5, stride: int = 1) -> tuple[Calibration, dict]:
    """Fit the calibration of the database at ``path`` on its held-out views and store it
    in its meta table; returns it and the reliability before and after (in-sample: the
    same held-out views) as plain data."""
    from objcat.shape.database import ModelDatabase
    from objcat.shape.knn import ShapeClassifier

    with ModelDatabase.open(path) as db:
        single = [c["class"] for c in db.summary() if c["models"] < 2]
        if single:
            raise InputError(path, "cannot calibrate: leave-one-model-out needs at least 2 "
                             f"models per class, and {', '.join(single)} "
                             f"{'has' if len(single) == 1 else 'have'} one")
        classifier = ShapeClassifier.from_database(db, k=k, calibrate=False)
        views = db.config.views
        first = views.azimuths * len(views.elevations) if views.ranges else 0
        rows, raw, right, _, nearest = held_out_scores(classifier, db.model_boxes(), stride,
                                                       first)
        fitted = isotonic(raw, right)
        calibration = Calibration(fitted.x, fitted.y, fitted.samples,
                                  len(classifier.classes_),
                                  float(np.percentile(nearest, 99)))
        db.set_meta(META_KEY, dumps(calibration))
        # out-of-fold check: models in two halves, each half's map scores the other half
        half = np.asarray([zlib_half(str(m)) for m in classifier.models_[rows]])
        cross = np.empty(len(raw))
        for h in (0, 1):
            fold = isotonic(raw[half != h], right[half != h]) if (half != h).any() else fitted
            cross[half == h] = fold(raw[half == h])
    report = {"raw": reliability(raw, right), "calibrated": reliability(cross, right),
              "k": k, "stride": stride, "views": int(len(raw)), "first_view": first}
    return calibration, report


def zlib_half(name: str) -> int:
    """A model's fold (0 or 1) for the out-of-fold check, from its name."""
    import zlib

    return zlib.crc32(name.encode()) & 1
