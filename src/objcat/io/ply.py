"""PLY point clouds: ascii, binary little and big endian, any vertex property set.

Why our own reader: Open3D's PLY reader keeps only positions, colours and normals (it
drops ``label``, ``intensity`` and every other property) and has no organized layout.
Decoding is vectorised: a binary vertex element is one ``np.frombuffer`` with a
structured dtype; elements before it (rare) are skipped, row by row only when they hold
list properties.

Property mapping to :class:`objcat.Cloud`: ``x y z`` -> points; ``red green blue`` ->
colors; ``label`` -> labels; ``nx ny nz`` (or ``normal_x``...) -> normals; every other
vertex property -> ``Cloud.fields``. objcat writes three comments that make its own
files round-trip exactly and that other readers ignore: ``objcat organized W H`` (the
H x W layout), ``objcat intrinsics {json}`` and ``objcat pose <16 numbers>``; columns of
a multi-valued field ``f`` are written as ``f_0 .. f_k`` and listed in
``objcat fields f:k``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_bytes
from objcat.io.files import read_bytes

FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")
_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
          "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
          "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
          "float64": "f8"}
_TYPE_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int",
               "u4": "uint", "f4": "float", "f8": "double"}
_NORMALS = (("nx", "ny", "nz"), ("normal_x", "normal_y", "normal_z"))
_COLOURS = (("red", "green", "blue"), ("r", "g", "b"))


@dataclass(frozen=True)
class PlyProperty:
    name: str
    dtype: str  # numpy type code without byte order, e.g. "f4"
    count_dtype: str | None = None  # set for list properties


@dataclass(frozen=True)
class PlyElement:
    name: str
    count: int
    properties: tuple[PlyProperty, ...]

    @property
    def has_lists(self) -> bool:
        return any(p.count_dtype for p in self.properties)


@dataclass(frozen=True)
class PlyHeader:
    format: str
    elements: tuple[PlyElement, ...]
    comments: tuple[str, ...]
    data_offset: int

    @property
    def byte_order(self) -> str:
        return ">" if self.format == "binary_big_endian" else "<"


def parse_ply_header(raw: bytes, path: str | os.PathLike[str]) -> PlyHeader:
    """Parse the header up to ``end_header``; raise InputError naming the problem."""
    if not raw.startswith(b"ply"):
        raise InputError(path, "not a PLY file (does not start with 'ply')")
    end = raw.find(b"end_header")
    if end < 0:
        raise InputError(path, "PLY header has no end_header line (truncated?)")
    newline = raw.find(b"\n", end)
    offset = len(raw) if newline < 0 else newline + 1
    fmt, comments = None, []
    elements: list[tuple[str, int, list[PlyProperty]]] = []
    for number, line in enumerate(raw[:end].decode("ascii", "replace").splitlines()[1:], 2):
        words = line.split()
        if not words:
            continue
        key = words[0]
        try:
            if key == "format":
                fmt = words[1]
            elif key in ("comment", "obj_info"):
                comments.append(line.split(None, 1)[1] if len(words) > 1 else "")
            elif key == "element":
                elements.append((words[1], int(words[2]), []))
            elif key == "property" and words[1] == "list":
                elements[-1][2].append(PlyProperty(words[4], _TYPES[words[3]],
                                                   _TYPES[words[2]]))
            elif key == "property":
                elements[-1][2].append(PlyProperty(words[2], _TYPES[words[1]]))
            else:
                raise ValueError(f"unknown keyword {key!r}")
        except (IndexError, KeyError, ValueError) as exc:
            raise InputError(path, f"PLY header line {number} {line.strip()!r} is malformed "
                             f"({exc})") from None
    if fmt not in FORMATS:
        raise InputError(path, f"PLY format {fmt!r} is not one of {FORMATS}")
    parsed = tuple(PlyElement(n, c, tuple(p)) for n, c, p in elements)
    for element in parsed:
        names = [p.name for p in element.properties]
        if element.count < 0 or len(set(names)) != len(names):
            raise InputError(path, f"PLY element {element.name!r} has a negative count or "
                             "a repeated property name")
    return PlyHeader(fmt, parsed, tuple(comments), offset)


def _scalar_dtype(element: PlyElement, order: str) -> np.dtype:
    return np.dtype([(p.name, order + p.dtype) for p in element.properties])


def _skip_binary(raw: bytes, offset: int, element: PlyElement, order: str, path) -> int:
    """Offset just after ``element``: vectorised for scalar rows, walking rows with lists."""
    if not element.has_lists:
        return offset + element.count * _scalar_dtype(element, order).itemsize
    for _ in range(element.count):
        for prop in element.properties:
            item = np.dtype(order + prop.dtype).itemsize
            if prop.count_dtype is None:
                offset += item
                continue
            count_type = np.dtype(order + prop.count_dtype)
            if offset + count_type.itemsize > len(raw):
                raise InputError(path, f"PLY element {element.name!r} is truncated")
            n = int(np.frombuffer(raw, count_type, 1, offset)[0])
            offset += count_type.itemsize + n * item
    return offset


def read_vertices(raw: bytes, header: PlyHeader, path) -> np.ndarray:
    """The vertex element as a structured array (one named column per property)."""
    names = [e.name for e in header.elements]
    if "vertex" not in names:
        raise InputError(path, "PLY file has no vertex element")
    index = names.index("vertex")
    vertex = header.elements[index]
    if vertex.has_lists:
        raise InputError(path, "PLY vertex element has list properties (not a point cloud)")
    order = header.byte_order
    dtype = _scalar_dtype(vertex, order)
    if header.format == "ascii":
        lines = raw[header.data_offset:].split(b"\n")
        start = sum(e.count for e in header.elements[:index])
        rows = lines[start:start + vertex.count]
        tokens = b" ".join(rows).split()
        per_row = len(vertex.properties)
        if len(rows) < vertex.count or len(tokens) != vertex.count * per_row:
            raise InputError(path, f"PLY ascii vertex data has {len(tokens)} values, header "
                             f"promises {vertex.count} x {per_row} (truncated or malformed)")
        table = np.array(tokens).reshape(vertex.count, per_row)
        record = np.empty(vertex.count, dtype=dtype)
        try:
            for i, prop in enumerate(vertex.properties):
                parsed = table[:, i].astype(np.float64 if prop.dtype[0] == "f" else np.int64)
                record[prop.name] = parsed
        except (ValueError, OverflowError) as exc:
            raise InputError(path, f"PLY ascii data has a value that is not a number "
                             f"({exc})") from None
        return record
    offset = header.data_offset
    for element in header.elements[:index]:
        offset = _skip_binary(raw, offset, element, order, path)
    need = vertex.count * dtype.itemsize
    if len(raw) - offset < need:
        raise InputError(path, f"PLY binary vertex data has {max(len(raw) - offset, 0)} "
                         f"bytes, header promises {need} (truncated?)")
    return np.frombuffer(raw, dtype=dtype, count=vertex.count, offset=offset)


def _comment_value(comments: tuple[str, ...], key: str) -> str | None:
    for comment in comments:
        if comment.startswith(f"objcat {key} "):
            return comment[len(key) + 8:]
    return None


def _take(columns: dict[str, np.ndarray], names: tuple[str, ...]) -> np.ndarray | None:
    if all(n in columns for n in names):
        return np.stack([columns.pop(n) for n in names], axis=-1)
    return None


def read_ply(path: str | os.PathLike[str]) -> Cloud:
    """Read the vertices of a PLY file (ascii or binary) into a Cloud."""
    return decode_ply(read_bytes(path, "PLY file"), path)


def decode_ply(raw: bytes, path: str | os.PathLike[str] = "ply") -> Cloud:
    """A Cloud from the bytes of a PLY file; ``path`` names it in error messages."""
    header = parse_ply_header(raw, path)
    record = read_vertices(raw, header, path)
    # Native byte order, so a big-endian file gives the same arrays as any other.
    columns = {name: record[name].astype(record.dtype[name].newbyteorder("="))
               for name in record.dtype.names or ()}
    for axis in "xyz":
        if axis not in columns:
            raise InputError(path, f"PLY vertex element has no {axis!r} property")
    points = _take(columns, ("x", "y", "z")).astype(np.float32)
    colors = None
    for names in _COLOURS:
        rgb = _take(columns, names)
        if rgb is not None:
            colors = rgb if rgb.dtype == np.uint8 else _float_colours(rgb)
            break
    normals = next((n for n in (_take(columns, names) for names in _NORMALS)
                    if n is not None), None)
    integer_label = "label" in columns and columns["label"].dtype.kind in "ui"
    labels = columns.pop("label") if integer_label else None  # a float label stays a field
    fields = _regroup(columns, _comment_value(header.comments, "fields"))
    cloud = Cloud(points=points, colors=colors, labels=labels, normals=normals,
                  fields=fields)
    return _apply_layout(cloud, header.comments, path)


def _float_colours(rgb: np.ndarray) -> np.ndarray:
    """Colours stored as numbers other than uchar: floats in [0, 1], integers in [0, 255]."""
    scale = 255.0 if rgb.dtype.kind == "f" and np.nanmax(rgb, initial=0) <= 1.0 else 1.0
    return np.clip(np.rint(rgb.astype(np.float64) * scale), 0, 255).astype(np.uint8)


def _regroup(columns: dict[str, np.ndarray], spec: str | None) -> dict[str, np.ndarray]:
    """Join ``f_0 .. f_k`` back into one (N, k) field for the fields named in ``spec``."""
    for item in (spec or "").split():
        name, _, count = item.rpartition(":")
        parts = [f"{name}_{i}" for i in range(int(count))] if count.isdigit() else []
        if parts and all(p in columns for p in parts):
            first = list(columns).index(parts[0])
            stacked = np.stack([columns.pop(p) for p in parts], axis=-1)
            items = list(columns.items())
            columns = dict(items[:first] + [(name, stacked)] + items[first:])
    return columns


def _apply_layout(cloud: Cloud, comments: tuple[str, ...], path) -> Cloud:
    """Restore the organized shape, intrinsics and pose that objcat wrote as comments."""
    try:
        organized = _comment_value(comments, "organized")
        if organized is not None:
            width, height = (int(v) for v in organized.split())
            if width * height == cloud.size:
                cloud = _reshape(cloud, (height, width))
        text = _comment_value(comments, "intrinsics")
        if text is not None and cloud.is_organized:
            cloud = cloud.with_(intrinsics=Intrinsics(**json.loads(text)))
        pose = _comment_value(comments, "pose")
        if pose is not None:
            cloud = cloud.with_(pose=np.array([float(v) for v in pose.split()]).reshape(4, 4))
    except (ValueError, TypeError) as exc:
        raise InputError(path, f"PLY objcat comment is malformed ({exc})") from None
    return cloud


def _reshape(cloud: Cloud, shape: tuple[int, int]) -> Cloud:
    def grid(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a.reshape(shape + a.shape[1:])

    return Cloud(points=grid(cloud.points), colors=grid(cloud.colors),
                 labels=grid(cloud.labels), normals=grid(cloud.normals),
                 fields={k: grid(v) for k, v in cloud.fields.items()}, pose=cloud.pose)


def _cloud_columns(cloud: Cloud) -> tuple[list[tuple[str, np.ndarray]], list[str]]:
    """Flat (N,) columns to write and the ``name:k`` list of split multi-valued fields."""
    n = cloud.size
    pts = cloud.flat()
    columns = [(a, pts[:, i]) for i, a in enumerate("xyz")]
    if cloud.colors is not None:
        colors = cloud.colors.reshape(n, 3)
        columns += [(c, colors[:, i]) for i, c in enumerate(_COLOURS[0])]
    if cloud.normals is not None:
        normals = cloud.normals.reshape(n, 3)
        columns += [(c, normals[:, i]) for i, c in enumerate(_NORMALS[0])]
    if cloud.labels is not None:
        columns.append(("label", cloud.labels.reshape(n)))
    grouped = []
    for name, value in cloud.fields.items():
        value = value.reshape(n, -1)
        if value.dtype.kind == "b":
            value = value.astype(np.uint8)
        if value.dtype.str[1:] not in _TYPE_NAMES:
            raise InputError(name, f"cannot store dtype {value.dtype} in a PLY property")
        if value.shape[1] == 1 and cloud.fields[name].ndim == len(cloud.shape):
            columns.append((name, value[:, 0]))
        else:
            grouped.append(f"{name}:{value.shape[1]}")
            columns += [(f"{name}_{i}", value[:, i]) for i in range(value.shape[1])]
    return columns, grouped


def encode_ply(cloud: Cloud, encoding: str = "binary_little_endian") -> bytes:
    """The bytes of a PLY file holding every attribute of ``cloud`` (one vertex element)."""
    if encoding not in FORMATS:
        raise InputError("encoding", f"must be one of {FORMATS}, got {encoding!r}")
    columns, grouped = _cloud_columns(cloud)
    lines = ["ply", f"format {encoding} 1.0", "comment written by objcat"]
    if cloud.is_organized:
        lines.append(f"comment objcat organized {cloud.shape[1]} {cloud.shape[0]}")
        if cloud.intrinsics is not None:
            lines.append("comment objcat intrinsics "
                         + json.dumps(json.loads(cloud.intrinsics.to_json())))
    if not np.array_equal(cloud.pose, np.eye(4)):
        lines.append("comment objcat pose " + " ".join(f"{v:.17g}" for v in cloud.pose.flat))
    if grouped:
        lines.append("comment objcat fields " + " ".join(grouped))
    lines.append(f"element vertex {cloud.size}")
    lines += [f"property {_TYPE_NAMES[c.dtype.str[1:]]} {n}" for n, c in columns]
    header = ("\n".join(lines) + "\nend_header\n").encode("ascii")
    order = ">" if encoding == "binary_big_endian" else "<"
    dtype = np.dtype([(n, order + c.dtype.str[1:]) for n, c in columns])
    record = np.empty(cloud.size, dtype=dtype)
    for name, column in columns:
        record[name] = column
    if encoding != "ascii":
        return header + record.tobytes()
    formats = " ".join("%.9g" if c.dtype == np.float32 else "%.17g" if c.dtype.kind == "f"
                       else "%d" for _, c in columns) + "\n"
    table = np.stack([c.astype(object) for _, c in columns], axis=1)
    return header + "".join(formats % tuple(row) for row in table).encode("ascii")


def write_ply(cloud: Cloud, path: str | os.PathLike[str],
              encoding: str = "binary_little_endian") -> None:
    """Write ``cloud`` to ``path`` atomically."""
    atomic_write_bytes(path, encode_ply(cloud, encoding))
