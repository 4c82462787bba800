"""Speed of naming one candidate: descriptor + calibrated kNN with the upright size prior,
against 50,000 views; with DB's scene stacker (when it has one), descriptor + the
stacker's features (20 nearest views, geometric features) + its forest.

The 50,000-view database is synthetic as in ``benchmarks/shape.py`` (mixtures of real
SH view descriptors of DB, spread like real ones), with DB's calibration attached; the
candidates are a placed view (a mug standing on a plane 1.8 m away, ~600 points) and a
zoomed view (~5000 points) of a procedural mug. Prints JSON lines: wall and CPU ms per
candidate (median of repeats), descriptor and kNN separately.

    python benchmarks/candidate.py --db home.db
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.scenes.objects import make_object  # noqa: E402
from objcat.segment.candidates import OrientedBox  # noqa: E402
from objcat.sensors.presets import get_sensor  # noqa: E402
from objcat.shape.database import ModelDatabase  # noqa: E402
from objcat.shape.descriptors import describe  # noqa: E402
from objcat.shape.knn import ShapeClassifier  # noqa: E402
from objcat.shape.stacking import stack_features  # noqa: E402
from objcat.shape.views import ViewParams, render_views  # noqa: E402


def median_ms(func, calls: int, repeats: int = 5) -> tuple[float, float]:
    walls, cpus = [], []
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        for _ in range(calls):
            func()
        walls.append((time.perf_counter() - wall) * 1000 / calls)
        cpus.append((time.process_time() - cpu) * 1000 / calls)
    return statistics.median(walls), statistics.median(cpus)


def synthetic_classifier(db_path: Path, size: int) -> ShapeClassifier:
    with ModelDatabase.open(db_path) as db:
        real = db.view_table()
        ranges = db.class_sizes()
        calibration = db.calibration()
    rng = np.random.default_rng(0)
    x = real.descriptors
    a, b, c, d = (rng.integers(0, len(x), size) for _ in range(4))
    w = rng.uniform(0, 1, (size, 1)).astype(np.float32)
    out = w * x[a] + (1 - w) * x[b] + rng.normal(0, 0.1, (size, 1)).astype(np.float32) \
        * (x[c] - x[d])
    out = (out / np.linalg.norm(out, axis=1, keepdims=True)).astype(np.float32)
    classes = real.classes[np.where(w[:, 0] > 0.5, a, b)]
    models = np.array([f"synthetic-{i // 24}" for i in range(size)])
    from objcat.shape.calibration import Calibration

    if calibration is not None:  # keep the map, drop the view-count check
        calibration = Calibration(calibration.x, calibration.y, calibration.samples, size,
                                  calibration.max_distance)
    return ShapeClassifier(k=5).fit(out, classes, models, np.arange(size) % 24,
                                    {k: hi for k, (_, hi) in ranges.items()},
                                    {k: lo for k, (lo, _) in ranges.items()},
                                    calibration=calibration)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", type=Path, required=True, help="a calibrated SH database")
    parser.add_argument("--views", type=int, default=50_000)
    parser.add_argument("--calls", type=int, default=50)
    args = parser.parse_args()
    classifier = synthetic_classifier(args.db, args.views)
    with ModelDatabase.open(args.db) as db:
        stacker = db.stacker()
    with ModelDatabase.open(args.db) as db:
        config = db.config.resolved()
    mesh = make_object("mug", np.random.default_rng(3)).mesh
    sensor = get_sensor("kinect")
    placed = render_views(mesh, sensor, ViewParams(azimuths=1, elevations=(), ranges=(1.8,),
                                                   range_elevations=(35.0,)), seed=1)[0]
    zoomed = render_views(mesh, sensor, ViewParams(azimuths=1, elevations=(45.0,)),
                          seed=1)[0]
    upright = np.array([0.12, 0.09, 0.1])
    for name, view in (("placed", placed), ("zoomed", zoomed)):
        points = view.points.astype(np.float64)
        descriptor = describe(points, config.descriptor, config.settings)
        d_wall, d_cpu = median_ms(lambda p=points: describe(p, config.descriptor,
                                                            config.settings), args.calls)
        k_wall, k_cpu = median_ms(lambda q=descriptor: classifier.classify(
            q, upright, upright=upright), args.calls)
        stacked = {}
        if stacker is not None:
            box = OrientedBox(points.mean(axis=0), np.eye(3), np.ptp(points, axis=0))

            def name_stacked(q=descriptor, p=points, b=box):
                return stacker.predict(stack_features(classifier, q, p, b))

            s_wall, s_cpu = median_ms(name_stacked, args.calls)
            stacked = {"stacked_ms": round(s_wall, 3), "stacked_cpu_ms": round(s_cpu, 3),
                       "stacked_total_cpu_ms": round(d_cpu + s_cpu, 3)}
        print(json.dumps({"bench": "candidate", "view": name, "points": len(points), **stacked,
                          "views": args.views, "calibrated": classifier.calibration_
                          is not None,
                          "descriptor_ms": round(d_wall, 3), "descriptor_cpu_ms":
                          round(d_cpu, 3), "knn_ms": round(k_wall, 3),
                          "knn_cpu_ms": round(k_cpu, 3),
                          "total_ms": round(d_wall + k_wall, 3),
                          "total_cpu_ms": round(d_cpu + k_cpu, 3)}), flush=True)


if __name__ == "__main__":
    main()
