"""The ``Cloud`` value that flows through every stage of objcat.

A cloud is either *organized* (H x W grid from a depth camera; invalid pixels hold NaN
coordinates) or *unorganized* (N points). Coordinates are in the sensor's optical frame:
x right, y down, z forward, metres. Per-point attributes share the leading shape of
``points`` so that a pixel keeps its index in every array.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np

from objcat.camera import Intrinsics
from objcat.errors import InputError


@dataclass(frozen=True, eq=False)
class Cloud:
    """Points with optional per-point colours, labels, normals and extra fields.

    points:     (H, W, 3) or (N, 3) float32, NaN where a pixel has no measurement.
    colors:     same leading shape, 3 uint8 (RGB), or None.
    labels:     same leading shape, uint32 (mOSD convention, see objcat.io.datasets), or None.
    normals:    same leading shape, 3 float32 unit vectors towards the sensor, or None.
    fields:     any other per-point fields read from a file (e.g. ``intensity``, ``curvature``),
                each with the same leading shape.
    intrinsics: the pinhole camera that produced an organized cloud, when known.
    pose:       4 x 4 sensor-to-world transform (PCD VIEWPOINT); identity when unknown.
    """

    points: np.ndarray
    colors: np.ndarray | None = None
    labels: np.ndarray | None = None
    normals: np.ndarray | None = None
    fields: Mapping[str, np.ndarray] = field(default_factory=dict)
    intrinsics: Intrinsics | None = None
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float32)
        if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
            raise InputError("cloud", f"points must be (N, 3) or (H, W, 3), got {pts.shape}")
        object.__setattr__(self, "points", pts)
        lead = pts.shape[:-1]
        for name, dtype, tail in (("colors", np.uint8, (3,)), ("labels", np.uint32, ()),
                                  ("normals", np.float32, (3,))):
            value = getattr(self, name)
            if value is None:
                continue
            value = np.asarray(value, dtype=dtype)
            if value.shape != lead + tail:
                raise InputError("cloud", f"{name} shape {value.shape} != {lead + tail}")
            object.__setattr__(self, name, value)
        extra = {}
        for name, value in self.fields.items():
            value = np.asarray(value)
            if value.shape[: len(lead)] != lead:
                raise InputError("cloud", f"field {name!r} shape {value.shape} does not "
                                 f"start with {lead}")
            extra[name] = value
        object.__setattr__(self, "fields", MappingProxyType(extra))
        pose = np.asarray(self.pose, dtype=np.float64)
        if pose.shape != (4, 4):
            raise InputError("cloud", f"pose must be 4 x 4, got {pose.shape}")
        object.__setattr__(self, "pose", pose)

    # ----------------------------------------------------------------- shape
    @property
    def is_organized(self) -> bool:
        return self.points.ndim == 3

    @property
    def shape(self) -> tuple[int, ...]:
        """(H, W) for organized clouds, (N,) otherwise."""
        return self.points.shape[:-1]

    @property
    def size(self) -> int:
        """Number of points including invalid ones (H * W for organized clouds)."""
        return int(np.prod(self.shape))

    @property
    def valid(self) -> np.ndarray:
        """Boolean mask (leading shape) of points with finite coordinates."""
        return np.isfinite(self.points).all(axis=-1)

    @property
    def n_valid(self) -> int:
        return int(self.valid.sum())

    def flat(self) -> np.ndarray:
        """Points as (N, 3) in row-major pixel order (a view, not a copy, where possible)."""
        return self.points.reshape(-1, 3)

    def valid_points(self) -> np.ndarray:
        """The finite points only, (M, 3)."""
        pts = self.flat()
        return pts[np.isfinite(pts).all(axis=1)]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Min and max corner of the valid points; raises InputError when there are none."""
        pts = self.valid_points()
        if len(pts) == 0:
            raise InputError("cloud", "has no valid points")
        return pts.min(axis=0), pts.max(axis=0)

    def field_names(self) -> list[str]:
        """Names of the attributes this cloud carries, in file order (x y z first)."""
        names = ["x", "y", "z"]
        names += [n for n in ("colors", "labels", "normals") if getattr(self, n) is not None]
        return names + list(self.fields)

    def with_(self, **changes) -> Cloud:
        """A copy with some attributes replaced (the dataclass is frozen)."""
        return replace(self, **changes)

    def select(self, mask_or_indices: np.ndarray) -> Cloud:
        """An unorganized cloud of the chosen points (boolean mask or flat indices)."""
        index = np.asarray(mask_or_indices)
        if index.dtype == bool:
            index = np.flatnonzero(index.reshape(-1))

        def take(a: np.ndarray | None) -> np.ndarray | None:
            if a is None:
                return None
            return a.reshape((self.size,) + a.shape[len(self.shape):])[index]

        return Cloud(
            points=take(self.points), colors=take(self.colors), labels=take(self.labels),
            normals=take(self.normals), fields={k: take(v) for k, v in self.fields.items()},
            intrinsics=None, pose=self.pose,
        )
