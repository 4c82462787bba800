"""Per-point normals and curvature, oriented towards the sensor at the optical-frame origin.

Organized clouds (depth images) use an image-space method: the tangents at a pixel are
averaged central differences of the 3D points ``scale`` pixels to each side, sampled on
three rows (columns) so that the estimate is an average 3D gradient over a square window,
as PCL's ``AVERAGE_3D_GRADIENT`` integral-image normals do. Two choices make it robust on
Kinect-class data:

* depth-adaptive smoothing: the depth noise of a structured-light sensor grows with z**2
  while a pixel's footprint grows with z, so the angular noise of a fixed-pixel difference
  grows with z; the pixel scale grows linearly with depth to keep it constant;
* no normals across depth discontinuities: a sample whose depth differs from the centre's
  by more than ``max_depth_change * z`` per pixel of offset is dropped; a pixel left
  without a tangent in either direction gets no normal (NaN), which later keeps region
  growing from joining surfaces at different depths.

Curvature is the surface variation of the same samples about the centre point along the
estimated normal, ``n^T S n / trace(S)`` with ``S`` their scatter matrix: it equals PCL's
``lambda_min / (lambda_0 + lambda_1 + lambda_2)`` when ``n`` is the scatter's smallest
eigenvector (0 on a plane, up to 1/3 for isotropic scatter) and costs no eigen-solve.

The kernel walks each row in runs of pixels with the same stencil width, so that every
sample of a run sits at a fixed offset in padded x, y, z planes; the per-pixel code is
branch-free and LLVM vectorises it (see the note on its alias-check limits below). It
computes in float32 like its input: the offsets of nearby samples are exact differences
of float32 values, and the normals agree with float64 arithmetic to 2e-7 (on the 45 mOSD
frames, identical segmentations), at twice the vector width.

Unorganized clouds use k-nearest-neighbour PCA via Open3D, oriented towards the origin.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from objcat import runtime
from objcat.errors import InputError

_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}  # IEEE NaN semantics kept
# The stencil loop vectorises only under objcat.runtime.LLVM_OPTIONS; they must hold
# whenever these kernels compile (a kernel compiled without them is cached that way), so
# this module asks for them itself, for library users who did not call configure().
runtime.configure_llvm()
SURFEL_CHANNELS = 8
"""Surfel layout: x, y, z, nx, ny, nz, curvature, unused. One pixel's data shares a cache
line, which halves the memory traffic of region growing's scattered neighbour reads."""


@numba.njit(cache=True, inline="always", fastmath=_FAST)
def _pair(x: np.ndarray, y: np.ndarray, z: np.ndarray, ia: int, ib: int, cx: float,
          cy: float, cz: float, limit: float, bend: float
          ) -> tuple[int, float, float, float, float, float, float, float, float, float]:
    """Tangent (central difference of samples a and b, one-sided if one is missing) and
    the scatter terms of the samples about the centre; count 0 when both are missing.

    A sample is missing when its depth differs from the centre's by more than ``limit``
    (NaN: invalid or outside the image). A surface is locally linear in depth, so when the
    second difference ``|za + zb - 2 zc|`` exceeds ``bend`` one sample lies across a
    discontinuity: the one with the larger depth step is dropped (a slanted plane passes
    the first-order ``limit`` with big steps on both sides, a jump shows only on one).
    Loads first, then selects only: the caller's loop over pixels vectorises."""
    ax, ay, az = x[ia] - cx, y[ia] - cy, z[ia] - cz
    bx, by, bz = x[ib] - cx, y[ib] - cy, z[ib] - cz
    da, db = abs(az), abs(bz)
    ok_a, ok_b = da <= limit, db <= limit  # false for NaN
    jump = ok_a & ok_b & (abs(az + bz) > bend)
    a_far = da > db
    ok_a = ok_a & (not (jump & a_far))
    ok_b = ok_b & (not (jump & (not a_far)))
    zero = np.float32(0.0)
    ax, ay, az = (ax, ay, az) if ok_a else (zero, zero, zero)  # a zero offset adds nothing
    bx, by, bz = (bx, by, bz) if ok_b else (zero, zero, zero)
    scale = np.float32(1.0) if ok_a & ok_b else np.float32(2.0)
    return ((1 if ok_a | ok_b else 0), scale * (bx - ax), scale * (by - ay),
            scale * (bz - az), ax * ax + bx * bx, ax * ay + bx * by, ax * az + bx * bz,
            ay * ay + by * by, ay * az + by * bz, az * az + bz * bz)


