"""Decompose the naming loss on labelled frames: extraction vs classification.

Runs the candidate extractor once per frame of FOLDER (``objcat simulate`` output or
mOSD files), then names every extracted candidate and every oracle candidate (the
object's ground-truth points, i.e. a perfect extractor) with a model database, and
prints per class: objects, extracted, named right of the extracted, named right with
the oracle; and the confusion matrices. JSON lines; ``--markdown`` adds the tables for
docs/shape.md.

    python benchmarks/naming.py FOLDER --db home.db [--mosd] [--no-stacker] [--markdown]
"""

from __future__ import annotations

import argparse
import json
import pickle
from pathlib import Path

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.experiments.naming import CHAIR_META, confusion, decomposition, folder_samples  # noqa: E402
from objcat.scene.classify import DatabaseClassifier  # noqa: E402
from objcat.scene.evaluate import MOSD_CLASS_MAP, map_class  # noqa: E402
from objcat.scene.pipeline import UNKNOWN  # noqa: E402
from objcat.segment.candidates import CandidateExtractor  # noqa: E402
from objcat.shape.calibration import plot_reliability, reliability  # noqa: E402

HOME_CLASSES = ("table", "dining_chair", "office_chair", "armchair", "mug", "cup", "bowl",
                "plate", "bottle", "can", "cereal_box", "ball")


def markdown(rows: list[dict], keys: list[str]) -> str:
    def cell(v):
        return f"{v:.2f}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(cell(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--db", type=Path, required=True)
    parser.add_argument("--mosd", action="store_true", help="mOSD frames (box / cylindric)")
    parser.add_argument("--tolerance", type=float, default=0.05, help="clustering kernel")
    parser.add_argument("--min-score", type=float, default=0.0)
    parser.add_argument("--limit", type=int, default=None, help="first N frames only")
    parser.add_argument("--cache", type=Path, default=None,
                        help="pickle of the extracted samples (reused when present)")
    parser.add_argument("--reliability", type=Path, default=None, metavar="PNG",
                        help="write the reliability diagram of the extracted and oracle "
                             "objects' scores")
    parser.add_argument("--no-stacker", action="store_true",
                        help="name by the kNN vote even when the database has a scene "
                             "stacker")
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()
    if args.cache and args.cache.is_file():
        samples = pickle.loads(args.cache.read_bytes())
    else:
        samples = folder_samples(args.folder, CandidateExtractor(tolerance=args.tolerance),
                                 pattern="learn*.pcd" if args.mosd else "*.pcd",
                                 limit=args.limit)
        if args.cache:
            args.cache.parent.mkdir(parents=True, exist_ok=True)
            args.cache.write_bytes(pickle.dumps(samples))
    classifier = DatabaseClassifier(args.db, stacked=not args.no_stacker)
    labels, scores, best = [], [], []
    for s in samples:
        verdict = classifier.classify_points(s.points, s.box, s.box, s.upright)
        top = max(verdict.scores, key=lambda c: (verdict.scores[c], c), default=UNKNOWN)
        score = verdict.scores.get(top, 0.0)
        labels.append(top if score >= args.min_score and score > 0 else UNKNOWN)
        scores.append(score)
        best.append(top)
    class_map = MOSD_CLASS_MAP if args.mosd else None
    classes = None if args.mosd else HOME_CLASSES
    tables = {"classes": decomposition(samples, labels, classes, class_map)}
    if not args.mosd:
        meta = dict(CHAIR_META)
        tables["meta"] = decomposition(samples, labels, classes, meta)
    kinds = {}
    for kind in ("extracted", "oracle"):
        keep = [i for i, s in enumerate(samples) if s.kind == kind
                and (classes is None or samples[i].truth in classes)]
        kinds[kind] = confusion([samples[i].truth for i in keep],
                                [labels[i] if not class_map else class_map.get(labels[i],
                                 labels[i]) for i in keep])
    for name, rows in tables.items():
        for row in rows:
            print(json.dumps({"benchmark": "naming", "table": name, **row}))
    for kind, matrix in kinds.items():
        print(json.dumps({"benchmark": "naming", "confusion": kind, "matrix": matrix}))
    curves = {}
    for kind in ("extracted", "oracle"):
        keep = [i for i, s in enumerate(samples) if s.kind == kind
                and (classes is None or s.truth in classes)]
        named = [map_class(labels[i] if labels[i] != UNKNOWN else best[i], class_map)
                 for i in keep]
        rel = reliability([scores[i] for i in keep],
                          [named[j] == map_class(samples[i].truth, None)
                           for j, i in enumerate(keep)])
        curves[kind] = rel
        unknown = sum(labels[i] == UNKNOWN for i in keep)
        print(json.dumps({"benchmark": "naming", "calibration": kind, "ece": rel["ece"],
                          "accuracy": rel["accuracy"], "samples": rel["samples"],
                          "unknown": unknown, "min_score": args.min_score,
                          "bins": rel["bins"]}))
    if args.reliability:
        plot_reliability(curves, args.reliability,
                         f"{args.folder.name}: scene candidates, {args.db.name}")
    false = [labels[i] for i, s in enumerate(samples) if s.kind == "false"]
    print(json.dumps({"benchmark": "naming", "false_candidates": len(false),
                      "named_unknown": sum(lab == UNKNOWN for lab in false)}))
    if args.markdown:
        keys = ["class", "objects", "extracted", "named", "named_of_extracted",
                "oracle_named", "oracle_accuracy"]
        for name, rows in tables.items():
            print(f"\n{name}\n\n" + markdown(rows, keys))


if __name__ == "__main__":
    main()
