"""Time plane-set detection after segmentation: candidates, description, rule scores.

Per frame, ``PlaneSetDetector.detect_planes`` (floor removal, adjacency candidates and
runs, the frame's facts and knowledge base, every theory on every candidate, overlap
resolution, boxes) on planes segmented beforehand, as the robot's segmentation already
gives them. Each frame runs ``--repeats`` times after one warm-up pass; the times are
CPU time of this thread (``time.thread_time``: one core, no waiting for a busy one).
Prints one JSON line per stage (median ms per frame) and one with the total.

    objcat simulate nist-arena --scenes 220 --seed 11 --out TRAIN
    objcat dataset build TRAIN --out DS
    objcat learn DS --class C --i 2 --clauselength 6 --minpos 3 --noise 10 --nodes 1000 \
        --out C.pl
    objcat simulate nist-arena --scenes 10 --seed 12 --out SCANS
    .venv/bin/python benchmarks/detect.py SCANS --rules-dataset DS --rules staircase.pl ...
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.io import read_cloud  # noqa: E402
from objcat.relational.plane_sets import up_in_sensor  # noqa: E402
from objcat.scene.classify import RulesClassifier  # noqa: E402
from objcat.scene.detect import PlaneSetDetector, description_pose  # noqa: E402
from objcat.scenes.record import camera_pose  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scans", type=Path, help="folder of scans (.pcd)")
    parser.add_argument("--rules", type=Path, action="append", required=True)
    parser.add_argument("--rules-dataset", type=Path, required=True)
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    detector = PlaneSetDetector(RulesClassifier.from_dataset(args.rules, args.rules_dataset))
    frames = []
    for path in sorted(args.scans.glob("*.pcd"))[: args.frames]:
        cloud = read_cloud(path)
        pose = camera_pose(path)
        frames.append((cloud.flat(), detector.segment(cloud), up_in_sensor(pose),
                       description_pose(cloud, pose)))
    for points, planes, up, pose in frames:  # warm-up
        detector.detect_planes(points, planes, up, pose=pose)
    stages: dict[str, list[float]] = {}
    totals, counts = [], []
    for points, planes, up, pose in frames:
        best = []
        for _ in range(args.repeats):
            start = time.thread_time()
            result = detector.detect_planes(points, planes, up, pose=pose)
            best.append(1000 * (time.thread_time() - start))
        totals.append(float(np.median(best)))
        counts.append((len(planes), len(result.candidates)))
        for name in ("candidates", "describe", "score"):
            stages.setdefault(name, []).append(result.timings_ms[name])
    for name, values in stages.items():
        print(json.dumps({"stage": name, "median_wall_ms": round(float(np.median(values)), 2)}))
    print(json.dumps({
        "benchmark": "detect_after_segmentation", "frames": len(frames),
        "theories": len(detector.classes),
        "rules": sum(len(t.general_rules) for t in detector.rules.theories.values()),
        "planes_median": float(np.median([c[0] for c in counts])),
        "candidates_median": float(np.median([c[1] for c in counts])),
        "median_cpu_ms": round(float(np.median(totals)), 2),
        "max_cpu_ms": round(float(np.max(totals)), 2)}))


if __name__ == "__main__":
    main()
