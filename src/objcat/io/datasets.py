"""The modified Object Segmentation Database (mOSD): Kinect tabletop scenes with labels.

Public location: the PointCloudLibrary/data repository on GitHub,
``segmentation/mOSD/{learn,test}/<split><number>.pcd`` (45 learn and 66 test scenes,
organized 640 x 480, fields ``label x y z rgba``). A local copy is a directory with the
same ``learn/`` and ``test/`` folders; give it as an argument or in ``$OBJCAT_MOSD``.
:func:`fetch` downloads scenes into such a directory (needs internet; nothing else here
does).

Labels (upstream README): 0 = invalid (NaN) point, 1-9 = parts of the supporting table,
20-29 parts of the first object, 30-39 of the second, ... The object id of a point is
``label // 10`` with the table as 1 and invalid points as 0. The upstream scene
numbering gives each scene a category, and the category the class of its objects:
boxes and stacked boxes hold boxes, cylindric scenes hold cylindric objects (bowls,
mugs, cups, plates, cans); occluded, mixed and complex scenes hold objects of unknown
class.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_bytes
from objcat.io.pcd import parse_header, read_pcd

MOSD_ENV = "OBJCAT_MOSD"
MOSD_URL = "https://raw.githubusercontent.com/PointCloudLibrary/data/master/segmentation/mOSD"
SPLITS = {"learn": 45, "test": 66}
# (first, last, category) per split, from the upstream README.
CATEGORIES = {
    "learn": ((0, 16, "boxes"), (17, 24, "stacked"), (25, 32, "occluded"),
              (33, 44, "cylindric")),
    "test": ((0, 15, "boxes"), (16, 23, "stacked"), (24, 30, "occluded"),
             (31, 42, "cylindric"), (43, 54, "mixed"), (55, 65, "complex")),
}
CATEGORY_CLASS = {"boxes": "box", "stacked": "box", "cylindric": "cylindric"}
INVALID_ID, TABLE_ID = 0, 1
_NAME = re.compile(r"^(learn|test)(\d+)\.pcd$")


@dataclass(frozen=True)
class MosdObject:
    """One labelled object of a scene: its id (>= 2), class and number of points."""

    id: int
    object_class: str
    points: int


@dataclass(frozen=True, eq=False)
class MosdScene:
    """A scene: its cloud, the per-point object ids (cloud's shape) and its objects."""

    name: str
    split: str
    number: int
    category: str
    cloud: Cloud
    object_ids: np.ndarray
    objects: tuple[MosdObject, ...]

    def object_class(self, object_id: int) -> str:
        """Class of an object id ('table' for 1, 'invalid' for 0)."""
        if object_id == TABLE_ID:
            return "table"
        if object_id == INVALID_ID:
            return "invalid"
        return CATEGORY_CLASS.get(self.category, "unknown")


def _check_scene(split: str, number: int) -> None:
    if split not in SPLITS:
        raise InputError("split", f"must be one of {sorted(SPLITS)}, got {split!r}")
    if not 0 <= number < SPLITS[split]:
        raise InputError("number", f"mOSD {split} scenes are 0..{SPLITS[split] - 1}, "
                         f"got {number}")


def scene_category(split: str, number: int) -> str:
    """boxes / stacked / occluded / cylindric / mixed / complex, per the upstream README."""
    _check_scene(split, number)
    return next(name for first, last, name in CATEGORIES[split] if first <= number <= last)


def object_class(split: str, number: int) -> str:
    """The class of every object in a scene: 'box', 'cylindric' or 'unknown'."""
    return CATEGORY_CLASS.get(scene_category(split, number), "unknown")


def object_ids(labels: np.ndarray) -> np.ndarray:
    """Per-point object id from mOSD labels: 0 invalid, 1 table, label // 10 otherwise."""
    labels = np.asarray(labels, dtype=np.uint32)
    return np.where(labels < 10, np.minimum(labels, TABLE_ID), labels // 10).astype(np.uint32)


def parse_scene_name(path: str | os.PathLike[str]) -> tuple[str, int] | None:
    """(split, number) when a file is named like an mOSD scene (``learn12.pcd``)."""
    match = _NAME.match(Path(path).name)
    if match is None:
        return None
    split, number = match.group(1), int(match.group(2))
    return (split, number) if number < SPLITS[split] else None


def scene_from_cloud(cloud: Cloud, path: str | os.PathLike[str]) -> MosdScene:
    """The scene view of a cloud already read from an mOSD file."""
    parsed = parse_scene_name(path)
    if parsed is None:
        raise InputError(path, "not an mOSD scene name (expected learnN.pcd or testN.pcd)")
    if cloud.labels is None:
        raise InputError(path, "mOSD scene has no 'label' field")
    split, number = parsed
    ids = object_ids(cloud.labels)
    values, counts = np.unique(ids, return_counts=True)
    cls = object_class(split, number)
    objects = tuple(MosdObject(int(v), cls, int(c))
                    for v, c in zip(values, counts, strict=True) if v > TABLE_ID)
    return MosdScene(Path(path).stem, split, number, scene_category(split, number), cloud,
                     ids, objects)


def read_scene(path: str | os.PathLike[str]) -> MosdScene:
    """Read one mOSD scene file (``.../learn12.pcd``)."""
    return scene_from_cloud(read_pcd(path), path)


def mosd_root(root: str | os.PathLike[str] | None = None) -> Path:
    """The local mOSD directory: the argument, else ``$OBJCAT_MOSD``."""
    if root is None:
        root = os.environ.get(MOSD_ENV)
        if not root:
            raise InputError(MOSD_ENV, "no mOSD directory given: pass one or set "
                             f"${MOSD_ENV} (objcat.io.datasets.fetch downloads it)")
    root = Path(root)
    if not root.is_dir():
        raise InputError(root, "mOSD directory does not exist")
    return root


def scene_path(root: str | os.PathLike[str], split: str, number: int) -> Path:
    _check_scene(split, number)
    return Path(root) / split / f"{split}{number}.pcd"


def scene_url(split: str, number: int) -> str:
    _check_scene(split, number)
    return f"{MOSD_URL}/{split}/{split}{number}.pcd"


def available(root: str | os.PathLike[str] | None = None, split: str = "learn") -> list[int]:
    """Numbers of the scenes of ``split`` present in the local directory, sorted."""
    root = mosd_root(root)
    _check_scene(split, 0)
    found = (parse_scene_name(p) for p in (root / split).glob(f"{split}*.pcd"))
    return sorted(parsed[1] for parsed in found if parsed is not None)


def scenes(root: str | os.PathLike[str] | None = None, split: str = "learn",
           numbers: Iterable[int] | None = None) -> Iterator[MosdScene]:
    """Yield the scenes of a split in number order (all local ones unless ``numbers``)."""
    root = mosd_root(root)
    chosen = available(root, split) if numbers is None else list(numbers)
    if not chosen:
        raise InputError(root / split, f"no mOSD {split} scenes found")
    for number in chosen:
        path = scene_path(root, split, number)
        if not path.exists():
            raise InputError(path, "mOSD scene missing from the local copy (see fetch)")
        yield read_scene(path)


def fetch(dest: str | os.PathLike[str], split: str = "learn",
          numbers: Iterable[int] | None = None, overwrite: bool = False,
          timeout: float = 60.0) -> list[Path]:
    """Download scenes from the public repository into ``dest/<split>/`` (needs internet).

    Files already present are kept unless ``overwrite``; each download is checked to be a
    PCD file and written atomically, so an interrupted fetch can simply be run again.
    Returns the paths of the scenes now present.
    """
    import urllib.error
    import urllib.request  # with http, ssl and email: 0.1 s, for downloads only

    _check_scene(split, 0)
    chosen = range(SPLITS[split]) if numbers is None else list(numbers)
    paths = []
    for number in chosen:
        path = scene_path(dest, split, number)
        if overwrite or not path.exists():
            url = scene_url(split, number)
            try:
                with urllib.request.urlopen(url, timeout=timeout) as response:
                    data = response.read()
            except (urllib.error.URLError, OSError) as exc:
                raise InputError(url, f"download failed ({exc})") from None
            parse_header(data, url)  # an HTML error page or a cut-off file fails here
            atomic_write_bytes(path, data)
        paths.append(path)
    return paths
