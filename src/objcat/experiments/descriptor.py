"""A fixed-length descriptor of a plane set, for the non-relational baseline (paper's Table 10).

The relational learner sees planes and their pairwise relations; a propositional learner
needs one vector per example. The vector summarises the same geometry without naming
planes: how many planes, how big, how the normals point (area-weighted histograms of the
spherical angles, in the sensor frame as the relational features are), how the normals
of plane pairs meet, and the size of the whole set. Nothing in it depends on plane order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from objcat.geometry.plane import Plane

PHI_EDGES = np.linspace(90.0, 180.0, 7)      # visible normals have phi in [90, 180]
THETA_EDGES = np.linspace(-180.0, 180.0, 9)
ANGLE_EDGES = np.linspace(0.0, 180.0, 7)
NAMES = (["planes", "area_total", "area_max", "area_mean", "rms_mean",
          "size_x", "size_y", "size_z", "ch_ratio_mean", "ch_ratio_max"]
         + [f"phi_{int(a)}" for a in PHI_EDGES[:-1]]
         + [f"theta_{int(a)}" for a in THETA_EDGES[:-1]]
         + [f"pair_angle_{int(a)}" for a in ANGLE_EDGES[:-1]])
SIZE = len(NAMES)


def _histogram(values: np.ndarray, edges: np.ndarray, weights: np.ndarray | None = None
               ) -> np.ndarray:
    counts, _ = np.histogram(np.clip(values, edges[0], edges[-1]), edges, weights=weights)
    total = counts.sum()
    return counts / total if total > 0 else counts.astype(float)


def plane_set_descriptor(planes: Sequence[Plane]) -> np.ndarray:
    """(SIZE,) float64 vector of one plane set (see the module docstring and NAMES)."""
    if not planes:
        return np.zeros(SIZE)
    normals = np.array([p.normal for p in planes], dtype=np.float64)
    area = np.array([p.area for p in planes], dtype=np.float64)
    lo = np.min([p.bbox_min for p in planes], axis=0)
    hi = np.max([p.bbox_max for p in planes], axis=0)
    ch = np.array([p.hull_diameter / max(p.hull_width, 1e-3) for p in planes])
    phi = np.degrees(np.arccos(np.clip(normals[:, 2], -1, 1)))
    theta = np.degrees(np.arctan2(normals[:, 1], normals[:, 0]))
    weights = np.maximum(area, 1e-6)
    cos = np.clip(normals @ normals.T, -1, 1)
    pairs = np.degrees(np.arccos(cos[np.triu_indices(len(planes), 1)]))
    head = [len(planes), area.sum(), area.max(), area.mean(),
            float(np.mean([p.rms for p in planes])), *(hi - lo), ch.mean(), ch.max()]
    return np.concatenate([head, _histogram(phi, PHI_EDGES, weights),
                           _histogram(theta, THETA_EDGES, weights),
                           _histogram(pairs, ANGLE_EDGES)])
