"""Frame sources: one way for a command to walk whatever a user hands it, frame by frame.

A single cloud file is one frame; a folder of cloud files, a ROS bag
(:mod:`objcat.io.bags`), a TUM RGB-D folder or a folder of depth/colour PNG pairs
(:mod:`objcat.io.rgbd`) are streams; :mod:`objcat.sensors.recordings` adds folders of
rectified stereo pairs, whose matcher lives in the sensor layer above this one. A stream
is read lazily, so a command that handles each frame and lets it go runs in constant
memory however long the recording is.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.files import read_intrinsics

CLOUD_SUFFIXES = (".pcd", ".npz", ".ply")


@dataclass(frozen=True, eq=False)
class Frame:
    """One frame of a stream.

    name:        stem for the files written about it (``frame000042``, ``learn7``).
    index:       position in the source stream (before --every thinned it).
    timestamp:   seconds since the stream's first message, when the source has time.
    stamp_ns:    the message's own header stamp (ROS bags).
    pose_source: ``"tf"``/``"imu"`` when ``cloud.pose`` came from the recording.
    path:        the file the frame was read from (ground-truth sidecars live beside it).
    """

    cloud: Cloud
    name: str
    index: int
    timestamp: float | None = None
    stamp_ns: int | None = None
    pose_source: str | None = None
    path: Path | None = None


class FileFrames:
    """Cloud files, one frame each, read when reached."""

    def __init__(self, files: list[Path], intrinsics=None):
        self.files, self.intrinsics = files, intrinsics

    def __len__(self) -> int:
        return len(self.files)

    def __iter__(self) -> Iterator[Frame]:
        from objcat.io.clouds import read_cloud

        for index, path in enumerate(self.files):
            yield Frame(cloud=read_cloud(path, intrinsics=self.intrinsics), name=path.stem,
                        index=index, path=path)


def is_stream(path: str | os.PathLike[str]) -> bool:
    """A bag or an RGB-D folder, not a single cloud file (folders of stereo pairs:
    :func:`objcat.sensors.recordings.is_stream`)."""
    from objcat.io.bags import is_bag
    from objcat.io.rgbd import is_pair_folder, is_tum_folder
    path = Path(path)
    return is_bag(path) or is_tum_folder(path) or is_pair_folder(path)


def open_frames(path: str | os.PathLike[str], topic: str | None = None, every: int = 1,
                start: float | None = None, end: float | None = None,
                intrinsics: Intrinsics | str | os.PathLike[str] | None = None,
                colour_topic: str | None = None, right_topic: str | None = None,
                bag_type: type | None = None):
    """The frames of ``path``: a bag, an RGB-D folder, a folder of clouds or one cloud file.
    The result has ``len()`` (frames it will yield at most) and is iterated once.
    ``bag_type`` reads bags (default :class:`objcat.io.bags.BagFrames`; the sensor layer's
    subclass also matches stereo pairs)."""
    from objcat.io.bags import BagFrames, is_bag
    from objcat.io.rgbd import FolderFrames, is_pair_folder, is_tum_folder

    path = Path(path)
    if every < 1:
        raise InputError("--every", f"must be >= 1, got {every}")
    if is_bag(path):
        camera = read_intrinsics(intrinsics) if intrinsics is not None and \
            not isinstance(intrinsics, Intrinsics) else intrinsics
        return (bag_type or BagFrames)(path, topic, every, start, end, camera, colour_topic,
                                       right_topic)
    for name, value in (("--topic", topic), ("--right-topic", right_topic)):
        if value is not None:
            raise InputError(name, f"{path} is not a ROS bag; {name} needs one")
    if is_tum_folder(path) or is_pair_folder(path):
        return FolderFrames(path, every, start, end, intrinsics)
    if start is not None or end is not None:
        raise InputError("--start", f"{path} has no timestamps (a bag or TUM folder has)")
    if not path.exists():
        raise InputError(path, "no such file or folder")
    if path.is_dir():
        files = cloud_files(path)
        if not files:
            raise InputError(path, "folder holds no cloud files (.pcd, .npz, .ply), no bag "
                             "and no RGB-D frames (depth.txt or depth/)")
        return FileFrames(files[::every], intrinsics)
    return FileFrames([path], intrinsics)


def add_frame_arguments(parser: argparse.ArgumentParser, intrinsics: bool = True) -> None:
    """The options every command that takes a cloud has for bags and RGB-D folders."""
    group = parser.add_argument_group("recordings (ROS bags, RGB-D folders, stereo pairs)")
    group.add_argument("--topic", help="bag topic of the frames: PointCloud2, depth Image or "
                       "a stereo pair's left Image (default: the bag's only one)")
    group.add_argument("--every", type=int, default=1, metavar="N",
                       help="use every N-th frame (default 1)")
    group.add_argument("--start", type=float, metavar="S",
                       help="skip frames before S seconds from the recording's start")
    group.add_argument("--end", type=float, metavar="S",
                       help="stop at S seconds from the recording's start")
    group.add_argument("--colour-topic", metavar="TOPIC",
                       help="bag topic of the colour image aligned with the depth image "
                            "(default: the only Image topic named rgb/color)")
    group.add_argument("--right-topic", metavar="TOPIC",
                       help="bag topic of a stereo pair's right image; --topic is the "
                            "left one (default: the only Image topics named left/right)")
    if intrinsics:
        group.add_argument("--intrinsics", type=Path,
                           help="camera JSON for depth images without CameraInfo")


def cloud_files(folder: Path) -> list[Path]:
    """The cloud files of a folder (by suffix), sorted: the frames of a folder of scans."""
    return sorted(p for p in Path(folder).iterdir() if p.suffix.lower() in CLOUD_SUFFIXES)


def print_stream_summary(summary: dict, as_json: bool) -> None:
    """What a streaming command prints at the end: the summary as JSON, or one line."""
    from objcat.console import print_json

    if as_json:
        print_json(summary)
    else:
        print(f"{summary['frames']} frames in {summary['seconds']} s "
              f"({summary['frames_per_second']} frames/s); wrote {summary['jsonl']}")


def stream_frames(frames, handle, jsonl: Path, desc: str, png_every: int = 0,
                  draw=None) -> dict:
    """Run ``handle(frame) -> dict`` on each frame, appending its record as one JSON line
    to ``jsonl`` (flushed per frame, so an interrupted or failing stream keeps every frame
    done before), calling ``draw(frame, record)`` every ``png_every`` frames, with a
    progress bar. Returns the summary: frames, seconds, frames per second.

    The JSON-lines file is a log that grows as frames arrive (not written atomically):
    that is what keeps the finished frames when a bag turns out to be truncated."""
    import time

    from objcat.console import progress, to_json

    jsonl.parent.mkdir(parents=True, exist_ok=True)
    count, started = 0, time.perf_counter()
    with jsonl.open("w") as log:
        for frame in progress(frames, desc, total=len(frames)):
            record = {"frame": frame.name, "index": frame.index,
                      "timestamp": frame.timestamp, **handle(frame)}
            log.write(to_json(record) + "\n")
            log.flush()
            if draw is not None and png_every > 0 and count % png_every == 0:
                draw(frame, record)
            count += 1
    seconds = time.perf_counter() - started
    return {"frames": count, "seconds": round(seconds, 3),
            "frames_per_second": round(count / seconds, 2) if seconds > 0 else None,
            "jsonl": str(jsonl)}