_Z = np.float32(0.0)
_NO_SUMS = (0, _Z, _Z, _Z, 0, _Z, _Z, _Z, _Z, _Z, _Z, _Z, _Z, _Z)


@numba.njit(cache=True, inline="always", fastmath=_FAST)
def _pairs(sums: tuple, x: np.ndarray, y: np.ndarray, z: np.ndarray, i: int, j: np.uint64,
           k: int, s: int, half: int, wp: int, cx: float, cy: float, cz: float, tol: float
           ) -> tuple:
    """``sums`` (count, tangent of the horizontal pairs; the same of the vertical ones;
    scatter) plus the pair left/right of the centre on row ``k * half`` and the pair
    above/below it on column ``k * half``; the centre is at flat padded index i + j (i a
    run's first pixel, j unsigned; wp the padded width)."""
    nh, hx, hy, hz, nv, vx, vy, vz, sxx, sxy, sxz, syy, syz, szz = sums
    # bend: a jump, not a slant
    limit, bend = tol * np.float32(s + abs(k) * half), np.float32(2.0) * tol
    r = i + k * half * wp
    ok, dx, dy, dz, a0, a1, a2, a3, a4, a5 = _pair(
        x, y, z, np.uint64(r - s) + j, np.uint64(r + s) + j, cx, cy, cz, limit, bend)
    nh, hx, hy, hz = nh + ok, hx + dx, hy + dy, hz + dz
    sxx, sxy, sxz, syy, syz, szz = sxx + a0, sxy + a1, sxz + a2, syy + a3, syz + a4, szz + a5
    c = i + k * half
    ok, dx, dy, dz, a0, a1, a2, a3, a4, a5 = _pair(
        x, y, z, np.uint64(c - s * wp) + j, np.uint64(c + s * wp) + j, cx, cy, cz, limit, bend)
    nv, vx, vy, vz = nv + ok, vx + dx, vy + dy, vz + dz
    sxx, sxy, sxz, syy, syz, szz = sxx + a0, sxy + a1, sxz + a2, syy + a3, syz + a4, szz + a5
    return nh, hx, hy, hz, nv, vx, vy, vz, sxx, sxy, sxz, syy, syz, szz


@numba.njit(cache=True, inline="always", error_model="numpy", fastmath=_FAST)
def _write(o: np.ndarray, curv: np.ndarray, q: int, j: np.uint64, sums: tuple, cx: float,
           cy: float, cz: float) -> None:
    """Surfel q + j of the flat output (its curvature also in ``curv``) from the sums:
    normal = v x h facing the sensor, curvature = n^T S n / trace S; NaN normal and
    curvature without a tangent in both directions."""
    nh, hx, hy, hz, nv, vx, vy, vz, sxx, sxy, sxz, syy, syz, szz = sums
    nx = vy * hz - vz * hy
    ny = vz * hx - vx * hz
    nz = vx * hy - vy * hx
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    norm = -norm if nx * cx + ny * cy + nz * cz > np.float32(0.0) else norm  # face the sensor
    nx, ny, nz = nx / norm, ny / norm, nz / norm
    trace = sxx + syy + szz
    var = (nx * nx * sxx + ny * ny * syy + nz * nz * szz
           + np.float32(2.0) * (nx * ny * sxy + nx * nz * sxz + ny * nz * syz))
    curvature = var / trace if trace > np.float32(0.0) else np.float32(0.0)
    ok = (nh > 0) & (nv > 0) & (norm != np.float32(0.0))
    q0, q = q, np.uint64(SURFEL_CHANNELS * q) + np.uint64(SURFEL_CHANNELS) * j  # fixed stride
    u = np.uint64  # unsigned + signed would be float in numba: every offset unsigned
    o[q], o[q + u(1)], o[q + u(2)] = cx, cy, cz
    nan = np.float32(np.nan)
    o[q + u(3)] = nx if ok else nan
    o[q + u(4)] = ny if ok else nan
    o[q + u(5)] = nz if ok else nan
    o[q + u(6)] = curv[u(q0) + j] = curvature if ok else nan
    o[q + u(7)] = 0.0


