"""Plane segmentation speed on the mOSD learn frames (640 x 480 Kinect).

Prints one JSON line per thread count:
    {"frames": N, "threads": T, "median_ms": {"normals", "region_growing", "attributes",
     "total"}}
medians over every frame and repeat (the machine may be shared: repeats smooth noise).
Usage: python benchmarks/segmentation.py [--data DIR] [--repeats 3] [--threads 1 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from segmentation_quality import default_data  # noqa: E402

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.console import print_json, progress  # noqa: E402
from objcat.io import read_cloud  # noqa: E402
from objcat.segment import KINECT_PARAMS, segment_planes  # noqa: E402

STAGES = ("normals", "region_growing", "attributes", "total")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=None)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--cpu", action="store_true",
                        help="time with CPU time of the calling thread instead of the wall "
                             "clock (for a shared machine; meaningful with 1 thread only)")
    args = parser.parse_args()
    data = args.data or default_data()
    files = sorted(data.glob("learn*.pcd"), key=lambda p: int(p.stem[5:]))
    clouds = [read_cloud(f) for f in files]
    segment_planes(clouds[0], KINECT_PARAMS)  # compile / load the numba cache
    clock = time.thread_time if args.cpu else time.perf_counter
    for threads in args.threads:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        times = {stage: [] for stage in STAGES}
        for _ in progress(range(args.repeats), f"{threads} thread(s)"):
            for cloud in clouds:
                timings = segment_planes(cloud, KINECT_PARAMS, clock=clock).timings_ms
                for stage in STAGES:
                    times[stage].append(timings[stage])
        print_json({"frames": len(clouds), "threads": numba.get_num_threads(),
                    "median_ms": {s: round(float(np.median(times[s])), 2) for s in STAGES}})


if __name__ == "__main__":
    main()
