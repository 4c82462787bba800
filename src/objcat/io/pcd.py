"""PCD (Point Cloud Library) files: all three encodings, any field set.

Why our own reader: Open3D's readers drop fields they do not know (``label``, arbitrary
``COUNT > 1`` fields) and do not keep the organized H x W layout, which every later stage
of objcat needs. Decoding is vectorised: binary data is one ``np.frombuffer`` with a
structured dtype, binary_compressed is one LZF call (liblzf via python-lzf) and a
reshape of the field-major block.

Field mapping to :class:`objcat.Cloud`: ``x y z`` -> points; ``rgb`` (packed float) or
``rgba`` (packed uint32) -> colors; ``label`` -> labels; ``normal_x normal_y normal_z``
-> normals; every other field (``intensity``, ``curvature``, ...) -> ``Cloud.fields``
under its own name; padding fields named ``_`` are skipped.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import lzf
import numpy as np

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_bytes
from objcat.io.files import read_bytes

ENCODINGS = ("ascii", "binary", "binary_compressed")
_TYPE_CODES = {("F", 4): "<f4", ("F", 8): "<f8", ("U", 1): "u1", ("U", 2): "<u2",
               ("U", 4): "<u4", ("U", 8): "<u8", ("I", 1): "i1", ("I", 2): "<i2",
               ("I", 4): "<i4", ("I", 8): "<i8"}
_NORMAL_FIELDS = ("normal_x", "normal_y", "normal_z")
_REQUIRED = ("FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "DATA")


@dataclass(frozen=True)
class PcdHeader:
    """The parsed header of a PCD file; ``data_offset`` is where the payload starts."""

    fields: tuple[str, ...]
    sizes: tuple[int, ...]
    types: tuple[str, ...]
    counts: tuple[int, ...]
    width: int
    height: int
    viewpoint: tuple[float, ...]
    points: int
    encoding: str
    data_offset: int

    @property
    def dtype(self) -> np.dtype:
        """Structured dtype of one point record (the binary layout, no padding)."""
        return np.dtype([
            (f"f{i}", _TYPE_CODES[(t, s)], (c,) if c > 1 else ())
            for i, (t, s, c) in enumerate(zip(self.types, self.sizes, self.counts, strict=True))
        ])


def parse_header(raw: bytes, path: str | os.PathLike[str]) -> PcdHeader:
    """Parse the ASCII header that precedes the payload; raise InputError on any mistake."""
    entries: dict[str, list[str]] = {}
    offset = 0
    while True:
        end = raw.find(b"\n", offset)
        if end < 0:
            raise InputError(path, "PCD header has no DATA line (truncated or not a PCD file)")
        line = raw[offset:end].decode("ascii", errors="replace").strip()
        offset = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        entries[key.upper()] = values
        if key.upper() == "DATA":
            break
        if len(entries) > 32:
            raise InputError(path, "not a PCD file (no DATA line in the header)")
    missing = [k for k in _REQUIRED if k not in entries]
    if missing:
        raise InputError(path, f"PCD header lacks {', '.join(missing)}")
    fields = tuple(entries["FIELDS"])
    n = len(fields)
    counts_raw = entries.get("COUNT", ["1"] * n)
    for key, values in (("SIZE", entries["SIZE"]), ("TYPE", entries["TYPE"]),
                        ("COUNT", counts_raw)):
        if len(values) != n:
            raise InputError(path, f"PCD header has {n} FIELDS but {len(values)} {key} values")
    try:
        sizes = tuple(int(s) for s in entries["SIZE"])
        counts = tuple(int(c) for c in counts_raw)
        width, height = int(entries["WIDTH"][0]), int(entries["HEIGHT"][0])
        points = int(entries.get("POINTS", [width * height])[0])
        viewpoint = tuple(float(v) for v in entries.get("VIEWPOINT", "0 0 0 1 0 0 0".split()))
    except (ValueError, IndexError) as exc:
        raise InputError(path, f"PCD header has a malformed number ({exc})") from None
    types = tuple(t.upper() for t in entries["TYPE"])
    for t, s in zip(types, sizes, strict=True):
        if (t, s) not in _TYPE_CODES:
            raise InputError(path, f"PCD field type {t}{s} is not supported")
    if min(counts, default=1) < 1 or width < 0 or height < 1:
        raise InputError(path, "PCD header has a non-positive COUNT, WIDTH or HEIGHT")
    if sum(s * c for s, c in zip(sizes, counts, strict=True)) >= 2**31:
        raise InputError(path, "PCD header's COUNT values give a point record over 2 GiB")
    if points != width * height:
        raise InputError(path, f"PCD POINTS {points} != WIDTH * HEIGHT {width * height}")
    if len(viewpoint) != 7:
        raise InputError(path, "PCD VIEWPOINT needs 7 numbers")
    encoding = entries["DATA"][0].lower() if entries["DATA"] else ""
    if encoding not in ENCODINGS:
        raise InputError(path, f"PCD DATA encoding {encoding!r} is not one of {ENCODINGS}")
    for axis in "xyz":
        if axis not in fields:
            raise InputError(path, f"PCD file has no {axis!r} field")
        if counts[fields.index(axis)] != 1:
            raise InputError(path, f"PCD field {axis!r} must have COUNT 1")
    return PcdHeader(fields, sizes, types, counts, width, height, viewpoint, points, encoding,
                     offset)


def _decode_ascii(payload: bytes, header: PcdHeader, path) -> list[np.ndarray]:
    """One line per point, exactly the header's values on each; a value that does not fit
    its field (-1 in U4, 300 in U1, 1e39 in F4) is an error, not a wrapped number."""
    per_point = sum(header.counts)
    if header.points and not payload.rstrip(b" \t\r").endswith(b"\n"):
        raise InputError(path, "ascii data ends inside a line (truncated?)")
    lines = [line for line in payload.split(b"\n") if line.strip()]
    if len(lines) != header.points:
        raise InputError(path, f"ascii data has {len(lines)} lines, header promises "
                         f"{header.points} points" + (" (truncated?)"
                                                      if len(lines) < header.points else ""))
    tokens = payload.split()
    if len(tokens) != header.points * per_point:
        bad = next(n for n, line in enumerate(lines) if len(line.split()) != per_point)
        raise InputError(path, f"ascii point {bad} has {len(lines[bad].split())} values, "
                         f"the header's fields need {per_point}")
    table = np.array(tokens).reshape(header.points, per_point)
    record = np.empty(header.points, dtype=header.dtype)
    column = 0
    for i, count in enumerate(header.counts):
        target = record.dtype[i].base
        chunk = table[:, column:column + count]
        name = f"{header.fields[i]!r} ({header.types[i]}{header.sizes[i]})"
        if header.fields[i] in ("rgb", "rgba") and target == np.float32:
            values = _ascii_packed_colour(_parse_floats(chunk, np.dtype(np.float64), name, path))
        elif target.kind == "f":
            values = _parse_floats(chunk, target, name, path)
        else:
            values = _parse_integers(chunk, target, name, path)
        record[f"f{i}"] = values.reshape(record[f"f{i}"].shape)
        column += count
    return _record_columns(record)


def _parse_floats(chunk: np.ndarray, target: np.dtype, name: str, path) -> np.ndarray:
    try:
        parsed = chunk.astype(np.float64)
    except ValueError as exc:
        raise InputError(path, f"ascii field {name} has a value that is not a number "
                         f"({exc})") from None
    big = np.isinf(parsed) | (np.abs(np.nan_to_num(parsed)) > np.finfo(target).max)
    if big.any():  # "inf" written as such is a value; 1e39 for a float32 is not
        written = [v.decode("ascii", "replace") for v in chunk[big].tolist()]
        wrong = [v for v in written if "inf" not in v.lower()]
        if wrong:
            raise InputError(path, f"ascii field {name}: {wrong[0]} is out of range")
    return parsed.astype(target)


def _parse_integers(chunk: np.ndarray, target: np.dtype, name: str, path) -> np.ndarray:
    try:
        parsed = np.array([int(v) for v in chunk.ravel().tolist()], dtype=object)
    except ValueError as exc:
        raise InputError(path, f"ascii field {name} has a value that is not an integer "
                         f"({exc})") from None
    info = np.iinfo(target)
    outside = (parsed < info.min) | (parsed > info.max)
    if outside.any():
        raise InputError(path, f"ascii field {name}: {parsed[outside][0]} is outside "
                         f"{info.min}..{info.max}")
    return parsed.astype(target).reshape(chunk.shape)


def _record_columns(record: np.ndarray) -> list[np.ndarray]:
    return [record[name] for name in record.dtype.names]


def _ascii_packed_colour(parsed: np.ndarray) -> np.ndarray:
    """A float ``rgb`` column as written in ascii: PCL writes the packed bits as an unsigned
    integer (a float would lose them), older writers the float itself. Integers in
    [0, 2**32) are taken as bits; anything else as the float value."""
    as_bits = (parsed == np.floor(parsed)) & (parsed >= 1) & (parsed < 2**32)
    out = parsed.astype(np.float32)
    out[as_bits] = parsed[as_bits].astype(np.uint32).view(np.float32)
    return out


def _decode_binary(payload: bytes, header: PcdHeader, path) -> list[np.ndarray]:
    need = header.points * header.dtype.itemsize
    if len(payload) < need:
        raise InputError(path, f"binary data has {len(payload)} bytes, header promises {need} "
                         "(truncated?)")
    return _record_columns(np.frombuffer(payload, dtype=header.dtype, count=header.points))


def _decode_compressed(payload: bytes, header: PcdHeader, path) -> list[np.ndarray]:
    if len(payload) < 8:
        raise InputError(path, "binary_compressed data is missing its size words (truncated)")
    compressed_size, raw_size = np.frombuffer(payload[:8], dtype="<u4")
    need = header.points * header.dtype.itemsize
    if raw_size != need:
        raise InputError(path, f"binary_compressed block holds {raw_size} bytes, header "
                         f"promises {need}")
    block = payload[8:8 + int(compressed_size)]
    if len(block) < compressed_size:
        raise InputError(path, f"binary_compressed block is {len(block)} of {compressed_size} "
                         "bytes (truncated)")
    if need == 0:
        return _record_columns(np.empty(0, dtype=header.dtype))
    try:
        raw = lzf.decompress(block, int(raw_size))
    except ValueError:
        raw = None
    if raw is None or len(raw) != raw_size:
        raise InputError(path, "binary_compressed block is not valid LZF data (corrupt)")
    return field_major_columns(raw, header)


def field_major_columns(raw: bytes, header: PcdHeader) -> list[np.ndarray]:
    """Views of PCL's field-major block (one field after another), no copy: each field is
    already contiguous, so building point records first would only cost time."""
    columns, start = [], 0
    for i, count in enumerate(header.counts):
        base = header.dtype[i].base
        column = np.frombuffer(raw, dtype=base, count=header.points * count, offset=start)
        columns.append(column.reshape((header.points, count) if count > 1 else -1))
        start += header.points * count * base.itemsize
    return columns


_DECODERS = {"ascii": _decode_ascii, "binary": _decode_binary,
             "binary_compressed": _decode_compressed}


def unpack_rgb(packed: np.ndarray) -> np.ndarray:
    """PCL's packed colour (uint32 0x00RRGGBB, or the same bits in a float32) to RGB uint8."""
    bits = np.ascontiguousarray(packed).view(np.uint32).astype("<u4", copy=False)
    # In little-endian memory 0xAARRGGBB is the bytes B G R A: pick R G B, no shifting.
    return bits.view(np.uint8).reshape(bits.shape + (4,))[..., 2::-1].copy()


