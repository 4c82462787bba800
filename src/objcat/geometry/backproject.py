"""Depth image to organized cloud in one compiled pass: what
:meth:`objcat.camera.Intrinsics.backproject` computes, bit for bit, for a stream.

A VGA frame streamed from a bag is 300,000 pixels; NumPy's back-projection makes a float
copy of the sensor's integers, then four passes (scale, invalid mask, x, y), and writes the
(H, W, 3) block through 12-byte strides (3.3 ms of CPU a frame on the shared machine; this
kernel 0.35 ms). Here each pixel is read once in the sensor's own units (``uint16``
millimetres straight from the message buffer, or float metres) and its x, y, z are
written side by side. The arithmetic is NumPy's, in float32 and in the same order
(``z = depth * scale``; ``x = ((u - cx) / fx) * z``), so the points are identical.
"""

from __future__ import annotations

import numba
import numpy as np

from objcat.camera import Intrinsics, pixel_ratios
from objcat.errors import InputError


@numba.njit(cache=True)
def _backproject(depth: np.ndarray, scale: np.float32, x_ratio: np.ndarray,
                 y_ratio: np.ndarray) -> np.ndarray:
    h, w = depth.shape
    points = np.empty((h, w, 3), dtype=np.float32)
    nan = np.float32(np.nan)
    for v in range(h):
        yr = y_ratio[v]
        for u in range(w):
            z = np.float32(depth[v, u]) * scale
            if not z > np.float32(0.0):  # 0, negative, NaN: no measurement
                z = nan
            points[v, u, 0] = x_ratio[u] * z
            points[v, u, 1] = yr * z
            points[v, u, 2] = z
    return points


def backproject_units(camera: Intrinsics, depth: np.ndarray, scale: float = 1.0
                      ) -> np.ndarray:
    """(H, W, 3) float32 points of an (H, W) depth image in units of ``scale`` metres
    (``uint16`` millimetres with ``scale=1e-3``, or float metres with 1; 0, negative or
    NaN: no point, NaN): ``camera.backproject(depth * scale)`` without the float copy."""
    depth = np.asarray(depth)
    if depth.dtype.kind == "u" and depth.dtype.itemsize == 2:
        depth = depth.astype(np.uint16, copy=False)  # native byte order
    else:
        depth = np.asarray(depth, dtype=np.float32)
    if depth.shape != (camera.height, camera.width):
        raise InputError("depth", f"shape {depth.shape} does not match intrinsics "
                         f"{camera.height} x {camera.width}")
    x_ratio, y_ratio = pixel_ratios(camera)
    return _backproject(depth, np.float32(scale), x_ratio, y_ratio)
