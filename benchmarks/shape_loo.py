"""Leave-one-model-out accuracy of CAD-model classification on the procedural home classes.

For each descriptor (SH, ESF) a database of N procedural models per home class is built
(24 noisy Kinect views each; reused and extended if it exists); then every view of every
model is classified by kNN against the views of all *other* models, with and without the
bounding-box size prior. Prints one JSON line per (descriptor, prior) with per-class
accuracy, and with ``--markdown`` writes the table for docs/shape.md.

    python benchmarks/shape_loo.py --per-class 10 --workers 2 --markdown out/shape_loo.md
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.parallel import Executor  # noqa: E402
from objcat.scenes.objects import classes_of  # noqa: E402
from objcat.shape.classes import load_class_table  # noqa: E402
from objcat.shape.database import BuildConfig, ModelDatabase, build  # noqa: E402
from objcat.shape.knn import ShapeClassifier  # noqa: E402
from objcat.shape.sources import procedural_models  # noqa: E402

# Run as a script, this folder comes first on sys.path, where benchmarks/dask.py would stand
# in for the ``dask`` package (here and in spawned workers): drop it before Dask is imported.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]


def leave_one_model_out(db: ModelDatabase, k: int, size_prior: bool) -> dict:
    table = db.view_table()
    classifier = ShapeClassifier.from_database(db, k=k, size_prior=size_prior)
    hits: dict[str, list[bool]] = {}
    for i in range(len(table.models)):
        result = classifier.classify(table.descriptors[i], table.extents[i],
                                     exclude_model=table.models[i])
        hits.setdefault(str(table.classes[i]), []).append(result.label == table.classes[i])
    per_class = {c: float(np.mean(v)) for c, v in sorted(hits.items())}
    overall = float(np.mean([h for v in hits.values() for h in v]))
    return {"accuracy": overall, "mean_class_accuracy": float(np.mean(list(per_class.values()))),
            "per_class": per_class, "views": len(table.models),
            "models": len(set(table.models.tolist()))}


def markdown(results: list[dict]) -> str:
    columns = [(r["descriptor"], r["size_prior"]) for r in results]
    classes = sorted(results[0]["per_class"])
    head = "| class | " + " | ".join(f"{d.upper()}{' + prior' if p else ''}"
                                    for d, p in columns) + " |"
    lines = [head, "|" + "---|" * (len(columns) + 1)]
    for c in classes:
        lines.append(f"| {c} | " + " | ".join(f"{100 * r['per_class'][c]:.1f}"
                                             for r in results) + " |")
    lines.append("| **all views** | " + " | ".join(f"**{100 * r['accuracy']:.1f}**"
                                                 for r in results) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-class", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--k", type=int, default=5)
    parser.add_argument("--descriptors", nargs="+", default=["sh", "esf"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--dir", type=Path, default=Path("out/shape_loo"))
    parser.add_argument("--markdown", type=Path, default=None)
    args = parser.parse_args()

    classes = classes_of("home")
    entries = procedural_models(classes, args.per_class, args.seed)
    table = load_class_table()
    results = []
    with Executor(workers=args.workers) as executor:
        for name in args.descriptors:
            path = args.dir / f"home_{name}_{args.per_class}.sqlite"
            start = time.perf_counter()
            added = sum(1 for _ in build(path, entries, table,
                                         BuildConfig(descriptor=name, seed=args.seed),
                                         executor))
            build_seconds = time.perf_counter() - start
            with ModelDatabase.open(path) as db:
                for prior in (False, True):
                    start = time.perf_counter()
                    result = leave_one_model_out(db, args.k, prior)
                    result.update(descriptor=name, size_prior=prior, k=args.k,
                                  per_class_models=args.per_class, seed=args.seed,
                                  models_built=added, build_seconds=round(build_seconds, 1),
                                  loo_seconds=round(time.perf_counter() - start, 1))
                    results.append(result)
                    print(json.dumps(result), flush=True)
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(markdown(results))


if __name__ == "__main__":
    main()