@numba.njit(cache=True, inline="always", fastmath=_FAST)
def _centre(x: np.ndarray, y: np.ndarray, z: np.ndarray, i: int, j: np.uint64,
            max_depth_change: float) -> tuple[float, float, float, float]:
    """Point and depth tolerance of the centre pixel at flat index i + j (abs: tolerate
    clouds whose forward axis is -z)."""
    c = np.uint64(i) + j
    cz = z[c]
    return x[c], y[c], cz, np.float32(max_depth_change) * abs(cz)


@numba.njit(cache=True, error_model="numpy", fastmath=_FAST)
def _run(x: np.ndarray, y: np.ndarray, z: np.ndarray, o: np.ndarray, curv: np.ndarray,
         base: int,
         out_start: int, u0: int, u1: int, s: int, half: int, band: int, wp: int,
         max_depth_change: float) -> None:
    """Surfels of pixels u0..u1-1 of one row (flat start ``base`` in the padded planar
    input, surfel ``out_start`` in the flat outputs ``o`` and ``curv``), all with stencil
    half-width ``s``: every sample is at a fixed offset and the body has no branches.
    With the presets' ``band == 1`` the three sample rows are unrolled, so the loop over
    pixels vectorises; other bands loop over the rows."""
    # unsigned offsets from the run's first pixel: the indices are affine in the loop
    # counter without wraparound selects, so the loads and stores vectorise
    i, q = base + u0, out_start + u0
    if band == 1:  # a separate loop: a branch or inner loop in the body stops vectorising
        for u in range(u1 - u0):
            j = np.uint64(u)
            cx, cy, cz, tol = _centre(x, y, z, i, j, max_depth_change)
            sums = _pairs(_NO_SUMS, x, y, z, i, j, -1, s, half, wp, cx, cy, cz, tol)
            sums = _pairs(sums, x, y, z, i, j, 0, s, half, wp, cx, cy, cz, tol)
            sums = _pairs(sums, x, y, z, i, j, 1, s, half, wp, cx, cy, cz, tol)
            _write(o, curv, q, j, sums, cx, cy, cz)
        return
    for u in range(u1 - u0):
        j = np.uint64(u)
        cx, cy, cz, tol = _centre(x, y, z, i, j, max_depth_change)
        sums = _NO_SUMS
        for k in range(-band, band + 1):
            sums = _pairs(sums, x, y, z, i, j, k, s, half, wp, cx, cy, cz, tol)
        _write(o, curv, q, j, sums, cx, cy, cz)


@numba.njit(cache=True, inline="always")
def _stencil(z: float, scale_per_m: float, min_px: int, max_px: int) -> int:
    """Depth-adaptive stencil half-width (pixels) at depth z (finite)."""
    return min(max_px, max(min_px, int(scale_per_m * abs(z) + 0.5)))


