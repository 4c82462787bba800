"""Segmentation quality against per-point ground truth (mOSD labels, simulated scenes).

Ground truth follows the mOSD convention: label 0 = no measurement, 1-9 = parts of the
supporting table, 10 * k + j = part j of object k (k >= 2). Objects are compared by
``label // 10`` (the table is object 0 here) so the disjoint parts of an occluded object
count as one object. The criteria are those of the segmentation issue:

* table coverage: the share of the table's labelled points in its best plane (>= 0.9);
* bleeding: the share of a plane's points outside the object holding its majority, for
  planes above a size (<= 0.02 for planes of more than 500 points); also reported with
  a 2-pixel band along the ground truth's object borders left out, since the mOSD labels
  are drawn by hand and are off by a pixel or two along many borders;
* box faces: a box counts as seen when two of its planes (300+ points) are perpendicular
  within 10 degrees;
* curved coverage: the share of a curved object's points in its largest plane (<= 0.6).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from objcat.io import datasets
from objcat.segment.region_growing import Segmentation

TABLE = 0


def ground_truth_objects(labels: np.ndarray) -> np.ndarray:
    """Flat object ids: -1 for unlabelled points, 0 for the table, k for object k."""
    ids = datasets.object_ids(np.asarray(labels).reshape(-1)).astype(np.int64)
    return np.where(ids == datasets.TABLE_ID, TABLE,
                    np.where(ids == datasets.INVALID_ID, -1, ids))


def mosd_category(number: int) -> str:
    """Scene category of mOSD learn scene ``number`` (data README)."""
    if number <= 16:
        return "boxes"
    if number <= 24:
        return "stacked boxes"
    if number <= 32:
        return "occluded"
    return "cylindric"


def _plane_objects(segmentation: Segmentation, objects: np.ndarray
                   ) -> list[tuple[int, int, int]]:
    """Per plane: (majority object, points on it, labelled points)."""
    out = []
    for plane in segmentation.planes:
        ids = objects[plane.indices]
        ids = ids[ids >= 0]
        if len(ids) == 0:
            out.append((-1, 0, 0))
            continue
        values, counts = np.unique(ids, return_counts=True)
        best = int(np.argmax(counts))
        out.append((int(values[best]), int(counts[best]), len(ids)))
    return out


def table_coverage(segmentation: Segmentation, objects: np.ndarray) -> float:
    """Largest share of the table's labelled points that lies in one plane (0 if none)."""
    table = objects == TABLE
    n_table = int(table.sum())
    if n_table == 0:
        return 0.0
    labels = segmentation.labels.reshape(-1)[table]
    labels = labels[labels >= 0]
    if len(labels) == 0:
        return 0.0
    return float(np.bincount(labels).max() / n_table)


def label_boundary(objects: np.ndarray, shape: tuple[int, ...], radius: int) -> np.ndarray:
    """Flat mask of labelled pixels within ``radius`` pixels of another object's pixel
    (organized ground truth only; hand-drawn labels are uncertain there)."""
    grid = objects.reshape(shape)
    size = 2 * radius + 1
    low = ndimage.minimum_filter(np.where(grid < 0, np.iinfo(np.int64).max, grid), size)
    high = ndimage.maximum_filter(grid, size)
    return ((grid >= 0) & ((low != grid) | (high != grid))).reshape(-1)


def bleeding(segmentation: Segmentation, objects: np.ndarray, min_points: int = 500,
             ignore: np.ndarray | None = None) -> list[float]:
    """For each plane with more than ``min_points`` points: the share of its labelled
    points outside the object (or table) that holds its majority. Points flagged in
    ``ignore`` (e.g. :func:`label_boundary`) count on neither side."""
    if ignore is not None:
        objects = np.where(ignore, -1, objects)
    out = []
    for plane, (_, on, total) in zip(segmentation.planes, _plane_objects(segmentation, objects),
                                     strict=True):
        if plane.count > min_points and total:
            out.append(1.0 - on / total)
    return out


