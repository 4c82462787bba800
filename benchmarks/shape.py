"""Speed of the CAD-model classifier: descriptors, database builds, kNN queries.

Prints JSON lines:
- ``descriptor``: ms per descriptor of a ~5000-point noisy Kinect view of a procedural mug
  (SH with Gaussian EDT, SH binary, ESF), median of repeats;
- ``build``: views per second of a database build of procedural home models, in this
  process and on a local Dask cluster of 2 workers (both cores; cluster start-up excluded);
- ``query``: ms per kNN query (with the size prior) against a 50,000-view database of
  synthetic descriptors made from real ones (mixtures of two real view descriptors plus
  a random multiple of the difference of two others, so they spread like real ones),
  next to a brute-force scan.
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.parallel import Executor  # noqa: E402
from objcat.scenes.objects import classes_of, make_object  # noqa: E402
from objcat.sensors.presets import get_sensor  # noqa: E402
from objcat.shape.classes import load_class_table  # noqa: E402
from objcat.shape.database import BuildConfig, ModelDatabase, build  # noqa: E402
from objcat.shape.esf import esf_descriptor  # noqa: E402
from objcat.shape.knn import ShapeClassifier  # noqa: E402
from objcat.shape.sh import SHParams, sh_descriptor  # noqa: E402
from objcat.shape.sources import procedural_models  # noqa: E402
from objcat.shape.views import ViewParams, render_views  # noqa: E402

# Run as a script, this folder comes first on sys.path, where benchmarks/dask.py would stand
# in for the ``dask`` package (here and in spawned workers): drop it before Dask is imported.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]


def median_ms(func, repeats: int) -> tuple[float, float]:
    """Median wall-clock and CPU milliseconds per call (CPU time shows the cost when
    other jobs share the machine)."""
    func()  # warm-up (JIT, caches)
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        func()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return 1000 * statistics.median(wall), 1000 * statistics.median(cpu)


def bench_descriptors() -> None:
    mug = make_object("mug", np.random.default_rng(0)).mesh
    views = render_views(mug, get_sensor("kinect"), ViewParams(), seed=0)
    view = max(views, key=lambda v: len(v.points))
    points = view.points
    for name, func in [("sh_gaussian", lambda: sh_descriptor(points)),
                       ("sh_binary", lambda: sh_descriptor(points, SHParams(voxel="binary"))),
                       ("esf", lambda: esf_descriptor(points))]:
        wall, cpu = median_ms(func, 50)
        print(json.dumps({"bench": "descriptor", "name": name, "points": len(points),
                          "ms": round(wall, 3), "cpu_ms": round(cpu, 3)}), flush=True)


def bench_build(per_class: int = 2) -> None:
    entries = procedural_models(classes_of("home"), per_class, seed=7)
    table = load_class_table()
    for workers in (0, 2):
        with tempfile.TemporaryDirectory() as tmp, Executor(workers=workers) as executor:
            path = Path(tmp) / "bench.sqlite"
            start = time.perf_counter()
            views = sum(len(m.views) for m in build(path, entries, table, BuildConfig(),
                                                    executor))
            seconds = time.perf_counter() - start
        print(json.dumps({"bench": "build", "workers": workers or 1,
                          "backend": "dask" if workers else "in-process",
                          "models": len(entries), "views": views,
                          "views_per_second": round(views / seconds, 1)}), flush=True)


def bench_query(size: int = 50_000, queries: int = 200) -> None:
    entries = procedural_models(classes_of("home"), 2, seed=11)
    table = load_class_table()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "real.sqlite"
        list(build(path, entries, table))
        with ModelDatabase.open(path) as db:
            real = db.view_table()
            sizes = {c: hi for c, (_, hi) in db.class_sizes().items()}
    rng = np.random.default_rng(0)
    real_x = real.descriptors
    n = len(real_x)

    def like_real(count: int, base: np.ndarray) -> np.ndarray:
        """Descriptors spread like real ones: ``base`` plus a random multiple of the
        difference of two real views (isotropic noise would be unlike any descriptor)."""
        c, d = rng.integers(0, n, count), rng.integers(0, n, count)
        out = base + rng.normal(0, 0.1, (count, 1)).astype(np.float32) * (real_x[c] - real_x[d])
        return (out / np.linalg.norm(out, axis=1, keepdims=True)).astype(np.float32)

    a, b = rng.integers(0, n, size), rng.integers(0, n, size)
    w = rng.uniform(0, 1, (size, 1)).astype(np.float32)
    synthetic = like_real(size, w * real_x[a] + (1 - w) * real_x[b])
    classes = real.classes[np.where(w[:, 0] > 0.5, a, b)]
    models = np.array([f"synthetic-{i // 24}" for i in range(size)])
    views = np.arange(size) % 24
    start = time.perf_counter()
    classifier = ShapeClassifier(k=5).fit(synthetic, classes, models, views, sizes)
    fit_seconds = time.perf_counter() - start
    picks = rng.integers(0, n, queries)
    probes = like_real(queries, real_x[picks])
    extents = real.extents[picks]

    def run_indexed():
        for q, e in zip(probes, extents, strict=True):
            classifier.classify(q, e)

    norms = np.einsum("ij,ij->i", synthetic, synthetic)

    def run_brute():
        for q in probes:
            d = norms - 2 * (synthetic @ q.astype(np.float32))
            np.argpartition(d, 5)[:5]

    indexed, indexed_cpu = median_ms(run_indexed, 5)
    brute, brute_cpu = median_ms(run_brute, 3)
    print(json.dumps({"bench": "query", "views": size, "dims": 512, "k": 5,
                      "ms_per_query": round(indexed / queries, 3),
                      "cpu_ms_per_query": round(indexed_cpu / queries, 3),
                      "brute_force_ms": round(brute / queries, 3),
                      "brute_force_cpu_ms": round(brute_cpu / queries, 3),
                      "index_build_s": round(fit_seconds, 2)}), flush=True)


if __name__ == "__main__":
    bench_descriptors()
    bench_query()
    bench_build()
