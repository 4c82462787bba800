"""ROS 1 and ROS 2 bags (``.bag``, ``.db3``, ``.mcap``, or a ROS 2 bag folder), read and
written with the pure-Python ``rosbags`` library: no ROS installation is needed.

What a robot records becomes a stream of :class:`objcat.io.frames.Frame`, one message of
the chosen topic at a time, so a long recording is processed in constant memory:

- ``sensor_msgs/PointCloud2``, organized (height > 1) or not, any field layout: fields map
  to :class:`objcat.Cloud` exactly as PCD fields do (``x y z``, ``rgb``/``rgba``, ``label``,
  ``normal_*``, anything else into ``Cloud.fields``), NaNs kept.
- ``sensor_msgs/Image`` depth, ``16UC1``/``mono16`` (millimetres, 0 = none) or ``32FC1``
  (metres, 0 or NaN = none), back-projected through the ``sensor_msgs/CameraInfo`` of the
  same namespace (``/cam/depth/image_raw`` -> ``/cam/depth/camera_info``) or through
  ``--intrinsics``; a colour image of the same size (``rgb8``, ``bgr8``, ``rgba8``,
  ``bgra8``, ``mono8``) recorded within ``COLOUR_TOLERANCE_S`` becomes ``Cloud.colors``.
- Rectified stereo pairs: a left and a right ``sensor_msgs/Image`` (``mono8``, ``rgb8``,
  ``bgr8``) paired by header stamp within ``STEREO_TOLERANCE_S``, with the CameraInfo of
  each camera (the left's projection matrix P is the rectified camera, the right's
  ``P[3] = -fx * baseline`` gives the baseline, as ROS's stereo_image_proc reads it); the
  matcher lives in :mod:`objcat.sensors.stereo` (``StereoBagFrames``), above this layer.
- ``/tf`` (``tf2_msgs/TFMessage``, ``/tf_static`` too) gives the camera's pose: the chain
  from the image's ``frame_id`` up to the root of the tree becomes ``Cloud.pose``
  (sensor-to-world, as a simulator's pose). Without tf, a ``sensor_msgs/Imu`` orientation
  gives the rotation relative to gravity (translation unknown, left at 0).

Imports of ``rosbags`` stay inside the functions that need it: the CLI loads this module
only when a bag is opened.
"""

from __future__ import annotations

import os
import posixpath
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
IMU = "sensor_msgs/msg/Imu"
FRAME_TYPES = (POINTCLOUD2, IMAGE)
BAG_SUFFIXES = (".bag", ".db3", ".mcap")
#: a colour image belongs to the depth image recorded within this many seconds
COLOUR_TOLERANCE_S = 0.02
#: a left and a right image whose header stamps differ by at most this many seconds are
#: one stereo pair (a stereo driver stamps both with the same capture time)
STEREO_TOLERANCE_S = 0.02
STEREO_ENCODINGS = ("mono8", "rgb8", "bgr8", "rgba8", "bgra8")
DEPTH_ENCODINGS = {"16UC1": ("u2", 1e-3), "mono16": ("u2", 1e-3), "32FC1": ("f4", 1.0)}
COLOUR_ENCODINGS = {"rgb8": (3, [0, 1, 2]), "bgr8": (3, [2, 1, 0]), "rgba8": (4, [0, 1, 2]),
                    "bgra8": (4, [2, 1, 0]), "mono8": (1, [0, 0, 0])}
# sensor_msgs/PointField datatypes
_POINTFIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_POINTFIELD_CODES = {np.dtype(v).str[1:]: k for k, v in _POINTFIELD_TYPES.items()}
_TF_MSGDEF = "geometry_msgs/TransformStamped[] transforms"


def is_bag(path: str | os.PathLike[str]) -> bool:
    """A ROS 1 bag, a ROS 2 storage file, or a ROS 2 bag folder (``metadata.yaml``)."""
    path = Path(path)
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.suffix.lower() in BAG_SUFFIXES


def _read_errors() -> tuple[type[BaseException], ...]:
    """Everything a damaged bag can raise while it is opened or read."""
    import sqlite3
    import struct
    import zlib

    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError

    errors: list[type[BaseException]] = [AnyReaderError, Reader1Error, Reader2Error, SerdeError,
                                         sqlite3.DatabaseError, struct.error, zlib.error,
                                         EOFError, OSError, ValueError, KeyError, IndexError,
                                         AssertionError, RuntimeError]
    try:
        import lz4.frame

        errors.append(lz4.frame.LZ4FrameError if hasattr(lz4.frame, "LZ4FrameError")
                      else RuntimeError)
    except ImportError:  # pragma: no cover - lz4 is a dependency of rosbags
        pass
    return tuple(errors)


def open_bag(path: str | os.PathLike[str]):
    """An open ``rosbags`` AnyReader (use as a context manager's value; close it)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    if not path.exists():
        raise InputError(path, "no such file or folder")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise InputError(path, "folder is not a ROS 2 bag (no metadata.yaml)")
    ros1 = path.suffix.lower() == ".bag"
    store = Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE
    try:
        reader = AnyReader([path], default_typestore=get_typestore(store))
        reader.open()
    except _read_errors() as exc:
        if ros1 and _has_ros1_magic(path):  # index lost (a truncated recording): scan
            return Ros1Scan(path)
        if path.suffix.lower() == ".mcap" and path.is_file() and _has_mcap_magic(path):
            return _open_truncated_mcap(path, exc)
        raise InputError(path, f"not a readable ROS bag ({_describe(exc)})") from None
    return reader


_MCAP_MAGIC = b"\x89MCAP0\r\n"


def _has_mcap_magic(path: Path) -> bool:
    with path.open("rb") as handle:
        return handle.read(8) == _MCAP_MAGIC


def _complete_records_end(bio, start: int, size: int) -> int:
    """Offset after the last whole top-level MCAP record (opcode, uint64 length, body)."""
    import struct

    position = start
    while position + 9 <= size:
        bio.seek(position)
        opcode, length = struct.unpack("<BQ", bio.read(9))
        if opcode == 0x02 or position + 9 + length > size:  # footer, or cut short
            break
        position += 9 + length
    return position


def _open_truncated_mcap(path: Path, first_error: BaseException):
    """An MCAP file without its footer (``ros2 bag record`` killed): rosbags' own
    summary-less scan, over the whole records before the cut; reading past them raises,
    so that the stream reports the truncation after yielding the frames before it."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import ReaderError
    from rosbags.rosbag2.storage_mcap import McapReader

    class TruncatedMcap(McapReader):
        def _open(self) -> None:
            bio = self.bio
            size = bio.seek(0, os.SEEK_END)
            bio.seek(8)
            if ord(bio.read(1)) != 0x01:
                raise ReaderError("MCAP header record missing")
            self.data_start = 9 + 8 + int.from_bytes(bio.read(8), "little")
            self.data_end = _complete_records_end(bio, self.data_start, size)
            self.cut = self.data_end < size
            self.meta_scan()
            stats = self.statistics
            self.connections = [c._replace(msgcount=stats.channel_message_counts.get(c.id, 0))
                                for c in self.connections]
            count = stats.message_count
            self.metadata = self.metadata._replace(
                duration=stats.end_time - stats.start_time + 1 if count else 0,
                start_time=stats.start_time if count else 2**63 - 1,
                end_time=stats.end_time + 1 if count else 0, message_count=count)

        def messages(self, connections, start=None, stop=None):
            yield from super().messages(connections, start, stop)
            raise ReaderError(f"MCAP file has no footer and ends inside a record at byte "
                              f"{self.data_end}" if self.cut else "MCAP file has no footer")

    reader = AnyReader([path])
    reader.readers[0].storage = TruncatedMcap(path)
    try:
        reader.open()
    except _read_errors() as exc:
        raise InputError(path, f"not a readable ROS bag ({_describe(first_error)}; "
                         f"scanning without the footer: {_describe(exc)})") from None
    return reader


