"""Depth images: 16-bit PNG in millimetres (0 = no measurement) plus pinhole intrinsics.

This is how Kinect-style datasets (TUM RGB-D, NYU, OSD) store frames. The intrinsics
live in a sidecar JSON file next to the image (``frame.png`` -> ``frame.json``, the
format of :meth:`Intrinsics.to_json`) or are passed in; back-projection turns the image
into an organized cloud in the optical frame (x right, y down, z forward, metres).
"""

from __future__ import annotations

import io
import os
import warnings

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_bytes, atomic_write_text
from objcat.io.files import check_readable, read_intrinsics, sidecar_path

MM_PER_M = 1000.0
MAX_DEPTH_M = 65535 / MM_PER_M


def resolve_intrinsics(path: str | os.PathLike[str],
                       intrinsics: Intrinsics | str | os.PathLike[str] | None) -> Intrinsics:
    """The given intrinsics (a value or a JSON file), else the image's sidecar JSON."""
    if isinstance(intrinsics, Intrinsics):
        return intrinsics
    if intrinsics is not None:
        return read_intrinsics(intrinsics)
    sidecar = sidecar_path(path)
    if not sidecar.exists():
        raise InputError(path, f"depth image needs intrinsics: no {sidecar.name} beside it "
                         "and none given (--intrinsics FILE.json)")
    return read_intrinsics(sidecar)


def read_depth_png(path: str | os.PathLike[str],
                   intrinsics: Intrinsics | str | os.PathLike[str] | None = None) -> Cloud:
    """A 16-bit millimetre depth PNG as an organized cloud (NaN where depth is 0)."""
    check_readable(path, "PNG image")
    from PIL import Image, UnidentifiedImageError  # Pillow: loaded for depth images only

    try:
        with warnings.catch_warnings():  # a huge image is refused, not decoded
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as image:
                image.load()
                mode = image.mode
                depth = np.asarray(image)
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise InputError(path, f"image too large ({exc})") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise InputError(path, f"not a readable PNG image ({exc})") from None
    if mode not in ("I;16", "I;16B", "I") or depth.ndim != 2:
        raise InputError(path, f"not a 16-bit depth image (PNG mode {mode}, expected I;16)")
    camera = resolve_intrinsics(path, intrinsics)
    if depth.shape != (camera.height, camera.width):
        raise InputError(path, f"image is {depth.shape[1]} x {depth.shape[0]} but the "
                         f"intrinsics are {camera.width} x {camera.height}")
    metres = depth.astype(np.float32) / np.float32(MM_PER_M)
    return Cloud(points=camera.backproject(metres), intrinsics=camera)


def depth_millimetres(cloud: Cloud, source: str | os.PathLike[str] = "cloud") -> np.ndarray:
    """The z channel of an organized cloud as uint16 millimetres, 0 where invalid."""
    if not cloud.is_organized:
        raise InputError(source, "a depth image needs an organized cloud")
    z = cloud.points[..., 2].astype(np.float64)
    valid = np.isfinite(z) & (z > 0)
    if np.any(z[valid] > MAX_DEPTH_M):
        raise InputError(source, f"depth beyond {MAX_DEPTH_M} m does not fit 16-bit millimetres")
    return np.where(valid, np.rint(np.where(valid, z, 0) * MM_PER_M), 0).astype(np.uint16)


def write_depth_png(cloud: Cloud, path: str | os.PathLike[str],
                    intrinsics: Intrinsics | None = None) -> None:
    """Write the depth PNG and its sidecar intrinsics JSON, both atomically.

    Only z survives: x and y are recomputed from the intrinsics when the image is read,
    and depth is rounded to whole millimetres.
    """
    camera = intrinsics or cloud.intrinsics
    if camera is None:
        raise InputError(path, "writing a depth image needs the cloud's intrinsics")
    if cloud.shape != (camera.height, camera.width):
        raise InputError(path, f"cloud is {cloud.shape} but intrinsics are "
                         f"{camera.height} x {camera.width}")
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(depth_millimetres(cloud, path)).save(buffer, format="PNG")
    atomic_write_bytes(path, buffer.getvalue())
    atomic_write_text(sidecar_path(path), camera.to_json() + "\n")
