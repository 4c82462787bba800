"""k-nearest-neighbour classification of views, with the bounding-box size prior.

:class:`NearestViews` is an exact Euclidean kNN index. Scanning a 50,000 x 512 float32
matrix reads 100 MB per query (about 10 ms here, memory bound), so the index also keeps
each row's projection on the top principal components (64 by default) and the norm of
the rest. For a query q and row x,

    ||x - q||^2 >= ||P(x - q)||^2 + (||x_res|| - ||q_res||)^2,

(orthogonal split, then the reverse triangle inequality on the residuals), a lower bound
computed from a matrix 8 times smaller. Rows are then checked exactly in order of their
bound until the next bound exceeds the k-th exact distance: the same neighbours as a
full scan, at a fraction of the memory traffic. (Real SH and ESF view descriptors keep
over 99 % of their variance in 64 components; for a query where the bound is loose the
index falls back to the full scan.) (An approximate index such as FAISS or
HNSW would be the next step beyond millions of views; at the sizes of the paper's
databases exact search is fast enough.)

:class:`ShapeClassifier` turns neighbours into a ranking of classes: distance-weighted
votes of the k nearest views of the classes the size prior allows. The prior drops a
class when the query's extents (sorted, along its principal axes) exceed what any view of
the class's largest objects (from the class table) can span, by more than a tolerance
(:func:`objcat.shape.classes.extent_limits`). An object standing on a known support
plane gives more: its upright box (footprint and height above the plane), which must fit
the class's size range, height between the class's smallest and largest
(:func:`objcat.shape.classes.fits_upright`); a query that fits no class falls back to
the view-independent prior.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from objcat.errors import InputError, check_positive
from objcat.shape.calibration import Calibration
from objcat.shape.classes import extent_limits, fits_upright, holds


class NearestViews:
    """Exact kNN with a principal-component lower bound (see the module docstring)."""

    def __init__(self, rank: int = 64, first_batch: int = 128):
        self.rank = rank
        self.first_batch = first_batch

    def fit(self, descriptors: np.ndarray) -> NearestViews:
        x = np.ascontiguousarray(descriptors, dtype=np.float32)
        if x.ndim != 2 or len(x) == 0:
            raise InputError("descriptors", f"need a non-empty (n, d) matrix, got {x.shape}")
        self.descriptors_ = x
        self.mean_ = x.mean(axis=0, dtype=np.float64)
        # Principal axes from at most 20000 evenly spaced rows: deterministic, and plenty
        # for a 512-dimensional covariance.
        sample = x[:: max(1, len(x) // 20000)] - self.mean_
        rank = min(self.rank, x.shape[1])
        _, vectors = np.linalg.eigh(sample.T @ sample)  # ascending eigenvalues
        self.components_ = np.ascontiguousarray(vectors[:, ::-1][:, :rank], dtype=np.float32)
        centred = x - self.mean_.astype(np.float32)
        self.projected_ = np.ascontiguousarray(centred @ self.components_)
        self.projected_sq_ = np.einsum("ij,ij->i", self.projected_, self.projected_)
        total_sq = np.einsum("ij,ij->i", centred, centred)
        self.residual_ = np.sqrt(np.maximum(total_sq - self.projected_sq_, 0.0))
        self.squared_norms_ = np.einsum("ij,ij->i", x, x)
        return self

    def kneighbors(self, query: np.ndarray, k: int = 5, allowed: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Indices and Euclidean distances of the k nearest rows (nearest first) among
        ``allowed`` rows (boolean mask; all when None)."""
        q = np.asarray(query, dtype=np.float32).reshape(-1)
        bound = self._lower_bounds(q)
        if allowed is not None:
            bound[~allowed] = np.inf
        available = int(np.isfinite(bound).sum())
        k = min(k, available)
        if k == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        batch = max(self.first_batch, 4 * k)
        while 4 * batch <= available:  # pruning pays while it checks a small part
            order = np.argpartition(bound, batch - 1)[:batch]
            exact = self._exact(order, q)
            best = np.argsort(exact, kind="stable")[:k]
            unchecked = bound < exact[best[-1]]
            unchecked[order] = False
            if not unchecked.any():
                return order[best], np.sqrt(exact[best])
            batch *= 4
        # The bound is too loose for this query: scan every allowed row (float32 BLAS),
        # then order the best candidates by their exact distance.
        scan = _scan(self.descriptors_, q, self.squared_norms_, bound)
        keep = min(4 * k, available)
        candidates = np.argpartition(scan, keep - 1)[:keep]
        exact = self._exact(candidates, q)
        best = np.argsort(exact, kind="stable")[:k]
        return candidates[best], np.sqrt(exact[best])

    def _lower_bounds(self, q: np.ndarray) -> np.ndarray:
        centred = q - self.mean_.astype(np.float32)
        zq = centred @ self.components_
        rq = np.sqrt(max(float(centred @ centred) - float(zq @ zq), 0.0))
        return _bounds(self.projected_, zq, self.projected_sq_, self.residual_, rq)

    def _exact(self, rows: np.ndarray, q: np.ndarray) -> np.ndarray:
        diff = self.descriptors_[rows].astype(np.float64) - q
        return np.einsum("ij,ij->i", diff, diff)

    def distances(self, queries: np.ndarray) -> np.ndarray:
        """All (m, n) Euclidean distances of m queries: one matrix product, for batches."""
        q = np.asarray(queries, dtype=np.float32)
        d2 = (np.einsum("ij,ij->i", q, q)[:, None] + self.squared_norms_[None, :]
              - 2.0 * (q @ self.descriptors_.T))
        return np.sqrt(np.maximum(d2, 0.0))


