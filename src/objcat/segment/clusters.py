"""Euclidean clustering of the points above a support plane, and the candidate filters.

Clustering is exact single-linkage at ``tolerance`` (two points closer than it share a
cluster, as in PCL's EuclideanClusterExtraction) but works on voxels instead of points.
With cells of side ``tolerance / sqrt(3)`` every two points of one cell are within the
tolerance, so a cell is joined as a whole; two cells are joined as soon as one pair of
their points is close enough, and a pair of cells is only examined when union-find has
not already joined them and their points' bounding boxes are within the tolerance. On a
tabletop frame that is a few thousand cell pairs instead of the millions of point pairs a
radius search visits: 5-16 ms per mOSD frame where Open3D's DBSCAN(min_points=1), the
same partition, takes 1.4-3.7 s.

Filters (Wohlkinger & Vincze): the *region prior* keeps a cluster whose points, projected
into the support plane, fall inside the plane's 2D convex hull (odd-even rule); the
*supported* filter keeps a cluster whose lowest point is close to the plane.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from objcat.errors import check_positive


@njit(cache=True)
def _find(parent: np.ndarray, i: int) -> int:
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        parent[i], i = root, parent[i]
    return root


@njit(cache=True)
def _cells_close(pts: np.ndarray, a0: int, a1: int, b0: int, b1: int, tol2: float) -> bool:
    for i in range(a0, a1):
        for j in range(b0, b1):
            d = ((pts[i, 0] - pts[j, 0]) ** 2 + (pts[i, 1] - pts[j, 1]) ** 2
                 + (pts[i, 2] - pts[j, 2]) ** 2)
            if d <= tol2:
                return True
    return False


@njit(cache=True)
def _join_cells(pts, starts, cell_keys, cell_lo, cell_hi, offsets, dims, tol):  # noqa: ANN001
    """Union-find over occupied cells; returns each cell's root."""
    n_cells = len(cell_keys)
    parent = np.arange(n_cells)
    tol2 = tol * tol
    stride_y, stride_z = dims[0], dims[0] * dims[1]
    for a in range(n_cells):
        for k in range(len(offsets)):
            key = cell_keys[a] + offsets[k, 0] + offsets[k, 1] * stride_y + offsets[k, 2] * stride_z
            b = np.searchsorted(cell_keys, key)
            if b >= n_cells or cell_keys[b] != key:
                continue
            ra, rb = _find(parent, a), _find(parent, b)
            if ra == rb:
                continue
            gap2 = 0.0
            for d in range(3):
                g = max(cell_lo[b, d] - cell_hi[a, d], cell_lo[a, d] - cell_hi[b, d], 0.0)
                gap2 += g * g
            if gap2 > tol2:
                continue
            if _cells_close(pts, starts[a], starts[a + 1], starts[b], starts[b + 1], tol2):
                parent[max(ra, rb)] = min(ra, rb)
    for a in range(n_cells):
        parent[a] = _find(parent, a)
    return parent


def _neighbour_offsets(cell: float, tolerance: float) -> np.ndarray:
    """Cell offsets (half of them: pairs are symmetric) whose cells can hold close points."""
    reach = int(np.ceil(tolerance / cell))
    grid = np.stack(np.meshgrid(*[np.arange(-reach, reach + 1)] * 3, indexing="ij"), -1)
    grid = grid.reshape(-1, 3)
    gap = np.maximum(np.abs(grid) - 1, 0) * cell
    near = (gap**2).sum(axis=1) < tolerance**2
    positive = (grid[:, 2] > 0) | ((grid[:, 2] == 0) & (grid[:, 1] > 0)) | (
        (grid[:, 2] == 0) & (grid[:, 1] == 0) & (grid[:, 0] > 0))
    return grid[near & positive].astype(np.int64)


def euclidean_clusters(points: np.ndarray, tolerance: float = 0.05,
                       min_size: int = 1) -> np.ndarray:
    """Cluster label of each of the (N, 3) finite points, -1 for clusters below
    ``min_size``; clusters are numbered 0, 1, ... by decreasing size (ties by first point)."""
    check_positive("tolerance", tolerance)
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 0:
        return np.zeros(0, dtype=np.int64)
    cell = tolerance / np.sqrt(3.0)
    reach = int(np.ceil(tolerance / cell))
    cells = np.floor((pts - pts.min(axis=0)) / cell).astype(np.int64) + reach
    dims = cells.max(axis=0) + reach + 1
    keys = (cells[:, 2] * dims[1] + cells[:, 1]) * dims[0] + cells[:, 0]
    order = np.argsort(keys, kind="stable")
    sorted_pts = np.ascontiguousarray(pts[order])
    sorted_keys = keys[order]
    starts = np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]])
    cell_keys = sorted_keys[starts]  # np.unique without sorting the sorted keys again
    bounds = np.append(starts, len(pts))
    cell_lo = np.minimum.reduceat(sorted_pts, starts, axis=0)
    cell_hi = np.maximum.reduceat(sorted_pts, starts, axis=0)
    roots = _join_cells(sorted_pts, bounds, cell_keys, cell_lo, cell_hi,
                        _neighbour_offsets(cell, tolerance), dims, float(tolerance))
    point_root = np.empty(len(pts), dtype=np.int64)
    point_root[order] = np.repeat(roots, np.diff(bounds))
    return _number_by_size(point_root, min_size)


