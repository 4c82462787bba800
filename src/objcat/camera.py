"""Pinhole camera intrinsics in the sensor's optical frame (x right, y down, z forward, m)."""

from __future__ import annotations

import functools
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from objcat.errors import InputError


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera: image size in pixels, focal lengths and principal point in pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if not all(np.isfinite([self.fx, self.fy, self.cx, self.cy])):
            raise InputError("intrinsics", f"fx, fy, cx and cy must be finite numbers: {self}")
        if self.width <= 0 or self.height <= 0 or self.fx <= 0 or self.fy <= 0:
            raise InputError("intrinsics", f"width, height, fx and fy must be > 0: {self}")

    @property
    def matrix(self) -> np.ndarray:
        """The 3 x 3 camera matrix K."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], dtype=float)

    def scaled(self, factor: float) -> Intrinsics:
        """The same camera at another resolution (e.g. 0.5 for a half-size image)."""
        return Intrinsics(
            round(self.width * factor), round(self.height * factor),
            self.fx * factor, self.fy * factor,
            (self.cx + 0.5) * factor - 0.5, (self.cy + 0.5) * factor - 0.5,
        )

    def backproject(self, depth: np.ndarray) -> np.ndarray:
        """Depth image (H x W, metres, 0 or NaN for missing) to an organized H x W x 3 cloud."""
        depth = np.asarray(depth, dtype=np.float32)
        if depth.shape != (self.height, self.width):
            raise InputError("depth", f"shape {depth.shape} does not match intrinsics "
                             f"{self.height} x {self.width}")
        # written in place into one (H, W, 3) block: a stream of VGA frames spends its
        # reading time here, and np.stack of three temporaries took longer
        x_ratio, y_ratio = pixel_ratios(self)
        points = np.empty((self.height, self.width, 3), dtype=np.float32)
        z = points[..., 2]
        np.copyto(z, depth)
        z[~(depth > 0)] = np.nan
        np.multiply(x_ratio[None, :], z, out=points[..., 0])
        np.multiply(y_ratio[:, None], z, out=points[..., 1])
        return points

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points (..., 3) in the optical frame to pixel coordinates (u, v) as floats."""
        points = np.asarray(points, dtype=np.float64)
        z = points[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.fx * points[..., 0] / z + self.cx
            v = self.fy * points[..., 1] / z + self.cy
        return u, v

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)

    @classmethod
    def from_dict(cls, data: object, source: str | Path = "intrinsics") -> Intrinsics:
        """The camera of a JSON object; errors name ``source`` (the file it came from)."""
        try:
            return cls(_integer(data["width"]), _integer(data["height"]), float(data["fx"]),
                       float(data["fy"]), float(data["cx"]), float(data["cy"]))
        except InputError as exc:
            raise InputError(source, exc.problem) from None
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            raise InputError(source, f"not intrinsics JSON ({type(exc).__name__}: {exc}; "
                             "expected width, height, fx, fy, cx, cy)") from None


def _integer(value: object) -> int:
    """A whole number of pixels (1.5 or true are no image size)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value):
        raise ValueError(f"{value!r} is not a whole number")
    return int(value)


@functools.lru_cache(maxsize=16)
def pixel_ratios(camera: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(u - cx) / fx per column and (v - cy) / fy per row, float32 (read-only, cached)."""
    u = np.arange(camera.width, dtype=np.float32)
    v = np.arange(camera.height, dtype=np.float32)
    x, y = (u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy
    x.flags.writeable = y.flags.writeable = False
    return x, y


def fit_intrinsics(points: np.ndarray) -> Intrinsics:
    """The pinhole camera of an organized (H, W, 3) cloud, fitted by least squares to its
    valid pixels (u = fx x / z + cx, v = fy y / z + cy): recovers the camera of a cloud
    saved without one (an mOSD PCD), e.g. to store it as a depth image."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 3 or points.shape[-1] != 3:
        raise InputError("cloud", f"fitting intrinsics needs an organized cloud, got "
                         f"{points.shape}")
    h, w = points.shape[:2]
    valid = np.isfinite(points).all(axis=-1) & (points[..., 2] > 0)
    if valid.sum() < 3:
        raise InputError("cloud", "too few valid points to fit intrinsics")
    v, u = np.nonzero(valid)
    p = points[valid]
    fit = []
    for pixel, ratio in ((u, p[:, 0] / p[:, 2]), (v, p[:, 1] / p[:, 2])):
        design = np.stack([ratio, np.ones_like(ratio)], axis=1)
        fit.append(np.linalg.lstsq(design, pixel.astype(np.float64), rcond=None)[0])
    (fx, cx), (fy, cy) = fit
    return Intrinsics(w, h, float(fx), float(fy), float(cx), float(cy))
