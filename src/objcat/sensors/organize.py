"""Organizing an unorganized cloud: project every point into a camera image.

Later stages (integral-image normals, region growing over pixel neighbours, view
pictures) need the H x W layout. Given the intrinsics of the camera that saw the points
(or of a virtual one), each point lands in the pixel its ray crosses; when several land
in one pixel the nearest (smallest z) wins, as a depth camera would see it. Points
behind the camera or outside the image are dropped. Coordinates: optical frame.
"""

from __future__ import annotations

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError


def pixel_of(points: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """Flat pixel index (row-major) of each point (N, 3); -1 where it falls outside."""
    u, v = intrinsics.project(points)
    with np.errstate(invalid="ignore"):
        col, row = np.floor(u + 0.5), np.floor(v + 0.5)
        inside = ((points[:, 2] > 0) & (col >= 0) & (col < intrinsics.width)
                  & (row >= 0) & (row < intrinsics.height))
    index = np.full(len(points), -1, dtype=np.int64)
    index[inside] = row[inside].astype(np.int64) * intrinsics.width + col[inside].astype(np.int64)
    return index


def nearest_per_pixel(points: np.ndarray, intrinsics: Intrinsics) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    """(pixels, sources): for each pixel that receives a point, the index of its nearest.

    One lexsort by (pixel, z) instead of a loop: the first entry of each pixel's run is
    the nearest point.
    """
    pixel = pixel_of(points, intrinsics)
    candidates = np.flatnonzero(pixel >= 0)
    order = candidates[np.lexsort((points[candidates, 2], pixel[candidates]))]
    sorted_pixels = pixel[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = sorted_pixels[1:] != sorted_pixels[:-1]
    return sorted_pixels[first], order[first]


def organize(cloud: Cloud, intrinsics: Intrinsics) -> Cloud:
    """An organized (H x W) cloud of ``cloud``'s points as ``intrinsics`` would see them.

    Every attribute (colours, labels, normals, fields) moves with its point. Empty pixels
    get NaN points, normals and float fields, and zero colours, labels and integer
    fields. An organized input is flattened first, so this also re-projects a cloud into
    another camera.
    """
    points = cloud.flat()
    pixels, sources = nearest_per_pixel(points, intrinsics)
    size = intrinsics.height * intrinsics.width
    shape = (intrinsics.height, intrinsics.width)

    def scatter(values: np.ndarray | None, fill: float) -> np.ndarray | None:
        if values is None:
            return None
        flat = values.reshape((cloud.size,) + values.shape[len(cloud.shape):])
        out = np.full((size,) + flat.shape[1:], fill, dtype=flat.dtype)
        out[pixels] = flat[sources]
        return out.reshape(shape + flat.shape[1:])

    return Cloud(points=scatter(points, np.nan), colors=scatter(cloud.colors, 0),
                 labels=scatter(cloud.labels, 0), normals=scatter(cloud.normals, np.nan),
                 fields={k: scatter(v, np.nan if v.dtype.kind == "f" else 0)
                         for k, v in cloud.fields.items()},
                 intrinsics=intrinsics, pose=cloud.pose)


def virtual_intrinsics(points: np.ndarray, width: int = 640,
                       max_aspect: float = 4.0) -> Intrinsics:
    """A pinhole camera at the origin whose image just holds every point in front of it.

    For drawing an unorganized cloud recorded in a sensor frame (z forward) when its
    real intrinsics are unknown: one focal length for both axes, so shapes keep their
    proportions; the height follows from the points' vertical spread (at most
    ``max_aspect`` times the width).
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    front = points[np.isfinite(points).all(axis=1) & (points[:, 2] > 0)]
    if len(front) == 0:
        raise InputError("cloud", "has no valid points in front of the sensor (z > 0)")
    a, b = front[:, 0] / front[:, 2], front[:, 1] / front[:, 2]
    spread_a, spread_b = np.ptp(a), np.ptp(b)
    if spread_a == 0 and spread_b == 0:
        raise InputError("cloud", "all points lie on one ray; cannot choose a camera")
    focal = (width - 1) / max(spread_a, spread_b / max_aspect)
    height = int(np.clip(np.ceil(spread_b * focal) + 1, 1, max_aspect * width))
    return Intrinsics(width, height, float(focal), float(focal), float(-a.min() * focal),
                      float(-b.min() * focal))
