"""Plane segmentation by region growing over normals (the PLOCRL paper's method), guarded.

Seeds are taken in order of increasing curvature. A region grows breadth-first to a
neighbour (pixel 4/8-neighbourhood on organized clouds, kNN graph otherwise) when

1. the angle between the two neighbours' normals is below ``angle_deg`` (the paper's
   criterion),
2. there is no depth jump between them (organized: ``max_depth_change`` of the depth per
   pixel; unorganized: a neighbour gap below ``knn_max_gap`` of the depth),
3. the neighbour's normal is within ``plane_angle_deg`` of the region's fitted plane and
   the neighbour lies within ``distance_base_m + distance_per_m2 * z**2`` of that plane.

Tests 2 and 3 keep regions from leaking across depth discontinuities and from creeping
round gently curved surfaces (where each neighbour pair looks flat). The region's plane is
refitted from running moments whenever the region has grown by half since the last fit,
so the guard costs a 3x3 eigen-solve only O(log n) times per region. Regions smaller
than ``min_region_size`` are dropped; their points neither seed nor join later regions
(so every point is grown over once: linear time). Finally, unassigned points next to
regions join the region whose plane is nearest among those whose tests 2 and 3 they
pass, with the distance tolerance scaled by ``absorb_distance`` and without test 1
(normals straddle the edges there), up to ``absorb_px`` steps out. Regions are numbered
by decreasing size; unassigned points keep -1.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.geometry.normals import (
    SURFEL_CHANNELS,
    knn_surfels,
    organized_surfels_and_curvature,
)
from objcat.geometry.plane import Plane
from objcat.geometry.plane_attributes import planes_from_labels
from objcat.segment.merge import merge_coplanar
from objcat.segment.params import KINECT_PARAMS, SegmentationParams

FREE = -1  # no region
DROPPED = -2  # grown into a region that was too small: may join another, never seeds one

_SEED_BINS = 1024


@dataclass(frozen=True, eq=False)
class Segmentation:
    """The planes of one cloud.

    labels:    int32 with the cloud's leading shape: region number, -1 where unassigned.
    planes:    one :class:`~objcat.geometry.plane.Plane` per region; ``planes[k].index == k``.
    timings_ms: wall-clock milliseconds of the stages (normals, region_growing,
               attributes, total).
    """

    labels: np.ndarray
    planes: list[Plane]
    timings_ms: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The ``objcat segment --json`` object: planes and stage timings."""
        keys = ("id", "normal", "offset", "centroid", "count", "indices", "bbox",
                "hull_diameter", "hull_width", "rms")
        planes = []
        for plane in self.planes:
            full = plane.to_dict()
            planes.append({k: full[k] for k in keys})
        return {"planes": planes, "ms": dict(self.timings_ms)}


# --------------------------------------------------------------------------- kernels
@intrinsic
def _prefetch(typingctx, array, index):
    """Hint the CPU to fetch ``array[index]`` into cache (``llvm.prefetch``: no effect on
    results, no fault for any address)."""
    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        view = context.make_array(array_type)(context, builder, args[0])
        byte_pointer = ir.IntType(8).as_pointer()
        pointer = builder.bitcast(builder.gep(view.data, [args[1]]), byte_pointer)
        i32 = ir.IntType(32)
        function = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [byte_pointer, i32, i32, i32]),
            "llvm.prefetch.p0")
        builder.call(function, [pointer, i32(0), i32(3), i32(1)])  # read, keep, data
        return context.get_dummy_value()
    return types.void(array, types.intp), codegen


@numba.njit(cache=True)
def _seed_order(curvature: np.ndarray, max_curvature: float) -> np.ndarray:
    """Flat indices of points with a normal and curvature <= max, by increasing curvature
    (counting sort into bins: O(n), stable, so ties keep raster order). Binning is
    branch-free (it vectorises) and the histogram is kept four times over, one per
    residue of the index mod 4: neighbours mostly share a bin, and one counter would
    make every increment wait for the previous one."""
    n = curvature.shape[0]
    bins = np.empty(n, dtype=np.int16)
    scale = _SEED_BINS / max_curvature
    for i in range(n):
        c = curvature[i]
        seed = c <= max_curvature  # false for NaN: no normal
        b = min(int(c * scale if seed else 0.0), _SEED_BINS - 1)
        bins[i] = b if seed else -1
    partial = np.zeros((4, _SEED_BINS + 1), dtype=np.int64)  # column 0 counts non-seeds
    for i in range(n):
        partial[i % 4, bins[i] + 1] += 1
    counts = np.zeros(_SEED_BINS + 1, dtype=np.int64)
    for b in range(_SEED_BINS):
        counts[b + 1] = (counts[b] + partial[0, b + 1] + partial[1, b + 1]
                         + partial[2, b + 1] + partial[3, b + 1])
    order = np.empty(counts[_SEED_BINS], dtype=np.int32)
    for i in range(n):
        b = bins[i]
        if b >= 0:
            order[counts[b]] = i
            counts[b] += 1
    return order


