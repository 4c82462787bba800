"""Time the scene pipeline per 640 x 480 frame, end to end and per stage.

Prints JSON lines: one per stage with the median milliseconds over the frames and
repeats, then the end-to-end median. Frames: mOSD learn scenes (real Kinect data), each
run ``--repeats`` times after a warm-up run (numba compilation and caches are not
counted). ``median_cpu_ms`` is the process CPU time per frame: on a shared machine the
wall-clock numbers include waiting for a core, the CPU time does not (everything here
runs on one thread). With ``--db`` the candidates are classified too (the ``classify`` stage).
For scale: PCL's RANSAC plane (20 ms) + EuclideanClusterExtraction (0.63-0.86 s) take
about 0.75 s per mOSD frame on the development machine.

    .venv/bin/python benchmarks/scene.py [--frames 0,5,...] [--repeats 3] [--db DB]
        [--segmenter clusters|patches] [--home DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.io import read_cloud  # noqa: E402
from objcat.scene.pipeline import ScenePipeline  # noqa: E402
from objcat.segment.candidates import CandidateExtractor  # noqa: E402

DATA = Path(os.environ.get("OBJCAT_DATA", Path(__file__).resolve().parents[2] / "shared"
                           / "data"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mosd", type=Path, default=DATA / "mosd" / "learn")
    parser.add_argument("--frames", default="0,5,10,15,20,25,30,35,40,44")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--tolerance", type=float, default=0.05)
    parser.add_argument("--db", type=Path, help="also classify with this model database")
    parser.add_argument("--segmenter", choices=("clusters", "patches"), default="patches")
    parser.add_argument("--home", type=Path, help="also time these simulated home frames")
    args = parser.parse_args()
    classifiers = []
    if args.db is not None:
        from objcat.scene.classify import DatabaseClassifier

        classifiers.append(DatabaseClassifier(args.db))
    pipeline = ScenePipeline(CandidateExtractor(tolerance=args.tolerance,
                                                segmenter=args.segmenter), classifiers)
    clouds = [(read_cloud(args.mosd / f"learn{n}.pcd"), None)
              for n in args.frames.split(",")]
    pipeline.run(clouds[0][0])  # warm-up: numba caches, first-call costs
    sets = [("mosd", clouds)]
    if args.home is not None:
        from objcat.scene.commands import frame_robot

        sets.append(("home", [(read_cloud(p), frame_robot(p, None))
                              for p in sorted(args.home.glob("*.pcd"))]))
    for name, frames in sets:
        time_frames(pipeline, name, frames, args.repeats, bool(classifiers), args.segmenter)


def time_frames(pipeline: ScenePipeline, name: str, frames: list, repeats: int,
                classified: bool, segmenter: str) -> None:
    """Print the per-stage and end-to-end medians over ``frames`` (cloud, robot)."""
    stages: dict[str, list[float]] = {}
    wall, cpu = [], []
    for cloud, robot in frames:
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            result = pipeline.run(cloud, robot)
            wall.append((time.perf_counter() - start) * 1000)
            cpu.append((time.process_time() - start_cpu) * 1000)
            for stage, ms in result.timings_ms.items():
                stages.setdefault(stage, []).append(ms)
    for stage, values in stages.items():
        if stage != "total":
            print(json.dumps({"benchmark": "scene", "frames_from": name, "stage": stage,
                              "median_ms": round(float(np.median(values)), 2)}))
    print(json.dumps({
        "benchmark": "scene", "frames_from": name, "stage": "end_to_end",
        "segmenter": segmenter, "frames": len(frames), "repeats": repeats,
        "classified": classified,
        "median_ms": round(float(np.median(wall)), 2),
        "p90_ms": round(float(np.percentile(wall, 90)), 2),
        "median_cpu_ms": round(float(np.median(cpu)), 2),
        "load_average": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(),
    }))

if __name__ == "__main__":
    main()
