"""``objcat demo``: the whole pipeline on built-in defaults, with no data from the user.

Each stage appends its part: the demo grows as objcat does.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.console import print_table
from objcat.errors import seed_argument

KINECT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)


def register(subparsers: argparse._SubParsersAction) -> None:
    demo = subparsers.add_parser("demo", help="run objcat end to end on built-in defaults")
    demo.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder")
    demo.add_argument("--seed", type=seed_argument, default=0)
    demo.set_defaults(func=run_demo)


def floor_and_box_cloud(intrinsics: Intrinsics = KINECT, camera_height: float = 0.8,
                        seed: int = 0) -> Cloud:
    """An analytic depth frame: a floor seen from ``camera_height`` and a fronto-parallel
    box face 1.5 m away, with Gaussian depth noise."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:intrinsics.height, 0:intrinsics.width].astype(np.float64)
    ray_y = (v - intrinsics.cy) / intrinsics.fy
    ray_x = (u - intrinsics.cx) / intrinsics.fx
    with np.errstate(divide="ignore"):
        floor_z = np.where(ray_y > 0.01, camera_height / ray_y, np.inf)
    box = (np.abs(ray_x * 1.5) < 0.25) & (ray_y * 1.5 > camera_height - 0.4)
    depth = np.where(box & (floor_z > 1.5), 1.5, floor_z)
    depth = np.where(depth < 4.0, depth, 0.0)
    depth = depth + rng.normal(0, 0.0015, depth.shape) * depth**2
    labels = np.where(depth > 0, np.where(box & (floor_z > 1.5), 20, 1), 0).astype(np.uint32)
    return Cloud(points=intrinsics.backproject(depth), labels=labels, intrinsics=intrinsics)


def run_demo(args: argparse.Namespace) -> int:
    from objcat.io.clouds import write_cloud
    from objcat.io.commands import picture_of, summarise
    from objcat.io.pictures import save_png

    args.out.mkdir(parents=True, exist_ok=True)
    cloud = floor_and_box_cloud(seed=args.seed)
    path = args.out / "scene.pcd"
    write_cloud(cloud, path)
    summary = summarise(cloud, path)
    picture = args.out / "scene.png"
    save_png(picture_of(cloud, None, path), picture)
    print(f"demo scene written to {path}, its picture to {picture}")
    print_table([(k, v) for k, v in summary.items() if k != "bounds"], ["property", "value"])
    from objcat.scene.demo_scene import scene_demo

    print(f"scene pipeline picture: {scene_demo(args.out / 'scene', args.seed)}")

    from objcat.shape.demo import shape_demo

    print("\nclassification from CAD models (procedural models, 24 noisy Kinect views each):")
    print_table(shape_demo(args.out, args.seed), ["object", "classified as", "score",
                                                  "nearest model"])
    from objcat.experiments.experiments import demo as plocrl_demo

    plocrl_demo(args.out / "plocrl", args.seed)
    from objcat.experiments.detect_demo import detect_demo

    picture, rows = detect_demo(args.out / "detect", args.seed)
    print("\nrules learned from simulated arena scans recognise the objects of a fresh scan "
          "(objcat detect):")
    print_table(rows, ["class", "score", "planes", "rule that fired"])
    print(f"picture: {picture}")
    return 0