@numba.njit(cache=True)
def _smallest_eigenvector(a00: float, a01: float, a02: float, a11: float, a12: float,
                          a22: float) -> tuple[bool, float, float, float]:
    """Unit eigenvector of the smallest eigenvalue of a symmetric 3x3 matrix, in closed
    form (trigonometric eigenvalue, then the largest cross product of two rows of
    A - lambda I): no LAPACK call and no allocation, as growing refits hundreds of small
    regions per frame. False when the eigenvalue is not simple (degenerate points)."""
    q = (a00 + a11 + a22) / 3.0
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1) / 6.0)
    if p <= 0.0:
        return False, 0.0, 0.0, 0.0
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    r = min(1.0, max(-1.0, det / (2.0 * p * p * p)))
    lam = q + 2.0 * p * math.cos(math.acos(r) / 3.0 + 2.0 * math.pi / 3.0)
    r00, r11, r22 = a00 - lam, a11 - lam, a22 - lam
    best = 0.0
    vx = vy = vz = 0.0
    for k in range(3):  # rows (0, 1), (0, 2), (1, 2) of A - lambda I
        if k == 0:
            ux, uy, uz = a01 * a12 - a02 * r11, a02 * a01 - r00 * a12, r00 * r11 - a01 * a01
        elif k == 1:
            ux, uy, uz = a01 * r22 - a02 * a12, a02 * a02 - r00 * r22, r00 * a12 - a01 * a02
        else:
            ux, uy, uz = r11 * r22 - a12 * a12, a12 * a02 - a01 * r22, a01 * a12 - r11 * a02
        norm = ux * ux + uy * uy + uz * uz
        if norm > best:
            best, vx, vy, vz = norm, ux, uy, uz
    if best <= 1e-30 * (p * p) ** 2:
        return False, 0.0, 0.0, 0.0
    scale = 1.0 / math.sqrt(best)
    return True, vx * scale, vy * scale, vz * scale


@numba.njit(cache=True)
def _fit(m: np.ndarray, ref: np.ndarray, plane: np.ndarray) -> None:
    """plane[:3] = unit normal towards the origin, plane[3] = offset, from moments."""
    n = m[0]
    mx, my, mz = m[1] / n, m[2] / n, m[3] / n
    ok, nx, ny, nz = _smallest_eigenvector(
        m[4] / n - mx * mx, m[5] / n - mx * my, m[6] / n - mx * mz, m[7] / n - my * my,
        m[8] / n - my * mz, m[9] / n - mz * mz)
    if not ok:  # degenerate (collinear) points: keep the previous plane
        return
    cx, cy, cz = ref[0] + mx, ref[1] + my, ref[2] + mz
    if nx * cx + ny * cy + nz * cz > 0.0:
        nx, ny, nz = -nx, -ny, -nz
    plane[0], plane[1], plane[2] = nx, ny, nz
    plane[3] = -(nx * cx + ny * cy + nz * cz)


@numba.njit(cache=True, inline="always")
def _fits_plane(sf: np.ndarray, q: int, plane: np.ndarray, cos_plane: float,
                dist_base: float, dist_quad: float) -> bool:
    """Surfel q lies near the plane and (if it has one) its normal is close to the plane's."""
    x, y, z = sf[q, 0], sf[q, 1], sf[q, 2]
    dist = abs(plane[0] * x + plane[1] * y + plane[2] * z + plane[3])
    if dist > dist_base + dist_quad * z * z:
        return False
    nx, ny, nz = sf[q, 3], sf[q, 4], sf[q, 5]
    if nx != nx:
        return True  # no normal (a rim point): distance alone decides
    return abs(plane[0] * nx + plane[1] * ny + plane[2] * nz) >= cos_plane


@numba.njit(cache=True, inline="always")
def _distance(sf: np.ndarray, q: int, planes: np.ndarray, region: int) -> float:
    """Distance (m) of surfel q from the plane of a region."""
    return abs(planes[region, 0] * sf[q, 0] + planes[region, 1] * sf[q, 1]
               + planes[region, 2] * sf[q, 2] + planes[region, 3])