@numba.njit(cache=True)
def _padded_planes(points: np.ndarray, pad: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat x, y, z planes of an (H, W, 3) cloud with a NaN border ``pad`` pixels wide:
    every stencil sample is then a plain load (outside the image it is NaN and fails the
    depth test like an invalid pixel). One pass over the points, each read once."""
    h, w = points.shape[0], points.shape[1]
    wp = w + 2 * pad
    planes = np.empty((3, (h + 2 * pad) * wp), dtype=np.float32)
    x, y, z = planes[0], planes[1], planes[2]
    nan = np.float32(np.nan)
    # the top rows and the first row's left border (all of it for an empty image)
    border = pad * wp + pad if h > 0 else planes.shape[1]
    x[:border] = nan
    y[:border] = nan
    z[:border] = nan
    for v in range(h):
        row = (v + pad) * wp + pad
        for u in range(w):
            x[row + u] = points[v, u, 0]
            y[row + u] = points[v, u, 1]
            z[row + u] = points[v, u, 2]
        # this row's right border and the next row's left one (or the bottom rows')
        tail = row + w + 2 * pad if v < h - 1 else planes.shape[1]
        x[row + w:tail] = nan
        y[row + w:tail] = nan
        z[row + w:tail] = nan
    return x, y, z


@numba.njit(cache=True, parallel=True, error_model="numpy", fastmath=_FAST)
def _organized_surfels(points: np.ndarray, scale_per_m: float, min_px: int, max_px: int,
                       max_depth_change: float, band: int) -> tuple[np.ndarray, np.ndarray]:
    h, w = points.shape[0], points.shape[1]
    pad = max(max_px, band * max(1, max_px // 2))  # the farthest sample offset
    wp = w + 2 * pad
    x, y, z = _padded_planes(points, pad)
    out = np.empty((h + 2, w + 2, SURFEL_CHANNELS), dtype=np.float32)
    out[0, :, :] = np.nan  # a one-pixel invalid border: neighbours need no bounds checks
    out[h + 1, :, :] = np.nan
    out[:, 0, :] = np.nan
    out[:, w + 1, :] = np.nan
    flat = out.reshape(-1)
    curvature = np.empty((h + 2) * (w + 2), dtype=np.float32)  # compact: for seed sorting
    grid = curvature.reshape(h + 2, w + 2)
    grid[0, :] = grid[h + 1, :] = grid[:, 0] = grid[:, w + 1] = np.nan
    for v in numba.prange(h):
        base = (v + pad) * wp + pad
        out_start = (v + 1) * (w + 2) + 1
        lead = _invalid_end(z, base, 0, w)  # a row-start hole: whole blocks skipped
        u = lead if lead == w else lead // _BLOCK * _BLOCK
        _invalid(x, y, z, flat, curvature, base, out_start, 0, u)
        while u < w:  # runs of equal stencil width (invalid pixels join any run)
            end = _invalid_end(z, base, u, w)
            s = _stencil(z[base + end], scale_per_m, min_px, max_px)
            last = end  # one past the run's last pixel with depth
            while end < w and (not z[base + end] == z[base + end] or _stencil(
                    z[base + end], scale_per_m, min_px, max_px) == s):
                if z[base + end] == z[base + end]:
                    last = end + 1
                end += 1
            # the run's trailing hole is cut off in whole blocks from its start, so that
            # each pixel with depth stays where it was in the vector loop (see _BLOCK)
            cut = -(-(last - u) // _BLOCK) * _BLOCK
            stop = u + cut if cut <= (end - u) // _BLOCK * _BLOCK else end
            _run(x, y, z, flat, curvature, base, out_start, u, stop, s, max(1, s // 2),
                 band, wp, max_depth_change)
            _invalid(x, y, z, flat, curvature, base, out_start, stop, end)
            u = end
    return out, curvature


#: Pixels without depth are written as such, not run through the stencil, in holes this
#: many pixels long (or longer, in whole multiples): a Kinect frame has 35-45 % of its
#: pixels in holes and out-of-range areas (mOSD learn), most in long ones, and the
#: stencil's result there is fixed (no tangent: NaN normal and curvature). Under fastmath
#: the vectorised loop body and its scalar remainder round differently in the last bit,
#: so a pixel with depth must keep its place relative to the vector steps of its run:
#: holes are cut from a run's start or end only in multiples of this block, a multiple of
#: every vector step (AVX2 or AVX-512 lanes times LLVM's unroll), which keeps every
#: surfel bit for bit as without the cut.
_BLOCK = 64


@numba.njit(cache=True, inline="always")
def _invalid_end(z: np.ndarray, base: int, u: int, w: int) -> int:
    """The first pixel at or after u of the row starting at ``base`` with a depth."""
    while u < w and not z[base + u] == z[base + u]:
        u += 1
    return u


@numba.njit(cache=True)
def _invalid(x: np.ndarray, y: np.ndarray, z: np.ndarray, o: np.ndarray, curv: np.ndarray,
             base: int, out_start: int, u0: int, u1: int) -> None:
    """Surfels of pixels u0..u1-1 without depth, exactly as :func:`_write` makes them
    there (the point as it is, NaN normal and curvature), without the stencil."""
    nan = np.float32(np.nan)
    for u in range(u0, u1):
        c, q = base + u, out_start + u
        k = SURFEL_CHANNELS * q
        o[k], o[k + 1], o[k + 2] = x[c], y[c], z[c]
        o[k + 3] = o[k + 4] = o[k + 5] = o[k + 6] = curv[q] = nan
        o[k + 7] = 0.0


def organized_surfels(points: np.ndarray, scale_per_m: float = 6.0, min_px: int = 2,
                      max_px: int = 12, max_depth_change: float = 0.02, band: int = 1
                      ) -> np.ndarray:
    """(H + 2, W + 2, 8) float32 surfels of an organized cloud: x, y, z, normal,
    curvature, 0, with a one-pixel NaN border (pixel (v, u) is surfel (v + 1, u + 1)).

    Parameters as for :func:`organized_normals`; the packed, padded layout is what region
    growing reads.
    """
    return organized_surfels_and_curvature(points, scale_per_m, min_px, max_px,
                                           max_depth_change, band)[0]


def organized_surfels_and_curvature(points: np.ndarray, scale_per_m: float = 6.0,
                                    min_px: int = 2, max_px: int = 12,
                                    max_depth_change: float = 0.02, band: int = 1
                                    ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`organized_surfels` and their curvature channel as a compact flat
    ((H + 2) * (W + 2),) array: region growing sorts its seeds by curvature, and reading
    one channel out of the 32-byte surfels costs a pass over all of them."""
    points = np.asarray(points, dtype=np.float32)
    if points.ndim != 3 or points.shape[-1] != 3:
        raise InputError("points", f"organized normals need (H, W, 3), got {points.shape}")
    if min_px < 1 or max_px < min_px:
        raise InputError("normals", f"need 1 <= min_px <= max_px, got {min_px}, {max_px}")
    if not scale_per_m > 0 or not max_depth_change > 0:
        raise InputError("normals", "scale_per_m and max_depth_change must be > 0")
    if band < 0:
        raise InputError("normals", f"band must be >= 0, got {band}")
    return _organized_surfels(np.ascontiguousarray(points), float(scale_per_m), int(min_px),
                              int(max_px), float(max_depth_change), int(band))


def organized_normals(points: np.ndarray, scale_per_m: float = 6.0, min_px: int = 2,
                      max_px: int = 12, max_depth_change: float = 0.02, band: int = 1
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Normals (H, W, 3) and curvature (H, W) of an organized (H, W, 3) cloud.

    scale_per_m:      half-width of the difference stencil in pixels per metre of depth
                      (6 -> 6 px at 1 m, 9 px at 1.5 m).
    min_px, max_px:   clamp of that half-width (pixels).
    max_depth_change: largest accepted depth difference between the centre and a sample,
                      as a fraction of the centre depth per pixel of offset (m/m/px).
    band:             sample pairs on 2 * band + 1 rows (columns) spaced half the
                      half-width apart; 0 uses the centre row (column) only.
    Pixels without a normal (invalid, isolated, or cut off by discontinuities) are NaN.
    """
    surfels = organized_surfels(points, scale_per_m, min_px, max_px, max_depth_change, band)
    return surfels[1:-1, 1:-1, 3:6], surfels[1:-1, 1:-1, 6]


def knn_normals(points: np.ndarray, k: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Normals (N, 3) and curvature (N,) of unorganized points by kNN PCA (Open3D).

    Invalid (NaN) points get NaN normals and curvature. Normals face the origin.
    """
    import open3d as o3d

    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if k < 3:
        raise InputError("normals", f"kNN normals need k >= 3, got {k}")
    valid = np.isfinite(points).all(axis=1)
    normals = np.full(points.shape, np.nan, dtype=np.float32)
    curvature = np.full(len(points), np.nan, dtype=np.float32)
    if valid.sum() < 3:
        return normals, curvature
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[valid]))
    search = o3d.geometry.KDTreeSearchParamKNN(knn=k)
    pcd.estimate_normals(search)
    pcd.orient_normals_towards_camera_location(np.zeros(3))
    pcd.estimate_covariances(search)
    eigenvalues = np.linalg.eigvalsh(np.asarray(pcd.covariances))
    trace = eigenvalues.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        curv = np.where(trace > 0, eigenvalues[:, 0] / trace, 0.0)
    normals[valid] = np.asarray(pcd.normals)
    curvature[valid] = np.clip(curv, 0.0, None)
    return normals, curvature


def knn_surfels(points: np.ndarray, k: int = 16) -> np.ndarray:
    """(N, 8) float32 surfels of unorganized points (layout of :func:`organized_surfels`)."""
    normals, curvature = knn_normals(points, k)
    surfels = np.zeros((len(normals), SURFEL_CHANNELS), dtype=np.float32)
    surfels[:, :3] = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    surfels[:, 3:6] = normals
    surfels[:, 6] = curvature
    return surfels
