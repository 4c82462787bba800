"""The frame the description measures planes in: the sensor's, or one aligned with gravity.

The paper bins normals and extents in the sensor frame, which works while the camera's
pitch stays put; on a robot whose sensor pitches 20-60 degrees (a mast or an arm) the
same tread then falls into different bins from frame to frame. The gravity-aligned frame
keeps the sensor's conventions (x right, y down, z forward) but undoes pitch and roll: y
is straight down, z the sensor's heading projected onto the floor, x = y x z. Up comes
from the sensor pose when the cloud has one (PCD VIEWPOINT, the simulator writes it), else
from the floor: the largest plane facing within 45 degrees of the sensor's up (-y).

Each plane is rotated as a whole: normal, centroid and in-plane axes exactly, the
bounding box from the plane's convex hull corners (the hull of the projected points, so
the box of the points themselves up to their millimetres off the plane).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from objcat.geometry.plane import Plane

FRAMES = ("sensor", "gravity")
FLOOR_CONE_DEG = 45.0
"""A plane may be the floor when its normal lies this close to the sensor's -y."""


def up_from_pose(pose: np.ndarray | None) -> np.ndarray | None:
    """World up (+z) in sensor coordinates, or None for a missing or identity pose (a
    cloud that does not know where its sensor was)."""
    if pose is None:
        return None
    pose = np.asarray(pose, dtype=np.float64)
    if np.allclose(pose, np.eye(4)):
        return None
    return pose[:3, :3].T @ np.array([0.0, 0.0, 1.0])


def up_from_floor(planes: Sequence[Plane]) -> np.ndarray | None:
    """The normal of the largest plane within 45 degrees of the sensor's up, if any."""
    cos = np.cos(np.radians(FLOOR_CONE_DEG))
    floors = [p for p in planes if -float(p.normal[1]) >= cos]
    if not floors:
        return None
    return np.asarray(max(floors, key=lambda p: p.count).normal, dtype=np.float64)


def gravity_rotation(up: np.ndarray) -> np.ndarray:
    """3 x 3 rotation, rows the new axes in sensor coordinates: y = -up, z = the optical
    axis made horizontal, x = y x z (x right, y down, z forward, as the sensor frame)."""
    y = -np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    z = np.array([0.0, 0.0, 1.0]) - y[2] * y
    if np.linalg.norm(z) < 1e-6:  # looking straight down: the sensor's -y is forward
        z = np.array([0.0, -1.0, 0.0]) - y[1] * y
    z /= np.linalg.norm(z)
    return np.stack([np.cross(y, z), y, z])


def rotate_plane(plane: Plane, rotation: np.ndarray) -> Plane:
    """The plane in the rotated frame (same id, points, hull and hull measures)."""
    corners = plane.centroid + plane.hull @ plane.basis if len(plane.hull) else \
        plane.centroid[None, :]
    turned = corners @ rotation.T
    return replace(plane, normal=rotation @ plane.normal, centroid=rotation @ plane.centroid,
                   basis=plane.basis @ rotation.T, bbox_min=turned.min(axis=0),
                   bbox_max=turned.max(axis=0))


def in_frame(planes: Sequence[Plane], frame: str, pose: np.ndarray | None = None
             ) -> list[Plane]:
    """The planes as the description measures them in ``frame`` (see the module doc)."""
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    if frame == "sensor":
        return list(planes)
    up = up_from_pose(pose)
    if up is None:
        up = up_from_floor(planes)
    if up is None:
        return list(planes)
    rotation = gravity_rotation(up)
    return [rotate_plane(p, rotation) for p in planes]