@numba.njit(cache=True, inline="always")
def _neighbours(i: int, w: int, eight: bool, graph: np.ndarray, out: np.ndarray) -> int:
    """Neighbours of point i: pixel neighbourhood on a padded grid ``w`` wide (w > 0; the
    invalid border makes bounds checks unnecessary), else row i of the kNN graph."""
    if w > 0:
        out[0], out[1], out[2], out[3] = i - 1, i + 1, i - w, i + w
        if not eight:
            return 4
        out[4], out[5], out[6], out[7] = i - w - 1, i - w + 1, i + w - 1, i + w + 1
        return 8
    k = 0
    for j in range(graph.shape[1]):
        q = graph[i, j]
        if q >= 0 and q != i:
            out[k] = q
            k += 1
    return k


@numba.njit(cache=True, inline="always")
def _connected(sf: np.ndarray, p: int, q: int, organized: bool, gap: float) -> bool:
    """No discontinuity between neighbours p and q (depth step or kNN gap)."""
    zp = sf[p, 2]
    if organized:
        return abs(sf[q, 2] - zp) <= gap * abs(zp)  # false for NaN
    dx, dy, dz = sf[q, 0] - sf[p, 0], sf[q, 1] - sf[p, 1], sf[q, 2] - zp
    return dx * dx + dy * dy + dz * dz <= (gap * zp) ** 2  # (gap * |z|) squared


