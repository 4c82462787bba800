"""``objcat simulate``: write simulated depth frames (PCD + JSON ground truth) to a folder."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from objcat.console import print_json, print_table, to_json
from objcat.errors import InputError, seed_argument
from objcat.io.atomic import atomic_write_text, check_output
from objcat.io.pcd import write_pcd
from objcat.io.pictures import render, save_png
from objcat.parallel import add_execution_arguments, executor_from_args
from objcat.scenes.generate import CONFIGS, simulate_scene
from objcat.sensors.presets import SENSORS, get_sensor


def register(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser(
        "simulate", help="render procedural scenes through a simulated depth sensor",
        description="Render procedural rescue-arena or household scenes through a "
                    "simulated depth sensor. Writes scene_NNNN.pcd (organized, fields "
                    "x y z label, mOSD labels) and scene_NNNN.json (camera, objects, "
                    "parts) per scene; the same seed gives byte-identical files.")
    sim.add_argument("family", choices=sorted(CONFIGS))
    sim.add_argument("--scenes", type=int, default=10, help="number of scenes (default 10)")
    sim.add_argument("--seed", type=seed_argument, default=0)
    sim.add_argument("--sensor", choices=sorted(SENSORS), default="kinect")
    sim.add_argument("--out", type=Path, required=True, help="output folder")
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
    sensor = get_sensor(sensor_name)
    rendering, record = simulate_scene(family, sensor, seed, index, noise)
    cloud = rendering.cloud.with_(normals=None)  # true normals stay out of the dataset
    stem = out / f"scene_{index:04d}"
    write_pcd(cloud, stem.with_suffix(".pcd"))
    atomic_write_text(stem.with_suffix(".json"), to_json(record, indent=1) + "\n")
    if preview and cloud.n_valid:
        save_png(render(cloud), stem.with_suffix(".png"))  # what `objcat view` draws
    return len(record["objects"]), record["valid_points"]


def run_simulate(args: argparse.Namespace) -> int:
    if args.scenes < 1:
        raise InputError("--scenes", f"must be >= 1, got {args.scenes}")
    if args.start < 0:
        raise InputError("--start", f"must be >= 0, got {args.start}")
    check_output(args.out, folder=True)
    sensor = get_sensor(args.sensor)
    noise = not args.no_noise
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    indices = range(args.start, args.start + args.scenes)
    out = args.out.resolve()  # absolute: workers may run in another folder
    with executor_from_args(args) as executor:
        counts = executor.map(write_scene, indices, args.family, sensor.name, args.seed, noise,
                              out, args.preview, desc=f"simulate {args.family}")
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