def principal_extents(points: np.ndarray) -> np.ndarray:
    """Extents (3,) of a point set along its principal axes, largest first; from the 1st
    to 99th percentile so that a few flying pixels do not inflate them."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) < 3:
        raise InputError("cloud", f"needs at least 3 valid points, got {len(pts)}")
    centred = pts - pts.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    local = centred @ vectors
    q = (1, 99) if len(pts) >= 100 else (0, 100)
    lo, hi = np.percentile(local, q, axis=0)
    return np.sort(hi - lo)[::-1]


@dataclass(frozen=True)
class Neighbour:
    model: str
    class_name: str
    view: int
    distance: float


@dataclass(frozen=True)
class Classification:
    """ranking: (class, score) best first, scores sum to 1; neighbours nearest first;
    dropped: classes the size prior excluded."""

    ranking: list[tuple[str, float]]
    neighbours: list[Neighbour]
    dropped: list[str]

    @property
    def label(self) -> str | None:
        return self.ranking[0][0] if self.ranking else None

    def to_dict(self) -> dict:
        return {"ranking": [{"class": c, "score": round(s, 6)} for c, s in self.ranking],
                "neighbours": [{"model": n.model, "class": n.class_name, "view": n.view,
                                "distance": round(n.distance, 6)} for n in self.neighbours]}


class ShapeClassifier:
    """kNN over database views. k: neighbours that vote; size_prior: drop classes that
    cannot hold the query; tolerance: relative slack of the prior; upright_tolerance:
    relative slack of the upright-box prior (queries with an ``upright`` box);
    upright_fallback: when an upright box fits no class, fall back to the
    view-independent prior (True) or answer nothing (False: an object standing on a plane
    whose height no class has is none of them: a furniture fragment, clutter)."""

    def __init__(self, k: int = 5, size_prior: bool = True, tolerance: float = 0.15,
                 rank: int = 64, upright_tolerance: float = 0.2,
                 upright_fallback: bool = True):
        check_positive("k", k)
        check_positive("tolerance", tolerance, allow_zero=True)
        check_positive("upright_tolerance", upright_tolerance, allow_zero=True)
        self.k = int(k)
        self.size_prior = size_prior
        self.tolerance = tolerance
        self.rank = rank
        self.upright_tolerance = upright_tolerance
        self.upright_fallback = upright_fallback

    def fit(self, descriptors: np.ndarray, classes: np.ndarray, models: np.ndarray,
            views: np.ndarray, class_max: dict[str, np.ndarray],
            class_min: dict[str, np.ndarray] | None = None,
            extents: np.ndarray | None = None,
            calibration: Calibration | None = None) -> ShapeClassifier:
        """descriptors (n, d) with per-row class, model and view; class_max / class_min:
        class -> its largest / smallest [width, depth, height] (class_max in any order;
        the upright prior needs both, in this order); extents: each view's principal
        extents (n, 3) (for the held-out calibration); calibration: the map of the
        winning vote share to a probability (None: raw vote shares)."""
        self.extents_ = None if extents is None else np.asarray(extents, float)
        self.calibration_ = calibration
        self.classes_ = np.asarray(classes)
        self.models_ = np.asarray(models)
        self.views_ = np.asarray(views)
        self.class_names_ = sorted(set(self.classes_.tolist()))
        # integer codes make the per-query masks cheap on large databases
        self.class_codes_ = np.searchsorted(self.class_names_, self.classes_)
        self.model_names_, self.model_codes_ = np.unique(self.models_, return_inverse=True)
        self.class_limits_ = {c: extent_limits(class_max[c])
                              for c in self.class_names_ if c in class_max}
        self.class_ranges_ = {c: (np.asarray(class_min[c], float),
                                  np.asarray(class_max[c], float))
                              for c in self.class_names_
                              if class_min and c in class_min and c in class_max}
        self.index_ = NearestViews(rank=self.rank).fit(descriptors)
        return self

    @classmethod
    def from_database(cls, db, calibrate: bool = True, **params) -> ShapeClassifier:
        """The classifier of a database's views; ``calibrate``: apply the calibration
        stored in it (``objcat models calibrate``), when it has a current one."""
        table = db.view_table()
        ranges = db.class_sizes()
        calibration = db.calibration() if calibrate else None
        if calibration is not None and calibration.views != len(table.classes):
            calibration = None  # fitted before models were added: stale
        return cls(**params).fit(table.descriptors, table.classes, table.models,
                                 table.views, {c: hi for c, (_, hi) in ranges.items()},
                                 {c: lo for c, (lo, _) in ranges.items()},
                                 table.extents, calibration)

    def allowed_classes(self, extents: np.ndarray | None,
                        upright: np.ndarray | None = None) -> list[str]:
        """Classes the size prior keeps: by the upright box when given (and some class
        fits it), else by the view-independent extents."""
        if not self.size_prior:
            return list(self.class_names_)
        if upright is not None:
            fit = [c for c in self.class_names_ if c not in self.class_ranges_
                   or fits_upright(*self.class_ranges_[c], upright, self.upright_tolerance)]
            if fit or not self.upright_fallback:
                return fit
        if extents is None:
            return list(self.class_names_)
        return [c for c in self.class_names_ if c not in self.class_limits_
                or holds(self.class_limits_[c], extents, self.tolerance)]

    def classify(self, descriptor: np.ndarray, extents: np.ndarray | None = None,
                 exclude_model: str | None = None,
                 upright: np.ndarray | None = None,
                 calibrated: bool = True) -> Classification:
        """Rank classes for one view descriptor; ``extents`` feed the size prior, and
        ``upright`` ([length, width, height] on a support plane) its upright form;
        ``exclude_model`` leaves one model's views out (leave-one-model-out);
        ``calibrated``: scores through the fitted calibration (when there is one)."""
        allowed_classes = self.allowed_classes(extents, upright)
        lookup = np.isin(self.class_names_, allowed_classes)
        mask = lookup[self.class_codes_]
        if exclude_model is not None:
            code = np.searchsorted(self.model_names_, exclude_model)
            if code < len(self.model_names_) and self.model_names_[code] == exclude_model:
                mask &= self.model_codes_ != code
        if not allowed_classes:
            return Classification([], [], list(self.class_names_))
        index, distance = self.index_.kneighbors(descriptor, self.k, mask)
        return self._vote(index, distance, allowed_classes,
                          self.calibration_ if calibrated else None)

    def _vote(self, index: np.ndarray, distance: np.ndarray, allowed: list[str],
              calibration: Calibration | None = None) -> Classification:
        weights = 1.0 / (distance + 1e-6)
        scores: dict[str, float] = {}
        for i, w in zip(index, weights, strict=True):
            scores[self.classes_[i]] = scores.get(self.classes_[i], 0.0) + float(w)
        total = sum(scores.values()) or 1.0
        ranking = sorted(((c, s / total) for c, s in scores.items()),
                         key=lambda cs: (-cs[1], cs[0]))
        if calibration is not None and ranking:
            if len(distance) and distance[0] > calibration.max_distance:
                ranking = [(c, 0.0) for c, _ in ranking]  # like no view it was fitted on
            else:
                ranking = calibrated_ranking(ranking, calibration)
        neighbours = [Neighbour(str(self.models_[i]), str(self.classes_[i]),
                                int(self.views_[i]), float(d))
                      for i, d in zip(index, distance, strict=True)]
        dropped = [c for c in self.class_names_ if c not in allowed]
        return Classification(ranking, neighbours, dropped)


def calibrated_ranking(ranking: list[tuple[str, float]], calibration: Calibration
                       ) -> list[tuple[str, float]]:
    """The winner's raw vote share through the calibration; the other classes share the
    rest in proportion to their votes (nothing when the winner had every vote: the rest
    is the chance that the answer is none of these, so scores may sum below 1)."""
    top, share = ranking[0]
    p = float(calibration(share))
    rest = 1.0 - share
    out = [(top, p)]
    out += [(c, s * (1.0 - p) / rest if rest > 1e-12 else 0.0) for c, s in ranking[1:]]
    return out


# Fused single-pass kernels: one read of each matrix per query. (Multi-threaded BLAS
# matrix-vector products were 10x slower than one thread when other jobs share the cores.)


@njit(cache=True, fastmath={"reassoc", "contract"})
def _bounds(projected, zq, projected_sq, residual, rq):
    """The lower bound of every row's squared distance, less a relative margin for
    float32 rounding so that it stays a bound."""
    n, r = projected.shape
    zz = 0.0
    for j in range(r):
        zz += zq[j] * zq[j]
    out = np.empty(n)
    for i in range(n):
        dot = 0.0
        for j in range(r):
            dot += projected[i, j] * zq[j]
        b = projected_sq[i] - 2.0 * dot + zz + (residual[i] - rq) ** 2
        out[i] = b - 1e-4 * (abs(b) + zz) - 1e-7
    return out


@njit(cache=True, fastmath={"reassoc", "contract"})
def _scan(x, q, squared_norms, bound):
    """||x_i||^2 - 2 x_i . q for every row whose bound is finite, inf elsewhere."""
    n, d = x.shape
    out = np.full(n, np.inf)
    for i in range(n):
        if bound[i] < np.inf:
            dot = 0.0
            for j in range(d):
                dot += x[i, j] * q[j]
            out[i] = squared_norms[i] - 2.0 * dot
    return out
