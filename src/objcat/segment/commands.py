"""``objcat segment``: planes of one cloud file as a picture, a JSON file and a table; of a
recording (ROS bag, RGB-D folder), one JSON line per frame and a picture every N frames."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from objcat.console import print_json, print_table, to_json
from objcat.io.frames import add_frame_arguments
from objcat.segment.params import KINECT_FAR_PARAMS, KINECT_PARAMS, STEREO_PARAMS

if TYPE_CHECKING:
    from objcat.segment.region_growing import Segmentation

PRESETS = {"kinect": KINECT_PARAMS, "kinect-far": KINECT_FAR_PARAMS, "stereo": STEREO_PARAMS}


def register(subparsers: argparse._SubParsersAction) -> None:
    segment = subparsers.add_parser(
        "segment", help="segment a cloud into planes (PNG, JSON, table)",
        description="Region-growing plane segmentation. Writes <stem>_planes.png and "
                    "<stem>_planes.json into --out and prints a table of the planes.")
    segment.add_argument("file", type=Path, help="point-cloud file (.pcd, .npz), ROS bag "
                         "or RGB-D folder")
    segment.add_argument("--out", type=Path, default=Path("out/segment"),
                         help="folder for the PNG and JSON (default: out/segment)")
    segment.add_argument("--json", action="store_true",
                         help="print the planes and timings as one JSON object")
    segment.add_argument("--preset", choices=sorted(PRESETS), default="kinect",
                         help="sensor parameter preset (default: kinect)")
    segment.add_argument("--scene", default=None,
                         help="scene number or name for plane ids (default: file stem)")
    segment.add_argument("--png-every", type=int, default=30, metavar="N",
                         help="recordings: a picture every N frames (0: none; default 30)")
    add_frame_arguments(segment)
    segment.set_defaults(func=run_segment)


def scene_name(path: Path) -> int | str:
    """Plane-id scene part from a file name: its trailing number (learn7 -> 7), else 0."""
    stem = path.stem
    digits = stem[len(stem.rstrip("0123456789")):]
    return int(digits) if digits else 0


def plane_rows(segmentation: Segmentation) -> list[tuple]:
    rows = []
    for p in segmentation.planes:
        dx, dy, dz = p.extent
        rows.append((p.id, p.count, " ".join(f"{v:+.2f}" for v in p.normal), float(p.offset),
                     float(p.rms * 1000), float(dx), float(dy), float(dz),
                     float(p.hull_diameter), float(p.hull_width)))
    return rows


def run_segment(args: argparse.Namespace) -> int:
    from objcat.io.atomic import atomic_write_text, check_output
    from objcat.io.clouds import read_cloud
    from objcat.segment.region_growing import segment_planes
    from objcat.segment.render import render_segmentation
    from objcat.sensors.recordings import is_stream

    for suffix in (".png", ".json"):  # before the work: a bad --out fails at once
        check_output(args.out / f"{args.file.stem}_planes{suffix}")
    if is_stream(args.file):
        return run_segment_stream(args)
    cloud = read_cloud(args.file, intrinsics=args.intrinsics)
    scene = scene_name(args.file) if args.scene is None else (
        int(args.scene) if str(args.scene).isdecimal() else args.scene)
    segmentation = segment_planes(cloud, PRESETS[args.preset], scene=scene)
    stem = args.file.stem
    png = args.out / f"{stem}_planes.png"
    render_segmentation(cloud, segmentation, png,
                        title=f"{args.file.name}: {len(segmentation.planes)} planes")
    data = segmentation.to_dict()
    atomic_write_text(args.out / f"{stem}_planes.json", to_json(data) + "\n")
    if args.json:
        print_json(data)
        return 0
    print_table(plane_rows(segmentation),
                ["id", "count", "normal", "offset", "rms_mm", "dx", "dy", "dz",
                 "hull_diam", "hull_width"])
    ms = segmentation.timings_ms
    print(f"{len(segmentation.planes)} planes in {ms['total']:.1f} ms "
          f"(normals {ms['normals']:.1f}, growing {ms['region_growing']:.1f}, "
          f"attributes {ms['attributes']:.1f}); wrote {png} and "
          f"{args.out / f'{stem}_planes.json'}")
    return 0


def run_segment_stream(args: argparse.Namespace) -> int:
    """Segment every frame of a recording: ``<stem>_planes.jsonl`` (one line per frame:
    its planes without their point indices, and timings), a picture every N frames."""
    from objcat.io.frames import print_stream_summary, stream_frames
    from objcat.segment.region_growing import segment_planes
    from objcat.segment.render import render_segmentation
    from objcat.sensors.recordings import frames_from_args

    frames = frames_from_args(args, args.file)
    params = PRESETS[args.preset]
    stem = args.file.stem or args.file.name
    def handle(frame) -> dict:
        segmentation = segment_planes(frame.cloud, params, scene=frame.index)
        handle.last = segmentation
        # not Plane.to_dict: its point indices (300,000 ints a frame) cost more than the
        # segmentation; a frame's line keeps what describes each plane
        return {"planes": [{"id": p.id, "normal": p.normal.round(6).tolist(),
                            "offset": round(float(p.offset), 6), "count": p.count,
                            "rms": round(float(p.rms), 6),
                            "hull_diameter": round(float(p.hull_diameter), 6),
                            "hull_width": round(float(p.hull_width), 6)}
                           for p in segmentation.planes],
                "ms": {k: round(float(v), 3) for k, v in segmentation.timings_ms.items()}}

    def draw(frame, record) -> None:
        render_segmentation(frame.cloud, handle.last, args.out / f"{stem}_{frame.name}.png",
                            title=f"{frame.name}: {len(record['planes'])} planes")

    summary = stream_frames(frames, handle, args.out / f"{stem}_planes.jsonl", "segment",
                            args.png_every, draw)
    print_stream_summary(summary, args.json)
    return 0
