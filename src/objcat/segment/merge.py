"""Merging of coplanar neighbouring regions after region growing.

At grazing angles a structured-light sensor loses data in patches (see
:class:`objcat.sensors.noise.StructuredLightNoise`), so one physical plane, such as a
step's tread seen from a low robot, arrives as a dozen islands that region growing cannot
join. Two regions are one plane when their normals agree within ``merge_angle_deg``, each
centroid lies on the other's plane (within the growing distance tolerance at its depth
scaled by ``merge_distance``) and their 3-D bounding boxes come within ``merge_gap_m``
on every axis. Merging is transitive (union-find); regions are then renumbered by
decreasing size, as region growing numbers them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from objcat.geometry.plane import Plane
from objcat.segment.params import SegmentationParams


def coplanar_pairs(planes: Sequence[Plane], params: SegmentationParams) -> list[tuple[int, int]]:
    """Index pairs (i < j) of regions that are parts of one plane."""
    if len(planes) < 2:
        return []
    normals = np.array([p.normal for p in planes], dtype=np.float64)
    offsets = np.array([p.offset for p in planes], dtype=np.float64)
    centroids = np.array([p.centroid for p in planes], dtype=np.float64)
    lo = np.array([p.bbox_min for p in planes], dtype=np.float64)
    hi = np.array([p.bbox_max for p in planes], dtype=np.float64)
    parallel = normals @ normals.T >= np.cos(np.radians(params.merge_angle_deg))
    # distance[i, j]: centroid j from plane i, against the tolerance at centroid j's depth
    distance = np.abs(centroids @ normals.T + offsets).T
    depth = np.abs(centroids[:, 2])
    tolerance = params.merge_distance * (params.distance_base_m
                                         + params.distance_per_m2 * depth ** 2)
    on_plane = (distance <= tolerance[None, :]) & (distance.T <= tolerance[:, None])
    gap = np.maximum(lo[None, :, :] - hi[:, None, :], lo[:, None, :] - hi[None, :, :])
    near = np.all(gap <= params.merge_gap_m, axis=2)
    i, j = np.nonzero(np.triu(parallel & on_plane & near, k=1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


def merge_coplanar(labels: np.ndarray, planes: Sequence[Plane], params: SegmentationParams
                   ) -> np.ndarray:
    """``labels`` with coplanar neighbouring regions joined and renumbered by size."""
    pairs = coplanar_pairs(planes, params)
    if not pairs:
        return labels
    root = list(range(len(planes)))

    def find(k: int) -> int:
        while root[k] != k:
            root[k] = root[root[k]]
            k = root[k]
        return k

    for a, b in pairs:
        ra, rb = find(a), find(b)
        if ra != rb:
            root[max(ra, rb)] = min(ra, rb)
    group = np.array([find(k) for k in range(len(planes))])
    sizes = np.bincount(group, weights=[p.count for p in planes], minlength=len(planes))
    order = np.argsort(-sizes, kind="stable")
    rank = np.empty(len(planes), dtype=np.int32)
    rank[order] = np.arange(len(planes), dtype=np.int32)
    lookup = np.append(rank[group], -1).astype(np.int32)  # label -1 stays -1
    return lookup[labels]
