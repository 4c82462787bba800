"""All planes of a label image at once: the fast path behind ``plane_from_points``.

Fitting each region separately (a covariance, a hull of every point) costs milliseconds
per plane; here one compiled pass over the label image gathers every region's moments,
bounding box and, for organized clouds, its end pixels on every row and column. The
normal, offset and RMS residual follow exactly from the moments (``rms**2`` is the
smallest covariance eigenvalue). The convex hull is taken of those end pixels only: on
a depth image the points of one region's row lie on the line where the plane meets that
row's plane of viewing rays, so the row's end pixels already span the row (columns
likewise), and the hull of the ends equals the hull of all points up to the noise of
the points off the plane (about a millimetre on Kinect data). Semantics and fields are
those of :func:`objcat.geometry.plane.plane_from_points`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from objcat.geometry.plane import Plane, plane_id


@numba.njit(cache=True)
def _moments(points: np.ndarray, labels: np.ndarray, n_labels: int, height: int, width: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per label: [count, sum x,y,z, sum xx,xy,xz,yy,yz,zz] relative to a reference
    point, the reference, bbox (min, max), and the flat index of the first and last pixel
    of every row and column (-1 where the region is absent). Unorganized: height = 0.

    Labels come in runs along a row, so sums gather in local variables (registers) over a
    run and reach the per-label arrays once per run, not once per point."""
    m = np.zeros((n_labels, 10))
    ref = np.full((n_labels, 3), np.nan)
    box = np.empty((n_labels, 6))
    box[:, :3] = np.inf
    box[:, 3:] = -np.inf
    rows = np.full((n_labels, max(height, 1), 2), -1, dtype=np.int64)
    cols = np.full((n_labels, max(width, 1), 2), -1, dtype=np.int64)
    n = labels.shape[0]
    row_len = width if height > 0 else max(n, 1)
    for start in range(0, n, row_len):
        r = start // row_len
        end = min(start + row_len, n)
        i = start
        while i < end:
            lab = labels[i]
            if lab < 0:
                i += 1
                continue
            if ref[lab, 0] != ref[lab, 0]:
                ref[lab, 0], ref[lab, 1], ref[lab, 2] = points[i, 0], points[i, 1], points[i, 2]
            rx, ry, rz = ref[lab, 0], ref[lab, 1], ref[lab, 2]
            if height > 0 and rows[lab, r, 0] < 0:
                rows[lab, r, 0] = i  # raster order: the first hit is the leftmost
            count = sx = sy = sz = sxx = sxy = sxz = syy = syz = szz = 0.0
            x0 = y0 = z0 = np.inf
            x1 = y1 = z1 = -np.inf
            while i < end and labels[i] == lab:  # one run
                x, y, z = points[i, 0], points[i, 1], points[i, 2]
                dx, dy, dz = x - rx, y - ry, z - rz
                count += 1.0
                sx, sy, sz = sx + dx, sy + dy, sz + dz
                sxx, sxy, sxz = sxx + dx * dx, sxy + dx * dy, sxz + dx * dz
                syy, syz, szz = syy + dy * dy, syz + dy * dz, szz + dz * dz
                x0, y0, z0 = min(x0, x), min(y0, y), min(z0, z)
                x1, y1, z1 = max(x1, x), max(y1, y), max(z1, z)
                if height > 0:
                    c = i - start
                    if cols[lab, c, 0] < 0:
                        cols[lab, c, 0] = i
                    cols[lab, c, 1] = i
                i += 1
            if height > 0:
                rows[lab, r, 1] = i - 1
            m[lab, 0] += count
            m[lab, 1] += sx
            m[lab, 2] += sy
            m[lab, 3] += sz
            m[lab, 4] += sxx
            m[lab, 5] += sxy
            m[lab, 6] += sxz
            m[lab, 7] += syy
            m[lab, 8] += syz
            m[lab, 9] += szz
            box[lab, 0], box[lab, 1] = min(box[lab, 0], x0), min(box[lab, 1], y0)
            box[lab, 2], box[lab, 3] = min(box[lab, 2], z0), max(box[lab, 3], x1)
            box[lab, 4], box[lab, 5] = max(box[lab, 4], y1), max(box[lab, 5], z1)
    rows_cols = np.concatenate((rows.reshape(n_labels, -1), cols.reshape(n_labels, -1)),
                               axis=1)
    return m, ref, box, rows_cols


