"""Time the relational description of 640 x 480 frames after segmentation.

Segments real mOSD Kinect frames (and simulated rescue-arena frames, which hold more
planes) once, then times ``describe`` (plane attributes, angles, adjacency and
directional relations, as Fact values) and, separately, writing the facts as Prolog
text. Prints one JSON line per frame and a summary line; target: median <= 5 ms per
frame for ``describe``.

    python benchmarks/relational.py [--data DIR] [--frames learn0 ...] [--sim N] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.io.clouds import read_cloud  # noqa: E402
from objcat.relational.describe import describe  # noqa: E402
from objcat.scenes.generate import simulate_scene  # noqa: E402
from objcat.segment import KINECT_PARAMS, segment_planes  # noqa: E402
from objcat.sensors.presets import get_sensor  # noqa: E402

DEFAULT_DATA = Path(os.environ.get("OBJCAT_DATA", Path(__file__).resolve().parents[1].parent
                                   / "shared" / "data"))


def median_ms(func, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(1000 * (time.perf_counter() - start))
    return statistics.median(times)


def frames(args: argparse.Namespace):
    for name in args.frames:
        yield name, read_cloud(args.data / "mosd" / "learn" / f"{name}.pcd")
    for index in range(args.sim):
        rendering, _ = simulate_scene("arena", get_sensor("kinect"), 0, index)
        yield f"arena_seed0_{index}", rendering.cloud


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--frames", nargs="+",
                        default=["learn0", "learn10", "learn20", "learn30", "learn40"])
    parser.add_argument("--sim", type=int, default=3, help="simulated arena frames (seed 0)")
    parser.add_argument("--repeat", type=int, default=50)
    args = parser.parse_args()
    describe_ms, prolog_ms = [], []
    for name, cloud in frames(args):
        planes = segment_planes(cloud, KINECT_PARAMS, scene=0).planes
        describe(planes)  # warm up
        d = median_ms(lambda p=planes: describe(p), args.repeat)
        facts = describe(planes)
        w = median_ms(facts.to_prolog, args.repeat)
        describe_ms.append(d)
        prolog_ms.append(w)
        print(json.dumps({"frame": name, "shape": list(cloud.shape), "planes": len(planes),
                          "facts": len(facts), "describe_ms": round(d, 3),
                          "to_prolog_ms": round(w, 3)}))
    print(json.dumps({"benchmark": "relational_describe", "frames": len(describe_ms),
                      "repeat": args.repeat,
                      "median_describe_ms": round(statistics.median(describe_ms), 3),
                      "max_describe_ms": round(max(describe_ms), 3),
                      "median_to_prolog_ms": round(statistics.median(prolog_ms), 3),
                      "target_ms": 5.0}))


if __name__ == "__main__":
    main()