def _number_by_size(groups: np.ndarray, min_size: int) -> np.ndarray:
    """Renumber arbitrary group ids 0.. by decreasing size; small groups become -1."""
    groups = np.asarray(groups, dtype=np.int64)
    if groups.min() >= 0 and groups.max() < 4 * len(groups) + 16:
        # small non-negative ids (cell roots): counting instead of np.unique's sort
        counts = np.bincount(groups)
        first = np.full(len(counts), len(groups), dtype=np.int64)
        first[groups[::-1]] = np.arange(len(groups) - 1, -1, -1)
        ids = np.flatnonzero(counts)
        counts, first = counts[ids], first[ids]
        position = np.full(int(groups.max()) + 1, -1, dtype=np.int64)
        position[ids] = np.arange(len(ids))
        inverse = position[groups]
    else:
        ids, first, inverse, counts = np.unique(groups, return_index=True,
                                                return_inverse=True, return_counts=True)
    rank = np.lexsort((first, -counts))
    new_id = np.full(len(ids), -1, dtype=np.int64)
    big = counts[rank] >= min_size
    new_id[rank[big]] = np.arange(int(big.sum()))
    return new_id[inverse]


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Odd-even (crossing number) test of (N, 2) points against a (K, 2) polygon."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    poly = np.ascontiguousarray(polygon, dtype=np.float64)
    if len(poly) < 3:
        return np.zeros(len(pts), dtype=bool)
    return _points_in_polygon(pts, poly)


@njit(cache=True)
def _points_in_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Compiled :func:`points_in_polygon`: the (N, K) temporaries of the vectorised
    test cost more than the test on the small sampled sets and hulls here."""
    k = len(poly)
    out = np.empty(len(pts), dtype=np.bool_)
    for i in range(len(pts)):
        px, py = pts[i, 0], pts[i, 1]
        crossings = 0
        for e in range(k):
            x0, y0 = poly[e, 0], poly[e, 1]
            x1, y1 = poly[(e + 1) % k, 0], poly[(e + 1) % k, 1]
            if (y0 > py) != (y1 > py) and px < x0 + (py - y0) * (x1 - x0) / (y1 - y0):
                crossings += 1
        out[i] = crossings % 2 == 1
    return out


def edge_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance of (N, 2) points to the nearest edge of a closed (K, 2) polygon."""
    return _edge_distance(np.ascontiguousarray(points, dtype=np.float64),
                          np.ascontiguousarray(polygon, dtype=np.float64))


@njit(cache=True)
def _edge_distance(pts: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Compiled :func:`edge_distance` (same arithmetic, no (N, K, 2) temporaries)."""
    k = len(a)
    out = np.full(len(pts), np.inf)
    for e in range(k):
        ax, ay = a[e, 0], a[e, 1]
        bx, by = a[(e + 1) % k, 0] - ax, a[(e + 1) % k, 1] - ay
        length2 = max(bx * bx + by * by, 1e-18)
        for i in range(len(pts)):
            rx, ry = pts[i, 0] - ax, pts[i, 1] - ay
            t = min(max((rx * bx + ry * by) / length2, 0.0), 1.0)
            nx, ny = rx - t * bx, ry - t * by
            d = np.sqrt(nx * nx + ny * ny)
            if d < out[i]:
                out[i] = d
    return out


def inside_fraction(points: np.ndarray, centroid: np.ndarray, basis: np.ndarray,
                    hull: np.ndarray, margin: float = 0.0, sample: int = 500) -> float:
    """Fraction of (N, 3) points whose projection into a plane (centroid, (2, 3) in-plane
    basis) lies inside the plane's 2D hull, at least ``margin`` from its boundary (so
    that a wall standing on the floor's far edge does not count as inside); a strided
    sample keeps it cheap."""
    pts = np.asarray(points)[:: max(1, len(points) // sample)]
    if len(pts) == 0 or len(hull) < 3:
        return 0.0
    flat = (pts - centroid) @ basis.T
    inside = points_in_polygon(flat, hull)
    if margin > 0 and inside.any():
        inside[inside] = edge_distance(flat[inside], hull) >= margin
    return float(inside.mean())


def occluded_foot(points: np.ndarray, indices: np.ndarray, reach: int = 6,
                  margin: float = 0.02) -> float:
    """Fraction of a cluster's image columns whose lowest pixel is directly above
    (within ``reach`` pixels) a point nearer to the camera by ``margin`` metres.

    An object behind another shows no foot: the supported filter would drop it for not
    touching the plane although it stands on it. In an organized frame (camera upright,
    image down = world down) the pixels under its visible bottom edge then belong to the
    occluder, which is nearer; this is the evidence we accept in place of contact.
    """
    h, w = points.shape[:2]
    rows, cols = np.divmod(np.asarray(indices, dtype=np.int64), w)
    if len(rows) == 0:
        return 0.0
    order = np.lexsort((rows, cols))
    last = np.flatnonzero(np.append(np.diff(cols[order]) != 0, True))
    foot_r, foot_c = rows[order][last], cols[order][last]
    foot_z = points[foot_r, foot_c, 2]
    below = foot_r[:, None] + np.arange(1, reach + 1)[None, :]
    inside = below < h
    z_below = points[np.minimum(below, h - 1), foot_c[:, None], 2]
    nearer = inside & (z_below < foot_z[:, None] - margin)
    return float(nearer.any(axis=1).mean())
