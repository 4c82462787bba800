"""Evaluate the scene pipeline on the mOSD learn scenes (real Kinect frames).

Object extraction: a ground-truth object (label // 10) counts as extracted when one
candidate overlaps it with IoU >= 0.5; recall and precision per scene category.
Classification: box vs cylindric accuracy of the extracted objects, with a model
database built only from procedural models (no real training data); the database's
classes map to mOSD's two by ``objcat.scene.evaluate.MOSD_CLASS_MAP``.

Prints JSON lines (one per category and clustering tolerance, one per class, the
average precisions) and, with ``--markdown``, the tables for docs/scene.md. The
database is built once into ``--db`` (incremental: an existing file is reused).

    .venv/bin/python benchmarks/scene_eval.py [--per-class 4] [--db out/bench/mosd.db]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.io import read_cloud  # noqa: E402
from objcat.scene.classify import DatabaseClassifier  # noqa: E402
from objcat.scene.evaluate import (  # noqa: E402
    classification_table,
    evaluate_frame,
    extraction_table,
    ground_truth,
    plot_pr_curves,
    pr_curves,
)
from objcat.scene.pipeline import ScenePipeline  # noqa: E402
from objcat.segment.candidates import CandidateExtractor  # noqa: E402
from objcat.shape.classes import load_class_table  # noqa: E402
from objcat.shape.database import BuildConfig, build  # noqa: E402
from objcat.shape.sources import procedural_models  # noqa: E402

DATA = Path(os.environ.get("OBJCAT_DATA", Path(__file__).resolve().parents[2] / "shared"
                           / "data"))


#: the database's classes: the household boxes and cylinders of objcat/data/classes.json
#: (carton left out: see docs/scene.md)
MOSD_DB_CLASSES = ["bottle", "bowl", "box", "can", "cereal_box", "cup", "mug", "plate",
                   "small_box", "tea_box"]


def ensure_database(path: Path, per_class: int, seed: int, descriptor: str) -> float:
    """Build (or complete) the procedural-model database; returns the seconds spent."""
    start = time.perf_counter()
    classes = MOSD_DB_CLASSES
    for _ in build(path, procedural_models(classes, per_class, seed=seed), load_class_table(),
                   BuildConfig(descriptor=descriptor, seed=seed)):
        pass
    return time.perf_counter() - start


def run(mosd: Path, tolerance: float, classifier: DatabaseClassifier | None, out: Path):
    pipeline = ScenePipeline(CandidateExtractor(tolerance=tolerance),
                             [classifier] if classifier else [])
    frames = []
    for path in sorted(mosd.glob("learn*.pcd"), key=lambda p: int(p.stem[5:])):
        cloud = read_cloud(path)
        result = pipeline.run(cloud)
        frames.append(evaluate_frame(result, ground_truth(cloud, path), path.stem))
    return frames


def markdown(rows: list[dict], keys: list[str]) -> str:
    def cell(v):
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(cell(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mosd", type=Path, default=DATA / "mosd" / "learn")
    parser.add_argument("--db", type=Path, default=Path("out/bench/mosd_procedural.db"))
    parser.add_argument("--per-class", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--descriptor", default="sh", help="sh or esf (a new --db)")
    parser.add_argument("--tolerances", default="0.05,0.04")
    parser.add_argument("--out", type=Path, default=Path("out/bench/scene_eval"))
    parser.add_argument("--no-upright", action="store_true",
                        help="size prior without the upright box (the earlier prior)")
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    seconds = ensure_database(args.db, args.per_class, args.seed, args.descriptor)
    print(json.dumps({"benchmark": "scene_eval", "database": str(args.db),
                      "descriptor": args.descriptor, "upright_prior": not args.no_upright,
                      "classes": MOSD_DB_CLASSES, "per_class": args.per_class,
                      "build_seconds": round(seconds, 1)}))
    classifier = DatabaseClassifier(args.db, upright=not args.no_upright)
    tables = []
    for tol in (float(t) for t in args.tolerances.split(",")):
        frames = run(args.mosd, tol, classifier, args.out)
        extraction = extraction_table(frames)
        classes = classification_table(frames)
        curves = pr_curves(frames)
        plot_pr_curves(curves, args.out / f"pr_curves_tol{tol:.2f}.png",
                       f"mOSD learn, procedural-model database, {tol * 100:.0f} cm kernel")
        for row in extraction:
            print(json.dumps({"benchmark": "scene_eval", "tolerance": tol, **row}))
        for row in classes:
            print(json.dumps({"benchmark": "scene_eval", "tolerance": tol, **row}))
        print(json.dumps({"benchmark": "scene_eval", "tolerance": tol, "average_precision":
                          {c: round(v["average_precision"], 3) for c, v in curves.items()}}))
        tables.append((tol, extraction, classes))
    if args.markdown:
        for tol, extraction, classes in tables:
            print(f"\nTolerance {tol * 100:.0f} cm\n")
            print(markdown(extraction, ["category", "frames", "objects", "extracted",
                                        "recall", "candidates", "precision",
                                        "mean_best_iou"]))
            print()
            print(markdown(classes, ["class", "extracted", "correct", "accuracy"]))


if __name__ == "__main__":
    main()
