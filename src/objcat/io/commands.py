"""``objcat info`` (inspect a cloud, depth image, mOSD scene or mesh) and ``objcat view``
(a picture of a cloud)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from objcat.console import print_json, print_table
from objcat.errors import InputError
from objcat.io.files import read_intrinsics
from objcat.io.frames import add_frame_arguments
from objcat.io.pictures import MODES

if TYPE_CHECKING:
    from objcat.cloud import Cloud
    from objcat.geometry.mesh import Mesh


def register(subparsers: argparse._SubParsersAction) -> None:
    info = subparsers.add_parser("info", help="summarise a point-cloud, depth-image or mesh "
                                 "file, or a ROS bag (topics, types, counts, rates)")
    info.add_argument("file", type=Path)
    info.add_argument("--intrinsics", type=Path, help="camera JSON for a depth PNG "
                      "(default: the PNG's sidecar <name>.json)")
    info.add_argument("--json", action="store_true", help="print JSON instead of a table")
    info.set_defaults(func=run_info)

    view = subparsers.add_parser("view", help="draw a cloud as depth / colour / label pictures")
    view.add_argument("file", type=Path)
    view.add_argument("--out", type=Path, required=True, help="PNG file to write")
    view.add_argument("--mode", choices=MODES, action="append",
                      help="picture to draw (repeatable; default: all the cloud has data "
                           "for, side by side)")
    view.add_argument("--intrinsics", type=Path, help="camera JSON: for a depth PNG, or to "
                      "project an unorganized cloud (default: a virtual camera at the origin)")
    add_frame_arguments(view, intrinsics=False)
    view.set_defaults(func=run_view)


def is_mesh_file(path: Path) -> bool:
    """OFF/STL/OBJ are meshes; a PLY file is a mesh when it has faces, else a cloud."""
    from objcat.io.meshes import MESH_FORMATS
    from objcat.io.ply import parse_ply_header

    suffix = path.suffix.lower()
    if suffix != ".ply":
        return suffix in MESH_FORMATS
    try:
        with path.open("rb") as handle:
            head = handle.read(1 << 16)
        header = parse_ply_header(head, path)
    except (OSError, InputError):
        return False  # the cloud reader reports the problem
    return any(e.name == "face" and e.count > 0 for e in header.elements)


def summarise(cloud: Cloud, path: Path) -> dict:
    """Plain-data summary of a cloud: size, layout, valid points, bounds, fields."""
    from objcat.io.datasets import parse_scene_name, scene_from_cloud

    summary: dict = {
        "file": str(path),
        "format": path.suffix.lstrip(".").lower(),
        "organized": cloud.is_organized,
        "shape": list(cloud.shape),
        "points": cloud.size,
        "valid": cloud.n_valid,
        "fields": cloud.field_names(),
    }
    if cloud.n_valid:
        lo, hi = cloud.bounds()
        summary["bounds"] = {"min": lo.astype(float).round(4).tolist(),
                             "max": hi.astype(float).round(4).tolist()}
    if cloud.labels is not None:
        values, counts = np.unique(cloud.labels, return_counts=True)
        summary["labels"] = {int(v): int(c) for v, c in zip(values, counts, strict=True)}
    if cloud.labels is not None and parse_scene_name(path) is not None:
        scene = scene_from_cloud(cloud, path)
        summary["mosd"] = {
            "split": scene.split, "number": scene.number, "category": scene.category,
            "objects": [{"id": o.id, "class": o.object_class, "points": o.points}
                        for o in scene.objects],
        }
    return summary


def summarise_mesh(mesh: Mesh, path: Path) -> dict:
    lo, hi = mesh.bounds
    return {"file": str(path), "format": path.suffix.lstrip(".").lower(), "kind": "mesh",
            "vertices": len(mesh.vertices), "faces": len(mesh.faces),
            "bounds": {"min": lo.round(6).tolist(), "max": hi.round(6).tolist()},
            "extent": (hi - lo).round(6).tolist()}


def run_bag_info(args: argparse.Namespace) -> int:
    from objcat.io.bags import summarise_bag

    summary = summarise_bag(args.file)
    if args.json:
        print_json(summary)
        return 0
    print_table([(t["topic"], t["type"], t["count"],
                  "-" if t["rate_hz"] is None else round(t["rate_hz"], 2))
                 for t in summary["topics"]], ["topic", "type", "messages", "rate (Hz)"])
    print(f"{summary['format']}: {summary['messages']} messages over "
          f"{summary['duration_s']:.2f} s")
    return 0


def run_info(args: argparse.Namespace) -> int:
    from objcat.io.bags import is_bag
    from objcat.io.clouds import read_cloud
    from objcat.io.meshes import read_mesh

    if is_bag(args.file):
        return run_bag_info(args)
    if is_mesh_file(args.file):
        summary = summarise_mesh(read_mesh(args.file), args.file)
    else:
        summary = summarise(read_cloud(args.file, intrinsics=args.intrinsics), args.file)
    if args.json:
        print_json(summary)
        return 0
    skip = ("bounds", "labels", "mosd")
    rows = [(k, v) for k, v in summary.items() if k not in skip]
    if "bounds" in summary:
        rows.append(("bounds min", summary["bounds"]["min"]))
        rows.append(("bounds max", summary["bounds"]["max"]))
    if "labels" in summary:
        rows.append(("labels", ", ".join(f"{k}: {v}" for k, v in summary["labels"].items())))
    if "mosd" in summary:
        mosd = summary["mosd"]
        rows.append(("mOSD scene", f"{mosd['split']} {mosd['number']} ({mosd['category']})"))
    print_table(rows, ["property", "value"])
    if "mosd" in summary:
        print()
        print_table([(o["id"], o["class"], o["points"]) for o in summary["mosd"]["objects"]],
                    ["object", "class", "points"])
    return 0


def picture_of(cloud: Cloud, modes: tuple[str, ...] | None, source: Path) -> np.ndarray:
    """The picture ``objcat view`` draws; an unorganized cloud is projected first (through
    its intrinsics, else a virtual camera at the sensor origin)."""
    from objcat.io.pictures import render
    from objcat.sensors.organize import organize, virtual_intrinsics

    try:
        if cloud.n_valid == 0:
            raise InputError(source, f"has no valid points (0 of {cloud.size}): nothing to draw")
        if not cloud.is_organized:
            cloud = organize(cloud, cloud.intrinsics or virtual_intrinsics(cloud.flat()))
        return render(cloud, modes)
    except InputError as exc:
        if exc.source == str(source):
            raise
        raise InputError(source, exc.problem) from None


def run_view_stream(args: argparse.Namespace) -> int:
    """A picture per frame of a recording: ``<out stem>_<frame>.png``."""
    from objcat.io.pictures import save_png
    from objcat.sensors.recordings import frames_from_args

    written = 0
    modes = tuple(args.mode) if args.mode else None
    for frame in frames_from_args(args, args.file):
        picture = picture_of(frame.cloud, modes, args.file)
        save_png(picture, args.out.with_name(f"{args.out.stem}_{frame.name}.png"))
        written += 1
    print(f"wrote {written} pictures {args.out.with_name(args.out.stem + '_*.png')}")
    return 0


def run_view(args: argparse.Namespace) -> int:
    from objcat.io.atomic import check_output
    from objcat.io.clouds import read_cloud
    from objcat.io.pictures import save_png
    from objcat.sensors.recordings import is_stream

    check_output(args.out)  # before the work: a bad --out fails at once
    if is_stream(args.file):
        return run_view_stream(args)
    if is_mesh_file(args.file):
        raise InputError(args.file, "is a mesh; objcat view draws point clouds and depth images")
    cloud = read_cloud(args.file, intrinsics=args.intrinsics)
    if args.intrinsics is not None and not cloud.is_organized:
        cloud = cloud.with_(intrinsics=read_intrinsics(args.intrinsics))
    picture = picture_of(cloud, tuple(args.mode) if args.mode else None, args.file)
    save_png(picture, args.out)
    print(f"wrote {args.out} ({picture.shape[1]} x {picture.shape[0]})")
    return 0

