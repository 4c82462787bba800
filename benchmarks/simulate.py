"""Frames per second of the simulator on 640 x 480 arena scenes (generate + render + noise +
write PCD and JSON), and of each step on its own. Prints one JSON line per measurement."""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.console import print_json, to_json  # noqa: E402
from objcat.io.atomic import atomic_write_text  # noqa: E402
from objcat.io.pcd import write_pcd  # noqa: E402
from objcat.scenes.generate import CONFIGS, generate_scene, render_scene, scene_record, scene_rng  # noqa: E402
from objcat.sensors.presets import get_sensor  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--family", default="arena", choices=sorted(CONFIGS))
    parser.add_argument("--sensor", default="kinect")
    args = parser.parse_args()
    sensor = get_sensor(args.sensor)
    steps: dict[str, list[float]] = {"generate": [], "render": [], "write": [], "frame": []}
    with tempfile.TemporaryDirectory() as tmp:
        for index in range(args.frames + 1):  # frame 0 warms up (imports, Embree)
            t0 = time.perf_counter()
            rng = scene_rng(0, index)
            scene = generate_scene(CONFIGS[args.family], sensor, rng)
            t1 = time.perf_counter()
            rendering = render_scene(scene, sensor, int(rng.integers(2**31)))
            t2 = time.perf_counter()
            record = scene_record(scene, rendering, sensor, index, 0, True)
            stem = Path(tmp) / f"scene_{index:04d}"
            write_pcd(rendering.cloud.with_(normals=None), stem.with_suffix(".pcd"))
            atomic_write_text(stem.with_suffix(".json"), to_json(record, indent=1))
            t3 = time.perf_counter()
            if index:
                for name, seconds in (("generate", t1 - t0), ("render", t2 - t1),
                                      ("write", t3 - t2), ("frame", t3 - t0)):
                    steps[name].append(seconds)
    w, h = sensor.intrinsics.width, sensor.intrinsics.height
    for name, times in steps.items():
        median = statistics.median(times)
        print_json({"benchmark": f"simulate.{name}", "family": args.family,
                    "sensor": sensor.name, "size": f"{w}x{h}", "frames": args.frames,
                    "median_s": round(median, 4),
                    "frames_per_second": round(1 / median, 2),
                    "frames_per_hour": round(3600 / median)})


if __name__ == "__main__":
    main()
