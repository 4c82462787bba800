"""The ``Plane`` value: one planar region of a cloud with the attributes later stages need.

A plane is fitted by PCA (the smallest-eigenvalue eigenvector of the points' covariance is
the normal), its normal flipped to face the sensor at the origin of the optical frame.
The convex hull is taken of the points projected into the plane (2D), which is what the
PLOCRL paper's ``ch_ratio`` (hull diameter / hull width) is computed on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Plane:
    """A planar region.

    id:        ``pl<scene>_<plane>`` as in the paper (unique per dataset).
    index:     the region number in its segmentation (label image value).
    normal:    unit normal (3,), pointing towards the sensor.
    offset:    d in n . p + d = 0 (metres).
    centroid:  mean of the points (3,).
    indices:   flat row-major indices into the organized cloud (point indices otherwise).
    rms:       root-mean-square point-to-plane distance (metres).
    bbox_min, bbox_max: axis-aligned bounding box in the sensor frame (3,) each.
    basis:     (2, 3) orthonormal in-plane axes used for the 2D hull.
    hull:      (K, 2) convex hull polygon of the projected points, counter-clockwise.
    hull_diameter: largest distance between two hull vertices (metres).
    hull_width:    smallest distance between two parallel support lines (metres).
    area:      area of the hull polygon (square metres).
    """

    id: str
    index: int
    normal: np.ndarray
    offset: float
    centroid: np.ndarray
    indices: np.ndarray
    rms: float
    bbox_min: np.ndarray
    bbox_max: np.ndarray
    basis: np.ndarray
    hull: np.ndarray
    hull_diameter: float
    hull_width: float
    area: float

    @property
    def count(self) -> int:
        return len(self.indices)

    @property
    def extent(self) -> np.ndarray:
        """(dx, dy, dz) of the axis-aligned bounding box in the sensor frame."""
        return self.bbox_max - self.bbox_min

    def to_dict(self) -> dict:
        """Plain data for JSON output (``objcat segment --json``)."""
        return {
            "id": self.id, "index": self.index, "normal": self.normal.tolist(),
            "offset": float(self.offset), "centroid": self.centroid.tolist(),
            "count": self.count, "indices": self.indices.tolist(),
            "bbox": {"min": self.bbox_min.tolist(), "max": self.bbox_max.tolist()},
            "hull_diameter": float(self.hull_diameter), "hull_width": float(self.hull_width),
            "area": float(self.area), "rms": float(self.rms),
        }


def plane_id(scene: int | str, index: int) -> str:
    """The paper's plane identifier, ``pl00_3`` for scene 0, plane 3."""
    scene_part = f"{scene:02d}" if isinstance(scene, int) else str(scene)
    return f"pl{scene_part}_{index}"


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, float]:
    """PCA plane of (N, 3) points: (normal towards the origin, offset, centroid, rms)."""
    centroid = points.mean(axis=0)
    centred = points - centroid
    _, vectors = np.linalg.eigh(centred.T @ centred)
    normal = vectors[:, 0]
    if normal @ centroid > 0:  # the sensor sits at the origin: face it
        normal = -normal
    residual = centred @ normal
    return normal, float(-normal @ centroid), centroid, float(np.sqrt(np.mean(residual**2)))


def plane_basis(normal: np.ndarray) -> np.ndarray:
    """Two orthonormal in-plane axes; the first is as horizontal (x-z) as the plane allows."""
    helper = np.array([0.0, 1.0, 0.0]) if abs(normal[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, normal)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(normal, u)])


def hull_measures(points_2d: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    """Convex hull of 2D points with its diameter, minimum width and area.

    Width uses the rotating-calipers fact that the minimum width is attained with one
    support line along a hull edge; degenerate (collinear) input has width and area 0.
    """
    from scipy.spatial import ConvexHull, QhullError  # 0.3 s to load: not on every import

    try:
        hull = points_2d[ConvexHull(points_2d).vertices]
    except (QhullError, ValueError):
        # Collinear or too few points: the hull is the segment between the extremes.
        if len(points_2d) == 0:
            return np.zeros((0, 2)), 0.0, 0.0, 0.0
        direction = points_2d[np.argmax(np.linalg.norm(points_2d - points_2d[0], axis=1))]
        ends = np.stack([points_2d[0], direction])
        return ends, float(np.linalg.norm(ends[1] - ends[0])), 0.0, 0.0
    diffs = hull[:, None, :] - hull[None, :, :]
    diameter = float(np.sqrt((diffs**2).sum(-1).max()))
    edges = np.roll(hull, -1, axis=0) - hull
    lengths = np.linalg.norm(edges, axis=1)
    keep = lengths > 0
    normals = np.stack([-edges[keep, 1], edges[keep, 0]], axis=1) / lengths[keep, None]
    spans = hull @ normals.T  # (K, E): projection of every vertex on every edge normal
    width = float((spans.max(axis=0) - spans.min(axis=0)).min())
    x, y = hull[:, 0], hull[:, 1]
    area = 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))
    return hull, diameter, width, area


def plane_from_points(points: np.ndarray, indices: np.ndarray, index: int,
                      scene: int | str = 0) -> Plane:
    """Fit a :class:`Plane` to (N, 3) points that came from ``indices`` of a cloud."""
    normal, offset, centroid, rms = fit_plane(points)
    basis = plane_basis(normal)
    hull, diameter, width, area = hull_measures((points - centroid) @ basis.T)
    return Plane(
        id=plane_id(scene, index), index=index, normal=normal, offset=offset,
        centroid=centroid, indices=np.asarray(indices, dtype=np.int64), rms=rms,
        bbox_min=points.min(axis=0), bbox_max=points.max(axis=0), basis=basis, hull=hull,
        hull_diameter=diameter, hull_width=width, area=area,
    )
