"""Where the scene extraction loses: every ground-truth object and every false candidate
of a folder of frames, put into one row of a loss table.

An object is *extracted* (a candidate overlaps it at IoU >= 0.5) or lost as:

* ``tiny``: fewer visible points than the extractor's ``min_points``;
* ``merged``: one candidate holds at least half of it but also much else (with another
  object, its host, or the background: ``merged_with`` says which);
* ``split``: its points lie in two or more candidates, none holding half;
* ``rejected: REASON``: a dropped cluster (region prior, supported filter, size) would
  have extracted it;
* ``in support``: most of its points are in a support plane's inliers (a plate within
  the table's band);
* ``not clustered``: most of its points are in no candidate and no support (below the
  height band, beyond the range, or a cluster under ``min_points``).

A false candidate (extracting no object) is ``fragment`` (most of its points from one
object that another candidate extracts or that is split), ``merge`` (several objects,
none at IoU 0.5) or ``background`` (walls, floor, no object).

Prints one JSON line per frame set with the table by class; ``--details`` also lists
every lost object (frame, id, class, points, reason).

    .venv/bin/python benchmarks/scene_loss.py DIR [DIR...] [--segmenter clusters|patches]
        [--details] [--parity even|odd]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from objcat import runtime  # noqa: E402

runtime.configure()

from objcat.io import read_cloud  # noqa: E402
from objcat.scene.evaluate import ground_truth  # noqa: E402
from objcat.segment.candidates import CandidateExtractor  # noqa: E402
from objcat.segment.support import frame_robot  # noqa: E402


def frame_losses(extractor: CandidateExtractor, path: Path) -> tuple[list[dict], list[dict]]:
    """(one row per ground-truth object, one row per false candidate) of one frame."""
    cloud = read_cloud(path)
    truth = ground_truth(cloud, path)
    result = extractor.extract(cloud, frame_robot(path, None))
    ids = truth.object_ids
    n_ids = int(ids.max(initial=0)) + 1
    sizes = np.bincount(ids, minlength=n_ids)
    support_pts = np.concatenate([p.indices for p in result.supports]) if result.supports \
        else np.zeros(0, int)
    in_support = np.bincount(ids[support_pts], minlength=n_ids)

    def inter(cands):
        return np.array([np.bincount(ids[c.indices], minlength=n_ids) for c in cands]
                        ).reshape(len(cands), n_ids)

    accepted = inter(result.candidates)
    dropped = inter([c for c, _ in result.rejected])
    cand_sizes = accepted.sum(axis=1)
    iou = accepted / np.maximum(cand_sizes[:, None] + sizes[None] - accepted, 1)
    rej_sizes = dropped.sum(axis=1)
    rej_iou = dropped / np.maximum(rej_sizes[:, None] + sizes[None] - dropped, 1)
    objects, extracted_by = [], {}
    for oid, cls in sorted(truth.classes.items()):
        n = int(sizes[oid])
        row = {"frame": path.stem, "id": oid, "class": cls, "points": n,
               "category": truth.category}
        col = iou[:, oid]
        if len(col) and col.max() >= 0.5:
            extracted_by[int(np.argmax(col))] = oid
            row["loss"] = "extracted"
        elif n < extractor.min_points:
            row["loss"] = "tiny"
        elif len(col) and accepted[:, oid].max() >= 0.5 * n:
            k = int(np.argmax(accepted[:, oid]))
            others = [(int(j), int(accepted[k, j])) for j in np.flatnonzero(accepted[k])
                      if j != oid and accepted[k, j] >= 0.1 * n]
            row["loss"] = "merged"
            row["merged_with"] = [truth.classes.get(j, "background" if j <= 1 else "?")
                                  for j, _ in sorted(others, key=lambda t: -t[1])]
        elif len(col) and (accepted[:, oid] >= 0.15 * n).sum() >= 2:
            row["loss"] = "split"
            row["parts"] = sorted((int(v) for v in accepted[:, oid] if v >= 0.15 * n),
                                  reverse=True)
        elif len(rej_iou) and rej_iou[:, oid].max() >= 0.5:
            row["loss"] = "rejected: " + result.rejected[int(np.argmax(rej_iou[:, oid]))][1]
        elif len(rej_iou) and dropped[:, oid].max() >= 0.5 * n:
            row["loss"] = "rejected (merged): " + result.rejected[
                int(np.argmax(dropped[:, oid]))][1]
        elif in_support[oid] >= 0.5 * n:
            row["loss"] = "in support"
        else:
            row["loss"] = "not clustered"
            row["best_iou"] = round(float(col.max()), 2) if len(col) else 0.0
        objects.append(row)
    false = []
    for k, cand in enumerate(result.candidates):
        if k in extracted_by:
            continue
        counts = accepted[k].copy()
        top = int(np.argmax(counts))
        share = counts[top] / max(cand_sizes[k], 1)
        big = [j for j in np.flatnonzero(counts >= 0.2 * cand_sizes[k]) if j > 1]
        if top <= 1:
            kind = "background"
        elif len(big) >= 2:
            kind = "merge"
        else:
            kind = "fragment"
        false.append({"frame": path.stem, "kind": kind, "category": truth.category,
                      "class": truth.classes.get(top, "background"),
                      "points": int(cand_sizes[k]), "share": round(float(share), 2),
                      "size": [round(float(v), 2) for v in cand.box.size],
                      "gap": round(cand.gap, 3), "support": cand.support})
    return objects, false


def table(objects: list[dict], false: list[dict]) -> dict:
    """Per class: objects, extracted, recall and the loss counts; false candidates."""
    by_class: dict[str, Counter] = defaultdict(Counter)
    for o in objects:
        by_class[o["class"]][o["loss"]] += 1
        by_class["all"][o["loss"]] += 1
    rows = {}
    for cls, counts in sorted(by_class.items(), key=lambda kv: (kv[0] == "all", kv[0])):
        total = sum(counts.values())
        rows[cls] = {"objects": total, "extracted": counts["extracted"],
                     "recall": round(counts["extracted"] / total, 3),
                     **{k: v for k, v in sorted(counts.items()) if k != "extracted"}}
    fp: dict[str, Counter] = defaultdict(Counter)
    for f in false:
        fp[f["class"]][f["kind"]] += 1
    n_true = by_class["all"]["extracted"]
    categories = {}
    for cat in sorted({o["category"] for o in objects} - {""}):
        got = sum(o["loss"] == "extracted" for o in objects if o["category"] == cat)
        n_cat = sum(o["category"] == cat for o in objects)
        n_false = sum(f["category"] == cat for f in false)
        categories[cat] = {"objects": n_cat, "extracted": got,
                           "recall": round(got / n_cat, 3),
                           "precision": round(got / max(got + n_false, 1), 3)}
    return {"classes": rows, "categories": categories,
            "false_candidates": {c: dict(v) for c, v in sorted(fp.items())},
            "candidates": n_true + len(false), "true": n_true,
            "precision": round(n_true / max(n_true + len(false), 1), 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path)
    parser.add_argument("--segmenter", choices=("clusters", "patches"), default="patches")
    parser.add_argument("--details", action="store_true")
    parser.add_argument("--parity", choices=("even", "odd"),
                        help="only frames whose number is even / odd (mOSD tuning split)")
    args = parser.parse_args()
    extractor = CandidateExtractor(segmenter=args.segmenter)
    for folder in args.folders:
        objects, false = [], []
        for path in sorted(folder.glob("*.pcd")):
            digits = "".join(ch for ch in path.stem if ch.isdigit())
            if args.parity and digits and int(digits) % 2 != (args.parity == "odd"):
                continue
            o, f = frame_losses(extractor, path)
            objects += o
            false += f
        print(json.dumps({"benchmark": "scene_loss", "folder": str(folder),
                          "segmenter": args.segmenter, **table(objects, false)}))
        if args.details:
            for o in objects:
                if o["loss"] != "extracted":
                    print(json.dumps(o))
            for f in false:
                print(json.dumps({"false": True, **f}))


if __name__ == "__main__":
    main()