def object_planes(segmentation: Segmentation, objects: np.ndarray, min_points: int
                  ) -> dict[int, list[int]]:
    """Object id -> indices of the planes of ``min_points``+ points whose majority it is."""
    owners: dict[int, list[int]] = {}
    for k, (owner, _, _) in enumerate(_plane_objects(segmentation, objects)):
        if owner > TABLE and segmentation.planes[k].count >= min_points:
            owners.setdefault(owner, []).append(k)
    return owners


def perpendicular_pair(normals: list[np.ndarray], tolerance_deg: float = 10.0) -> bool:
    """Whether two of the normals are perpendicular within ``tolerance_deg``."""
    limit = math.sin(math.radians(tolerance_deg))
    for i in range(len(normals)):
        for j in range(i + 1, len(normals)):
            if abs(float(normals[i] @ normals[j])) <= limit:
                return True
    return False


def boxes_seen(segmentation: Segmentation, objects: np.ndarray, min_points: int = 300,
               tolerance_deg: float = 10.0) -> dict[int, bool]:
    """Box object id -> covered by two perpendicular planes of ``min_points``+ points."""
    owners = object_planes(segmentation, objects, min_points)
    result = {}
    for obj in np.unique(objects[objects > TABLE]):
        planes = owners.get(int(obj), [])
        result[int(obj)] = perpendicular_pair(
            [segmentation.planes[k].normal for k in planes], tolerance_deg)
    return result


def curved_coverage(segmentation: Segmentation, objects: np.ndarray
                    ) -> dict[int, tuple[float, int]]:
    """Curved object id -> (largest share of its labelled points inside one plane, that
    plane's index or -1)."""
    labels = segmentation.labels.reshape(-1)
    result = {}
    for obj in np.unique(objects[objects > TABLE]):
        mine = labels[objects == obj]
        n = len(mine)
        mine = mine[mine >= 0]
        if len(mine) == 0:
            result[int(obj)] = (0.0, -1)
            continue
        counts = np.bincount(mine)
        result[int(obj)] = (float(counts.max() / n), int(np.argmax(counts)))
    return result


def table_normal(segmentation: Segmentation, objects: np.ndarray) -> np.ndarray | None:
    """Normal of the plane holding most table points (None without one)."""
    table = segmentation.labels.reshape(-1)[objects == TABLE]
    table = table[table >= 0]
    if len(table) == 0:
        return None
    return segmentation.planes[int(np.argmax(np.bincount(table)))].normal


def scene_quality(segmentation: Segmentation, labels: np.ndarray, category: str) -> dict:
    """All criteria of one scene as plain data (``passes`` per criterion)."""
    objects = ground_truth_objects(labels)
    bleed = bleeding(segmentation, objects)
    report: dict = {
        "category": category,
        "planes": len(segmentation.planes),
        "table_coverage": round(table_coverage(segmentation, objects), 4),
        "max_bleeding": round(max(bleed, default=0.0), 4),
        "bleeding_planes_over_2pct": sum(b > 0.02 for b in bleed),
    }
    if segmentation.labels.ndim == 2:
        edge = label_boundary(objects, segmentation.labels.shape, 2)
        report["max_bleeding_2px"] = round(max(bleeding(segmentation, objects, ignore=edge),
                                               default=0.0), 4)
    report["table_ok"] = report["table_coverage"] >= 0.9
    report["bleeding_ok"] = report["max_bleeding"] <= 0.02
    if category in ("boxes", "stacked boxes"):
        seen = boxes_seen(segmentation, objects)
        report["boxes_seen"] = sum(seen.values())
        report["boxes"] = len(seen)
        report["objects_ok"] = all(seen.values())
    elif category == "cylindric":
        coverage = curved_coverage(segmentation, objects)
        report["max_curved_coverage"] = round(max((c for c, _ in coverage.values()),
                                                  default=0.0), 4)
        over = [k for c, k in coverage.values() if c > 0.6]
        report["curved_over_60pct"] = len(over)
        # a can's lid or a plate seen from above is a real plane parallel to the table
        up = table_normal(segmentation, objects)
        report["curved_over_60pct_parallel_to_table"] = 0 if up is None else sum(
            abs(float(segmentation.planes[k].normal @ up)) >= math.cos(math.radians(10))
            for k in over)
        report["objects_ok"] = report["curved_over_60pct"] == 0
    return report