def pack_rgb(colors: np.ndarray, alpha: int = 255) -> np.ndarray:
    """RGB uint8 (..., 3) to PCL's packed uint32 with the given alpha."""
    c = colors.astype(np.uint32)
    return (np.uint32(alpha) << 24) | (c[..., 0] << 16) | (c[..., 1] << 8) | c[..., 2]


def viewpoint_to_pose(viewpoint: tuple[float, ...]) -> np.ndarray:
    """PCD VIEWPOINT (tx ty tz qw qx qy qz) to a 4 x 4 sensor-to-world matrix."""
    t, (w, x, y, z) = np.array(viewpoint[:3]), viewpoint[3:]
    norm = np.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    pose = np.eye(4)
    pose[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    pose[:3, 3] = t
    return pose


def pose_to_viewpoint(pose: np.ndarray) -> tuple[float, ...]:
    """Inverse of :func:`viewpoint_to_pose` (rotation part must be orthonormal)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    return (*pose[:3, 3].tolist(), w, x, y, z)


def read_pcd(path: str | os.PathLike[str]) -> Cloud:
    """Read a PCD file (ascii, binary or binary_compressed) into a Cloud."""
    return decode_pcd(read_bytes(path, "PCD file"), path)


def decode_pcd(raw: bytes, source: str | os.PathLike[str] = "pcd") -> Cloud:
    """A Cloud from the bytes of a PCD file; ``source`` names it in error messages."""
    header = parse_header(raw, source)
    columns = _DECODERS[header.encoding](raw[header.data_offset:], header, source)
    try:
        return _columns_to_cloud(columns, header)
    except InputError as exc:  # a field of the wrong shape for its role, e.g. COUNT 3 label
        raise InputError(source, exc.problem) from None


def _columns_to_cloud(decoded: list[np.ndarray], header: PcdHeader) -> Cloud:
    """Map the decoded fields to Cloud attributes; every array is a fresh, writable copy
    (the decoded columns may be read-only views of the file's bytes)."""
    lead = (header.height, header.width) if header.height > 1 else (header.points,)
    columns = {name: column.reshape(lead + column.shape[1:])
               for name, column in zip(header.fields, decoded, strict=True) if name != "_"}
    points = np.stack([columns.pop(a) for a in "xyz"], axis=-1).astype(np.float32, copy=False)
    colors = None
    for name in ("rgb", "rgba"):
        column = columns.get(name)
        if column is not None and column.dtype.itemsize == 4 and column.ndim == len(lead):
            colors = unpack_rgb(columns.pop(name))
            break
    labels = None
    label = columns.get("label")
    if label is not None and label.dtype.kind in "ui" and label.ndim == len(lead):
        labels = columns.pop("label").astype(np.uint32)
    normals = None
    if all(n in columns and columns[n].ndim == len(lead) for n in _NORMAL_FIELDS):
        normals = np.stack([columns.pop(n) for n in _NORMAL_FIELDS], axis=-1)
    return Cloud(points=points, colors=colors, labels=labels, normals=normals,
                 fields={k: np.array(v) for k, v in columns.items()},
                 pose=viewpoint_to_pose(header.viewpoint))


def _cloud_columns(cloud: Cloud) -> list[tuple[str, np.ndarray]]:
    """The named per-point columns to write, flattened to (N,) or (N, count)."""
    n = cloud.size
    pts = cloud.flat()
    columns = [("x", pts[:, 0]), ("y", pts[:, 1]), ("z", pts[:, 2])]
    if cloud.colors is not None:
        columns.append(("rgb", pack_rgb(cloud.colors.reshape(n, 3)).view(np.float32)))
    if cloud.labels is not None:
        columns.append(("label", cloud.labels.reshape(n)))
    if cloud.normals is not None:
        normals = cloud.normals.reshape(n, 3)
        columns += [(name, normals[:, i]) for i, name in enumerate(_NORMAL_FIELDS)]
    for name, value in cloud.fields.items():
        columns.append((name, value.reshape((n,) + value.shape[len(cloud.shape):])))
    return columns


def _type_of(array: np.ndarray) -> tuple[str, int]:
    kind = {"f": "F", "u": "U", "i": "I", "b": "U"}.get(array.dtype.kind)
    if kind is None or (kind, array.dtype.itemsize) not in _TYPE_CODES:
        raise InputError("pcd", f"cannot store dtype {array.dtype} in a PCD field")
    return kind, array.dtype.itemsize


def encode_pcd(cloud: Cloud, encoding: str = "binary_compressed") -> bytes:
    """The bytes of a PCD v0.7 file holding every attribute of ``cloud``."""
    if encoding not in ENCODINGS:
        raise InputError("encoding", f"must be one of {ENCODINGS}, got {encoding!r}")
    columns = _cloud_columns(cloud)
    types = [_type_of(c) for _, c in columns]
    counts = [1 if c.ndim == 1 else int(np.prod(c.shape[1:])) for _, c in columns]
    height, width = cloud.shape if cloud.is_organized else (1, cloud.size)
    viewpoint = " ".join(f"{v:.17g}" for v in pose_to_viewpoint(cloud.pose))
    header = (
        "# .PCD v0.7 - Point Cloud Data file format (written by objcat)\nVERSION 0.7\n"
        f"FIELDS {' '.join(n for n, _ in columns)}\n"
        f"SIZE {' '.join(str(s) for _, s in types)}\n"
        f"TYPE {' '.join(t for t, _ in types)}\n"
        f"COUNT {' '.join(map(str, counts))}\n"
        f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT {viewpoint}\n"
        f"POINTS {cloud.size}\nDATA {encoding}\n"
    ).encode("ascii")
    flat = [np.ascontiguousarray(c.reshape(cloud.size, count).astype(_TYPE_CODES[t]))
            for (_, c), t, count in zip(columns, types, counts, strict=True)]
    if encoding == "ascii":
        return header + _ascii_payload(flat, types, [n for n, _ in columns])
    if encoding == "binary":
        dtype = np.dtype([(f"f{i}", a.dtype, (a.shape[1],)) for i, a in enumerate(flat)])
        record = np.empty(cloud.size, dtype=dtype)
        for i, a in enumerate(flat):
            record[f"f{i}"] = a
        return header + record.tobytes()
    raw = b"".join(a.tobytes() for a in flat)
    compressed = lzf.compress(raw, len(raw) + len(raw) // 16 + 64) if raw else b""
    sizes = np.array([len(compressed), len(raw)], dtype="<u4").tobytes()
    return header + sizes + compressed


def _ascii_payload(flat: list[np.ndarray], types: list[tuple[str, int]],
                   names: list[str]) -> bytes:
    # repr-precision floats (%.9g for float32, %.17g for float64) keep the round trip exact.
    formats = []
    for i, (array, (kind, size)) in enumerate(zip(flat, types, strict=True)):
        if names[i] in ("rgb", "rgba") and array.dtype == np.float32:
            flat[i] = array.view(np.uint32)  # packed bits as an integer, as PCL writes them
            kind = "U"
        fmt = ("%.9g" if size == 4 else "%.17g") if kind == "F" else "%d"
        formats += [fmt] * array.shape[1]
    if not flat or len(flat[0]) == 0:
        return b""
    table = np.concatenate([a.astype(object) for a in flat], axis=1)
    line = " ".join(formats) + "\n"
    return "".join(line % tuple(row) for row in table).encode("ascii")


def write_pcd(cloud: Cloud, path: str | os.PathLike[str],
              encoding: str = "binary_compressed") -> None:
    """Write ``cloud`` to ``path`` atomically (temporary file, then rename)."""
    atomic_write_bytes(path, encode_pcd(cloud, encoding))
