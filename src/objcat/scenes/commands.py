"""``objcat simulate``: write simulated depth frames (PCD + JSON ground truth) to a folder."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from objcat.console import print_json, print_table, to_json
from objcat.errors import InputError, seed_argument
from objcat.io.atomic import check_output
from objcat.lazy import LazyChoices
from objcat.parallel import add_execution_arguments, executor_from_args


def register(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser(
        "simulate", help="render procedural scenes through a simulated depth sensor",
        description="Render procedural rescue-arena or household scenes through a "
                    "simulated depth sensor. Writes scene_NNNN.pcd (organized, fields "
                    "x y z label, mOSD labels) and scene_NNNN.json (camera, objects, "
                    "parts) per scene; the same seed gives byte-identical files.")
    sim.add_argument("family", metavar="FAMILY", help="%(choices)s",
                     choices=LazyChoices("objcat.scenes.generate", "CONFIGS"))
    sim.add_argument("--scenes", type=int, default=10, help="number of scenes (default 10)")
    sim.add_argument("--seed", type=seed_argument, default=0)
    sim.add_argument("--sensor", metavar="SENSOR", default="kinect",
                     choices=LazyChoices("objcat.sensors.presets", "SENSORS"),
                     help="%(choices)s (default: %(default)s)")
    sim.add_argument("--out", type=Path, required=True,
                     help="output folder (--format bag: the bag, .bag for ROS 1, .mcap or "
                          "a folder name for ROS 2)")
    sim.add_argument("--format", choices=("pcd", "bag"), default="pcd",
                     help="pcd: a PCD + JSON per scene (default); bag: one ROS bag with "
                          "each scene as a frame (PointCloud2 with labels, depth image + "
                          "CameraInfo, /tf pose, ground truth JSON on /objcat/scene)")
    sim.add_argument("--rate", type=float, default=10.0,
                     help="--format bag: frames per second of bag time (default 10)")
    sim.add_argument("--start", type=int, default=0,
                     help="index of the first scene (to extend a run)")
    sim.add_argument("--no-noise", action="store_true", help="exact geometry, no sensor noise")
    sim.add_argument("--preview", action="store_true",
                     help="also write scene_NNNN.png (depth and labels, as objcat view)")
    sim.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_execution_arguments(sim)
    sim.set_defaults(func=run_simulate)


def write_scene(index: int, family: str, sensor_name: str, seed: int, noise: bool,
                out: Path, preview: bool) -> tuple[int, int]:
    """Simulate scene ``index`` and write its files; returns (objects, valid points).
    Scenes are independent, so any worker may write any scene."""
    from objcat.io.pictures import render, save_png
    from objcat.scenes.generate import simulate_scene
    from objcat.scenes.record import write_frame
    from objcat.sensors.presets import get_sensor

    sensor = get_sensor(sensor_name)
    rendering, record = simulate_scene(family, sensor, seed, index, noise)
    cloud = rendering.cloud.with_(normals=None)  # true normals stay out of the dataset
    stem = out / f"scene_{index:04d}"
    write_frame(stem, cloud, record)
    if preview and cloud.n_valid:
        save_png(render(cloud), stem.with_suffix(".png"))  # what `objcat view` draws
    return len(record["objects"]), record["valid_points"]


def write_bag(args: argparse.Namespace, noise: bool) -> tuple[int, int]:
    """Simulate the scenes one after another into one bag (frames in order, constant
    memory); returns (objects, valid points)."""
    from objcat.console import progress
    from objcat.io.bags import BagWriter
    from objcat.scenes.generate import simulate_scene
    from objcat.sensors.presets import get_sensor

    if args.rate <= 0:
        raise InputError("--rate", f"must be > 0, got {args.rate}")
    sensor = get_sensor(args.sensor)
    objects = points = 0
    start_ns = 1_700_000_000 * 10**9  # a fixed epoch: the same seed gives the same bag
    with BagWriter(args.out) as bag:
        string = bag.typestore.types["std_msgs/msg/String"]
        indices = range(args.start, args.start + args.scenes)
        for k, index in enumerate(progress(indices, f"simulate {args.family}",
                                           total=args.scenes)):
            rendering, record = simulate_scene(args.family, sensor, args.seed, index, noise)
            cloud = rendering.cloud.with_(normals=None)
            stamp = start_ns + round(k * 1e9 / args.rate)
            bag.write_pose(cloud.pose, stamp, "world", "camera")
            bag.write_cloud("/camera/depth/points", cloud, stamp, "camera")
            bag.write_depth("/camera/depth/image_raw", cloud, stamp, "camera")
            bag.write("/objcat/scene", string(data=to_json(record)), "std_msgs/msg/String",
                      stamp)
            objects += len(record["objects"])
            points += record["valid_points"]
    return objects, points


def run_simulate(args: argparse.Namespace) -> int:
    from objcat.sensors.presets import get_sensor

    if args.scenes < 1:
        raise InputError("--scenes", f"must be >= 1, got {args.scenes}")
    if args.start < 0:
        raise InputError("--start", f"must be >= 0, got {args.start}")
    # before the work: a bad --out fails at once (a bag is a file, or a ROS 2 folder)
    check_output(args.out, folder=args.format == "pcd" or not args.out.suffix)
    sensor = get_sensor(args.sensor)
    noise = not args.no_noise
    started = time.perf_counter()
    if args.format == "bag":
        objects, points = write_bag(args, noise)
    else:
        if args.out.exists() and not args.out.is_dir():
            raise InputError(args.out, "exists and is not a folder")
        args.out.mkdir(parents=True, exist_ok=True)
        indices = range(args.start, args.start + args.scenes)
        out = args.out.resolve()  # absolute: workers may run in another folder
        with executor_from_args(args) as executor:
            counts = executor.map(write_scene, indices, args.family, sensor.name, args.seed,
                                  noise, out, args.preview, desc=f"simulate {args.family}")
        objects = sum(c[0] for c in counts)
        points = sum(c[1] for c in counts)
    seconds = time.perf_counter() - started
    summary = {"family": args.family, "sensor": sensor.name, "scenes": args.scenes,
               "seed": args.seed, "noise": noise, "out": str(args.out), "objects": objects,
               "valid_points": points, "seconds": round(seconds, 3),
               "frames_per_second": round(args.scenes / seconds, 3)}
    if args.json:
        print_json(summary)
    else:
        print_table(list(summary.items()), ["property", "value"])
    return 0
