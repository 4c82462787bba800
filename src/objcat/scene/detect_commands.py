"""``objcat detect``: recognise objects in new scans with learned rules over plane sets.

On one file it writes ``<stem>.json`` and ``<stem>.png`` (each detection's planes
outlined and named) into ``--out`` and prints a table (or the JSON with ``--json``). On a
folder it does that per frame and, where frames carry ground truth (a simulator's JSON
sidecar, mOSD file names), scores the detections: per class precision and recall at
IoU >= 0.5 (``evaluation.json``) and a confusion matrix (``confusion.png``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

PAPER_CLASS_MAP = {"pitch_ramp": "ramp", "roll_ramp": "ramp"}


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "detect", help="recognise objects as plane sets named by learned rules",
        description="Segment each frame into planes, describe them as the rules' dataset "
                    "was, form candidate plane sets from the plane adjacency graph without "
                    "the floor (connected groups, neighbourhoods, staircase runs), score "
                    "every candidate with every class's theory (Laplace-corrected training "
                    "precision of the best covering rule) and keep the best disjoint ones. "
                    "A folder with ground truth is also evaluated.")
    p.add_argument("path", type=Path, help="a cloud file, or a folder of them")
    p.add_argument("--rules", type=Path, action="append", required=True, metavar="RULES.pl",
                   help="rules learned by objcat learn (repeatable; one theory per class)")
    p.add_argument("--rules-dataset", type=Path, metavar="DATASET",
                   help="the dataset the rules were learned from: its segmentation and "
                        "description parameters (default: dataset build's defaults)")
    p.add_argument("--min-score", type=float, default=0.7,
                   help="report candidates whose best rule scores more than this "
                        "(default 0.7, chosen on simulator seed 12)")
    p.add_argument("--class-map", metavar="FILE.json|paper|none", default="paper",
                   help="evaluation: classes counted as one (default 'paper': pitch_ramp "
                        "and roll_ramp are 'ramp'; a JSON object of class -> class)")
    p.add_argument("--min-points", type=int, default=500,
                   help="evaluation: objects with fewer visible points are not in view")
    p.add_argument("--oracle", choices=("candidates", "rules", "both"),
                   help="replace the candidates (by the ground-truth plane sets), the "
                        "rules (by a perfect judge) or both, to decompose the loss")
    p.add_argument("--out", type=Path, default=Path("out/detect"), help="output folder")
    p.add_argument("--no-pictures", action="store_true", help="write no PNG per frame")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=run_detect)


def class_map(spec: str) -> dict[str, str]:
    from objcat.errors import InputError
    from objcat.io.files import read_json

    if spec == "paper":
        return dict(PAPER_CLASS_MAP)
    if spec == "none":
        return {}
    data = read_json(spec)
    if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
        raise InputError(spec, "must be a JSON object of class names to class names")
    return data


def frame_truth(cloud, path: Path):
    """The frame's ground truth, or None when it has none."""
    from objcat.errors import InputError
    from objcat.relational.truth import scene_truth

    if cloud.labels is None:
        return None
    try:
        return scene_truth(cloud, path)
    except InputError:
        return None


def run_frame(detector, path: Path, args: argparse.Namespace, classes: list[str],
              mapping: dict[str, str]):
    """Detect in one frame, write its JSON (and PNG); returns (result, match or None)."""
    from objcat.console import to_json
    from objcat.io import read_cloud
    from objcat.io.atomic import atomic_write_text
    from objcat.relational.plane_sets import up_in_sensor
    from objcat.scene.detect import description_pose
    from objcat.scene.detect_eval import match_frame
    from objcat.scene.detect_render import render_detections
    from objcat.scene.oracle import perfect_scorer, truth_candidates
    from objcat.scene.render import save_png
    from objcat.scenes.record import camera_pose

    cloud = read_cloud(path)
    truth = frame_truth(cloud, path)
    if args.oracle and truth is None:
        from objcat.errors import InputError

        raise InputError(path, "--oracle needs ground truth (a sidecar or an mOSD name)")
    up = up_in_sensor(camera_pose(path))
    if args.oracle is None:
        result = detector.detect(cloud, camera_pose(path))
    else:
        planes = detector.segment(cloud)
        given = truth_candidates(planes, truth) if args.oracle != "rules" else None
        scorer = (perfect_scorer(planes, truth, detector.classes, mapping)
                  if args.oracle != "candidates" else None)
        result = detector.detect_planes(cloud.flat(), planes, up, candidates=given,
                                        scorer=scorer,
                                        pose=description_pose(cloud, camera_pose(path)))
    frame = {"file": str(path), **result.to_dict()}
    atomic_write_text(args.out / f"{path.stem}.json", to_json(frame) + "\n")
    if not args.no_pictures and (cloud.is_organized or cloud.intrinsics is not None):
        save_png(render_detections(cloud, result, detector.classes),
                 args.out / f"{path.stem}.png")
    match = None
    if truth is not None:
        match = match_frame([(d.cls, d.indices) for d in result.detections], truth, classes,
                            mapping, min_points=args.min_points, name=path.stem)
    return result, match


