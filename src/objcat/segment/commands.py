"""``objcat segment``: planes of one cloud file as a picture, a JSON file and a table."""

from __future__ import annotations

import argparse
from pathlib import Path

from objcat.console import print_json, print_table, to_json
from objcat.io.atomic import atomic_write_text, check_output
from objcat.io.clouds import read_cloud
from objcat.segment.params import KINECT_FAR_PARAMS, KINECT_PARAMS, STEREO_PARAMS
from objcat.segment.region_growing import Segmentation, segment_planes
from objcat.segment.render import render_segmentation

PRESETS = {"kinect": KINECT_PARAMS, "kinect-far": KINECT_FAR_PARAMS, "stereo": STEREO_PARAMS}


def register(subparsers: argparse._SubParsersAction) -> None:
    segment = subparsers.add_parser(
        "segment", help="segment a cloud into planes (PNG, JSON, table)",
        description="Region-growing plane segmentation. Writes <stem>_planes.png and "
                    "<stem>_planes.json into --out and prints a table of the planes.")
    segment.add_argument("file", type=Path, help="point-cloud file (.pcd, .npz)")
    segment.add_argument("--out", type=Path, default=Path("out/segment"),
                         help="folder for the PNG and JSON (default: out/segment)")
    segment.add_argument("--json", action="store_true",
                         help="print the planes and timings as one JSON object")
    segment.add_argument("--preset", choices=sorted(PRESETS), default="kinect",
                         help="sensor parameter preset (default: kinect)")
    segment.add_argument("--scene", default=None,
                         help="scene number or name for plane ids (default: file stem)")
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
    for suffix in (".png", ".json"):
        check_output(args.out / f"{args.file.stem}_planes{suffix}")
    cloud = read_cloud(args.file)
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