@numba.njit(cache=True)
def _grow(sf: np.ndarray, curvature: np.ndarray, w: int, graph: np.ndarray, eight: bool,
          gap: float, cos_angle: float, cos_plane: float, dist_base: float, dist_quad: float,
          max_seed_curvature: float, min_size: int
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Region labels (flat int32, in creation order; DROPPED for too-small regions), the
    regions' planes (n, d), sizes and number. The growing region's moments and plane live
    in local variables: this loop runs once per point and is the hot path."""
    n = sf.shape[0]
    organized = w > 0
    labels = np.full(n, FREE, dtype=np.int32)
    queue = np.empty(n, dtype=np.int32)
    nbr = np.empty(max(8, graph.shape[1]), dtype=np.int64)
    m = np.zeros(10)
    ref = np.zeros(3)
    plane = np.zeros(4)
    planes = np.zeros((16, 4))
    sizes = np.zeros(16, dtype=np.int64)
    n_regions = 0
    for seed in _seed_order(curvature, max_seed_curvature):
        if labels[seed] != FREE:
            continue
        region = n_regions
        rx, ry, rz = sf[seed, 0], sf[seed, 1], sf[seed, 2]
        ref[0], ref[1], ref[2] = rx, ry, rz
        a, b, c = sf[seed, 3], sf[seed, 4], sf[seed, 5]
        d = -(a * rx + b * ry + c * rz)
        m0 = 1.0
        m1 = m2 = m3 = m4 = m5 = m6 = m7 = m8 = m9 = 0.0
        labels[seed] = region
        queue[0] = seed
        head, tail = 0, 1
        refit_at = 8
        while head < tail:
            p = queue[head]
            head += 1
            px, py, pz = sf[p, 3], sf[p, 4], sf[p, 5]
            for j in range(_neighbours(p, w, eight, graph, nbr)):
                q = nbr[j]
                if labels[q] != FREE:
                    continue
                nx, ny, nz = sf[q, 3], sf[q, 4], sf[q, 5]
                if not px * nx + py * ny + pz * nz >= cos_angle:
                    continue  # also rejects a NaN normal
                if not _connected(sf, p, q, organized, gap):
                    continue
                x, y, z = sf[q, 0], sf[q, 1], sf[q, 2]
                if abs(a * x + b * y + c * z + d) > dist_base + dist_quad * z * z:
                    continue
                if abs(a * nx + b * ny + c * nz) < cos_plane:
                    continue
                labels[q] = region
                queue[tail] = q
                tail += 1
                if organized:  # q's neighbours are read one ring later: fetch them now
                    _prefetch(sf, q * SURFEL_CHANNELS + w * SURFEL_CHANNELS)
                    _prefetch(sf, q * SURFEL_CHANNELS - w * SURFEL_CHANNELS)
                dx, dy, dz = x - rx, y - ry, z - rz
                m0 += 1.0
                m1 += dx
                m2 += dy
                m3 += dz
                m4 += dx * dx
                m5 += dx * dy
                m6 += dx * dz
                m7 += dy * dy
                m8 += dy * dz
                m9 += dz * dz
                if tail >= refit_at:
                    m[0], m[1], m[2], m[3], m[4] = m0, m1, m2, m3, m4
                    m[5], m[6], m[7], m[8], m[9] = m5, m6, m7, m8, m9
                    _fit(m, ref, plane)
                    a, b, c, d = plane[0], plane[1], plane[2], plane[3]
                    refit_at = tail + tail // 2
        if tail < min_size:
            for k in range(tail):
                labels[queue[k]] = DROPPED
            continue
        m[0], m[1], m[2], m[3], m[4] = m0, m1, m2, m3, m4
        m[5], m[6], m[7], m[8], m[9] = m5, m6, m7, m8, m9
        if n_regions == planes.shape[0]:
            planes = np.concatenate((planes, np.zeros_like(planes)))
            sizes = np.concatenate((sizes, np.zeros_like(sizes)))
        _fit(m, ref, planes[region])
        sizes[region] = tail
        n_regions += 1
    return labels, planes[:n_regions], sizes[:n_regions], n_regions


@numba.njit(cache=True)
def _absorb(sf: np.ndarray, labels: np.ndarray, planes: np.ndarray, sizes: np.ndarray,
            w: int, graph: np.ndarray, eight: bool, gap: float, cos_plane: float,
            dist_base: float, dist_quad: float, absorb_steps: int) -> None:
    """Unassigned points join a neighbouring region that they fit, ring by ring."""
    n = sf.shape[0]
    organized = w > 0
    queue = np.empty(n, dtype=np.int32)
    nbr = np.empty(max(8, graph.shape[1]), dtype=np.int64)
    around = np.empty_like(nbr)
    tail = 0
    for i in range(n if absorb_steps > 0 else 0):
        if labels[i] < 0 or (organized and not eight and labels[i - 1] >= 0
                             and labels[i + 1] >= 0 and labels[i - w] >= 0
                             and labels[i + w] >= 0):
            continue  # the bulk: unassigned, or inside a region (no pixel neighbour free)
        for j in range(_neighbours(i, w, eight, graph, nbr)):
            if labels[nbr[j]] < 0 and sf[nbr[j], 2] == sf[nbr[j], 2]:
                queue[tail] = i
                tail += 1
                break
    head = 0
    for _ in range(absorb_steps):
        ring_end = tail
        while head < ring_end:
            p = queue[head]
            head += 1
            for j in range(_neighbours(p, w, eight, graph, nbr)):
                q = nbr[j]
                if labels[q] >= 0 or not sf[q, 2] == sf[q, 2]:
                    continue
                # q joins the nearest plane among the regions it touches (not the first)
                best, best_dist = -1, np.inf
                for k in range(_neighbours(q, w, eight, graph, around)):
                    r = around[k]
                    region = labels[r]
                    if region < 0 or not _connected(sf, r, q, organized, gap):
                        continue
                    if not _fits_plane(sf, q, planes[region], cos_plane, dist_base, dist_quad):
                        continue
                    dist = _distance(sf, q, planes, region)
                    if dist < best_dist:
                        best, best_dist = region, dist
                if best < 0:
                    continue
                labels[q] = best
                sizes[best] += 1
                queue[tail] = q
                tail += 1
                if organized:  # as in growing: the next ring's reads
                    _prefetch(sf, q * SURFEL_CHANNELS + w * SURFEL_CHANNELS)
                    _prefetch(sf, q * SURFEL_CHANNELS - w * SURFEL_CHANNELS)


@numba.njit(cache=True)
def _renumbered(labels: np.ndarray, sizes: np.ndarray, height: int, width: int
                ) -> np.ndarray:
    """Labels with regions numbered by decreasing size (ties: creation order), the rest
    -1; organized clouds (height > 0) lose the one-pixel border of the padded grid in the
    same pass, giving (height, width)."""
    n_regions = sizes.shape[0]
    rank = np.argsort(-sizes[:n_regions], kind="mergesort")
    new = np.empty(n_regions, dtype=np.int32)
    for k in range(n_regions):
        new[rank[k]] = k
    if height == 0:
        out = np.empty(labels.shape[0], dtype=np.int32)
        height, width, pad = 1, labels.shape[0], 0
    else:
        out = np.empty(height * width, dtype=np.int32)
        pad = 1
    for v in range(height):
        row = (v + pad) * (width + 2 * pad) + pad
        for u in range(width):
            lab = labels[row + u]
            out[v * width + u] = new[lab] if lab >= 0 else FREE
    return out


# --------------------------------------------------------------------------- API
def _knn_graph(points: np.ndarray, k: int) -> np.ndarray:
    """(N, k) neighbour indices of the valid points (-1 for invalid rows)."""
    from scipy.spatial import cKDTree

    valid = np.flatnonzero(np.isfinite(points).all(axis=1))
    graph = np.full((len(points), k), -1, dtype=np.int64)
    if len(valid) > 1:
        tree = cKDTree(points[valid])
        _, nearest = tree.query(points[valid], k=min(k + 1, len(valid)), workers=-1)
        nearest = nearest[:, 1:]  # drop the point itself
        graph[valid, : nearest.shape[1]] = valid[nearest]
    return graph


def segment_planes(cloud: Cloud, params: SegmentationParams = KINECT_PARAMS,
                   scene: int | str = 0, *, clock: Callable[[], float] = time.perf_counter
                   ) -> Segmentation:
    """Planar regions of a cloud with their :class:`Plane` attributes.

    Organized clouds use image-space normals and pixel neighbourhoods; unorganized ones
    kNN normals (Open3D) and a kNN graph. An empty or all-NaN cloud gives no planes.
    Plane ids are ``pl<scene>_<k>``. ``clock`` is the time source of ``timings_ms``
    (wall clock; ``time.thread_time`` gives single-thread CPU time on a busy machine).
    """
    if not isinstance(cloud, Cloud):
        raise InputError("cloud", f"expected a Cloud, got {type(cloud).__name__}")
    if not isinstance(params, SegmentationParams):
        raise InputError("params", f"expected SegmentationParams, got {type(params).__name__}")
    start = clock()
    points = cloud.points
    labels, t_normals = _plane_labels(cloud, params, clock)
    t_grow = clock()
    planes = planes_from_labels(points, labels, scene)
    if params.merge_angle_deg > 0:
        merged = merge_coplanar(labels, planes, params)
        if merged is not labels:
            labels = merged
            planes = planes_from_labels(points, labels, scene)
    t_end = clock()
    timings = {
        "normals": (t_normals - start) * 1e3,
        "region_growing": (t_grow - t_normals) * 1e3,
        "attributes": (t_end - t_grow) * 1e3,
        "total": (t_end - start) * 1e3,
    }
    return Segmentation(labels=labels, planes=planes, timings_ms=timings)


def plane_labels(cloud: Cloud, params: SegmentationParams = KINECT_PARAMS) -> np.ndarray:
    """Only the label image of :func:`segment_planes` (region number per point, -1 where
    none), without the planes' attributes (and before ``merge_angle_deg``'s coplanar
    merge): what object segmentation needs of it."""
    if not isinstance(cloud, Cloud):
        raise InputError("cloud", f"expected a Cloud, got {type(cloud).__name__}")
    return _plane_labels(cloud, params, time.perf_counter)[0]


def _plane_labels(cloud: Cloud, params: SegmentationParams, clock: Callable[[], float]
                  ) -> tuple[np.ndarray, float]:
    """Region labels (cloud's leading shape) and the clock reading after the normals."""
    points = cloud.points
    if cloud.is_organized:
        surfels, curvature = organized_surfels_and_curvature(
            points, params.normal_scale_per_m, params.normal_min_px, params.normal_max_px,
            params.max_depth_change, params.normal_band)
        w = cloud.shape[1] + 2  # the padded grid
        graph = np.zeros((0, 0), dtype=np.int64)
        gap = params.max_depth_change
        t_normals = clock()
    else:
        surfels = knn_surfels(points, params.knn)
        curvature = np.ascontiguousarray(surfels[:, 6])
        t_normals = clock()
        w = 0
        graph = _knn_graph(points.astype(np.float64), params.knn)
        gap = params.knn_max_gap
    flat = surfels.reshape(-1, SURFEL_CHANNELS)
    cos_plane = math.cos(math.radians(params.plane_angle_deg))
    labels, planes, sizes, _ = _grow(
        flat, curvature, w, graph, params.eight_connected, gap,
        math.cos(math.radians(params.angle_deg)), cos_plane, params.distance_base_m,
        params.distance_per_m2, params.max_seed_curvature, params.min_region_size)
    if params.absorb_px:
        _absorb(flat, labels, planes, sizes, w, graph, params.eight_connected, gap,
                cos_plane, params.absorb_distance * params.distance_base_m,
                params.absorb_distance * params.distance_per_m2, params.absorb_px)
    height, width = cloud.shape if cloud.is_organized else (0, 0)
    labels = _renumbered(labels, sizes, height, width).reshape(cloud.shape)
    return labels, t_normals
