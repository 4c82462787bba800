"""Every recording a command can stream: the sources of :mod:`objcat.io.frames` (ROS
bags, RGB-D folders, cloud files) and folders of rectified stereo pairs, which need the
stereo matcher of this layer (``left/NAME.png``, ``right/NAME.png``, ``calib.json``)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from objcat.errors import InputError
from objcat.io import frames as io_frames


def is_stream(path: str | os.PathLike[str]) -> bool:
    """A bag, an RGB-D folder or a folder of stereo pairs, not a single cloud file."""
    from objcat.sensors.stereo import is_stereo_folder

    return io_frames.is_stream(path) or is_stereo_folder(Path(path))


def open_frames(path: str | os.PathLike[str], topic: str | None = None, every: int = 1,
                start: float | None = None, end: float | None = None, intrinsics=None,
                colour_topic: str | None = None, right_topic: str | None = None):
    """:func:`objcat.io.frames.open_frames`, folders of stereo pairs and bags of them."""
    from objcat.sensors.stereo import StereoBagFrames, StereoFolderFrames, is_stereo_folder

    path = Path(path)
    if is_stereo_folder(path):
        for name, value in (("--topic", topic), ("--right-topic", right_topic)):
            if value is not None:
                raise InputError(name, f"{path} is not a ROS bag; {name} needs one")
        if start is not None or end is not None:
            raise InputError("--start", f"{path}: stereo pair folders have no timestamps")
        if every < 1:
            raise InputError("--every", f"must be >= 1, got {every}")
        return StereoFolderFrames(path, every)
    return io_frames.open_frames(path, topic, every, start, end, intrinsics, colour_topic,
                                 right_topic, bag_type=StereoBagFrames)


def frames_from_args(args: argparse.Namespace, path: Path):
    """``open_frames`` with a command's parsed recording options
    (:func:`objcat.io.frames.add_frame_arguments`)."""
    return open_frames(path, topic=args.topic, every=args.every, start=args.start,
                       end=args.end, intrinsics=getattr(args, "intrinsics", None),
                       colour_topic=args.colour_topic,
                       right_topic=getattr(args, "right_topic", None))