def _has_ros1_magic(path: Path) -> bool:
    with path.open("rb") as handle:
        return handle.read(13) == b"#ROSBAG V2.0\n"


@dataclass(frozen=True)
class _ScanTopic:
    msgtype: str
    msgcount: int


class Ros1Scan:
    """A ROS 1 bag read front to back without its index, which is written last and so
    is missing when a recording was cut short: the chunks before the cut are read as
    they are, the damage raises when reached. Offers the part of ``AnyReader`` that
    :class:`BagFrames` and :func:`summarise_bag` use."""

    is2 = False

    def __init__(self, path: Path):
        from rosbags.typesys import Stores, get_typestore

        self.path = path
        self.typestore = get_typestore(Stores.EMPTY)
        self.connections: list = []
        counts: dict[int, int] = {}
        self.start_time = None
        try:
            for conn, stamp, _ in self._records():
                counts[conn] = counts.get(conn, 0) + 1
                if self.start_time is None:
                    self.start_time = stamp
        except _read_errors():
            pass  # the damage is reported when the messages are read
        self.start_time = self.start_time or 0
        self._counts = counts

    @property
    def topics(self) -> dict[str, _ScanTopic]:
        topics: dict[str, _ScanTopic] = {}
        for c in self.connections:
            old = topics.get(c.topic)
            topics[c.topic] = _ScanTopic(c.msgtype, self._counts.get(c.id, 0) +
                                         (old.msgcount if old else 0))
        return topics

    def _records(self) -> Iterator[tuple[int, int, bytes]]:
        """(connection id, time ns, raw message) in file order; registers connections."""
        import io

        from rosbags.interfaces import Connection, MessageDefinition, MessageDefinitionFormat
        from rosbags.rosbag1.reader import (
            Header,
            RecordType,
            decompressors,
            deserialize_time,
            normalize,
            read_bytes,
            read_uint32,
        )
        from rosbags.typesys import get_types_from_msg
        from rosbags.typesys.msg import normalize_msgtype

        known = {c.id for c in self.connections}
        with self.path.open("rb") as bio:
            bio.readline()
            header = Header.read(bio, RecordType.BAGHEADER)
            bio.seek(read_uint32(bio), os.SEEK_CUR)
            while bio.peek(1) if hasattr(bio, "peek") else True:
                header = Header.read(bio)
                if header.get_uint8("op") != RecordType.CHUNK:
                    bio.seek(read_uint32(bio), os.SEEK_CUR)
                    continue
                raw = decompressors[header.get_string("compression")](
                    read_bytes(bio, read_uint32(bio)))
                chunk = io.BytesIO(raw)
                while chunk.tell() < len(raw):
                    record = Header.read(chunk)
                    data = read_bytes(chunk, read_uint32(chunk))
                    op = record.get_uint8("op")
                    if op == RecordType.CONNECTION:
                        conn = record.get_uint32("conn")
                        if conn in known:
                            continue
                        fields = Header.read(io.BytesIO(len(data).to_bytes(4, "little") +
                                                        data))
                        msgtype = normalize_msgtype(fields.get_string("type"))
                        msgdef = fields.get_string("message_definition")
                        self.typestore.register(get_types_from_msg(msgdef, msgtype))
                        self.connections.append(Connection(
                            conn, normalize(record.get_string("topic")), msgtype,
                            MessageDefinition(MessageDefinitionFormat.MSG, msgdef),
                            fields.get_string("md5sum"), 0, None, self))
                        known.add(conn)
                    elif op == RecordType.MSGDATA:
                        yield record.get_uint32("conn"), deserialize_time(record["time"]), data

    def messages(self, connections=(), start: int | None = None, stop: int | None = None):
        wanted = {c.id for c in connections} if connections else None
        by_id = {c.id: c for c in self.connections}
        for conn, stamp, data in self._records():
            if (wanted is None or conn in wanted) and (start is None or stamp >= start) and \
                    (stop is None or stamp < stop):
                yield by_id[conn], stamp, data

    def deserialize(self, raw: bytes, msgtype: str):
        return self.typestore.deserialize_ros1(raw, msgtype)

    def close(self) -> None:
        pass


