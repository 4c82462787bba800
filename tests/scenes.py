"""Ray-cast depth frames with exact per-pixel ground truth for the segmentation tests."""

from __future__ import annotations

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud

KINECT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
FLOOR, FACE_X, FACE_Z, TOP = 1, 20, 21, 22


def box_on_floor(intrinsics: Intrinsics = KINECT, camera_height: float = 0.7,
                 centre=(0.0, 1.6), size=(0.4, 0.3, 0.4), yaw_deg: float = 35.0,
                 noise: float = 0.0012, seed: int = 0) -> tuple[Cloud, np.ndarray]:
    """A box standing on a floor, turned by ``yaw_deg`` so that two side faces and the top
    show; Kinect-like depth noise (``noise * z**2`` metres, seeded).

    Returns the cloud and the true unit normal (towards the camera) of every label.
    """
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:intrinsics.height, 0:intrinsics.width].astype(np.float64)
    rays = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy,
                     np.ones_like(u)], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        floor_t = np.where(rays[..., 1] > 1e-3, camera_height / rays[..., 1], np.inf)
    yaw = np.radians(yaw_deg)
    rot = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
    half = np.asarray(size) / 2
    box_centre = np.array([centre[0], camera_height - half[1], centre[1]])
    local_dir = rays @ rot  # R^T d for each ray
    local_origin = -box_centre @ rot
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - local_origin) / local_dir
        t2 = (half - local_origin) / local_dir
    t_near_axes = np.minimum(t1, t2)
    t_near = t_near_axes.max(axis=-1)
    t_far = np.maximum(t1, t2).min(axis=-1)
    hit = (t_near <= t_far) & (t_near > 0)
    axis = t_near_axes.argmax(axis=-1)
    box_t = np.where(hit, t_near, np.inf)
    on_box = box_t < floor_t
    t = np.where(on_box, box_t, floor_t)
    labels = np.where(on_box, np.choose(axis, [FACE_X, TOP, FACE_Z]), FLOOR)
    depth = t  # rays have z = 1
    depth = np.where(depth < 4.0, depth, np.nan)
    depth = depth + rng.normal(0.0, 1.0, depth.shape) * noise * depth**2
    labels = np.where(np.isfinite(depth), labels, 0).astype(np.uint32)
    points = (rays * depth[..., None]).astype(np.float32)
    normals = {FLOOR: np.array([0.0, -1.0, 0.0]), TOP: np.array([0.0, -1.0, 0.0])}
    for label, column in ((FACE_X, 0), (FACE_Z, 2)):
        n = rot[:, column]
        face_point = box_centre + n * half[column]
        normals[label] = n if n @ face_point < 0 else -n
    return Cloud(points=points, labels=labels, intrinsics=intrinsics), normals