@numba.njit(cache=True)
def _cross(o0: float, o1: float, a0: float, a1: float, b0: float, b1: float) -> float:
    return (a0 - o0) * (b1 - o1) - (a1 - o1) * (b0 - o0)


@numba.njit(cache=True)
def hull_measures_fast(points_2d: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    """Convex hull (counter-clockwise), diameter, minimum width and area of 2D points.

    Andrew's monotone chain; same results as :func:`objcat.geometry.plane.hull_measures`
    (degenerate input: the segment between the extremes, width and area 0).
    """
    n = points_2d.shape[0]
    if n == 0:
        return np.zeros((0, 2)), 0.0, 0.0, 0.0
    order = np.argsort(points_2d[:, 0])
    p = points_2d[order]
    start = 0
    for i in range(1, n + 1):  # runs of equal x: by y (insertion sort; runs are short)
        if i < n and p[i, 0] == p[start, 0]:
            continue
        for j in range(start + 1, i):
            key_y = p[j, 1]
            k = j - 1
            while k >= start and p[k, 1] > key_y:
                p[k + 1, 1] = p[k, 1]
                k -= 1
            p[k + 1, 1] = key_y
        start = i
    hull = np.empty((2 * n + 1, 2))
    k = 0
    for i in range(n):  # lower chain
        while k >= 2 and _cross(hull[k - 2, 0], hull[k - 2, 1], hull[k - 1, 0], hull[k - 1, 1],
                                p[i, 0], p[i, 1]) <= 0.0:
            k -= 1
        hull[k] = p[i]
        k += 1
    lower = k + 1
    for i in range(n - 2, -1, -1):  # upper chain
        while k >= lower and _cross(hull[k - 2, 0], hull[k - 2, 1], hull[k - 1, 0],
                                    hull[k - 1, 1], p[i, 0], p[i, 1]) <= 0.0:
            k -= 1
        hull[k] = p[i]
        k += 1
    k = max(k - 1, 1)
    hull = hull[:k].copy()
    if k < 3:
        ends = np.empty((2, 2))
        ends[0] = p[0]
        ends[1] = p[n - 1]
        return ends, math.hypot(p[n - 1, 0] - p[0, 0], p[n - 1, 1] - p[0, 1]), 0.0, 0.0
    diameter = 0.0
    for i in range(k):
        for j in range(i + 1, k):
            diameter = max(diameter, math.hypot(hull[i, 0] - hull[j, 0],
                                                hull[i, 1] - hull[j, 1]))
    width = np.inf
    area = 0.0
    for i in range(k):
        j = (i + 1) % k
        ex, ey = hull[j, 0] - hull[i, 0], hull[j, 1] - hull[i, 1]
        area += hull[i, 0] * hull[j, 1] - hull[j, 0] * hull[i, 1]
        length = math.hypot(ex, ey)
        if length == 0.0:
            continue
        nx, ny = -ey / length, ex / length
        lo, hi = np.inf, -np.inf
        for q in range(k):
            s = hull[q, 0] * nx + hull[q, 1] * ny
            lo, hi = min(lo, s), max(hi, s)
        width = min(width, hi - lo)
    return hull, diameter, width, 0.5 * abs(area)


@numba.njit(cache=True)
def _group_indices(labels: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Counting sort: flat indices grouped by label (ascending within each), and offsets."""
    n_labels = counts.shape[0]
    starts = np.zeros(n_labels + 1, dtype=np.int64)
    for i in range(n_labels):
        starts[i + 1] = starts[i] + int(counts[i])
    fill = starts[:-1].copy()
    order = np.empty(starts[n_labels], dtype=np.int64)
    n = labels.shape[0]
    i = 0
    while i < n:  # by runs of equal labels: one block write each, no per-point counter
        lab = labels[i]
        end = i + 1
        while end < n and labels[end] == lab:
            end += 1
        if lab >= 0:
            at = fill[lab]
            for j in range(end - i):
                order[at + j] = i + j
            fill[lab] = at + end - i
        i = end
    return order, starts


@numba.njit(cache=True)
def _basis(n: np.ndarray) -> np.ndarray:
    """Same axes as :func:`objcat.geometry.plane.plane_basis`."""
    if abs(n[1]) < 0.9:
        helper = np.array([0.0, 1.0, 0.0])
    else:
        helper = np.array([1.0, 0.0, 0.0])
    u = np.cross(helper, n)
    u /= np.sqrt((u**2).sum())
    out = np.empty((2, 3))
    out[0] = u
    out[1] = np.cross(n, u)
    return out


@numba.njit(cache=True)
def _hulls(points: np.ndarray, normals: np.ndarray, centroids: np.ndarray, rows: np.ndarray,
           order: np.ndarray, starts: np.ndarray, organized: bool
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every plane's basis, 2D hull (concatenated, with offsets) and (diameter, width,
    area); organized clouds take the hull of the row and column extremes only (``rows``
    holds their flat indices per plane, -1 for none)."""
    k_planes = normals.shape[0]
    bases = np.empty((k_planes, 2, 3))
    measures = np.empty((k_planes, 3))
    hull_starts = np.zeros(k_planes + 1, dtype=np.int64)
    capacity = rows.size + 2 * k_planes if organized else order.shape[0] + 2 * k_planes
    flat = np.empty((capacity, 2))  # every hull, back to back (hulls never outgrow input)
    for k in range(k_planes):
        if organized:
            candidates = rows[k][rows[k] >= 0]
        else:
            candidates = order[starts[k]:starts[k + 1]]
        basis = _basis(normals[k])
        projected = np.empty((candidates.shape[0], 2))
        for i in range(candidates.shape[0]):
            j = candidates[i]
            dx = points[j, 0] - centroids[k, 0]
            dy = points[j, 1] - centroids[k, 1]
            dz = points[j, 2] - centroids[k, 2]
            projected[i, 0] = dx * basis[0, 0] + dy * basis[0, 1] + dz * basis[0, 2]
            projected[i, 1] = dx * basis[1, 0] + dy * basis[1, 1] + dz * basis[1, 2]
        hull, diameter, width, area = hull_measures_fast(projected)
        bases[k] = basis
        measures[k, 0], measures[k, 1], measures[k, 2] = diameter, width, area
        hull_starts[k + 1] = hull_starts[k] + hull.shape[0]
        flat[hull_starts[k]:hull_starts[k + 1]] = hull
    return bases, flat[:hull_starts[k_planes]].copy(), hull_starts, measures


def planes_from_labels(points: np.ndarray, labels: np.ndarray, scene: int | str = 0
                       ) -> list[Plane]:
    """One :class:`Plane` per label value 0..K-1 of ``labels`` (-1 = no plane).

    ``points`` is the cloud's (H, W, 3) or (N, 3) array and ``labels`` has its leading
    shape; plane ``k`` gets index ``k``, id ``pl<scene>_<k>`` and the flat row-major
    indices of its points. Labels must be numbered without gaps.
    """
    organized = points.ndim == 3
    height, width = points.shape[:2] if organized else (0, 0)
    flat_points = np.ascontiguousarray(points.reshape(-1, 3), dtype=np.float32)
    flat_labels = np.ascontiguousarray(labels.reshape(-1), dtype=np.int32)
    n_labels = int(flat_labels.max()) + 1 if flat_labels.size else 0
    if n_labels <= 0:
        return []
    m, ref, box, rows = _moments(flat_points, flat_labels, n_labels, height, width)
    order, starts = _group_indices(flat_labels, m[:, 0])
    count = m[:, 0]
    mean = m[:, 1:4] / count[:, None]
    second = m[:, [4, 5, 6, 5, 7, 8, 6, 8, 9]].reshape(-1, 3, 3) / count[:, None, None]
    covariance = second - mean[:, :, None] * mean[:, None, :]
    eigenvalues, eigenvectors = np.linalg.eigh(covariance)
    centroids = ref + mean
    normals = eigenvectors[:, :, 0].copy()
    flip = np.einsum("ij,ij->i", normals, centroids) > 0  # the sensor sits at the origin
    normals[flip] *= -1.0
    bases, hulls, hull_starts, measures = _hulls(
        flat_points, normals, centroids, rows, order, starts, organized)
    rms = np.sqrt(np.maximum(eigenvalues[:, 0], 0.0))
    offsets = -np.einsum("ij,ij->i", normals, centroids)
    box_min, box_max = box[:, :3].astype(np.float32), box[:, 3:].astype(np.float32)
    return [
        Plane(id=plane_id(scene, k), index=k, normal=normals[k], offset=float(offsets[k]),
              centroid=centroids[k], indices=order[starts[k]:starts[k + 1]],
              rms=float(rms[k]), bbox_min=box_min[k], bbox_max=box_max[k], basis=bases[k],
              hull=hulls[hull_starts[k]:hull_starts[k + 1]],
              hull_diameter=float(measures[k, 0]), hull_width=float(measures[k, 1]),
              area=float(measures[k, 2]))
        for k in range(n_labels)
    ]