def _describe(exc: BaseException) -> str:
    text = " ".join(str(a) for a in exc.args) or type(exc).__name__
    return text if len(text) < 200 else text[:200] + "..."


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag: its type, message count and rate over its own time span."""

    topic: str
    msgtype: str
    count: int
    rate_hz: float | None
    start_s: float | None
    end_s: float | None

    def to_dict(self) -> dict:
        return {"topic": self.topic, "type": self.msgtype, "count": self.count,
                "rate_hz": None if self.rate_hz is None else round(self.rate_hz, 3),
                "start_s": self.start_s, "end_s": self.end_s}


def summarise_bag(path: str | os.PathLike[str]) -> dict:
    """Topics, types, counts and rates of a bag (timestamps only; no message is decoded)."""
    reader = open_bag(path)
    try:
        first: dict[str, int] = {}
        last: dict[str, int] = {}
        counts: dict[str, int] = {}
        try:
            for connection, stamp, _ in reader.messages():
                topic = connection.topic
                first.setdefault(topic, stamp)
                last[topic] = stamp
                counts[topic] = counts.get(topic, 0) + 1
        except _read_errors() as exc:
            raise InputError(path, f"bag is truncated or corrupt ({_describe(exc)})") from None
        origin = min(first.values()) if first else 0
        topics = []
        for name, info in sorted(reader.topics.items()):
            n = counts.get(name, 0)
            span = (last[name] - first[name]) / 1e9 if n else 0.0
            topics.append(TopicSummary(
                name, info.msgtype or "?", n, (n - 1) / span if n > 1 and span > 0 else None,
                round((first[name] - origin) / 1e9, 6) if n else None,
                round((last[name] - origin) / 1e9, 6) if n else None))
        return {"file": str(path), "format": "ros1 bag" if not reader.is2 else "ros2 bag",
                "messages": sum(counts.values()),
                "duration_s": round((max(last.values()) - origin) / 1e9, 6) if last else 0.0,
                "topics": [t.to_dict() for t in topics]}
    finally:
        reader.close()


# ------------------------------------------------------------------ message conversion
def stamp_ns(message) -> int:
    """The header stamp of a message in nanoseconds."""
    stamp = message.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _pointfield_dtype(message, source) -> tuple[list[str], np.dtype]:
    names, formats, offsets = [], [], []
    order = ">" if message.is_bigendian else "<"
    for f in message.fields:
        code = _POINTFIELD_TYPES.get(int(f.datatype))
        if code is None:
            raise InputError(source, f"PointCloud2 field {f.name!r} has unknown datatype "
                             f"{f.datatype}")
        if not f.name or f.name in names:
            continue
        names.append(f.name)
        count = int(f.count) if int(f.count) > 0 else 1
        formats.append((order + code, (count,)) if count > 1 else order + code)
        offsets.append(int(f.offset))
    missing = [a for a in "xyz" if a not in names]
    if missing:
        raise InputError(source, f"PointCloud2 has no {'/'.join(missing)} field "
                         f"(fields: {', '.join(names) or 'none'})")
    try:
        dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets,
                          "itemsize": int(message.point_step)})
    except ValueError as exc:
        raise InputError(source, f"PointCloud2 field layout does not fit point_step "
                         f"{message.point_step} ({exc})") from None
    return names, dtype


def pointcloud2_to_cloud(message, source: str | os.PathLike[str] = "PointCloud2") -> Cloud:
    """A ``sensor_msgs/PointCloud2`` as a Cloud: organized when height > 1, fields mapped as
    for PCD files (see :mod:`objcat.io.pcd`), row padding (row_step) skipped."""
    from objcat.io.pcd import PcdHeader, _columns_to_cloud

    names, dtype = _pointfield_dtype(message, source)
    height, width = int(message.height), int(message.width)
    data = np.asarray(message.data, dtype=np.uint8)
    row_step = int(message.row_step) or width * dtype.itemsize
    if width * dtype.itemsize > row_step or len(data) < row_step * (height - 1) + \
            width * dtype.itemsize:
        raise InputError(source, f"PointCloud2 data holds {len(data)} bytes, too few for "
                         f"{height} x {width} points of {dtype.itemsize} bytes")
    rows = np.lib.stride_tricks.as_strided(
        data, shape=(height, width * dtype.itemsize), strides=(row_step, 1))
    records = np.ascontiguousarray(rows).view(dtype).reshape(height * width)
    columns = [np.ascontiguousarray(records[n]).astype(records.dtype[n].base.newbyteorder("="))
               for n in names]
    header = PcdHeader(fields=tuple(names), sizes=(), types=(), counts=(), width=width,
                       height=height, viewpoint=(0, 0, 0, 1, 0, 0, 0), points=height * width,
                       encoding="binary", data_offset=0)
    return _columns_to_cloud(columns, header)


def cloud_to_pointcloud2(cloud: Cloud, typestore, stamp: int, frame_id: str):
    """A Cloud as a ``sensor_msgs/PointCloud2`` of ``typestore`` (ROS 1 or 2): every
    attribute becomes a field, in the PCD writer's order and naming."""
    from objcat.io.pcd import _cloud_columns

    columns = _cloud_columns(cloud)
    types = typestore.types
    point_field = types["sensor_msgs/msg/PointField"]
    fields, layout, offset = [], [], 0
    for name, column in columns:
        code = _POINTFIELD_CODES.get(np.dtype(column.dtype).str[1:])
        if code is None:
            raise InputError(name, f"cannot store a {column.dtype} field in PointCloud2")
        count = int(np.prod(column.shape[1:])) if column.ndim > 1 else 1
        fields.append(point_field(name=name, offset=offset, datatype=code, count=count))
        layout.append((name, "<" + np.dtype(column.dtype).str[1:], (count,) if count > 1 else ()))
        offset += np.dtype(column.dtype).itemsize * count
    records = np.empty(cloud.size, dtype=np.dtype(layout))
    for name, column in columns:
        records[name] = column.reshape(records[name].shape)
    height, width = cloud.shape if cloud.is_organized else (1, cloud.size)
    return types[POINTCLOUD2](
        header=_header(types, stamp, frame_id), height=height, width=width, fields=fields,
        is_bigendian=False, point_step=offset, row_step=offset * width,
        data=records.view(np.uint8).reshape(-1), is_dense=bool(cloud.n_valid == cloud.size))


def _header(types, stamp: int, frame_id: str):
    header_type = types["std_msgs/msg/Header"]
    time = types["builtin_interfaces/msg/Time"](sec=stamp // 1_000_000_000,
                                                nanosec=stamp % 1_000_000_000)
    if "seq" in header_type.__dataclass_fields__:
        return header_type(seq=0, stamp=time, frame_id=frame_id)
    return header_type(stamp=time, frame_id=frame_id)


