"""The class table: each object class's real-world size range.

Models are scaled into their class's range before rendering (web models come in any
unit), and kNN drops the classes whose largest objects are smaller than the query (the
bounding-box prior). The table ships as ``objcat/data/classes.json`` and is meant to be
edited; any JSON file of the same shape can replace it.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from objcat.errors import InputError


@dataclass(frozen=True)
class SizeRange:
    """[width, depth, height] bounds (metres) of the upright object's bounding box."""

    size_min: tuple[float, float, float]
    size_max: tuple[float, float, float]
    group: str = ""
    up: str | None = None
    """up axis of this class's mesh files (None: the folder layout's)"""

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.size_min, float), np.asarray(self.size_max, float)
        if lo.shape != (3,) or hi.shape != (3,) or (lo < 0).any() or (hi < lo).any():
            raise InputError("class table", f"bad size range {self.size_min} .. "
                             f"{self.size_max}: need 3 values each, 0 <= min <= max")

    def scale_for(self, extent: np.ndarray, u: float = 0.5) -> float:
        """A uniform scale factor that brings a model of bounding-box ``extent``
        ([x, y, z] upright, z up) into this range.

        Each axis allows factors in [min / extent, max / extent]; the horizontal sides are
        matched larger-to-width. Where the intervals overlap, ``u`` in [0, 1] picks a
        factor in the overlap (log-uniformly); where they do not (a model with another
        class's proportions), the geometric middle of the two limits is the least bad.
        """
        extent = np.asarray(extent, dtype=float)
        ordered = np.array([max(extent[0], extent[1]), min(extent[0], extent[1]), extent[2]])
        lo, hi = np.asarray(self.size_min, float), np.asarray(self.size_max, float)
        usable = (ordered > 1e-9) & (hi > 0)
        if not usable.any():
            raise InputError("model", f"has no extent to scale ({extent})")
        low = np.max(lo[usable] / ordered[usable])
        high = np.min(hi[usable] / ordered[usable])
        if low <= high:
            return float(low * (high / low) ** u) if low > 0 else float(high * u or high)
        return float(np.sqrt(low * high))

    def holds(self, extents: np.ndarray, tolerance: float = 0.15) -> bool:
        """Whether an object of this class can show a view with these principal extents
        (see :func:`extent_limits`), with ``tolerance`` (relative) for noise."""
        return holds(extent_limits(self.size_max), extents, tolerance)


def extent_limits(size_max: np.ndarray) -> np.ndarray:
    """Upper bounds on the sorted principal extents (e1 >= e2 >= e3) of any view of an
    object inside a box with sorted sides a >= b >= c: e1 <= |(a, b, c)| (no chord is
    longer than the diagonal), e2 <= |(a, b)|, e3 <= |(b, c)|. Comparing e_i with the
    sides themselves would be wrong: a chair seen at 45 degrees spans its seat's
    diagonal, not its width."""
    a, b, c = np.sort(np.asarray(size_max, dtype=float))[::-1]
    return np.array([np.sqrt(a * a + b * b + c * c), np.hypot(a, b), np.hypot(b, c)])


def holds(limits: np.ndarray, extents: np.ndarray, tolerance: float) -> bool:
    query = np.sort(np.asarray(extents, dtype=float))[::-1]
    return bool((query <= limits * (1.0 + tolerance)).all())


def fits_upright(size_min: np.ndarray, size_max: np.ndarray, box: np.ndarray,
                 tolerance: float) -> bool:
    """Whether an object standing on a support plane, seen with the box ``box`` =
    [length, width, height] (footprint sides in any order, height above the plane), can
    be of a class with sizes [width, depth, height] in [size_min, size_max].

    Unlike the view-independent limits of :func:`extent_limits`, a box on the support
    plane knows which side is up: the height is measured from the plane (the plane hides
    nothing of it), so it must lie within the class's height range, both ends; the
    visible footprint can only be smaller than the object's (a partial view), so its
    sides are checked against the class's largest width and depth only. This is what
    tells a flat round tin (19 x 19 x 7.5 cm) from a cereal box (at least 25 cm high)."""
    length, width = sorted(np.asarray(box[:2], dtype=float))[::-1]
    height = float(box[2])
    big, small = sorted(np.asarray(size_max[:2], dtype=float))[::-1]
    grow, shrink = 1.0 + tolerance, max(0.0, 1.0 - tolerance)
    return bool(length <= big * grow and width <= small * grow
                and size_min[2] * shrink <= height <= size_max[2] * grow)


