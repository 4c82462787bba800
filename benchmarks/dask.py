"""Speed-up of a model-database build on a local Dask cluster of two workers vs serial.

The job is ``objcat models build`` of procedural home models (12 classes x --per-class
models, each rendered from 24 viewpoints and described by the SH descriptor; one task
per model). Serial and two-worker builds alternate --repeats times; each writes its own
database, and every two-worker file must be byte-identical to the serial one.

The machine may be shared, so each run also reports the 1-minute load average before
and after it and the CPU cores the build actually got (CPU seconds over wall seconds).
A two-worker build's CPU seconds are those of the worker processes plus those of this
process, which runs the client, the SQLite writes and the local cluster's scheduler and
nannies (``worker_cpu_seconds`` and ``client_cpu_seconds`` apart). Cluster start-up
(worker processes, and each worker's imports and Numba cache loading, which the serial
run pays in its warm-up too) is timed apart: ``speedup`` leaves it out,
``speedup_with_startup`` counts it. ``cpu_efficiency`` (the serial build's CPU seconds
over the two-worker build's, same models) says how much of the CPU time spent was the
job's own work; with both cores free the speed-up is at most ``workers * cpu_efficiency``
(less if the serial build used more than one core).

Sizes: --per-class 6 is 72 models, 1728 views, about 30 CPU seconds per build.

Prints one JSON line per run and a summary line with the medians::

    python benchmarks/dask.py --per-class 6 --repeats 3
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.parallel import Executor  # noqa: E402
from objcat.scenes.objects import classes_of  # noqa: E402
from objcat.shape.classes import load_class_table  # noqa: E402
from objcat.shape.database import BuildConfig, build, model_views  # noqa: E402
from objcat.shape.sources import procedural_models  # noqa: E402


def load() -> float:
    return round(os.getloadavg()[0], 2)


def cpu_seconds(executor: Executor) -> tuple[float, float]:
    """CPU seconds so far of this process and of the workers (0 when in-process)."""
    workers = (sum(executor.client.run(time.process_time).values())
               if executor.client is not None else 0.0)
    return time.process_time(), workers


def warm_up(entry, table) -> None:
    """What a fresh process pays once: imports and loading the Numba cache."""
    model_views(entry, table, BuildConfig().resolved())


def timed_build(path: Path, entries, table, executor: Executor) -> dict:
    """One build; wall seconds, views and cores used (CPU seconds / wall seconds)."""
    load_before = load()
    client_cpu, worker_cpu = cpu_seconds(executor)
    start = time.perf_counter()
    views = sum(len(m.views) for m in build(path, entries, table, BuildConfig(), executor))
    seconds = time.perf_counter() - start
    client_end, worker_end = cpu_seconds(executor)
    client_cpu, worker_cpu = client_end - client_cpu, worker_end - worker_cpu
    cpu = client_cpu + worker_cpu
    split = ({"worker_cpu_seconds": round(worker_cpu, 2),
              "client_cpu_seconds": round(client_cpu, 2)} if executor.client else {})
    return {"seconds": round(seconds, 2), "views": views, "cpu_seconds": round(cpu, 2),
            **split, "views_per_second": round(views / seconds, 2),
            "cores_used": round(cpu / seconds, 2),
            "load_before": load_before, "load_after": load()}


def main() -> None:
    # Run as a script, this file's folder comes first on sys.path, where this file would
    # stand in for the ``dask`` package (here and in the spawned workers); Dask is only
    # imported when the first cluster starts, so dropping the folder now is in time.
    here = Path(__file__).parent.resolve()
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != here]
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--per-class", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    entries = procedural_models(classes_of("home"), args.per_class, seed=7)
    table = load_class_table()
    warm_up(entries[0], table)
    serial_s, dask_s, startup_s, serial_cpu, dask_cpu = [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            serial_db = Path(tmp) / f"serial-{repeat}.sqlite"
            run = timed_build(serial_db, entries, table, Executor())
            serial_s.append(run["seconds"])
            serial_cpu.append(run["cpu_seconds"])
            print(json.dumps({"bench": "models_build", "backend": "in-process",
                              "models": len(entries), **run}), flush=True)
            start = time.perf_counter()
            with Executor(workers=args.workers) as executor:
                executor.client.wait_for_workers(args.workers)
                executor.client.run(warm_up, entries[0], table)  # imports, JIT cache
                startup_s.append(time.perf_counter() - start)
                dask_db = Path(tmp) / f"dask-{repeat}.sqlite"
                run = timed_build(dask_db, entries, table, executor)
            dask_s.append(run["seconds"])
            dask_cpu.append(run["cpu_seconds"])
            identical = dask_db.read_bytes() == serial_db.read_bytes()
            print(json.dumps({"bench": "models_build", "backend": "dask-local",
                              "workers": args.workers, "models": len(entries),
                              "startup_seconds": round(startup_s[-1], 2), **run,
                              "identical_to_serial": identical}), flush=True)
            if not identical:
                raise SystemExit("the two-worker database differs from the serial one")
    serial, dask, startup = (statistics.median(x) for x in (serial_s, dask_s, startup_s))
    print(json.dumps({"bench": "models_build_speedup", "workers": args.workers,
                      "models": len(entries), "views_per_model": 24,
                      "repeats": args.repeats, "cpus": os.cpu_count(),
                      "serial_seconds": serial, "dask_seconds": dask,
                      "startup_seconds": round(startup, 2),
                      "speedup": round(serial / dask, 2),
                      "speedup_with_startup": round(serial / (dask + startup), 2),
                      # CPU seconds of the serial build over those of the two-worker
                      # build (workers and this process): the share that was the job's work
                      "cpu_efficiency": round(statistics.median(serial_cpu)
                                              / statistics.median(dask_cpu), 2),
                      "load_average_1_5_15": [round(x, 2) for x in os.getloadavg()]}),
          flush=True)


if __name__ == "__main__":
    main()