def _image_rows(message, channels: int, itemsize: int, source) -> np.ndarray:
    """The image bytes as (height, width * channels * itemsize), row padding dropped."""
    height, width = int(message.height), int(message.width)
    row = width * channels * itemsize
    step = int(message.step) or row
    data = np.asarray(message.data, dtype=np.uint8)
    if step < row or len(data) < step * height:
        raise InputError(source, f"image data holds {len(data)} bytes, too few for "
                         f"{width} x {height} {message.encoding}")
    return data[: step * height].reshape(height, step)[:, :row]


def depth_image_units(message, source: str | os.PathLike[str] = "Image"
                      ) -> tuple[np.ndarray, float]:
    """A depth ``sensor_msgs/Image`` as it was sent, (H, W) ``uint16`` or float32 in the
    message's byte order (a view of its buffer where the rows are unpadded), and the
    metres per unit (1e-3 for 16UC1/mono16 millimetres, 1 for 32FC1 metres)."""
    encoding = str(message.encoding)
    if encoding not in DEPTH_ENCODINGS:
        raise InputError(source, f"image encoding {encoding!r} is not depth (known: "
                         f"{', '.join(DEPTH_ENCODINGS)})")
    code, scale = DEPTH_ENCODINGS[encoding]
    dtype = np.dtype((">" if message.is_bigendian else "<") + code)
    rows = _image_rows(message, 1, dtype.itemsize, source)
    return np.ascontiguousarray(rows).view(dtype), scale


def depth_image_metres(message, source: str | os.PathLike[str] = "Image") -> np.ndarray:
    """A depth ``sensor_msgs/Image`` (16UC1 mm or 32FC1 m) as float32 metres, NaN = none."""
    raw, scale = depth_image_units(message, source)
    depth = raw.astype(np.float32)
    if scale != 1.0:
        depth *= np.float32(scale)
    depth[~(depth > 0)] = np.nan
    return depth


def colour_image_rgb(message, source: str | os.PathLike[str] = "Image") -> np.ndarray:
    """A colour ``sensor_msgs/Image`` as (H, W, 3) uint8 RGB."""
    encoding = str(message.encoding)
    if encoding not in COLOUR_ENCODINGS:
        raise InputError(source, f"image encoding {encoding!r} is not colour (known: "
                         f"{', '.join(COLOUR_ENCODINGS)})")
    channels, order = COLOUR_ENCODINGS[encoding]
    rows = _image_rows(message, channels, 1, source)
    pixels = rows.reshape(int(message.height), int(message.width), channels)
    return np.ascontiguousarray(pixels[..., order])


def camera_info_intrinsics(message, source: str | os.PathLike[str] = "CameraInfo"
                           ) -> Intrinsics:
    """The pinhole part of a ``sensor_msgs/CameraInfo`` (K; ROS 1 spells it ``K``)."""
    k = np.asarray(getattr(message, "k", None) if hasattr(message, "k") else message.K,
                   dtype=float)
    if k.size != 9 or k[0] <= 0 or k[4] <= 0:
        raise InputError(source, f"CameraInfo has no usable camera matrix K ({k.tolist()})")
    return Intrinsics(int(message.width), int(message.height), float(k[0]), float(k[4]),
                      float(k[2]), float(k[5]))


def _camera_array(message, name: str) -> np.ndarray:
    """CameraInfo's ``k``/``p`` (ROS 2) or ``K``/``P`` (ROS 1) as floats."""
    value = getattr(message, name, None)
    return np.asarray(value if value is not None else getattr(message, name.upper()),
                      dtype=float)


def stereo_camera_info(left, right, source: str | os.PathLike[str] = "CameraInfo"
                       ) -> tuple[Intrinsics, float]:
    """The rectified left camera and the baseline (m) of a stereo pair's CameraInfos, as
    ROS defines them: the left's projection matrix P is the rectified camera (its K if P
    is empty) and the right's ``P[3] = Tx = -fx' * baseline``."""
    p_left, p_right = _camera_array(left, "p"), _camera_array(right, "p")
    if p_left.size != 12 or p_left[0] <= 0 or p_left[5] <= 0:
        camera = camera_info_intrinsics(left, source)
    else:
        camera = Intrinsics(int(left.width), int(left.height), float(p_left[0]),
                            float(p_left[5]), float(p_left[2]), float(p_left[6]))
    if p_right.size != 12 or p_right[0] <= 0 or not -p_right[3] > 0:
        raise InputError(source, "the right camera's CameraInfo has no baseline: its "
                         f"projection matrix P needs P[3] = -fx * baseline < 0 (P = "
                         f"{p_right.tolist()})")
    return camera, float(-p_right[3] / p_right[0])


def intrinsics_camera_info(camera: Intrinsics, typestore, stamp: int, frame_id: str,
                           tx: float = 0.0):
    """A ``sensor_msgs/CameraInfo`` for a distortion-free pinhole camera; ``tx`` is P[3]
    (``-fx * baseline`` for the right camera of a rectified stereo pair)."""
    types = typestore.types
    info = types[CAMERA_INFO]
    names = info.__dataclass_fields__
    upper = "K" in names
    k = np.array([camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1], dtype=float)
    p = np.array([camera.fx, 0, camera.cx, tx, 0, camera.fy, camera.cy, 0, 0, 0, 1, 0],
                 dtype=float)
    arrays = {"D": np.zeros(5), "K": k, "R": np.eye(3).reshape(-1), "P": p}
    roi = types["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0,
                                                    width=0, do_rectify=False)
    return info(header=_header(types, stamp, frame_id), height=camera.height,
                width=camera.width, distortion_model="plumb_bob",
                **{(n if upper else n.lower()): v for n, v in arrays.items()},
                binning_x=0, binning_y=0, roi=roi)


def depth_image_message(depth_m: np.ndarray, typestore, stamp: int, frame_id: str,
                        encoding: str = "16UC1"):
    """A depth ``sensor_msgs/Image``: 16UC1 rounds to whole millimetres (0 = none), 32FC1
    keeps float metres (NaN = none)."""
    depth_m = np.asarray(depth_m, dtype=np.float64)
    valid = np.isfinite(depth_m) & (depth_m > 0)
    if encoding == "16UC1":
        if np.any(depth_m[valid] > 65.535):
            raise InputError("depth", "depth beyond 65.535 m does not fit 16UC1 millimetres")
        pixels = np.where(valid, np.rint(np.where(valid, depth_m, 0) * 1000), 0).astype("<u2")
    elif encoding == "32FC1":
        pixels = np.where(valid, depth_m, np.nan).astype("<f4")
    else:
        raise InputError("depth", f"unknown depth encoding {encoding!r} (16UC1, 32FC1)")
    return _image_message(pixels, encoding, typestore, stamp, frame_id)


