"""Folders of RGB-D frames: the TUM RGB-D benchmark layout and plain depth/colour PNG pairs.

TUM RGB-D (Sturm et al., IROS 2012; https://cvg.cit.tum.de/data/datasets/rgbd-dataset/
file_formats): ``rgb.txt`` and ``depth.txt`` list ``timestamp filename`` lines (``#`` starts
a comment); depth PNGs are 16-bit with 5000 units per metre (0 = no measurement); each
depth image is paired with the colour image nearest in time, within
``TUM_ASSOCIATION_S`` (the benchmark's ``associate.py`` uses 0.02 s). The camera comes from
``--intrinsics`` or ``intrinsics.json`` in the folder, else the benchmark's recommended
default for its raw data (fx = fy = 525, cx = 319.5, cy = 239.5).

Plain pairs: ``depth/NAME.png`` (16-bit millimetres, objcat's depth-PNG convention) with
an optional ``rgb/NAME.png`` (or ``color/``, ``colour/``) of the same size, and the camera
in ``intrinsics.json`` (or ``--intrinsics``). Frames come in file-name order.
"""

from __future__ import annotations

import bisect
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.files import read_intrinsics

TUM_DEPTH_SCALE = 5000.0
TUM_ASSOCIATION_S = 0.02
TUM_DEFAULT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
COLOUR_FOLDERS = ("rgb", "color", "colour")


def is_tum_folder(path: Path) -> bool:
    return path.is_dir() and (path / "depth.txt").is_file()


def is_pair_folder(path: Path) -> bool:
    return path.is_dir() and (path / "depth").is_dir()


def read_tum_list(path: Path) -> list[tuple[float, str]]:
    """``timestamp filename`` lines of a TUM list file, sorted by time."""
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise InputError(path, f"cannot read ({exc.strerror})") from None
    entries = []
    for number, line in enumerate(lines, 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        try:
            entries.append((float(parts[0]), parts[1]))
        except (ValueError, IndexError):
            raise InputError(f"{path}:{number}", "expected 'timestamp filename'") from None
    return sorted(entries)


def nearest(stamps: list[float], t: float, tolerance: float) -> int | None:
    """Index of the stamp nearest to ``t`` if within ``tolerance`` (stamps sorted)."""
    i = bisect.bisect_left(stamps, t)
    best = min((j for j in (i - 1, i) if 0 <= j < len(stamps)),
               key=lambda j: abs(stamps[j] - t), default=None)
    if best is None or abs(stamps[best] - t) > tolerance:
        return None
    return best


def read_png(path: Path, kind: str) -> np.ndarray:
    """A PNG as an array: 16-bit for ``depth``, RGB uint8 for ``colour``."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            if kind == "colour":
                return np.asarray(image.convert("RGB"))
            image.load()
            mode, pixels = image.mode, np.asarray(image)
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (UnidentifiedImageError, OSError, SyntaxError) as exc:
        raise InputError(path, f"not a readable PNG image ({exc})") from None
    if mode not in ("I;16", "I;16B", "I") or pixels.ndim != 2:
        raise InputError(path, f"not a 16-bit depth image (PNG mode {mode})")
    return pixels


def depth_cloud(depth_path: Path, colour_path: Path | None, camera: Intrinsics,
                units_per_metre: float) -> Cloud:
    """One organized cloud from a depth PNG (and colour PNG when it has the same size)."""
    raw = read_png(depth_path, "depth")
    if raw.shape != (camera.height, camera.width):
        raise InputError(depth_path, f"image is {raw.shape[1]} x {raw.shape[0]} but the "
                         f"intrinsics are {camera.width} x {camera.height}")
    metres = raw.astype(np.float32) * np.float32(1.0 / units_per_metre)
    colors = None
    if colour_path is not None:
        rgb = read_png(colour_path, "colour")
        if rgb.shape[:2] != raw.shape:
            raise InputError(colour_path, f"colour image is {rgb.shape[1]} x {rgb.shape[0]}"
                             f", the depth image {raw.shape[1]} x {raw.shape[0]}")
        colors = rgb
    return Cloud(points=camera.backproject(metres), colors=colors, intrinsics=camera)


def folder_camera(folder: Path, intrinsics: Intrinsics | str | os.PathLike[str] | None,
                  default: Intrinsics | None) -> Intrinsics:
    if isinstance(intrinsics, Intrinsics):
        return intrinsics
    if intrinsics is not None:
        return read_intrinsics(intrinsics)
    if (folder / "intrinsics.json").is_file():
        return read_intrinsics(folder / "intrinsics.json")
    if default is None:
        raise InputError(folder, "depth frames need intrinsics: no intrinsics.json in the "
                         "folder and none given (--intrinsics FILE.json)")
    return default


@dataclass
class _Entry:
    name: str
    depth: Path
    colour: Path | None
    timestamp: float | None


class FolderFrames:
    """The frames of a TUM RGB-D folder or a folder of depth/colour PNG pairs."""

    def __init__(self, folder: str | os.PathLike[str], every: int = 1,
                 start: float | None = None, end: float | None = None,
                 intrinsics: Intrinsics | str | os.PathLike[str] | None = None):
        self.folder = Path(folder)
        if every < 1:
            raise InputError("--every", f"must be >= 1, got {every}")
        if is_tum_folder(self.folder):
            entries, default, self.units = self._tum_entries(), TUM_DEFAULT, TUM_DEPTH_SCALE
        elif is_pair_folder(self.folder):
            entries, default, self.units = self._pair_entries(), None, 1000.0
        else:
            raise InputError(self.folder, "not an RGB-D folder (no depth.txt, no depth/)")
        if not entries:
            raise InputError(self.folder, "holds no depth frames")
        self.camera = folder_camera(self.folder, intrinsics, default)
        if start is not None or end is not None:
            origin = entries[0].timestamp
            if origin is None:
                raise InputError("--start", "PNG pair folders have no timestamps; use --every")
            entries = [e for e in entries if (start is None or e.timestamp - origin >= start)
                       and (end is None or e.timestamp - origin < end)]
        self.entries = entries[::every]
        self.indices = list(range(0, len(entries), every))

    def _tum_entries(self) -> list[_Entry]:
        depth = read_tum_list(self.folder / "depth.txt")
        rgb = read_tum_list(self.folder / "rgb.txt") if (self.folder / "rgb.txt").is_file() \
            else []
        stamps = [t for t, _ in rgb]
        entries = []
        for t, name in depth:
            j = nearest(stamps, t, TUM_ASSOCIATION_S)
            entries.append(_Entry(Path(name).stem, self.folder / name,
                                  None if j is None else self.folder / rgb[j][1], t))
        return entries

    def _pair_entries(self) -> list[_Entry]:
        colour_dir = next((self.folder / c for c in COLOUR_FOLDERS
                           if (self.folder / c).is_dir()), None)
        entries = []
        for depth in sorted((self.folder / "depth").glob("*.png")):
            colour = colour_dir / depth.name if colour_dir is not None else None
            entries.append(_Entry(depth.stem, depth,
                                  colour if colour is not None and colour.is_file() else None,
                                  None))
        return entries

    def __len__(self) -> int:
        return len(self.entries)

    def __iter__(self) -> Iterator:
        from objcat.io.frames import Frame

        origin = self.entries[0].timestamp if self.entries else None
        for index, entry in zip(self.indices, self.entries, strict=True):
            cloud = depth_cloud(entry.depth, entry.colour, self.camera, self.units)
            yield Frame(cloud=cloud, name=entry.name, index=index,
                        timestamp=None if origin is None else entry.timestamp - origin,
                        path=entry.depth)
