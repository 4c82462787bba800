"""One entry point for every point-cloud format objcat reads, chosen by file suffix."""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_bytes
from objcat.io.depth import read_depth_png, resolve_intrinsics, write_depth_png
from objcat.io.files import check_readable
from objcat.io.pcd import read_pcd, write_pcd
from objcat.io.ply import read_ply, write_ply

_NPZ_ARRAYS = ("points", "colors", "labels", "normals")


def read_npz(path: str | os.PathLike[str]) -> Cloud:
    """A cloud saved by :func:`write_npz` (arrays ``points``, ``colors``... ``field_<name>``)."""
    check_readable(path, "npz file")
    try:
        with np.load(path, allow_pickle=False) as data:
            if "points" not in data:
                raise InputError(path, "npz file has no 'points' array")
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(path, f"not a readable npz file ({exc})") from None
    intrinsics = None
    if "intrinsics" in arrays:
        try:
            data = json.loads(str(arrays.pop("intrinsics")))
        except (json.JSONDecodeError, RecursionError) as exc:
            raise InputError(path, f"its 'intrinsics' array is not JSON ({exc})") from None
        intrinsics = Intrinsics.from_dict(data, f"{path} (its 'intrinsics')")
    for name, array in arrays.items():
        if array.dtype.kind not in "biuf":
            raise InputError(path, f"array {name!r} holds {array.dtype} values, not numbers")
    try:
        return Cloud(
            points=arrays["points"],
            **{k: arrays.get(k) for k in _NPZ_ARRAYS[1:]},
            fields={k[6:]: v for k, v in arrays.items() if k.startswith("field_")},
            intrinsics=intrinsics,
            pose=arrays.get("pose", np.eye(4)),
        )
    except InputError as exc:  # the Cloud's own checks name no file
        raise InputError(path, exc.problem) from None


def write_npz(cloud: Cloud, path: str | os.PathLike[str]) -> None:
    arrays = {k: getattr(cloud, k) for k in _NPZ_ARRAYS if getattr(cloud, k) is not None}
    arrays |= {f"field_{k}": v for k, v in cloud.fields.items()}
    arrays["pose"] = cloud.pose
    if cloud.intrinsics is not None:
        arrays["intrinsics"] = np.array(cloud.intrinsics.to_json())
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    atomic_write_bytes(path, buffer.getvalue())


_READERS = {".pcd": read_pcd, ".ply": read_ply, ".npz": read_npz}
_WRITERS = {".pcd": write_pcd, ".ply": write_ply, ".npz": write_npz, ".png": write_depth_png}
SUFFIXES = tuple(sorted([*_READERS, ".png"]))


def read_cloud(path: str | os.PathLike[str],
               intrinsics: Intrinsics | str | os.PathLike[str] | None = None) -> Cloud:
    """Read any supported point-cloud file; the suffix picks the format.

    ``intrinsics`` (a value or a JSON file) is the camera of a depth image (``.png``;
    default: the sidecar ``<name>.json``); for an organized cloud of another format it is
    attached to the result, so that later stages can project into the image.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(path, f"unknown point-cloud format {suffix!r} "
                         f"(known: {', '.join(SUFFIXES)})")
    check_readable(path, "point-cloud file")
    if suffix == ".png":
        return read_depth_png(path, intrinsics)
    cloud = _READERS[suffix](path)
    if intrinsics is None:
        return cloud
    camera = resolve_intrinsics(path, intrinsics)
    if cloud.is_organized:
        if cloud.shape != (camera.height, camera.width):
            raise InputError(path, f"cloud is {cloud.shape[1]} x {cloud.shape[0]} but the "
                             f"intrinsics are {camera.width} x {camera.height}")
        cloud = cloud.with_(intrinsics=camera)
    return cloud


def write_cloud(cloud: Cloud, path: str | os.PathLike[str], **options) -> None:
    """Write a cloud atomically; the suffix picks the format (options go to the writer:
    ``encoding`` for PCD and PLY, ``intrinsics`` for a depth PNG)."""
    suffix = Path(path).suffix.lower()
    writer = _WRITERS.get(suffix)
    if writer is None:
        raise InputError(path, f"cannot write point-cloud format {suffix!r} "
                         f"(known: {', '.join(sorted(_WRITERS))})")
    writer(cloud, path, **options)