def colour_image_message(rgb: np.ndarray, typestore, stamp: int, frame_id: str):
    """An ``rgb8`` ``sensor_msgs/Image``, or ``mono8`` for an (H, W) grey image."""
    pixels = np.ascontiguousarray(rgb, dtype=np.uint8)
    return _image_message(pixels, "mono8" if pixels.ndim == 2 else "rgb8", typestore,
                          stamp, frame_id)


def stereo_image(message, source: str | os.PathLike[str] = "Image") -> np.ndarray:
    """One image of a stereo pair: (H, W) uint8 for ``mono8``, else (H, W, 3) RGB."""
    encoding = str(message.encoding)
    if encoding not in STEREO_ENCODINGS:
        raise InputError(source, f"image encoding {encoding!r} is not a stereo camera's "
                         f"(known: {', '.join(STEREO_ENCODINGS)})")
    if encoding == "mono8":
        return np.ascontiguousarray(_image_rows(message, 1, 1, source))
    return colour_image_rgb(message, source)


def _image_message(pixels: np.ndarray, encoding: str, typestore, stamp: int, frame_id: str):
    types = typestore.types
    height, width = pixels.shape[:2]
    data = pixels.reshape(height, -1).view(np.uint8).reshape(-1)
    return types[IMAGE](header=_header(types, stamp, frame_id), height=height, width=width,
                        encoding=encoding, is_bigendian=False, step=len(data) // height,
                        data=data)


# ------------------------------------------------------------------ poses
def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a (not necessarily unit) quaternion."""
    from objcat.io.pcd import viewpoint_to_pose

    return viewpoint_to_pose((0.0, 0.0, 0.0, w, x, y, z))[:3, :3]


def transform_matrix(transform) -> np.ndarray:
    """A ``geometry_msgs/Transform`` as a 4 x 4 matrix (child-to-parent)."""
    t, q = transform.translation, transform.rotation
    matrix = np.eye(4)
    matrix[:3, :3] = quaternion_matrix(q.x, q.y, q.z, q.w)
    matrix[:3, 3] = (t.x, t.y, t.z)
    return matrix


class TransformTree:
    """The latest transform of every tf link (child -> parent), enough to place a frame in
    the root of its tree; constant memory (one matrix per link)."""

    def __init__(self) -> None:
        self._parent: dict[str, tuple[str, np.ndarray]] = {}

    def add(self, message) -> None:
        for t in message.transforms:
            child = t.child_frame_id.lstrip("/")
            self._parent[child] = (t.header.frame_id.lstrip("/"), transform_matrix(t.transform))

    def to_root(self, frame: str) -> np.ndarray | None:
        """The frame-to-root transform, None when the frame is not in the tree."""
        frame = frame.lstrip("/")
        if frame not in self._parent:
            return None
        matrix, seen = np.eye(4), set()
        while frame in self._parent and frame not in seen:
            seen.add(frame)
            frame, link = self._parent[frame]
            matrix = link @ matrix
        return matrix


def imu_pose(message) -> np.ndarray:
    """Sensor-to-world rotation from an IMU orientation (translation unknown: zero)."""
    q = message.orientation
    pose = np.eye(4)
    pose[:3, :3] = quaternion_matrix(q.x, q.y, q.z, q.w)
    return pose


def transform_message(typestore, pose: np.ndarray, stamp: int, parent: str, child: str):
    """A ``tf2_msgs/TFMessage`` holding one transform (child-to-parent ``pose``)."""
    from objcat.io.pcd import pose_to_viewpoint

    types = typestore.types
    tx, ty, tz, qw, qx, qy, qz = pose_to_viewpoint(np.asarray(pose, dtype=float))
    geometry = types["geometry_msgs/msg/Transform"](
        translation=types["geometry_msgs/msg/Vector3"](x=tx, y=ty, z=tz),
        rotation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))
    stamped = types["geometry_msgs/msg/TransformStamped"](
        header=_header(types, stamp, parent), child_frame_id=child, transform=geometry)
    return types[TF_MESSAGE](transforms=[stamped])


# ------------------------------------------------------------------ reading frames
@dataclass(frozen=True)
class BagTopics:
    """The topics one frame stream reads: the frames' topic and its companions."""

    frames: str
    msgtype: str
    camera_info: str | None
    colour: str | None
    tf: tuple[str, ...]
    imu: str | None
    right: str | None = None  # a stereo pair's right image (frames: the left one)
    right_info: str | None = None

    @property
    def stereo(self) -> bool:
        return self.right is not None


def _namespace(topic: str) -> str:
    return posixpath.dirname(topic.rstrip("/"))


def _listing(types: dict[str, str]) -> str:
    return ", ".join(f"{t} ({m.rsplit('/', 1)[-1]})" for t, m in sorted(types.items())) or \
        "none"


def _camera_info_of(types: dict[str, str], topic: str) -> str | None:
    """The CameraInfo topic of an image topic: the one in its namespace, else the only one."""
    infos = sorted(t for t, m in types.items() if m == CAMERA_INFO)
    same = [t for t in infos if _namespace(t) == _namespace(topic)]
    return same[0] if same else (infos[0] if len(infos) == 1 else None)


def _stereo_topics(types: dict[str, str], topic: str | None, right_topic: str | None,
                   source) -> tuple[str, str] | None:
    """(left, right) image topics of a stereo pair: ``right_topic`` given; else, with no
    ``topic``, the only Image topics named left and right (when nothing names depth);
    with a ``topic`` naming left, the same name with right, if the bag has it."""
    images = sorted(t for t, m in types.items() if m == IMAGE)
    if right_topic is not None:
        if types.get(right_topic) != IMAGE:
            raise InputError(source, f"right topic {right_topic!r} is not an Image topic "
                             f"(topics: {_listing(types)})")
        if topic is None:
            lefts = [t for t in images if "left" in t.lower() and t != right_topic]
            if len(lefts) != 1:
                raise InputError(source, "--right-topic needs the left image's --topic "
                                 f"(topics: {_listing(types)})")
            topic = lefts[0]
        return topic, right_topic
    if topic is None:
        if any("depth" in t.lower() or m == POINTCLOUD2 for t, m in types.items()
               if m in FRAME_TYPES):
            return None
        lefts = [t for t in images if "left" in t.lower()]
        rights = [t for t in images if "right" in t.lower()]
        return (lefts[0], rights[0]) if len(lefts) == 1 and len(rights) == 1 else None
    if types.get(topic) == IMAGE and "left" in topic:
        right = topic.replace("left", "right")
        if types.get(right) == IMAGE:
            return topic, right
    return None


