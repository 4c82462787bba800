"""Seconds for a full-size 10-fold cross-validation of the five arena classes (target: 2 min).

The dataset is the ``full`` size of ``objcat experiment noise`` (440 simulated arena scenes,
about 900 examples), simulated and described once into ``--cache`` (default
``out/datasets``) and reused afterwards; only the cross-validation is timed (learning
from the cached facts and examples). Prints one JSON line per repeat and a median line.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.console import print_json  # noqa: E402
from objcat.experiments.crossval import crossvalidate  # noqa: E402
from objcat.experiments.data import PAPER_CLASSES, SimulationSpec, simulated_dataset  # noqa: E402
from objcat.experiments.experiments import SIZES  # noqa: E402
from objcat.experiments.problems import make_problems, plane_sets  # noqa: E402
from objcat.parallel import Executor  # noqa: E402

# Run as a script, this folder comes first on sys.path, where benchmarks/dask.py would stand
# in for the ``dask`` package (here and in spawned workers): drop it before Dask is imported.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cache", type=Path, default=Path("out/datasets"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--folds", type=int, default=10)
    parser.add_argument("--noise", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    spec = SimulationSpec(scenes=SIZES["full"].scenes, seed=0)
    with Executor(workers=args.workers) as executor:
        ds = simulated_dataset(spec, args.cache / spec.name, executor).select(PAPER_CLASSES)
        labels = [e.cls for e in ds.examples.examples]
        problems = make_problems(ds.facts, plane_sets(ds), labels, {"noise": args.noise})
        times = []
        for repeat in range(args.repeats):
            start = time.perf_counter()
            cv = crossvalidate(problems, list(PAPER_CLASSES), args.folds, 0,
                               ds.groups("scene"), executor)
            times.append(time.perf_counter() - start)
            print_json({"benchmark": "crossval", "repeat": repeat, "examples": len(labels),
                        "classes": len(PAPER_CLASSES), "folds": args.folds,
                        "workers": args.workers, "noise": args.noise,
                        "seconds": round(times[-1], 2), "mean": cv.to_dict()["mean"]})
    print_json({"benchmark": "crossval", "median_seconds": round(statistics.median(times), 2),
                "target_seconds": 120})


if __name__ == "__main__":
    main()