def run_detect(args: argparse.Namespace) -> int:
    import numpy as np

    from objcat.console import print_json, print_table, progress, to_json
    from objcat.errors import InputError
    from objcat.io.atomic import atomic_write_text
    from objcat.io.frames import cloud_files
    from objcat.scene.classify import RulesClassifier
    from objcat.scene.detect import PlaneSetDetector
    from objcat.scene.detect_eval import class_table, confusion, plot_confusion

    if not args.path.exists():
        raise InputError(args.path, "no such file or folder")
    rules = (RulesClassifier.from_dataset(args.rules, args.rules_dataset)
             if args.rules_dataset else RulesClassifier(args.rules))
    # the perfect judge scores a candidate by its IoU (>= 0.5): no rule threshold applies
    judged = args.oracle in ("rules", "both")
    detector = PlaneSetDetector(rules, min_score=0.0 if judged else args.min_score)
    mapping = class_map(args.class_map)
    classes = list(dict.fromkeys(mapping.get(c, c) for c in detector.classes))
    args.out.mkdir(parents=True, exist_ok=True)
    if args.path.is_file():
        result, _ = run_frame(detector, args.path, args, classes, mapping)
        if args.json:
            print_json({"file": str(args.path), **result.to_dict()})
            return 0
        print_table([(i, d.cls, round(d.score, 3), " ".join(d.plane_ids), d.kind,
                      f"rule {d.rule['rule']} [{d.rule['pos']}/{d.rule['neg']}]")
                     for i, d in enumerate(result.detections)],
                    ["#", "class", "score", "planes", "candidate", "why"])
        print(f"{len(result.planes)} planes, {len(result.candidates)} candidates; "
              f"{result.timings_ms['total']:.0f} ms; wrote {args.out / args.path.stem}"
              ".json and .png")
        return 0
    files = cloud_files(args.path)
    if not files:
        raise InputError(args.path, "folder holds no cloud files (.pcd, .npz, .ply)")
    matches, after, detections = [], [], 0
    for path in progress(files, "detect", total=len(files)):
        result, match = run_frame(detector, path, args, classes, mapping)
        after.append(result.timings_ms["after_segmentation"])
        detections += len(result.detections)
        if match is not None:
            matches.append(match)
    summary: dict = {"frames": len(files), "detections": detections,
                     "median_ms_after_segmentation": round(float(np.median(after)), 2),
                     "oracle": args.oracle, "out": str(args.out)}
    if matches:
        rows, cols, matrix = confusion(matches, classes)
        plot_confusion(rows, cols, matrix, args.out / "confusion.png",
                       f"{args.path.name}: {len(matches)} frames"
                       + (f", oracle {args.oracle}" if args.oracle else ""))
        summary["classes"] = class_table(matches, classes)
        summary["confusion"] = {"rows": rows, "columns": cols, "counts": matrix.tolist()}
        summary["ignored"] = sum(1 for m in matches for d in m.detections if d[1] is None)
        atomic_write_text(args.out / "evaluation.json", to_json(summary, indent=1) + "\n")
    if args.json:
        print_json(summary)
        return 0
    print(f"{len(files)} frames, {detections} detections, median "
          f"{summary['median_ms_after_segmentation']} ms per frame after segmentation; "
          f"results in {args.out}")
    if matches:
        print_table([(r["class"], r["objects"], r["detected"], round(r["recall"], 3),
                      r["detections"], r["correct"], round(r["precision"], 3))
                     for r in summary["classes"]],
                    ["class", "objects", "detected", "recall", "detections", "correct",
                     "precision"])
        print(f"{summary['ignored']} detections of support surfaces ignored; confusion "
              f"matrix: {args.out / 'confusion.png'}")
    return 0