@dataclass(frozen=True)
class ClassTable:
    classes: dict[str, SizeRange]

    def __contains__(self, name: str) -> bool:
        return name in self.classes

    def __getitem__(self, name: str) -> SizeRange:
        try:
            return self.classes[name]
        except KeyError:
            raise InputError("class", f"unknown class {name!r}; the class table knows: "
                             f"{', '.join(sorted(self.classes))}") from None

    def names(self, group: str | None = None) -> list[str]:
        return sorted(n for n, s in self.classes.items() if group is None or s.group == group)


CLASS_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
UP_AXES = ("x", "y", "z")


def load_class_table(path: str | Path | None = None) -> ClassTable:
    """The shipped table, or the JSON file at ``path`` (same layout): ``{"classes":
    {name: {"size_min": [w, d, h], "size_max": [w, d, h], "group": str, "up": "x"|"y"|"z"},
    ...}}``. Names are lower-case Prolog atoms (``[a-z][a-z0-9_]*``: they become rule
    heads and file names); ``up`` (optional) is the up axis of that class's mesh files.
    Any mistake is one :class:`InputError` naming the file, the class and the problem."""
    try:
        if path is None:
            text = resources.files("objcat").joinpath("data", "classes.json").read_text()
            source = "objcat/data/classes.json"
        else:
            text, source = Path(path).read_text(), str(path)
    except FileNotFoundError:
        raise InputError(path, "no such class table") from None
    except (IsADirectoryError, UnicodeDecodeError) as exc:
        raise InputError(path, f"not a class table ({exc})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(source, f"not JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(data, dict) or not isinstance(data.get("classes"), dict):
        raise InputError(source, 'needs a top-level object {"classes": {name: {...}}}')
    if not data["classes"]:
        raise InputError(source, "defines no classes")
    return ClassTable({name: _entry(source, name, entry)
                       for name, entry in data["classes"].items()})


def _entry(source: str, name: str, entry) -> SizeRange:
    """One validated class entry."""
    where = f"class {name!r}"
    if not CLASS_NAME.match(name):
        raise InputError(source, f"{where}: a class name is lower-case letters, digits and "
                         "_ starting with a letter (it becomes a Prolog atom)")
    if not isinstance(entry, dict):
        raise InputError(source, f"{where}: needs an object with size_min and size_max")
    unknown = sorted(set(entry) - {"size_min", "size_max", "group", "up", "_doc"})
    if unknown:
        raise InputError(source, f"{where}: unknown key(s) {', '.join(unknown)} (known: "
                         "size_min, size_max, group, up)")
    sizes = []
    for key in ("size_min", "size_max"):
        value = entry.get(key)
        if value is None:
            raise InputError(source, f"{where}: {key} missing ([width, depth, height] m)")
        if (not isinstance(value, list) or len(value) != 3
                or not all(isinstance(v, int | float) and not isinstance(v, bool)
                           and np.isfinite(v) for v in value)):
            raise InputError(source, f"{where}: {key} must be 3 numbers [width, depth, "
                             f"height] in metres, got {value!r}")
        sizes.append(tuple(float(v) for v in value))
    lo, hi = sizes
    if min(lo) < 0:
        raise InputError(source, f"{where}: size_min {list(lo)} has a negative size")
    bad = [axis for axis, a, b in zip(("width", "depth", "height"), lo, hi, strict=True)
           if a > b]
    if bad:
        raise InputError(source, f"{where}: size_min exceeds size_max in {', '.join(bad)}")
    if max(hi) <= 0:
        raise InputError(source, f"{where}: size_max {list(hi)} is all zero")
    if max(hi) > 20:
        raise InputError(source, f"{where}: size_max {list(hi)} exceeds 20 m: sizes are "
                         "metres")
    up = entry.get("up")
    if up is not None and up not in UP_AXES:
        raise InputError(source, f"{where}: up must be one of x, y, z, got {up!r}")
    group = entry.get("group", "")
    if not isinstance(group, str):
        raise InputError(source, f"{where}: group must be a string")
    return SizeRange(lo, hi, group, up)
