"""Geometric features of a candidate in its support frame: what a scale-normalised view
descriptor does not see.

The spherical harmonic descriptor of a mug, a cup and a can seen from 1.8 m is almost the
same (a partial cylinder of a few hundred points); what tells them apart is measured in
metres and in the frame of the plane they stand on: how tall and wide the object is, whether
its wall tapers (a cup is wider at the rim), whether points stick out of the circle its
wall lies on (a handle), and whether the middle of its top is lower than the rim (an open
vessel) or level with it (a can's lid, a box's top). Everything here is computed from the
candidate's points and its box on the support plane (:class:`OrientedBox`: rows of
``axes`` are length, width and the plane's normal), in about a tenth of a millisecond.

Features (all finite; an undefined one is 0, with the shape of a degenerate case):

- ``log_length``, ``log_width``, ``log_height``: the upright box (metres, log);
- ``width_ratio`` (width / length), ``height_ratio`` (height / length);
- ``circle_residual``: the RMS distance of the wall's points from the circle fitted to
  their footprint (Kasa's algebraic fit), relative to its radius (0 for a cylinder, large
  for a box's corner or a chair);
- ``log_radius_ratio``: the fitted circle's radius over half the box's length (a partial
  view of a cylinder fits its circle; a flat face fits a huge one);
- ``taper``: log of the wall's median radius in the top third over the bottom third;
- ``outside``: fraction of the points more than 25 % outside the circle (a handle);
- ``inner_fraction``: fraction of the points within 60 % of the radius of the axis, seen
  from above; ``inner_height``: their median height over the box height (an open mug's
  inside is low, a can's lid is at the top);
- ``top_fraction``: fraction of the points in the top tenth of the height;
- ``log_density``: log of the point count times the squared range (what the sensor's
  resolution at that distance would give for the visible area);
- ``log_range``: log distance from the sensor.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_POINTS = 1000
"""A candidate's features are measured on at most this many of its points (evenly
strided: the fractions and medians hardly move, the cost stays flat)."""
FEATURES = ("log_length", "log_width", "log_height", "width_ratio", "height_ratio",
            "circle_residual", "log_radius_ratio", "taper", "outside", "inner_fraction",
            "inner_height", "top_fraction", "log_density", "log_range")


def support_frame(points: np.ndarray, center: np.ndarray, axes: np.ndarray,
                  size: np.ndarray) -> np.ndarray:
    """The (N, 3) points in the box's frame: x along its length, y its width, z the height
    above the support plane (0 at the plane)."""
    local = (np.asarray(points, float) - center) @ np.asarray(axes, float).T
    local[:, 2] += size[2] / 2
    return local


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Kasa's least-squares circle through 2D points: (centre, radius); the centroid and
    zero radius when the points are too few or collinear."""
    cx, cy, radius = _circle(np.ascontiguousarray(xy, dtype=np.float64))
    return np.array([cx, cy]), float(radius)


def geometric_features(points: np.ndarray, center: np.ndarray, axes: np.ndarray,
                       size: np.ndarray) -> np.ndarray:
    """The features of :data:`FEATURES` for one candidate (sensor-frame points, its box on
    the support plane)."""
    pts = np.asarray(points, float)
    pts = pts[np.isfinite(pts).all(axis=1)]
    count = len(pts)
    pts = pts[:: max(1, count // MAX_POINTS)]
    size = np.maximum(np.asarray(size, float), 1e-3)
    length, width, height = size
    out = dict.fromkeys(FEATURES, 0.0)
    out["log_length"], out["log_width"], out["log_height"] = np.log(size)
    out["width_ratio"], out["height_ratio"] = width / length, height / length
    if len(pts) < 10:
        return np.array([out[f] for f in FEATURES])
    local = support_frame(pts, center, axes, size)
    shape = _shape_features(local, length, height)
    for name, value in zip(FEATURES[5:12], shape, strict=True):
        out[name] = float(value)
    rng = float(np.linalg.norm(pts.mean(axis=0)))
    out["log_range"] = float(np.log(max(rng, 0.1)))
    out["log_density"] = float(np.log(count * max(rng, 0.1) ** 2))
    return np.array([out[f] for f in FEATURES])


@njit(cache=True)
def _median(values: np.ndarray) -> float:
    return float(np.median(values)) if len(values) else 0.0


@njit(cache=True)
def _circle(xy: np.ndarray) -> tuple[float, float, float]:
    """Kasa's fit on the normal equations (3 x 3), centred for conditioning: (centre x,
    centre y, radius; the centroid and 0 when degenerate)."""
    cx, cy = xy[:, 0].mean(), xy[:, 1].mean()
    if len(xy) < 5:
        return cx, cy, 0.0
    a = np.empty((len(xy), 3))
    a[:, 0], a[:, 1], a[:, 2] = xy[:, 0] - cx, xy[:, 1] - cy, 1.0
    b = a[:, 0] ** 2 + a[:, 1] ** 2
    m = a.T @ a
    if abs(np.linalg.det(m)) < 1e-300:
        return cx, cy, 0.0
    sol = np.linalg.solve(m, a.T @ b)
    ox, oy = sol[0] / 2, sol[1] / 2
    r2 = sol[2] + ox * ox + oy * oy
    if not np.isfinite(r2) or r2 <= 0:
        return cx, cy, 0.0
    return cx + ox, cy + oy, np.sqrt(r2)


@njit(cache=True)
def _shape_features(local: np.ndarray, length: float, height: float) -> np.ndarray:
    """circle_residual, log_radius_ratio, taper, outside, inner_fraction, inner_height,
    top_fraction from the points in the box frame (see the module docstring)."""
    z = np.minimum(np.maximum(local[:, 2] / height, 0.0), 1.0)
    wall = (z > 0.15) & (z < 0.9)
    xy = np.ascontiguousarray(local[wall, :2] if wall.sum() >= 10 else local[:, :2])
    cx, cy, radius = _circle(xy)
    half = length / 2
    radius = min(radius, 20 * half) if radius > 0 else half
    dist = np.sqrt((local[:, 0] - cx) ** 2 + (local[:, 1] - cy) ** 2)
    wall_dist = np.sqrt((xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2)
    out = np.zeros(7)
    out[0] = np.sqrt(np.mean((wall_dist - radius) ** 2)) / radius
    out[1] = np.log(radius / half)
    low, high = wall & (z < 0.4), wall & (z > 0.6)
    if low.sum() >= 5 and high.sum() >= 5:
        out[2] = np.log(max(_median(dist[high]), 1e-3) / max(_median(dist[low]), 1e-3))
    out[3] = np.mean(dist > 1.25 * radius)
    inner = dist < 0.6 * radius
    out[4] = np.mean(inner)
    out[5] = _median(z[inner]) if inner.any() else 1.0
    out[6] = np.mean(z > 0.9)
    return out