def choose_topics(types: dict[str, str], topic: str | None, source,
                  colour_topic: str | None = None, right_topic: str | None = None
                  ) -> BagTopics:
    """Which topics make the frames: ``topic`` (default: the only PointCloud2/Image topic,
    or the only one of them named ``depth`` or of type PointCloud2), its
    CameraInfo, an aligned colour image, tf and IMU; or a stereo pair's left (``topic``)
    and right (``right_topic``) images with their CameraInfos (by default the only Image
    topics named left and right). Unknown topics list what the bag has."""
    candidates = sorted(t for t, m in types.items() if m in FRAME_TYPES)
    pair = _stereo_topics(types, topic, right_topic, source)
    if pair is not None:
        topic, right = pair
        if types.get(topic) != IMAGE:
            raise InputError(source, f"has no Image topic {topic!r} for the left camera "
                             f"(topics: {_listing(types)})")
        tf = tuple(sorted(t for t, m in types.items() if m == TF_MESSAGE))
        imus = sorted(t for t, m in types.items() if m == IMU)
        left_info, right_info = _camera_info_of(types, topic), _camera_info_of(types, right)
        if left_info is None or right_info is None or left_info == right_info:
            raise InputError(source, f"stereo topics {topic!r} and {right!r} need a "
                             "CameraInfo each, in their namespaces (the right one's P "
                             f"gives the baseline) (topics: {_listing(types)})")
        return BagTopics(topic, IMAGE, left_info, None, tf, imus[0] if imus else None,
                         right, right_info)
    if topic is None:
        if len(candidates) > 1:  # a depth camera's bag also holds its colour image
            named = [t for t in candidates if "depth" in t.lower() or
                     types[t] == POINTCLOUD2]
            candidates = named if len(named) == 1 else candidates
        if len(candidates) != 1:
            problem = "has no PointCloud2 or Image topic" if not candidates else \
                "has several frame topics; choose one with --topic"
            raise InputError(source, f"{problem} (topics: {_listing(types)})")
        topic = candidates[0]
    if topic not in types:
        raise InputError(source, f"has no topic {topic!r} (topics: {_listing(types)})")
    if types[topic] not in FRAME_TYPES:
        raise InputError(source, f"topic {topic!r} is {types[topic]}, not a PointCloud2 or "
                         f"Image (frame topics: {', '.join(candidates) or 'none'})")
    info = colour = None
    if types[topic] == IMAGE:
        info = _camera_info_of(types, topic)
        if colour_topic is not None:
            if types.get(colour_topic) != IMAGE:
                raise InputError(source, f"colour topic {colour_topic!r} is not an Image "
                                 f"topic (topics: {_listing(types)})")
            colour = colour_topic
        else:
            others = [t for t in types if types[t] == IMAGE and t != topic
                      and any(w in t.lower() for w in ("rgb", "color", "colour"))]
            colour = others[0] if len(others) == 1 else None
    tf = tuple(sorted(t for t, m in types.items() if m == TF_MESSAGE))
    imus = sorted(t for t, m in types.items() if m == IMU)
    return BagTopics(topic, types[topic], info, colour, tf, imus[0] if imus else None)


@dataclass
class _Pending:
    """A frame message waiting for its companions (CameraInfo, colour) to arrive."""

    index: int
    stamp: int
    message: object
    colour: object | None = None
    colour_dt: float = np.inf
    pose: tuple[str, np.ndarray] | None = None
    right: object | None = None  # a stereo pair's right image
    right_dt: float = np.inf


def _pose_now(tree: TransformTree, pose_imu: np.ndarray | None, frame_id: str
              ) -> tuple[str, np.ndarray] | None:
    """The camera pose when its frame arrives: tf's chain, else the IMU's rotation."""
    pose = tree.to_root(frame_id)
    if pose is not None:
        return "tf", pose
    return None if pose_imu is None else ("imu", pose_imu)


