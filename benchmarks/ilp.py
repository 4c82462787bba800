"""Time the ILP learner: seconds to learn each class and nodes searched per second.

Until the simulated rescue-arena dataset exists this uses the synthetic plane-set
problem (``objcat.ilp.synthetic``: 900 examples, 5 classes, about 48k background facts).
Single process, single core (NumPy's and numba's threads are pinned to one before
import); one warm-up run first loads the compiled kernels. Prints one JSON line per class
(median wall and CPU seconds of ``--repeats`` runs) and a summary line.
Usage: python benchmarks/ilp.py [--examples 900] [--clutter 4] [--clauselength 5]
       python benchmarks/ilp.py --dataset FOLDER    # an objcat dataset (its .b settings)
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
             "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.ilp import Problem, induce, synthetic  # noqa: E402
from objcat.relational.aleph import dataset_problem  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--examples", type=int, default=900)
    parser.add_argument("--clutter", type=int, default=4)
    parser.add_argument("--clauselength", type=int, default=5)
    parser.add_argument("--nodes", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dataset", help="objcat dataset folder instead of synthetic data")
    args = parser.parse_args()
    if args.dataset:
        from objcat.relational.dataset import load_dataset
        dataset, facts = load_dataset(args.dataset)
        classes = dataset.classes
        summary = {"benchmark": "ilp", "dataset": args.dataset,
                   "examples": len(dataset.examples), "facts": len(list(facts)), "classes": {}}

        def make(cls):
            return dataset_problem(args.dataset, cls)
    else:
        data = synthetic.generate(args.examples, seed=args.seed, clutter=args.clutter)
        classes = synthetic.CLASSES
        summary = {"benchmark": "ilp", "examples": args.examples, "facts": len(data.facts),
                   "classes": {}}

        def make(cls):
            return synthetic.problem(data, cls, clauselength=args.clauselength,
                                     nodes=args.nodes)
    induce(Problem.from_files(Path(__file__).resolve().parents[1] / "tests/data/trains/trains"))
    for cls in classes:
        runs = []
        for _ in range(args.repeats):
            problem = make(cls)
            start, cpu = time.perf_counter(), time.process_time()
            theory = induce(problem)
            runs.append((time.perf_counter() - start, theory, time.process_time() - cpu))
        seconds = statistics.median(r[0] for r in runs)
        cpu = statistics.median(r[2] for r in runs)
        theory = runs[0][1]
        line = {"class": cls, "seconds": round(seconds, 4), "cpu_seconds": round(cpu, 4),
                "nodes": theory.nodes, "nodes_per_second": round(theory.nodes / seconds, 1),
                "nodes_per_cpu_second": round(theory.nodes / cpu, 1),
                "rules": len(theory.rules),
                "pos_covered_by_first_rule": theory.rules[0].pos,
                "first_rule": theory.rules[0].clause}
        summary["classes"][cls] = line["seconds"]
        summary.setdefault("cpu", {})[cls] = line["cpu_seconds"]
        print(json.dumps(line), flush=True)
    summary["max_seconds"] = max(summary["classes"].values())
    summary["max_cpu_seconds"] = max(summary["cpu"].values())
    if args.dataset:
        print(json.dumps(summary))
        return
    with tempfile.TemporaryDirectory() as tmp:     # the classic three files, as ALEPH reads
        stem = Path(tmp) / "box"
        synthetic.write_files(data, "box", stem, clauselength=args.clauselength)
        start = time.perf_counter()
        problem = Problem.from_files(stem)
        summary["load_files_seconds"] = round(time.perf_counter() - start, 4)
        start = time.perf_counter()
        induce(problem)
        summary["learn_box_from_files_seconds"] = round(time.perf_counter() - start, 4)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