class BagFrames:
    """The frames of one topic of a bag, read lazily one message at a time.

    ``every`` keeps every N-th message of the topic (the others are not decoded);
    ``start``/``end`` are seconds from the bag's first message. Iterating yields
    :class:`objcat.io.frames.Frame` values; a damaged bag raises one InputError that says
    how many frames came before the damage (those were already yielded and used).

    A stereo pair's topics (``right_topic``, or left/right Image topics found by name) are
    paired here, and matched by a subclass that has a matcher
    (:class:`objcat.sensors.stereo.StereoBagFrames`, which the commands open); a left
    image without a right one within ``STEREO_TOLERANCE_S`` is skipped.
    """

    #: whether :meth:`_stereo_cloud` matches pairs (the sensor layer's subclass)
    matches_stereo = False

    def __init__(self, path: str | os.PathLike[str], topic: str | None = None, every: int = 1,
                 start: float | None = None, end: float | None = None,
                 intrinsics: Intrinsics | None = None, colour_topic: str | None = None,
                 right_topic: str | None = None):
        if every < 1:
            raise InputError("--every", f"must be >= 1, got {every}")
        if start is not None and end is not None and end <= start:
            raise InputError("--end", f"must be after --start ({start} s), got {end} s")
        self.path = Path(path)
        self.every, self.start, self.end = every, start, end
        self.intrinsics = intrinsics
        reader = open_bag(self.path)
        try:
            types = {name: info.msgtype or "?" for name, info in reader.topics.items()}
            self.counts = {name: info.msgcount for name, info in reader.topics.items()}
            self.topics = choose_topics(types, topic, self.path, colour_topic, right_topic)
            self._origin = reader.start_time
            if self.topics.stereo and not self.matches_stereo:
                raise InputError(self.path, f"{self.topics.frames} and {self.topics.right} "
                                 "are a stereo pair: open it with objcat.sensors.recordings"
                                 ".open_frames, which has the matcher")
        except BaseException:
            reader.close()
            raise
        # kept open for the first pass: opening reads the whole index of a ROS 1 bag
        self._reader = reader
        if self.topics.msgtype == IMAGE and self.topics.camera_info is None and \
                intrinsics is None:
            self.close()
            raise InputError(self.path, f"depth topic {self.topics.frames!r} has no "
                             "CameraInfo in this bag: give the camera with --intrinsics "
                             "FILE.json")

    def close(self) -> None:
        """Close the reader kept open for the first pass, if it was never iterated."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown: nothing left to close
            pass

    def __len__(self) -> int:
        """Frames the stream will yield at most (before --start/--end)."""
        return -(-self.counts.get(self.topics.frames, 0) // self.every)

    def __iter__(self) -> Iterator:
        from objcat.io.frames import Frame

        yielded = 0
        reader, self._reader = self._reader, None
        if reader is None:
            reader = open_bag(self.path)
        try:
            for frame in self._frames(reader, Frame):
                yielded += 1
                yield frame
        except InputError:
            raise
        except _read_errors() as exc:
            raise InputError(self.path, f"bag is truncated or corrupt after {yielded} "
                             f"frame(s) of {self.topics.frames} ({_describe(exc)}); the "
                             "frames before were processed") from None
        finally:
            reader.close()

    def _frames(self, reader, frame_type) -> Iterator:
        topics = self.topics
        wanted = {topics.frames, topics.camera_info, topics.colour, topics.imu, *topics.tf,
                  topics.right, topics.right_info}
        connections = [c for c in reader.connections if c.topic in wanted]
        lo = None if self.start is None else self._origin + int(self.start * 1e9)
        hi = None if self.end is None else self._origin + int(self.end * 1e9)
        tree, camera, pose_imu = TransformTree(), self.intrinsics, None
        infos: dict[str, object] = {}  # a stereo pair's latest CameraInfo messages
        rights: list[tuple[int, object]] = []  # right images that came before their left
        tolerance = int(STEREO_TOLERANCE_S * 1e9)
        pending: _Pending | None = None
        seen = 0
        messages = reader.messages(connections, start=lo, stop=hi)
        while True:
            try:
                connection, stamp, raw = next(messages)
            except StopIteration:
                break
            except _read_errors():
                if pending is not None:  # the frame read before the damage is whole
                    yield from self._complete(pending, camera, infos, frame_type)
                raise
            topic = connection.topic
            if topic == topics.frames:
                seen += 1
                if (seen - 1) % self.every:
                    continue
                if pending is not None:
                    yield from self._complete(pending, camera, infos, frame_type)
                message = reader.deserialize(raw, connection.msgtype)
                pending = _Pending(seen - 1, stamp, message,
                                   pose=_pose_now(tree, pose_imu, message.header.frame_id))
                if topics.stereo:
                    left_ns = stamp_ns(message)
                    near = [(abs(ns - left_ns), k) for k, (ns, _) in enumerate(rights)
                            if abs(ns - left_ns) <= tolerance]
                    if near:
                        dt, k = min(near)
                        pending.right, pending.right_dt = rights[k][1], dt
                        del rights[: k + 1]  # older right images have no left any more
            elif topic == topics.right:
                message = reader.deserialize(raw, connection.msgtype)
                right_ns = stamp_ns(message)
                dt = abs(right_ns - stamp_ns(pending.message)) if pending is not None \
                    else np.inf
                if dt <= tolerance and dt < pending.right_dt:
                    pending.right, pending.right_dt = message, dt
                else:  # its left image may come next: a few are kept (constant memory)
                    rights = [*rights[-3:], (right_ns, message)]
            elif topic in (topics.right_info, topics.camera_info) and topics.stereo:
                infos[topic] = reader.deserialize(raw, connection.msgtype)
            elif topic == topics.camera_info:
                if self.intrinsics is None:
                    camera = camera_info_intrinsics(
                        reader.deserialize(raw, connection.msgtype), self.path)
            elif topic == topics.colour:
                if pending is not None:
                    dt = abs(stamp - pending.stamp) / 1e9
                    if dt <= COLOUR_TOLERANCE_S and dt < pending.colour_dt:
                        pending.colour = reader.deserialize(raw, connection.msgtype)
                        pending.colour_dt = dt
            elif topic in topics.tf:
                tree.add(reader.deserialize(raw, connection.msgtype))
            elif topic == topics.imu:
                pose_imu = imu_pose(reader.deserialize(raw, connection.msgtype))
        if pending is not None:
            yield from self._complete(pending, camera, infos, frame_type)

    def _complete(self, pending: _Pending, camera: Intrinsics | None, infos: dict,
                  frame_type) -> Iterator:
        """The frame of a pending message, once its companions had their chance: nothing
        for a stereo left image without its right one."""
        if not self.topics.stereo:
            yield self._frame(pending, camera, frame_type)
            return
        if pending.right is None:
            return
        where = f"{self.path}:{self.topics.frames}#{pending.index}"
        left_info = infos.get(self.topics.camera_info)
        right_info = infos.get(self.topics.right_info)
        if left_info is None or right_info is None:
            raise InputError(where, "stereo pair arrived before the CameraInfo of both "
                             f"cameras ({self.topics.camera_info}, {self.topics.right_info})")
        camera, baseline = stereo_camera_info(left_info, right_info, where)
        left = stereo_image(pending.message, where)
        right = stereo_image(pending.right, f"{self.path}:{self.topics.right}")
        for image, name in ((left, "left"), (right, "right")):
            if image.shape[:2] != (camera.height, camera.width):
                raise InputError(where, f"{name} image is {image.shape[1]} x "
                                 f"{image.shape[0]} but the camera is {camera.width} x "
                                 f"{camera.height}")
        cloud = self._stereo_cloud(left, right, camera, baseline)
        yield self._framed(pending, cloud, frame_type)

    def _stereo_cloud(self, left: np.ndarray, right: np.ndarray, camera: Intrinsics,
                      baseline: float) -> Cloud:
        """The organized cloud of a rectified pair (the sensor layer's subclass)."""
        raise NotImplementedError

    def _frame(self, pending: _Pending, camera: Intrinsics | None, frame_type):
        from objcat.geometry.backproject import backproject_units

        message = pending.message
        where = f"{self.path}:{self.topics.frames}#{pending.index}"
        if self.topics.msgtype == POINTCLOUD2:
            cloud = pointcloud2_to_cloud(message, where)
            if camera is not None and cloud.is_organized and \
                    cloud.shape == (camera.height, camera.width):
                cloud = cloud.with_(intrinsics=camera)
        else:
            if camera is None:
                raise InputError(where, "depth image arrived before any CameraInfo: give "
                                 "the camera with --intrinsics FILE.json")
            depth, scale = depth_image_units(message, where)
            if depth.shape != (camera.height, camera.width):
                raise InputError(where, f"depth image is {depth.shape[1]} x "
                                 f"{depth.shape[0]} but the camera is {camera.width} x "
                                 f"{camera.height}")
            colors = None
            if pending.colour is not None:
                rgb = colour_image_rgb(pending.colour, where)
                colors = rgb if rgb.shape[:2] == depth.shape else None
            # straight from the message's millimetres into the organized points
            cloud = Cloud(points=backproject_units(camera, depth, scale), colors=colors,
                          intrinsics=camera)
        return self._framed(pending, cloud, frame_type)

    def _framed(self, pending: _Pending, cloud: Cloud, frame_type):
        """The Frame of a pending message's cloud, with the pose tf or the IMU gave."""
        message = pending.message
        pose_source = None
        if pending.pose is not None:
            pose_source, pose = pending.pose
            cloud = cloud.with_(pose=pose)
        return frame_type(cloud=cloud, name=f"frame{pending.index:06d}", index=pending.index,
                          timestamp=(pending.stamp - self._origin) / 1e9,
                          stamp_ns=stamp_ns(message), pose_source=pose_source)


# ------------------------------------------------------------------ writing
class BagWriter:
    """Write frames into a new bag: ``.bag`` is ROS 1, anything else a ROS 2 bag folder
    (``.mcap`` storage for a ``.mcap`` name, else sqlite3 ``.db3``). The bag is written
    beside its target and renamed into place when closed without error, so an
    interrupted run leaves no half bag under the target's name."""

    def __init__(self, path: str | os.PathLike[str]):
        self.path = Path(path)
        if self.path.exists():
            raise InputError(self.path, "exists already; bags are not overwritten")
        self.ros1 = self.path.suffix.lower() == ".bag"
        # a hidden folder beside the target holds the bag under its final name (a ROS 2
        # bag names its storage file after its folder) until it is renamed into place
        self._staging = self.path.with_name(f".{self.path.name}.partial-{os.getpid()}")
        self._tmp = self._staging / self.path.name
        self._connections: dict[str, object] = {}
        self._writer = None

    def __enter__(self) -> BagWriter:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self._staging.mkdir(parents=True)
        if self.ros1:
            from rosbags.rosbag1 import Writer

            self.typestore = get_typestore(Stores.ROS1_NOETIC)
            self.typestore.register(get_types_from_msg(_TF_MSGDEF, TF_MESSAGE))
            self._writer = Writer(self._tmp)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            self.typestore = get_typestore(Stores.ROS2_HUMBLE)
            plugin = StoragePlugin.MCAP if self.path.suffix.lower() == ".mcap" else \
                StoragePlugin.SQLITE3
            self._writer = Writer(self._tmp, version=9, storage_plugin=plugin)
        self._writer.open()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        import shutil

        self._writer.close()
        if exc_type is None:
            os.replace(self._tmp, self.path)
        shutil.rmtree(self._staging, ignore_errors=True)

    def write(self, topic: str, message, msgtype: str, stamp: int) -> None:
        """Serialize one message onto ``topic`` at bag time ``stamp`` (ns)."""
        connection = self._connections.get(topic)
        if connection is None:
            connection = self._writer.add_connection(topic, msgtype, typestore=self.typestore)
            self._connections[topic] = connection
        data = (self.typestore.serialize_ros1(message, msgtype) if self.ros1
                else self.typestore.serialize_cdr(message, msgtype))
        self._writer.write(connection, stamp, data)

    def write_cloud(self, topic: str, cloud: Cloud, stamp: int, frame_id: str = "camera"
                    ) -> None:
        self.write(topic, cloud_to_pointcloud2(cloud, self.typestore, stamp, frame_id),
                   POINTCLOUD2, stamp)

    def write_depth(self, topic: str, cloud: Cloud, stamp: int, frame_id: str = "camera",
                    encoding: str = "16UC1", camera: Intrinsics | None = None) -> None:
        """The cloud's depth image and, on ``<namespace>/camera_info``, its camera."""
        camera = camera or cloud.intrinsics
        if camera is None or not cloud.is_organized:
            raise InputError(topic, "a depth image needs an organized cloud with intrinsics")
        self.write(topic, depth_image_message(cloud.points[..., 2], self.typestore, stamp,
                                              frame_id, encoding), IMAGE, stamp)
        self.write(posixpath.join(_namespace(topic), "camera_info"),
                   intrinsics_camera_info(camera, self.typestore, stamp, frame_id),
                   CAMERA_INFO, stamp)
        if cloud.colors is not None:
            self.write(posixpath.join(_namespace(_namespace(topic)), "rgb", "image_raw"),
                       colour_image_message(cloud.colors, self.typestore, stamp, frame_id),
                       IMAGE, stamp)

    def write_stereo(self, namespace: str, left: np.ndarray, right: np.ndarray,
                     camera: Intrinsics, baseline: float, stamp: int,
                     frame_id: str = "camera") -> None:
        """A rectified pair as a stereo driver records it: ``<namespace>/left/image_rect``
        and ``<namespace>/right/image_rect`` (``mono8``, or ``rgb8`` for colour), each
        with its ``camera_info``; the right one's P[3] = -fx * baseline, as in ROS."""
        for side, image, tx in (("left", left, 0.0), ("right", right, -camera.fx * baseline)):
            topic = posixpath.join(namespace, side)
            self.write(posixpath.join(topic, "image_rect"),
                       colour_image_message(image, self.typestore, stamp, frame_id), IMAGE,
                       stamp)
            self.write(posixpath.join(topic, "camera_info"),
                       intrinsics_camera_info(camera, self.typestore, stamp, frame_id, tx),
                       CAMERA_INFO, stamp)

    def write_pose(self, pose: np.ndarray, stamp: int, parent: str = "world",
                   child: str = "camera") -> None:
        self.write("/tf", transform_message(self.typestore, pose, stamp, parent, child),
                   TF_MESSAGE, stamp)
